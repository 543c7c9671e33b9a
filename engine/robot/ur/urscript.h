#pragma once

// The subset of URScript that Cairn's UR driver sends and its emulator runs
// (docs/robot.md): a program `def name(): ... end` or bare lines, each line
// one call of
//   movej(q | p[...], a=1.4, v=1.05, t=0, r=0)   joint-space move
//   movel(p[...] | q, a=1.2, v=0.25, t=0, r=0)   straight tool move
//   stopj(a), stopl(a)                            decelerate and stop
//   set_tool_digital_out(n, True|False)           the gripper
//   set_tcp(p[...]), set_payload(m[, [cx, cy, cz]])
//   sleep(t), sync(), textmsg("...")
// and `#` comments. Arguments may be positional or named (a=, v=, t=, r=),
// as in URScript. The driver writes with the functions below, the emulator
// reads with Parse, so the two cannot drift apart.

#include <array>
#include <map>
#include <string>
#include <vector>

#include "engine/robot/ur/rtde.h"
#include "engine/robot/ur_kinematics.h"

namespace cairn::robot::ur::urscript {

/// One argument.
struct Argument {
  enum class Kind { kNumber, kBool, kList, kPose, kString };
  Kind kind = Kind::kNumber;
  double number = 0.0;
  bool flag = false;
  std::vector<double> values;  ///< kList, kPose
  std::string text;            ///< kString
};

/// One call of the subset.
struct Call {
  std::string function;
  std::vector<Argument> positional;
  std::map<std::string, Argument> named;
  int line = 0;        ///< 1-based line in the program text
  std::string source;  ///< the line as written, trimmed
};

struct Program {
  std::string name;  ///< the def's name; empty for bare lines
  std::vector<Call> calls;
};

/// Parses `text`. @throws ProtocolError "URScript line N: ..." for a line
/// outside the subset (an unknown function, a bad argument, a def without
/// end), naming the line.
Program Parse(const std::string& text);

/// "movej([q1, ..., q6], a=A, v=V)" with 6 decimals of rad.
std::string Movej(const Joints& q, double a, double v);
/// "movel(p[x, y, z, rx, ry, rz], a=A, v=V)".
std::string Movel(const UrPose& pose, double a, double v);
std::string SetTcp(const UrPose& pose);
std::string SetToolDigitalOut(int pin, bool on);
std::string Sleep(double seconds);
/// Wraps lines into "def name():\n  line\n...end\n".
std::string Wrap(const std::string& name, const std::vector<std::string>& lines);

}  // namespace cairn::robot::ur::urscript
