#include "engine/robot/ur/ur_clients.h"

#include <cstdlib>

#include "engine/core/error.h"

namespace cairn::robot::ur {

UrAddress ParseUrAddress(const std::string& url) {
  const std::string prefix = "ur://";
  const auto bad = [&](const std::string& why) {
    return InputError("--robot '" + url + "': " + why +
                      " (ur://HOST or ur://HOST?rtde=P&script=P&dashboard=P)");
  };
  if (url.rfind(prefix, 0) != 0) throw bad("not a ur:// address");
  UrAddress address;
  const std::string rest = url.substr(prefix.size());
  const size_t question = rest.find('?');
  address.host = rest.substr(0, question);
  if (address.host.empty()) throw bad("no host");
  if (address.host.find(':') != std::string::npos || address.host.find('/') != std::string::npos) {
    throw bad("the host is a name or an IPv4 address; ports go in the query");
  }
  if (question == std::string::npos) return address;
  std::string query = rest.substr(question + 1);
  size_t start = 0;
  while (start < query.size()) {
    const size_t amp = query.find('&', start);
    const std::string pair =
        query.substr(start, amp == std::string::npos ? std::string::npos : amp - start);
    const size_t equals = pair.find('=');
    if (equals == std::string::npos) throw bad("'" + pair + "' is not key=port");
    const std::string key = pair.substr(0, equals);
    const std::string value = pair.substr(equals + 1);
    char* end = nullptr;
    const long port = std::strtol(value.c_str(), &end, 10);
    if (value.empty() || *end != '\0' || port < 1 || port > 65535) {
      throw bad("'" + value + "' is not a port");
    }
    if (key == "rtde") {
      address.rtde_port = static_cast<int>(port);
    } else if (key == "script") {
      address.script_port = static_cast<int>(port);
    } else if (key == "dashboard") {
      address.dashboard_port = static_cast<int>(port);
    } else {
      throw bad("unknown key '" + key + "'");
    }
    if (amp == std::string::npos) break;
    start = amp + 1;
  }
  return address;
}

namespace {

// Reads until one packet of `command` arrives (a text message on the way is
// skipped), as UR's own client does.
rtde::Packet Expect(TcpStream& stream, std::vector<std::uint8_t>& buffer, std::uint8_t command,
                    std::chrono::milliseconds timeout, const std::string& what) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    while (std::optional<rtde::Packet> packet = rtde::TakePacket(buffer)) {
      if (packet->command == command) return *packet;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      throw ConnectionError("RTDE " + stream.peer() + ": no answer to " + what + " within " +
                            std::to_string(timeout.count()) + " ms");
    }
    stream.ReceiveSome(buffer, left);
  }
}

void SendPacket(TcpStream& stream, std::uint8_t command, const std::vector<std::uint8_t>& payload) {
  const std::vector<std::uint8_t> bytes = rtde::Encode(command, payload);
  stream.SendAll(bytes.data(), bytes.size());
}

}  // namespace

const std::vector<std::string>& RtdeClient::RecipeFields() {
  static const std::vector<std::string> fields{
      "timestamp",  "actual_q",    "actual_qd",     "actual_TCP_pose",           "actual_TCP_force",
      "robot_mode", "safety_mode", "runtime_state", "actual_digital_output_bits"};
  return fields;
}

RtdeClient::RtdeClient(const std::string& host, int port, double frequency,
                       std::chrono::milliseconds timeout) {
  try {
    stream_ = TcpStream::Connect(host, port, timeout);
  } catch (const ConnectionError& error) {
    throw ConnectionError(std::string("RTDE ") + error.what());
  }
  rtde::Writer version;
  version.U16(rtde::kProtocolVersion);
  SendPacket(stream_, rtde::kRequestProtocolVersion, version.bytes());
  {
    const rtde::Packet answer =
        Expect(stream_, buffer_, rtde::kRequestProtocolVersion, timeout, "the protocol version");
    rtde::Reader reader(answer.payload, "RTDE protocol version answer");
    if (reader.U8() != 1) {
      throw ConnectionError("RTDE " + stream_.peer() +
                            ": the controller refuses protocol version 2");
    }
  }
  SendPacket(stream_, rtde::kGetUrcontrolVersion, {});
  {
    const rtde::Packet answer =
        Expect(stream_, buffer_, rtde::kGetUrcontrolVersion, timeout, "the controller version");
    rtde::Reader reader(answer.payload, "RTDE controller version");
    const std::uint32_t major = reader.U32(), minor = reader.U32(), bugfix = reader.U32(),
                        build = reader.U32();
    version_ = std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix) +
               "." + std::to_string(build);
  }
  rtde::Writer setup;
  setup.F64(frequency);
  std::string names;
  for (const std::string& field : RecipeFields()) names += (names.empty() ? "" : ",") + field;
  setup.Text(names);
  SendPacket(stream_, rtde::kSetupOutputs, setup.bytes());
  {
    const rtde::Packet answer =
        Expect(stream_, buffer_, rtde::kSetupOutputs, timeout, "the output setup");
    rtde::Reader reader(answer.payload, "RTDE output setup answer");
    reader.U8();  // recipe id: one recipe, so every package is ours
    const std::vector<std::string> types = rtde::SplitNames(reader.Rest());
    for (size_t i = 0; i < RecipeFields().size(); ++i) {
      const std::optional<rtde::Type> type =
          i < types.size() ? rtde::ParseType(types[i]) : std::nullopt;
      if (!type) {
        throw ConnectionError("RTDE " + stream_.peer() + ": output '" + RecipeFields()[i] +
                              "' not found on the controller");
      }
      if (type != rtde::OutputType(RecipeFields()[i])) {
        throw ConnectionError("RTDE " + stream_.peer() + ": output '" + RecipeFields()[i] +
                              "' comes as " + rtde::TypeName(*type) + ", not " +
                              rtde::TypeName(*rtde::OutputType(RecipeFields()[i])));
      }
      types_.push_back(*type);
    }
  }
  SendPacket(stream_, rtde::kStart, {});
  {
    const rtde::Packet answer = Expect(stream_, buffer_, rtde::kStart, timeout, "start");
    rtde::Reader reader(answer.payload, "RTDE start answer");
    if (reader.U8() != 1)
      throw ConnectionError("RTDE " + stream_.peer() + ": the controller did not start");
  }
  reader_ = std::thread([this] { ReadLoop(); });
}

RtdeClient::~RtdeClient() {
  running_ = false;
  stream_.Shutdown();
  if (reader_.joinable()) reader_.join();
}

void RtdeClient::ReadLoop() {
  try {
    while (running_) {
      stream_.ReceiveSome(buffer_, std::chrono::milliseconds(100));
      while (std::optional<rtde::Packet> packet = rtde::TakePacket(buffer_)) {
        if (packet->command != rtde::kDataPackage) continue;
        rtde::Reader reader(packet->payload, "RTDE data package");
        reader.U8();
        ControllerState state;
        const auto six = [](const rtde::Value& v) { return std::get<std::array<double, 6>>(v); };
        state.timestamp = std::get<double>(reader.Get(types_[0]));
        state.q = six(reader.Get(types_[1]));
        state.qd = six(reader.Get(types_[2]));
        state.tcp_pose = six(reader.Get(types_[3]));
        state.tcp_force = six(reader.Get(types_[4]));
        state.robot_mode = std::get<std::int32_t>(reader.Get(types_[5]));
        state.safety_mode = std::get<std::int32_t>(reader.Get(types_[6]));
        state.runtime_state = std::get<std::uint32_t>(reader.Get(types_[7]));
        state.digital_outputs = std::get<std::uint64_t>(reader.Get(types_[8]));
        std::lock_guard<std::mutex> lock(mutex_);
        state.sequence = latest_.sequence + 1;
        latest_ = state;
        arrived_.notify_all();
      }
    }
  } catch (const std::exception& error) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_ = running_ ? std::string("RTDE ") + error.what() : "closed";
    arrived_.notify_all();
  }
}

ControllerState RtdeClient::Latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

bool RtdeClient::WaitNewer(long long after, std::chrono::milliseconds timeout,
                           ControllerState& out) const {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool arrived = arrived_.wait_for(
      lock, timeout, [&] { return latest_.sequence > after || !failure_.empty(); });
  out = latest_;
  return arrived && latest_.sequence > after;
}

std::string RtdeClient::failure() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failure_;
}

DashboardClient::DashboardClient(const std::string& host, int port,
                                 std::chrono::milliseconds timeout)
    : timeout_(timeout) {
  try {
    stream_ = TcpStream::Connect(host, port, timeout);
  } catch (const ConnectionError& error) {
    throw ConnectionError(std::string("dashboard ") + error.what());
  }
  const std::string greeting = Ask("");
  if (greeting.rfind("Connected: Universal Robots Dashboard Server", 0) != 0) {
    throw ConnectionError("dashboard " + stream_.peer() + ": not a UR dashboard server ('" +
                          greeting + "')");
  }
}

std::string DashboardClient::Ask(const std::string& command) {
  // After a timeout the answers would come one behind the questions.
  if (out_of_step_)
    throw ConnectionError("dashboard " + stream_.peer() + ": out of step after a timeout");
  try {
    if (!command.empty()) stream_.SendAll(command + "\n");
  } catch (const ConnectionError& error) {
    throw ConnectionError(std::string("dashboard ") + error.what());
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  std::vector<std::uint8_t> bytes;
  while (pending_.find('\n') == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      out_of_step_ = true;
      throw ConnectionError("dashboard " + stream_.peer() + ": no answer to '" + command + "'");
    }
    bytes.clear();
    try {
      if (stream_.ReceiveSome(bytes, left)) pending_.append(bytes.begin(), bytes.end());
    } catch (const ConnectionError& error) {
      throw ConnectionError(std::string("dashboard ") + error.what());
    }
  }
  const size_t newline = pending_.find('\n');
  std::string line = pending_.substr(0, newline);
  pending_.erase(0, newline + 1);
  while (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

ScriptClient::ScriptClient(const std::string& host, int port, std::chrono::milliseconds timeout) {
  try {
    stream_ = TcpStream::Connect(host, port, timeout);
  } catch (const ConnectionError& error) {
    throw ConnectionError(std::string("URScript ") + error.what());
  }
}

void ScriptClient::Send(const std::string& program) {
  try {
    stream_.SendAll(program);
    // The secondary interface streams state packages back; drain them so
    // the controller never blocks on a full socket.
    std::vector<std::uint8_t> drained;
    while (stream_.ReceiveSome(drained, std::chrono::milliseconds(0))) drained.clear();
  } catch (const ConnectionError& error) {
    throw ConnectionError(std::string("URScript ") + error.what());
  }
}

}  // namespace cairn::robot::ur
