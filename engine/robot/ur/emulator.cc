#include "engine/robot/ur/emulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <list>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "engine/core/error.h"
#include "engine/robot/ur/rtde.h"
#include "engine/robot/ur/tcp_socket.h"
#include "engine/robot/ur/urscript.h"

namespace cairn::robot::ur {

InjectedFault ParseInjection(const std::string& text) {
  const size_t at = text.find('@');
  const std::string kind = text.substr(0, at);
  InjectedFault fault;
  if (kind == "protective-stop") {
    fault.kind = InjectedFault::Kind::kProtectiveStop;
  } else if (kind == "drop") {
    fault.kind = InjectedFault::Kind::kDrop;
  } else {
    throw InputError("--inject '" + text +
                     "': the fault must be protective-stop@T or drop@T (T: seconds, or "
                     "PROGRAM[#K]+seconds)");
  }
  if (at == std::string::npos) throw InputError("--inject '" + text + "': needs @T (seconds)");
  std::string time = text.substr(at + 1);
  if (const size_t plus = time.find('+'); plus != std::string::npos) {
    std::string program = time.substr(0, plus);
    time = time.substr(plus + 1);
    if (const size_t hash = program.find('#'); hash != std::string::npos) {
      char* end = nullptr;
      const std::string count = program.substr(hash + 1);
      fault.occurrence = static_cast<int>(std::strtol(count.c_str(), &end, 10));
      if (count.empty() || *end != '\0' || fault.occurrence < 1) {
        throw InputError("--inject '" + text + "': #K must be a count >= 1");
      }
      program = program.substr(0, hash);
    }
    if (program.empty()) throw InputError("--inject '" + text + "': no program name before +");
    fault.program = program;
  }
  char* end = nullptr;
  fault.at = std::strtod(time.c_str(), &end);
  if (time.empty() || *end != '\0' || !(fault.at >= 0.0)) {
    throw InputError("--inject '" + text + "': T must be seconds >= 0");
  }
  return fault;
}

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;
constexpr std::chrono::milliseconds kPoll{50};

// A trapezoidal (or triangular) profile over a distance: the controller's
// own profile for movej and movel with a given v and a.
struct Profile {
  double distance = 0, v = 0, a = 0, t_acc = 0, duration = 0;
  static Profile Of(double distance, double v, double a) {
    Profile p;
    p.distance = distance;
    p.a = a;
    if (distance <= 0.0) return p;
    if (distance < v * v / a) {  // never reaches v
      p.t_acc = std::sqrt(distance / a);
      p.v = a * p.t_acc;
      p.duration = 2 * p.t_acc;
    } else {
      p.v = v;
      p.t_acc = v / a;
      p.duration = distance / v + v / a;
    }
    return p;
  }
  double Position(double t) const {
    if (t <= 0) return 0;
    if (t >= duration) return distance;
    if (t < t_acc) return 0.5 * a * t * t;
    if (t > duration - t_acc) {
      const double r = duration - t;
      return distance - 0.5 * a * r * r;
    }
    return 0.5 * a * t_acc * t_acc + v * (t - t_acc);
  }
};

struct Motion {
  enum class Kind { kNone, kJoint, kLinear, kSleep, kBrake };
  Kind kind = Kind::kNone;
  double t = 0;
  double duration = 0;
  Joints q0{}, q1{};
  Eigen::Isometry3d p0 = Eigen::Isometry3d::Identity(), p1 = Eigen::Isometry3d::Identity();
  Profile profile;
  Joints brake_qd0{};
  std::string source;
};

struct Recipe {
  int id = 0;
  double frequency = 125;
  std::vector<std::string> names;
  std::vector<rtde::Type> types;
  double next_emit = 0;
};

struct RtdeSession {
  TcpStream stream;
  std::mutex send_mutex;
  std::atomic<bool> closed{false};
  bool started = false;
  std::vector<Recipe> outputs;
  std::vector<Recipe> inputs;
};

struct Client {
  std::thread thread;
  std::shared_ptr<TcpStream> stream;
  std::shared_ptr<RtdeSession> rtde;
  std::shared_ptr<std::atomic<bool>> finished;
};

double LargestJointMove(const Joints& a, const Joints& b) {
  double largest = 0;
  for (int i = 0; i < 6; ++i) largest = std::max(largest, std::abs(b[i] - a[i]));
  return largest;
}

json Array(const Joints& q) {
  return json(std::vector<double>(q.begin(), q.end()));
}

}  // namespace

struct UrEmulator::Impl {
  EmulatorOptions options;
  std::unique_ptr<TcpListener> rtde_listener, script_listener, dashboard_listener;
  std::atomic<bool> running{true};
  std::thread control, rtde_accept, script_accept, dashboard_accept;
  mutable std::mutex clients_mutex;
  std::list<Client> clients;
  std::ofstream record;

  // The controller's state, under `mutex`.
  mutable std::mutex mutex;
  double time = 0;
  double program_time = 0;
  Joints q{}, qd{};
  Eigen::Isometry3d tcp_offset = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d previous_tcp = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 1> tcp_speed = Eigen::Matrix<double, 6, 1>::Zero();
  std::uint64_t digital = 0;
  double payload = 0;
  std::int32_t robot_mode = rtde::kRobotModeRunning;
  std::int32_t safety_mode = rtde::kSafetyNormal;
  double protective_stop_time = -1;
  double speed_fraction = 1.0;
  std::optional<urscript::Program> program;
  size_t next_call = 0;
  std::optional<urscript::Program> pending;  // waits for the arm to brake
  Motion motion;
  std::vector<bool> fired;
  std::vector<double> armed_at;             // program time a program-relative fault fires at
  std::map<std::string, int> program_runs;  // how often each program started
  int programs_received = 0;
  std::vector<std::string> errors;
  std::vector<std::shared_ptr<RtdeSession>> rtde_sessions;

  explicit Impl(EmulatorOptions o) : options(std::move(o)) {}

  void Record(const json& line) {
    if (!record.is_open()) return;
    // Clients send arbitrary bytes: a line is never refused for bad UTF-8.
    record << line.dump(-1, ' ', false, json::error_handler_t::replace) << "\n";
    if (!line.contains("q")) record.flush();
  }

  Eigen::Isometry3d Tcp(const Joints& joints) const {
    return ForwardKinematics(options.model, joints) * tcp_offset;
  }

  std::uint32_t Runtime() const {
    if (program) return rtde::kRuntimePlaying;
    if (motion.kind == Motion::Kind::kBrake) return rtde::kRuntimeStopping;
    return rtde::kRuntimeStopped;
  }

  // ---- the program interpreter (called with `mutex` held) ----

  void Abort(const std::string& why) {
    errors.push_back(why);
    Record({{"t", time}, {"event", "program_aborted"}, {"reason", why}});
    program.reset();
    motion = Motion{};
    qd.fill(0.0);
  }

  void ProtectiveStop(const std::string& why) {
    safety_mode = rtde::kSafetyProtectiveStop;
    protective_stop_time = time;
    Record({{"t", time}, {"event", "protective_stop"}, {"reason", why}});
    errors.push_back("protective stop: " + why);
    program.reset();
    pending.reset();
    motion = Motion{};
    qd.fill(0.0);
  }

  double Number(const urscript::Call& call, const std::string& name, size_t position,
                double fallback) {
    if (auto it = call.named.find(name); it != call.named.end()) return it->second.number;
    if (call.positional.size() > position &&
        call.positional[position].kind == urscript::Argument::Kind::kNumber) {
      return call.positional[position].number;
    }
    return fallback;
  }

  // The target of a move as joints (a pose goes through the IK nearest the
  // current joints, as the controller does).
  std::optional<Joints> TargetJoints(const urscript::Argument& target, std::string& why) {
    if (target.kind == urscript::Argument::Kind::kList && target.values.size() == 6) {
      Joints out{};
      std::copy(target.values.begin(), target.values.end(), out.begin());
      return out;
    }
    if (target.kind == urscript::Argument::Kind::kPose) {
      UrPose p{};
      std::copy(target.values.begin(), target.values.end(), p.begin());
      ArmMount mount;
      mount.flange_to_tcp = tcp_offset;
      const IkResult ik = JointsForTcp(options.model, mount, PoseFromUr(p), q, 1e-7);
      if (ik.solutions.empty()) {
        why = ik.reason;
        return std::nullopt;
      }
      return ik.solutions.front();
    }
    why = "the target must be 6 joints or a pose p[...]";
    return std::nullopt;
  }

  // Starts the next call; returns false when the program ended or stopped.
  bool StartNext() {
    if (!program || next_call >= program->calls.size()) {
      if (program) Record({{"t", time}, {"event", "program_end"}, {"name", program->name}});
      program.reset();
      return false;
    }
    const urscript::Call& call = program->calls[next_call++];
    Record({{"t", time}, {"event", "call"}, {"line", call.source}});
    const auto fail = [&](const std::string& why) {
      Abort("line " + std::to_string(call.line) + " '" + call.source + "': " + why);
      return false;
    };
    const std::string& f = call.function;
    if (f == "movej" || f == "movel") {
      if (call.positional.empty()) return fail("no target");
      if (Number(call, "t", 3, 0.0) > 0.0) return fail("t= is not supported by the emulator");
      const bool joint = f == "movej";
      const double a = Number(call, "a", 1, joint ? 1.4 : 1.2);
      const double v = Number(call, "v", 2, joint ? 1.05 : 0.25);
      if (!(a > 0) || !(v > 0)) return fail("a and v must be > 0");
      Motion m;
      m.source = call.source;
      if (joint) {
        std::string why;
        const std::optional<Joints> target = TargetJoints(call.positional[0], why);
        if (!target) return fail(why);
        for (int i = 0; i < 6; ++i) {
          if ((*target)[i] < options.model.position_min[i] ||
              (*target)[i] > options.model.position_max[i]) {
            return fail("joint " + std::to_string(i + 1) + " target outside its limits");
          }
        }
        m.kind = Motion::Kind::kJoint;
        m.q0 = q;
        m.q1 = *target;
        // The leading axis moves at v, a; no joint may exceed its own limit.
        const double lead = LargestJointMove(m.q0, m.q1);
        double vv = v, aa = a;
        for (int i = 0; i < 6; ++i) {
          const double share = std::abs(m.q1[i] - m.q0[i]) / std::max(lead, 1e-12);
          if (share > 0) {
            vv = std::min(vv, options.model.velocity_limit[i] / share);
            aa = std::min(aa, options.model.acceleration_limit[i] / share);
          }
        }
        m.profile = Profile::Of(lead, vv, aa);
      } else {
        const urscript::Argument& target = call.positional[0];
        Eigen::Isometry3d goal;
        if (target.kind == urscript::Argument::Kind::kPose) {
          UrPose p{};
          std::copy(target.values.begin(), target.values.end(), p.begin());
          goal = PoseFromUr(p);
        } else if (target.kind == urscript::Argument::Kind::kList && target.values.size() == 6) {
          Joints j{};
          std::copy(target.values.begin(), target.values.end(), j.begin());
          goal = Tcp(j);
        } else {
          return fail("the target must be a pose p[...] or 6 joints");
        }
        m.kind = Motion::Kind::kLinear;
        m.p0 = Tcp(q);
        m.p1 = goal;
        // Tool speed v in m/s along the line; a turn counts 0.1 m a radian
        // (a point 10 cm from the TCP), so a pure rotation takes time too.
        const double length = (m.p1.translation() - m.p0.translation()).norm();
        const double angle =
            Eigen::AngleAxisd(m.p0.rotation().transpose() * m.p1.rotation()).angle();
        m.profile = Profile::Of(std::max(length, angle * 0.1), v, a);
      }
      m.duration = m.profile.duration;
      motion = m;
      return true;
    }
    if (f == "sleep") {
      motion = Motion{};
      motion.kind = Motion::Kind::kSleep;
      motion.duration = Number(call, "t", 0, 0.0);
      motion.source = call.source;
      return true;
    }
    if (f == "stopj" || f == "stopl") {
      Brake(Number(call, "a", 0, 2.0));
      return true;
    }
    if (f == "set_tool_digital_out") {
      if (call.positional.size() != 2 ||
          call.positional[1].kind != urscript::Argument::Kind::kBool) {
        return fail("set_tool_digital_out(n, True|False)");
      }
      const int pin = static_cast<int>(call.positional[0].number);
      if (pin < 0 || pin > 1) return fail("tool digital outputs are 0 and 1");
      const std::uint64_t bit = 1ull << (16 + pin);
      digital = call.positional[1].flag ? (digital | bit) : (digital & ~bit);
      Record({{"t", time},
              {"event", "tool_digital_out"},
              {"pin", pin},
              {"value", call.positional[1].flag}});
      return true;
    }
    if (f == "set_tcp") {
      if (call.positional.empty() || call.positional[0].kind != urscript::Argument::Kind::kPose) {
        return fail("set_tcp(p[...])");
      }
      UrPose p{};
      std::copy(call.positional[0].values.begin(), call.positional[0].values.end(), p.begin());
      tcp_offset = PoseFromUr(p);
      previous_tcp = Tcp(q);
      return true;
    }
    if (f == "set_payload") {
      payload = Number(call, "m", 0, 0.0);
      return true;
    }
    if (f == "textmsg") {
      Record({{"t", time},
              {"event", "textmsg"},
              {"text", call.positional.empty() ? "" : call.positional[0].text}});
      return true;
    }
    return true;  // sync(): nothing to wait for in a kinematic arm
  }

  void Brake(double deceleration) {
    Motion m;
    m.kind = Motion::Kind::kBrake;
    m.brake_qd0 = qd;
    double fastest = 0;
    for (double v : qd) fastest = std::max(fastest, std::abs(v));
    m.duration = fastest / std::max(deceleration, 1e-6);
    m.source = "stop";
    motion = m;
  }

  void Advance(double dt) {
    motion.t += dt;
    const double t = std::min(motion.t, motion.duration);
    Joints before = q;
    switch (motion.kind) {
      case Motion::Kind::kJoint: {
        const double lead = LargestJointMove(motion.q0, motion.q1);
        const double s = lead > 0 ? motion.profile.Position(t) / lead : 1.0;
        for (int i = 0; i < 6; ++i) q[i] = motion.q0[i] + s * (motion.q1[i] - motion.q0[i]);
        break;
      }
      case Motion::Kind::kLinear: {
        const double s = motion.profile.distance > 0
                             ? motion.profile.Position(t) / motion.profile.distance
                             : 1.0;
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        pose.translation() =
            motion.p0.translation() + s * (motion.p1.translation() - motion.p0.translation());
        pose.linear() = Eigen::Quaterniond(motion.p0.rotation())
                            .slerp(s, Eigen::Quaterniond(motion.p1.rotation()))
                            .toRotationMatrix();
        ArmMount mount;
        mount.flange_to_tcp = tcp_offset;
        const IkResult ik = JointsForTcp(options.model, mount, pose, q, 1e-7);
        if (ik.solutions.empty()) {
          ProtectiveStop("movel: no inverse kinematics on the line (" + ik.reason + ")");
          return;
        }
        const Joints next = ik.solutions.front();
        for (int i = 0; i < 6; ++i) {
          // More than 1.5 times a joint's speed limit in one cycle: the line
          // passes a singularity; the real controller stops there too.
          if (std::abs(next[i] - q[i]) > 1.5 * options.model.velocity_limit[i] * dt + 1e-9) {
            ProtectiveStop("movel: joint " + std::to_string(i + 1) +
                           " would exceed its speed limit (a singularity on the line)");
            return;
          }
        }
        q = next;
        break;
      }
      case Motion::Kind::kBrake: {
        const double f = motion.duration > 0 ? std::max(0.0, 1.0 - t / motion.duration) : 0.0;
        for (int i = 0; i < 6; ++i) q[i] += motion.brake_qd0[i] * f * dt;
        break;
      }
      default:
        break;
    }
    for (int i = 0; i < 6; ++i) qd[i] = (q[i] - before[i]) / dt;
    if (motion.t >= motion.duration) {
      if (motion.kind == Motion::Kind::kBrake) {
        program.reset();
        qd.fill(0.0);
      }
      motion = Motion{};
    }
  }

  void CheckFaults() {
    for (size_t i = 0; i < options.faults.size(); ++i) {
      if (fired[i] || program_time < armed_at[i]) continue;
      fired[i] = true;
      if (options.faults[i].kind == InjectedFault::Kind::kProtectiveStop) {
        ProtectiveStop("injected at " + std::to_string(options.faults[i].at) + " s");
      } else {
        Record({{"t", time}, {"event", "drop"}});
        DropConnections();
      }
    }
  }

  void Step(double dt) {
    time += dt;
    if (pending && motion.kind != Motion::Kind::kBrake) {
      program = std::move(pending);
      pending.reset();
      next_call = 0;
      motion = Motion{};
      Record({{"t", time}, {"event", "program"}, {"name", program->name}});
      const int run = ++program_runs[program->name];
      for (size_t i = 0; i < options.faults.size(); ++i) {
        const InjectedFault& f = options.faults[i];
        if (f.program == program->name && f.occurrence == run) armed_at[i] = program_time + f.at;
      }
    }
    // Immediate calls run within the cycle; a timed one then takes it.
    for (int guard = 0; program && motion.kind == Motion::Kind::kNone && guard < 64; ++guard) {
      if (!StartNext()) break;
    }
    const bool moving = motion.kind != Motion::Kind::kNone;
    if (program) program_time += dt * speed_fraction;
    if (moving) {
      Advance(dt * speed_fraction);
    } else {
      qd.fill(0.0);
    }
    const Eigen::Isometry3d tcp = Tcp(q);
    tcp_speed.head<3>() = (tcp.translation() - previous_tcp.translation()) / dt;
    const Eigen::AngleAxisd turn(previous_tcp.rotation().transpose() * tcp.rotation());
    tcp_speed.tail<3>() = previous_tcp.rotation() * (turn.angle() * turn.axis()) / dt;
    previous_tcp = tcp;
    if (moving) Record({{"t", time}, {"q", Array(q)}, {"tcp", UrFromPose(tcp)}});
    CheckFaults();
  }

  // ---- what RTDE reports ----

  rtde::Value Output(const std::string& name) const {
    const Eigen::Isometry3d tcp = Tcp(q);
    const auto six = [](const auto& v) {
      std::array<double, 6> out{};
      for (int i = 0; i < 6; ++i) out[i] = v[i];
      return out;
    };
    if (name == "timestamp") return time;
    if (name == "target_q" || name == "actual_q") return six(q);
    if (name == "target_qd" || name == "actual_qd") return six(qd);
    if (name == "actual_TCP_pose" || name == "target_TCP_pose") return six(UrFromPose(tcp));
    if (name == "actual_TCP_speed" || name == "target_TCP_speed") return six(tcp_speed);
    if (name == "actual_TCP_force") return std::array<double, 6>{};
    if (name == "actual_digital_output_bits") return digital;
    if (name == "robot_mode") return robot_mode;
    if (name == "joint_mode") {
      std::array<std::int32_t, 6> modes{};
      modes.fill(robot_mode == rtde::kRobotModeRunning ? 253 : 239);  // JOINT_RUNNING / POWER_OFF
      return modes;
    }
    if (name == "safety_mode" || name == "safety_status") return safety_mode;
    if (name == "runtime_state") return Runtime();
    if (name == "speed_scaling" || name == "target_speed_fraction") return speed_fraction;
    if (name == "robot_status_bits") {
      return static_cast<std::uint32_t>((robot_mode >= rtde::kRobotModePowerOn ? 1u : 0u) |
                                        (program ? 2u : 0u));
    }
    if (name == "safety_status_bits") {
      std::uint32_t bits = 0;
      // UR's RTDE guide: bit 0 normal, 1 reduced, 2 protective stopped,
      // 4 safeguard stopped, 10 stopped due to safety.
      if (safety_mode == rtde::kSafetyNormal) bits |= 1u;
      if (safety_mode == rtde::kSafetyReduced) bits |= 2u;
      if (safety_mode == rtde::kSafetyProtectiveStop) bits |= 4u | (1u << 10);
      if (safety_mode == rtde::kSafetySafeguardStop) bits |= 16u | (1u << 10);
      return bits;
    }
    if (name == "tool_output_voltage") return std::int32_t{24};
    if (name == "payload") return payload;
    return 0.0;
  }

  void Emit() {
    for (const std::shared_ptr<RtdeSession>& session : rtde_sessions) {
      if (session->closed || !session->started) continue;
      for (Recipe& recipe : session->outputs) {
        if (time + 1e-12 < recipe.next_emit) continue;
        const double period = 1.0 / recipe.frequency;
        recipe.next_emit = std::max(recipe.next_emit + period, time - period);
        rtde::Writer writer;
        writer.U8(static_cast<std::uint8_t>(recipe.id));
        for (size_t i = 0; i < recipe.names.size(); ++i) {
          writer.Put(recipe.types[i], Output(recipe.names[i]));
        }
        const std::vector<std::uint8_t> bytes = rtde::Encode(rtde::kDataPackage, writer.bytes());
        try {
          std::lock_guard<std::mutex> lock(session->send_mutex);
          session->stream.SendAll(bytes.data(), bytes.size());
        } catch (const ConnectionError&) {
          session->closed = true;
        }
      }
    }
  }

  void ControlLoop() {
    const double dt = 1.0 / options.rate;
    const auto start = Clock::now();
    long long cycles = 0;
    while (running) {
      const double wall = std::chrono::duration<double>(Clock::now() - start).count();
      const long long due = static_cast<long long>(wall * options.rate * options.time_scale);
      // A stalled machine catches up at most 1 robot second at once.
      for (int n = 0; cycles < due && n < options.rate; ++n, ++cycles) {
        std::lock_guard<std::mutex> lock(mutex);
        Step(dt);
        Emit();
      }
      if (cycles < due) cycles = due;
      std::this_thread::sleep_for(std::chrono::microseconds(
          static_cast<long long>(std::clamp(1e6 * dt / options.time_scale, 200.0, 4000.0))));
    }
  }

  // ---- the three interfaces ----

  void DropConnections() {
    std::lock_guard<std::mutex> lock(clients_mutex);
    for (Client& client : clients) {
      if (client.stream) client.stream->Shutdown();
      if (client.rtde) {
        client.rtde->closed = true;
        client.rtde->stream.Shutdown();
      }
    }
  }

  void ServeRtde(const std::shared_ptr<RtdeSession>& session) {
    std::vector<std::uint8_t> buffer;
    std::uint16_t version = 1;
    const auto reply = [&](std::uint8_t command, const std::vector<std::uint8_t>& payload) {
      const std::vector<std::uint8_t> bytes = rtde::Encode(command, payload);
      std::lock_guard<std::mutex> lock(session->send_mutex);
      session->stream.SendAll(bytes.data(), bytes.size());
    };
    try {
      while (running && !session->closed) {
        if (!session->stream.ReceiveSome(buffer, kPoll)) continue;
        while (std::optional<rtde::Packet> packet = rtde::TakePacket(buffer)) {
          rtde::Writer out;
          rtde::Reader in(packet->payload, "RTDE packet");
          switch (packet->command) {
            case rtde::kRequestProtocolVersion: {
              const std::uint16_t asked = in.U16();
              const bool accepted = asked == rtde::kProtocolVersion;
              if (accepted) version = asked;
              out.U8(accepted ? 1 : 0);
              reply(packet->command, out.bytes());
              break;
            }
            case rtde::kGetUrcontrolVersion: {
              const bool eseries = options.model.name == "ur5e";
              out.U32(eseries ? 5 : 3);
              out.U32(eseries ? 11 : 15);
              out.U32(eseries ? 1 : 7);
              out.U32(eseries ? 108318 : 106331);
              reply(packet->command, out.bytes());
              break;
            }
            case rtde::kSetupOutputs: {
              Recipe recipe;
              recipe.frequency = version >= 2 ? in.F64() : options.rate;
              recipe.names = rtde::SplitNames(in.Rest());
              const bool frequency_ok = recipe.frequency >= 1 && recipe.frequency <= options.rate;
              std::string types;
              bool all_found = frequency_ok;
              for (const std::string& name : recipe.names) {
                const std::optional<rtde::Type> type = rtde::OutputType(name);
                if (!type) all_found = false;
                if (type) recipe.types.push_back(*type);
                types += (types.empty() ? "" : ",") +
                         std::string(type && frequency_ok ? rtde::TypeName(*type) : "NOT_FOUND");
              }
              {
                std::lock_guard<std::mutex> lock(mutex);
                // The controller keeps one output recipe: a new setup replaces it.
                recipe.id = all_found ? 1 : 0;
                recipe.next_emit = time;
                if (all_found && !session->started) session->outputs = {recipe};
                if (session->started) recipe.id = 0;
              }
              if (!frequency_ok) {
                reply(rtde::kTextMessage,
                      rtde::EncodeTextMessage({"output frequency " +
                                                   std::to_string(recipe.frequency) +
                                                   " Hz outside 1.." + std::to_string(options.rate),
                                               "RTDE", 1}));
              }
              out.U8(static_cast<std::uint8_t>(recipe.id));
              out.Text(types);
              reply(packet->command, out.bytes());
              break;
            }
            case rtde::kSetupInputs: {
              Recipe recipe;
              recipe.names = rtde::SplitNames(in.Rest());
              std::string types;
              bool all_found = true;
              for (const std::string& name : recipe.names) {
                const std::optional<rtde::Type> type = rtde::InputType(name);
                if (!type) all_found = false;
                if (type) recipe.types.push_back(*type);
                types += (types.empty() ? "" : ",") +
                         std::string(type ? rtde::TypeName(*type) : "NOT_FOUND");
              }
              recipe.id = all_found ? static_cast<int>(session->inputs.size()) + 1 : 0;
              if (all_found) session->inputs.push_back(recipe);
              out.U8(static_cast<std::uint8_t>(recipe.id));
              out.Text(types);
              reply(packet->command, out.bytes());
              break;
            }
            case rtde::kStart: {
              std::lock_guard<std::mutex> lock(mutex);
              session->started = !session->outputs.empty() || !session->inputs.empty();
              for (Recipe& recipe : session->outputs) recipe.next_emit = time;
              out.U8(session->started ? 1 : 0);
              const std::vector<std::uint8_t> bytes = rtde::Encode(packet->command, out.bytes());
              std::lock_guard<std::mutex> send(session->send_mutex);
              session->stream.SendAll(bytes.data(), bytes.size());
              break;
            }
            case rtde::kPause: {
              {
                std::lock_guard<std::mutex> lock(mutex);
                session->started = false;
              }
              out.U8(1);
              reply(packet->command, out.bytes());
              break;
            }
            case rtde::kDataPackage: {
              const int id = in.U8();
              for (const Recipe& recipe : session->inputs) {
                if (recipe.id != id) continue;
                std::uint32_t mask = 0;
                double fraction = -1;
                for (size_t i = 0; i < recipe.names.size(); ++i) {
                  const rtde::Value value = in.Get(recipe.types[i]);
                  if (recipe.names[i] == "speed_slider_mask") mask = std::get<std::uint32_t>(value);
                  if (recipe.names[i] == "speed_slider_fraction")
                    fraction = std::get<double>(value);
                }
                if ((mask & 1u) && fraction >= 0) {
                  std::lock_guard<std::mutex> lock(mutex);
                  speed_fraction = std::clamp(fraction, 0.0, 1.0);
                }
              }
              break;
            }
            case rtde::kTextMessage: {
              const rtde::TextMessage message = rtde::DecodeTextMessage(packet->payload);
              std::lock_guard<std::mutex> lock(mutex);
              Record({{"t", time}, {"event", "rtde_message"}, {"text", message.message}});
              break;
            }
            default:
              break;  // the controller ignores what it does not know
          }
        }
      }
    } catch (const ConnectionError&) {
    } catch (const std::exception& error) {
      // A malformed packet ends this client's session, never the emulator.
      std::lock_guard<std::mutex> lock(mutex);
      errors.push_back(std::string("RTDE client sent a bad packet: ") + error.what());
    }
    session->closed = true;
    session->stream.Shutdown();
  }

  void ReceiveProgram(const std::string& text) {
    std::lock_guard<std::mutex> lock(mutex);
    ++programs_received;
    Record({{"t", time}, {"event", "script"}, {"text", text}});
    if (safety_mode != rtde::kSafetyNormal || robot_mode != rtde::kRobotModeRunning) {
      errors.push_back(std::string("program refused: the robot is in ") +
                       (safety_mode != rtde::kSafetyNormal ? rtde::SafetyModeName(safety_mode)
                                                           : rtde::RobotModeName(robot_mode)));
      Record({{"t", time}, {"event", "program_refused"}, {"reason", errors.back()}});
      return;
    }
    try {
      urscript::Program parsed = urscript::Parse(text);
      // A new program replaces the running one: the arm brakes first.
      if (motion.kind == Motion::Kind::kJoint || motion.kind == Motion::Kind::kLinear) Brake(3.0);
      if (motion.kind != Motion::Kind::kBrake) motion = Motion{};
      program.reset();
      pending = std::move(parsed);
    } catch (const ProtocolError& error) {
      errors.push_back(std::string("program refused: ") + error.what());
      Record({{"t", time}, {"event", "program_refused"}, {"reason", errors.back()}});
    }
  }

  void ServeScript(const std::shared_ptr<TcpStream>& stream) {
    std::vector<std::uint8_t> bytes;
    std::string text;
    try {
      while (running) {
        if (!stream->ReceiveSome(bytes, kPoll)) continue;
        text.append(bytes.begin(), bytes.end());
        bytes.clear();
        // A program runs once it is complete: a def through its "end" line,
        // or one bare line.
        while (true) {
          const size_t first = text.find_first_not_of(" \t\r\n");
          if (first == std::string::npos) {
            text.clear();
            break;
          }
          text.erase(0, first);
          size_t end = std::string::npos;
          if (text.rfind("def ", 0) == 0) {
            size_t at = 0;
            while ((at = text.find('\n', at)) != std::string::npos) {
              const size_t next = text.find('\n', at + 1);
              const std::string line = text.substr(
                  at + 1, next == std::string::npos ? std::string::npos : next - at - 1);
              const size_t begin = line.find_first_not_of(" \t\r");
              const size_t last = line.find_last_not_of(" \t\r");
              if (begin != std::string::npos && line.substr(begin, last - begin + 1) == "end" &&
                  next != std::string::npos) {
                end = next + 1;
                break;
              }
              at = at + 1;
            }
          } else if (const size_t newline = text.find('\n'); newline != std::string::npos) {
            end = newline + 1;
          }
          if (end == std::string::npos) break;
          ReceiveProgram(text.substr(0, end));
          text.erase(0, end);
        }
      }
    } catch (const std::exception&) {
      // A lost or misbehaving client ends its own connection only.
    }
  }

  std::string Dashboard(const std::string& command) {
    std::lock_guard<std::mutex> lock(mutex);
    Record({{"t", time}, {"event", "dashboard"}, {"command", command}});
    if (command == "robotmode") return std::string("Robotmode: ") + rtde::RobotModeName(robot_mode);
    if (command == "safetymode")
      return std::string("Safetymode: ") + rtde::SafetyModeName(safety_mode);
    if (command == "safetystatus") {
      return std::string("Safetystatus: ") + rtde::SafetyModeName(safety_mode);
    }
    if (command == "unlock protective stop") {
      if (safety_mode != rtde::kSafetyProtectiveStop) return "Protective stop releasing";
      if (time - protective_stop_time < options.unlock_delay) {
        return "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of "
               "protective stop before unlocking";
      }
      safety_mode = rtde::kSafetyNormal;
      Record({{"t", time}, {"event", "unlocked"}});
      return "Protective stop releasing";
    }
    if (command == "close safety popup") return "closing safety popup";
    if (command == "power on") {
      if (robot_mode < rtde::kRobotModeIdle) robot_mode = rtde::kRobotModeIdle;
      return "Powering on";
    }
    if (command == "power off") {
      robot_mode = rtde::kRobotModePowerOff;
      program.reset();
      motion = Motion{};
      return "Powering off";
    }
    if (command == "brake release") {
      if (robot_mode >= rtde::kRobotModeIdle) robot_mode = rtde::kRobotModeRunning;
      return "Brake releasing";
    }
    if (command == "stop") {
      if (!program) return "Failed to execute: stop";
      Brake(3.0);
      return "Stopped";
    }
    if (command == "running")
      return std::string("Program running: ") + (program ? "true" : "false");
    if (command == "programState") {
      return program ? "PLAYING " + program->name : std::string("STOPPED <unnamed>");
    }
    if (command == "get robot model") return options.model.name == "ur5e" ? "UR5" : "UR10";
    if (command == "PolyscopeVersion") {
      return options.model.name == "ur5e" ? "URSoftware 5.11.1.108318 (Nov 29 2021)"
                                          : "URSoftware 3.15.7.106331 (Apr 12 2022)";
    }
    if (command == "is in remote control") return "true";
    return "could not understand: '" + command + "'";
  }

  void ServeDashboard(const std::shared_ptr<TcpStream>& stream) {
    std::vector<std::uint8_t> bytes;
    std::string text;
    try {
      stream->SendAll("Connected: Universal Robots Dashboard Server\n");
      while (running) {
        if (!stream->ReceiveSome(bytes, kPoll)) continue;
        text.append(bytes.begin(), bytes.end());
        bytes.clear();
        size_t newline;
        while ((newline = text.find('\n')) != std::string::npos) {
          std::string command = text.substr(0, newline);
          text.erase(0, newline + 1);
          while (!command.empty() && (command.back() == '\r' || command.back() == ' ')) {
            command.pop_back();
          }
          if (command == "quit") {
            stream->SendAll("Disconnected\n");
            return;
          }
          stream->SendAll(Dashboard(command) + "\n");
        }
      }
    } catch (const std::exception&) {
      // A lost or misbehaving client ends its own connection only.
    }
  }

  // Lock order: `mutex` before `clients_mutex` (the control loop drops
  // connections with the state locked).
  void AcceptLoop(TcpListener& listener, int kind) {
    while (running) {
      TcpStream accepted = listener.Accept(kPoll);
      if (!accepted.open()) continue;
      std::shared_ptr<RtdeSession> session;
      std::shared_ptr<TcpStream> stream;
      {
        std::lock_guard<std::mutex> state(mutex);
        Record({{"t", time},
                {"event", "connected"},
                {"interface", kind == 0   ? "rtde"
                              : kind == 1 ? "script"
                                          : "dashboard"},
                {"peer", accepted.peer()}});
        if (kind == 0) {
          session = std::make_shared<RtdeSession>();
          session->stream = std::move(accepted);
          // The control loop sends data packages with the state locked: a
          // client that stops reading for 200 ms is dropped, not waited for.
          session->stream.SetSendTimeout(std::chrono::milliseconds(200));
          rtde_sessions.erase(std::remove_if(rtde_sessions.begin(), rtde_sessions.end(),
                                             [](const auto& s) { return s->closed.load(); }),
                              rtde_sessions.end());
          rtde_sessions.push_back(session);
        } else {
          stream = std::make_shared<TcpStream>(std::move(accepted));
        }
      }
      std::lock_guard<std::mutex> lock(clients_mutex);
      // Finished clients are joined here, so a long session does not pile them up.
      for (auto it = clients.begin(); it != clients.end();) {
        if (it->finished && *it->finished && it->thread.joinable()) {
          it->thread.join();
          it = clients.erase(it);
        } else {
          ++it;
        }
      }
      Client& client = clients.emplace_back();
      client.rtde = session;
      client.stream = stream;
      client.finished = std::make_shared<std::atomic<bool>>(false);
      auto finished = client.finished;
      if (kind == 0) {
        client.thread = std::thread([this, session, finished] {
          ServeRtde(session);
          *finished = true;
        });
      } else if (kind == 1) {
        client.thread = std::thread([this, stream, finished] {
          ServeScript(stream);
          stream->Shutdown();
          *finished = true;
        });
      } else {
        client.thread = std::thread([this, stream, finished] {
          ServeDashboard(stream);
          stream->Shutdown();
          *finished = true;
        });
      }
    }
  }
};

UrEmulator::UrEmulator(EmulatorOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {
  Impl& m = *impl_;
  if (m.options.rate != 125 && m.options.rate != 500) {
    throw InputError("--rate " + std::to_string(m.options.rate) +
                     ": a UR controller runs at 125 (CB3) or 500 (e-Series) Hz");
  }
  if (!(m.options.time_scale > 0.0)) throw InputError("--time-scale must be > 0");
  m.q = m.options.start_joints;
  m.previous_tcp = m.Tcp(m.q);
  m.fired.assign(m.options.faults.size(), false);
  for (const InjectedFault& f : m.options.faults) {
    // A fault at a program's start waits (infinitely far) until it starts.
    m.armed_at.push_back(f.program.empty() ? f.at : std::numeric_limits<double>::infinity());
  }
  m.rtde_listener = std::make_unique<TcpListener>(m.options.host, m.options.rtde_port);
  m.script_listener = std::make_unique<TcpListener>(m.options.host, m.options.script_port);
  m.dashboard_listener = std::make_unique<TcpListener>(m.options.host, m.options.dashboard_port);
  if (!m.options.record.empty()) {
    m.record.open(m.options.record, std::ios::trunc);
    if (!m.record) throw InputError(m.options.record.string() + ": cannot write the record");
    m.Record({{"t", 0.0},
              {"event", "start"},
              {"model", m.options.model.name},
              {"rate", m.options.rate},
              {"q", Array(m.q)}});
  }
  m.control = std::thread([&m] { m.ControlLoop(); });
  m.rtde_accept = std::thread([&m] { m.AcceptLoop(*m.rtde_listener, 0); });
  m.script_accept = std::thread([&m] { m.AcceptLoop(*m.script_listener, 1); });
  m.dashboard_accept = std::thread([&m] { m.AcceptLoop(*m.dashboard_listener, 2); });
}

UrEmulator::~UrEmulator() {
  Shutdown();
}

void UrEmulator::Shutdown() {
  Impl& m = *impl_;
  if (!m.running.exchange(false)) return;
  for (std::thread* t : {&m.control, &m.rtde_accept, &m.script_accept, &m.dashboard_accept}) {
    if (t->joinable()) t->join();
  }
  m.DropConnections();
  std::lock_guard<std::mutex> lock(m.clients_mutex);
  for (Client& client : m.clients) {
    if (client.thread.joinable()) client.thread.join();
  }
  m.clients.clear();
  m.rtde_listener->Close();
  m.script_listener->Close();
  m.dashboard_listener->Close();
  if (m.record.is_open()) m.record.flush();
}

int UrEmulator::rtde_port() const {
  return impl_->rtde_listener->port();
}
int UrEmulator::script_port() const {
  return impl_->script_listener->port();
}
int UrEmulator::dashboard_port() const {
  return impl_->dashboard_listener->port();
}

EmulatorSnapshot UrEmulator::Snapshot() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  EmulatorSnapshot s;
  s.robot_time = m.time;
  s.q = m.q;
  s.qd = m.qd;
  s.tcp_pose = UrFromPose(m.Tcp(m.q));
  s.robot_mode = m.robot_mode;
  s.safety_mode = m.safety_mode;
  s.runtime_state = m.Runtime();
  s.digital_outputs = m.digital;
  s.programs_received = m.programs_received;
  s.errors = m.errors;
  return s;
}

}  // namespace cairn::robot::ur
