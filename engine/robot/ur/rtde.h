#pragma once

// The Real-Time Data Exchange protocol of Universal Robots' controllers
// (port 30004, protocol version 2), as UR documents it and as its own
// clients (RTDE_Python_Client_Library, ur_client_library) speak it: both the
// client side the UR driver uses and the server side of Cairn's emulator.
//
// Framing: every packet is a big-endian uint16 size (header included), a
// uint8 command, then the payload. Version 2 payloads:
//   'V' request protocol version: uint16 version -> uint8 accepted
//   'v' get URControl version: -> uint32 major, minor, bugfix, build
//   'O' setup outputs: double frequency + "name,name,..." ->
//       uint8 recipe id + "TYPE,TYPE,..." ("NOT_FOUND" for an unknown name)
//   'I' setup inputs: "name,..." -> uint8 recipe id + types ("IN_USE" if taken)
//   'S' start, 'P' pause: -> uint8 accepted
//   'U' data package: uint8 recipe id + the recipe's values, big-endian
//   'M' text message: uint8 length, message, uint8 length, source, uint8 level

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace cairn::robot::ur {

/// A packet that does not follow the protocol; what() is one line.
class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace rtde {

inline constexpr std::uint8_t kRequestProtocolVersion = 'V';
inline constexpr std::uint8_t kGetUrcontrolVersion = 'v';
inline constexpr std::uint8_t kTextMessage = 'M';
inline constexpr std::uint8_t kDataPackage = 'U';
inline constexpr std::uint8_t kSetupOutputs = 'O';
inline constexpr std::uint8_t kSetupInputs = 'I';
inline constexpr std::uint8_t kStart = 'S';
inline constexpr std::uint8_t kPause = 'P';
inline constexpr std::uint16_t kProtocolVersion = 2;

/// The controller's modes as RTDE reports them (UR's RTDE guide).
enum RobotMode : std::int32_t {
  kRobotModeNoController = -1,
  kRobotModeDisconnected = 0,
  kRobotModeConfirmSafety = 1,
  kRobotModeBooting = 2,
  kRobotModePowerOff = 3,
  kRobotModePowerOn = 4,
  kRobotModeIdle = 5,
  kRobotModeBackdrive = 6,
  kRobotModeRunning = 7,
};
enum SafetyMode : std::int32_t {
  kSafetyNormal = 1,
  kSafetyReduced = 2,
  kSafetyProtectiveStop = 3,
  kSafetyRecovery = 4,
  kSafetySafeguardStop = 5,
  kSafetySystemEmergencyStop = 6,
  kSafetyRobotEmergencyStop = 7,
  kSafetyViolation = 8,
  kSafetyFault = 9,
};
enum RuntimeState : std::uint32_t {
  kRuntimeStopping = 0,
  kRuntimeStopped = 1,
  kRuntimePlaying = 2,
  kRuntimePausing = 3,
  kRuntimePaused = 4,
  kRuntimeResuming = 5,
};
/// "NORMAL", "PROTECTIVE_STOP", ... as the dashboard server writes them.
const char* SafetyModeName(std::int32_t mode);
/// "RUNNING", "POWER_OFF", ...
const char* RobotModeName(std::int32_t mode);

/// The field types of RTDE recipes.
enum class Type {
  kBool,
  kUint8,
  kUint32,
  kUint64,
  kInt32,
  kDouble,
  kVector3d,
  kVector6d,
  kVector6Int32,
  kVector6Uint32,
};
/// "BOOL", "UINT8", ..., "VECTOR6D".
const char* TypeName(Type type);
/// The type of a name from a setup reply; nullopt for "NOT_FOUND", "IN_USE", …
std::optional<Type> ParseType(const std::string& name);

using Value = std::variant<bool, std::uint8_t, std::uint32_t, std::uint64_t, std::int32_t, double,
                           std::array<double, 3>, std::array<double, 6>,
                           std::array<std::int32_t, 6>, std::array<std::uint32_t, 6>>;

/// The output fields Cairn's emulator serves, with their types (a subset of
/// the controller's table; docs/robot.md lists them). nullopt: not served.
std::optional<Type> OutputType(const std::string& name);
/// The input fields the emulator accepts (and ignores but `speed_slider_*`).
std::optional<Type> InputType(const std::string& name);

/// Big-endian writing.
class Writer {
 public:
  void U8(std::uint8_t v) { bytes_.push_back(v); }
  void U16(std::uint16_t v);
  void U32(std::uint32_t v);
  void U64(std::uint64_t v);
  void I32(std::int32_t v) { U32(static_cast<std::uint32_t>(v)); }
  void F64(double v);
  void Text(const std::string& text) { bytes_.insert(bytes_.end(), text.begin(), text.end()); }
  /// `value` as `type` (it must hold that type). @throws ProtocolError otherwise.
  void Put(Type type, const Value& value);
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

/// Big-endian reading of one payload. Every read past the end throws
/// ProtocolError naming `what` ("RTDE data package: 12 bytes short").
class Reader {
 public:
  Reader(const std::vector<std::uint8_t>& bytes, std::string what)
      : bytes_(bytes), what_(std::move(what)) {}
  std::uint8_t U8();
  std::uint16_t U16();
  std::uint32_t U32();
  std::uint64_t U64();
  std::int32_t I32() { return static_cast<std::int32_t>(U32()); }
  double F64();
  std::string Rest();
  Value Get(Type type);
  size_t left() const { return bytes_.size() - offset_; }

 private:
  void Need(size_t n) const;
  const std::vector<std::uint8_t>& bytes_;
  std::string what_;
  size_t offset_ = 0;
};

struct Packet {
  std::uint8_t command = 0;
  std::vector<std::uint8_t> payload;
};

/// The bytes of one packet. @throws ProtocolError when the payload exceeds
/// the 16-bit size.
std::vector<std::uint8_t> Encode(std::uint8_t command, const std::vector<std::uint8_t>& payload);
/// Takes the first complete packet off the front of `buffer`; nullopt while
/// it is incomplete. @throws ProtocolError for a size below the 3-byte header.
std::optional<Packet> TakePacket(std::vector<std::uint8_t>& buffer);

/// "a,b,c" -> {"a", "b", "c"}.
std::vector<std::string> SplitNames(const std::string& text);

/// A text message ('M', version 2 layout).
struct TextMessage {
  std::string message;
  std::string source;
  std::uint8_t level = 3;  ///< 0 exception, 1 error, 2 warning, 3 info
};
std::vector<std::uint8_t> EncodeTextMessage(const TextMessage& message);
TextMessage DecodeTextMessage(const std::vector<std::uint8_t>& payload);

}  // namespace rtde
}  // namespace cairn::robot::ur
