// Fuzz targets for what arrives over the network: the web console's API
// requests (route, method, headers, body), RTDE packets as a client sends
// them to Cairn's UR emulator, and the URScript subset the emulator runs.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>

#include "engine/core/error.h"
#include "engine/robot/ur/emulator.h"
#include "engine/robot/ur/rtde.h"
#include "engine/robot/ur/urscript.h"
#include "engine/robot/ur_kinematics.h"
#include "tests/fuzz/fuzz_target.h"
#include "web/server/api.h"
#include "web/server/session_host.h"

namespace {

using namespace cairn;

constexpr const char* kToken = "fuzz-operator-token-0123456789abcdef";

// One untitled design session with no stones, and its API, for the whole
// process (as `cairn serve` keeps one).
web::Api& Console() {
  static std::unique_ptr<web::SessionHost> host;
  static std::unique_ptr<web::Api> api;
  if (!api) {
    web::SessionHostOptions session;
    session.state_folder = fuzz::ScratchFolder("web-state");
    session.planner_threads = 1;
    // A request waits for the loop's next sync point: at the studio's 30
    // per second the fuzzer would run 30 requests a second.
    session.frames_per_second = 1000.0;
    host = std::make_unique<web::SessionHost>(session);
    web::ApiOptions options;
    options.token = kToken;
    api = std::make_unique<web::Api>(*host, options);
  }
  return *api;
}

// "METHOD /path?a=1&b=2\nname: value\n...\n\nbody" → Request. A header
// line "auth" stands for the operator's valid bearer token, so that the
// operator routes are reached too.
web::Request ParseRequest(const std::string& text) {
  web::Request request;
  size_t at = text.find('\n');
  const std::string first = text.substr(0, at);
  const size_t space = first.find(' ');
  request.method = first.substr(0, space);
  std::string target = space == std::string::npos ? "/" : first.substr(space + 1);
  if (const size_t question = target.find('?'); question != std::string::npos) {
    std::string query = target.substr(question + 1);
    target.resize(question);
    size_t begin = 0;
    while (begin <= query.size()) {
      const size_t amp = std::min(query.find('&', begin), query.size());
      const std::string pair = query.substr(begin, amp - begin);
      const size_t eq = pair.find('=');
      request.query[pair.substr(0, eq)] = eq == std::string::npos ? "" : pair.substr(eq + 1);
      begin = amp + 1;
    }
  }
  request.path = target;
  while (at != std::string::npos) {
    const size_t next = text.find('\n', at + 1);
    const std::string line =
        text.substr(at + 1, next == std::string::npos ? std::string::npos : next - at - 1);
    at = next;
    if (line.empty()) break;
    if (line == "auth") {
      request.headers["authorization"] = std::string("Bearer ") + kToken;
      continue;
    }
    const size_t colon = line.find(':');
    std::string name = line.substr(0, colon);
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    request.headers[name] =
        colon == std::string::npos ? "" : line.substr(std::min(line.size(), colon + 2));
  }
  if (at != std::string::npos) request.body = text.substr(at + 1);
  request.remote_address = "127.0.0.1";
  return request;
}

// A UR10 controller emulator on free ports, for the whole process.
robot::ur::UrEmulator& Emulator() {
  static std::unique_ptr<robot::ur::UrEmulator> emulator = [] {
    robot::ur::EmulatorOptions options;
    options.model = robot::Ur10();
    options.rtde_port = options.script_port = options.dashboard_port = 0;
    options.time_scale = 20.0;
    return std::make_unique<robot::ur::UrEmulator>(options);
  }();
  return *emulator;
}

}  // namespace

CAIRN_FUZZ_TARGET(web_api) {
  const web::Request request = ParseRequest(std::string(reinterpret_cast<const char*>(data), size));
  (void)Console().Dispatch(request);  // every refusal is a JSON 4xx, never a throw
}

CAIRN_FUZZ_TARGET(urscript) {
  try {
    (void)robot::ur::urscript::Parse(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const robot::ur::ProtocolError&) {
    // Documented: "URScript line N: ...".
  }
}

// The bytes as one RTDE client's whole conversation: connect, send them,
// close the sending side, read what the emulator answers until it closes.
// The emulator must answer or drop the client, and go on serving.
CAIRN_FUZZ_TARGET(rtde) {
  robot::ur::UrEmulator& emulator = Emulator();
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(emulator.rtde_port()));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return;
  }
  timeval wait{2, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &wait, sizeof wait);
  size_t sent = 0;
  while (sent < size) {
    const ssize_t n = ::send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  char buffer[4096];
  while (::recv(fd, buffer, sizeof buffer, 0) > 0) {
  }
  ::close(fd);
}
