#pragma once

// Clients of a UR controller's three interfaces (docs/robot.md): RTDE for
// state at the controller's rate, the secondary interface for URScript, the
// dashboard server for modes and unlocking. Each throws ConnectionError with
// one line naming the interface and the address.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine/robot/ur/rtde.h"
#include "engine/robot/ur/tcp_socket.h"
#include "engine/robot/ur_kinematics.h"

namespace cairn::robot::ur {

/// Where a controller's interfaces are: `ur://HOST` (UR's ports 30004,
/// 30002, 29999) or `ur://HOST?rtde=P&script=P&dashboard=P`.
struct UrAddress {
  std::string host;
  int rtde_port = 30004;
  int script_port = 30002;
  int dashboard_port = 29999;
};
/// @throws InputError "--robot 'x': ..." for anything else.
UrAddress ParseUrAddress(const std::string& url);

/// One RTDE data package of the recipe the driver reads.
struct ControllerState {
  double timestamp = 0.0;  ///< s, the controller's clock
  Joints q{};
  Joints qd{};
  UrPose tcp_pose{};   ///< base frame, with the program's TCP
  UrPose tcp_force{};  ///< N, N·m
  std::int32_t robot_mode = 0;
  std::int32_t safety_mode = 0;
  std::uint32_t runtime_state = 0;
  std::uint64_t digital_outputs = 0;  ///< tool outputs are bits 16 and 17
  long long sequence = 0;             ///< packages received so far
};

/// RTDE, protocol version 2: negotiates, sets up the driver's recipe and
/// reads packages on a thread of its own; the latest is always at hand.
class RtdeClient {
 public:
  /// The fields the driver asks for, in the recipe's order.
  static const std::vector<std::string>& RecipeFields();

  /// Connects, negotiates version 2, reads the controller version, sets up
  /// the recipe at `frequency` Hz and starts.
  /// @throws ConnectionError for a refused connection, a controller that
  ///   does not accept version 2, a field it does not serve ("RTDE output
  ///   'x' not found"), or no answer within `timeout`.
  RtdeClient(const std::string& host, int port, double frequency,
             std::chrono::milliseconds timeout);
  ~RtdeClient();

  std::string controller_version() const { return version_; }
  /// The latest package; `sequence` 0 before the first.
  ControllerState Latest() const;
  /// Waits up to `timeout` for a package newer than `after`; false on timeout.
  bool WaitNewer(long long after, std::chrono::milliseconds timeout, ControllerState& out) const;
  /// Empty while connected; else why the connection ended.
  std::string failure() const;

 private:
  void ReadLoop();
  TcpStream stream_;
  std::string version_;
  std::vector<rtde::Type> types_;
  std::vector<std::uint8_t> buffer_;
  mutable std::mutex mutex_;
  mutable std::condition_variable arrived_;
  ControllerState latest_;
  std::string failure_;
  std::atomic<bool> running_{true};
  std::thread reader_;
};

/// The dashboard server: one request, one line of answer.
class DashboardClient {
 public:
  /// @throws ConnectionError when refused or the greeting is not the
  ///   dashboard server's.
  DashboardClient(const std::string& host, int port, std::chrono::milliseconds timeout);
  /// Sends `command` and returns the answer's line.
  /// @throws ConnectionError when the answer does not come within the timeout.
  std::string Ask(const std::string& command);

 private:
  TcpStream stream_;
  std::string pending_;
  std::chrono::milliseconds timeout_;
  bool out_of_step_ = false;
};

/// The secondary interface: URScript programs out (the state stream it
/// sends back is drained and not read: RTDE carries the state).
class ScriptClient {
 public:
  ScriptClient(const std::string& host, int port, std::chrono::milliseconds timeout);
  void Send(const std::string& program);

 private:
  TcpStream stream_;
};

}  // namespace cairn::robot::ur
