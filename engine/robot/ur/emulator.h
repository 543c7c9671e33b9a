#pragma once

// A Universal Robots controller emulator (issue 17): the three interfaces
// Cairn's UR driver uses, on 127.0.0.1, with the real controller's framing,
// so that the driver — and UR's own RTDE clients — run against it unchanged:
//   RTDE (30004): protocol version 2; the output fields rtde::OutputType knows
//     streamed at the requested frequency of robot time; inputs accepted.
//   secondary interface (30002): URScript programs (the subset of
//     urscript.h) run as the controller runs them: a new program replaces
//     the running one; motions integrated within the arm's joint limits.
//   dashboard server (29999): robotmode, safetymode, safetystatus, unlock
//     protective stop (not before 5 s after the stop, UR's rule), close
//     safety popup, power on/off, brake release, stop, running,
//     programState, get robot model, PolyscopeVersion, is in remote
//     control, quit.
// The arm is the ArmModel's kinematics: actual_q is integrated exactly
// (trapezoidal profiles), actual_TCP_pose is its forward kinematics with the
// program's set_tcp. What it does not model is said in docs/robot.md:
// dynamics, blending (r is accepted, the arm stops at each waypoint), the
// primary interface's state stream, forces (actual_TCP_force is zero).
//
// Faults for tests: a protective stop or a dropped connection at a given
// time of program execution (robot seconds during which a program ran), and
// a JSON Lines record of everything it executed and every sample of a motion.

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "engine/robot/ur_kinematics.h"

namespace cairn::robot::ur {

/// A fault the emulator injects.
struct InjectedFault {
  enum class Kind { kProtectiveStop, kDrop };
  Kind kind = Kind::kProtectiveStop;
  /// Robot seconds of program execution: from the emulator's start, or from
  /// the `occurrence`-th start of the program named `program`.
  double at = 0.0;
  std::string program;
  int occurrence = 1;
};
/// "protective-stop@2.5", "drop@4", or relative to a program:
/// "protective-stop@cairn_carry#2+3" (3 s into the second run of the program
/// `def cairn_carry()`; "#K" defaults to the first). @throws InputError
/// naming the text.
InjectedFault ParseInjection(const std::string& text);

struct EmulatorOptions {
  ArmModel model;
  std::string host = "127.0.0.1";
  int rtde_port = 30004;  ///< 0: the system picks a free port (tests)
  int script_port = 30002;
  int dashboard_port = 29999;
  /// Control rate, Hz: 125 for a CB3, 500 for an e-Series.
  int rate = 125;
  /// Robot seconds per wall second: 1 is real time; tests run faster.
  double time_scale = 1.0;
  /// Joint angles at power-up, rad.
  Joints start_joints{
      0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0.0};
  std::vector<InjectedFault> faults;
  /// JSON Lines of programs, motion samples and events; empty: none.
  std::filesystem::path record;
  /// Robot seconds after a protective stop before the dashboard unlocks it:
  /// UR's controllers refuse for 5 s ("Cannot unlock protective stop until
  /// 5s after occurrence").
  double unlock_delay = 5.0;
};

/// What the emulated controller is doing (for tests and the CLI).
struct EmulatorSnapshot {
  double robot_time = 0.0;
  Joints q{};
  Joints qd{};
  UrPose tcp_pose{};
  std::int32_t robot_mode = 0;
  std::int32_t safety_mode = 0;
  std::uint32_t runtime_state = 0;
  std::uint64_t digital_outputs = 0;
  int programs_received = 0;
  std::vector<std::string> errors;  ///< programs refused or aborted, one line each
};

class UrEmulator {
 public:
  /// Binds the three ports and starts serving.
  /// @throws ConnectionError "port 30004 on 127.0.0.1 is in use" and the like;
  ///   InputError for a rate other than 125 or 500, or time_scale <= 0.
  explicit UrEmulator(EmulatorOptions options);
  ~UrEmulator();
  UrEmulator(const UrEmulator&) = delete;
  UrEmulator& operator=(const UrEmulator&) = delete;

  int rtde_port() const;
  int script_port() const;
  int dashboard_port() const;
  EmulatorSnapshot Snapshot() const;
  /// Stops serving and closes every connection (the destructor does too).
  void Shutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::robot::ur
