#include "engine/robot/ur/rtde.h"

#include <cstring>
#include <map>

namespace cairn::robot::ur::rtde {

const char* SafetyModeName(std::int32_t mode) {
  switch (mode) {
    case kSafetyNormal:
      return "NORMAL";
    case kSafetyReduced:
      return "REDUCED";
    case kSafetyProtectiveStop:
      return "PROTECTIVE_STOP";
    case kSafetyRecovery:
      return "RECOVERY";
    case kSafetySafeguardStop:
      return "SAFEGUARD_STOP";
    case kSafetySystemEmergencyStop:
      return "SYSTEM_EMERGENCY_STOP";
    case kSafetyRobotEmergencyStop:
      return "ROBOT_EMERGENCY_STOP";
    case kSafetyViolation:
      return "VIOLATION";
    case kSafetyFault:
      return "FAULT";
  }
  return "UNKNOWN";
}

const char* RobotModeName(std::int32_t mode) {
  switch (mode) {
    case kRobotModeNoController:
      return "NO_CONTROLLER";
    case kRobotModeDisconnected:
      return "DISCONNECTED";
    case kRobotModeConfirmSafety:
      return "CONFIRM_SAFETY";
    case kRobotModeBooting:
      return "BOOTING";
    case kRobotModePowerOff:
      return "POWER_OFF";
    case kRobotModePowerOn:
      return "POWER_ON";
    case kRobotModeIdle:
      return "IDLE";
    case kRobotModeBackdrive:
      return "BACKDRIVE";
    case kRobotModeRunning:
      return "RUNNING";
  }
  return "UNKNOWN";
}

namespace {

const std::map<Type, const char*>& TypeNames() {
  static const std::map<Type, const char*> names{{Type::kBool, "BOOL"},
                                                 {Type::kUint8, "UINT8"},
                                                 {Type::kUint32, "UINT32"},
                                                 {Type::kUint64, "UINT64"},
                                                 {Type::kInt32, "INT32"},
                                                 {Type::kDouble, "DOUBLE"},
                                                 {Type::kVector3d, "VECTOR3D"},
                                                 {Type::kVector6d, "VECTOR6D"},
                                                 {Type::kVector6Int32, "VECTOR6INT32"},
                                                 {Type::kVector6Uint32, "VECTOR6UINT32"}};
  return names;
}

// The controller's names and types (UR's RTDE guide, "Controller outputs").
const std::vector<std::pair<std::string, Type>>& OutputTable() {
  static const std::vector<std::pair<std::string, Type>> table{
      {"timestamp", Type::kDouble},
      {"target_q", Type::kVector6d},
      {"target_qd", Type::kVector6d},
      {"actual_q", Type::kVector6d},
      {"actual_qd", Type::kVector6d},
      {"actual_TCP_pose", Type::kVector6d},
      {"actual_TCP_speed", Type::kVector6d},
      {"actual_TCP_force", Type::kVector6d},
      {"target_TCP_pose", Type::kVector6d},
      {"target_TCP_speed", Type::kVector6d},
      {"actual_digital_output_bits", Type::kUint64},
      {"robot_mode", Type::kInt32},
      {"joint_mode", Type::kVector6Int32},
      {"safety_mode", Type::kInt32},
      {"safety_status", Type::kInt32},
      {"runtime_state", Type::kUint32},
      {"speed_scaling", Type::kDouble},
      {"target_speed_fraction", Type::kDouble},
      {"robot_status_bits", Type::kUint32},
      {"safety_status_bits", Type::kUint32},
      {"tool_output_voltage", Type::kInt32},
      {"payload", Type::kDouble},
  };
  return table;
}

}  // namespace

const char* TypeName(Type type) {
  return TypeNames().at(type);
}

std::optional<Type> ParseType(const std::string& name) {
  for (const auto& [type, text] : TypeNames()) {
    if (name == text) return type;
  }
  return std::nullopt;
}

std::optional<Type> OutputType(const std::string& name) {
  for (const auto& [field, type] : OutputTable()) {
    if (field == name) return type;
  }
  return std::nullopt;
}

std::optional<Type> InputType(const std::string& name) {
  if (name == "speed_slider_mask") return Type::kUint32;
  if (name == "speed_slider_fraction") return Type::kDouble;
  if (name == "standard_digital_output_mask" || name == "standard_digital_output") {
    return Type::kUint8;
  }
  // Registers as the controller numbers them: int and double 0..47, bits
  // 64..127 (0..63 are the program's own bit registers).
  const auto numbered = [&](const char* prefix, int low, int high,
                            Type type) -> std::optional<Type> {
    const size_t n = std::strlen(prefix);
    if (name.compare(0, n, prefix) != 0 || name.size() == n || name.size() > n + 3) {
      return std::nullopt;
    }
    int number = 0;
    for (size_t i = n; i < name.size(); ++i) {
      if (name[i] < '0' || name[i] > '9') return std::nullopt;
      number = number * 10 + (name[i] - '0');
    }
    if (number < low || number > high) return std::nullopt;
    return type;
  };
  if (auto t = numbered("input_int_register_", 0, 47, Type::kInt32)) return t;
  if (auto t = numbered("input_double_register_", 0, 47, Type::kDouble)) return t;
  if (auto t = numbered("input_bit_register_", 64, 127, Type::kBool)) return t;
  return std::nullopt;
}

void Writer::U16(std::uint16_t v) {
  bytes_.push_back(static_cast<std::uint8_t>(v >> 8));
  bytes_.push_back(static_cast<std::uint8_t>(v));
}

void Writer::U32(std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    bytes_.push_back(static_cast<std::uint8_t>(v >> shift));
}

void Writer::U64(std::uint64_t v) {
  for (int shift = 56; shift >= 0; shift -= 8)
    bytes_.push_back(static_cast<std::uint8_t>(v >> shift));
}

void Writer::F64(double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  U64(bits);
}

void Writer::Put(Type type, const Value& value) {
  try {
    switch (type) {
      case Type::kBool:
        U8(std::get<bool>(value) ? 1 : 0);
        return;
      case Type::kUint8:
        U8(std::get<std::uint8_t>(value));
        return;
      case Type::kUint32:
        U32(std::get<std::uint32_t>(value));
        return;
      case Type::kUint64:
        U64(std::get<std::uint64_t>(value));
        return;
      case Type::kInt32:
        I32(std::get<std::int32_t>(value));
        return;
      case Type::kDouble:
        F64(std::get<double>(value));
        return;
      case Type::kVector3d:
        for (double v : std::get<std::array<double, 3>>(value)) F64(v);
        return;
      case Type::kVector6d:
        for (double v : std::get<std::array<double, 6>>(value)) F64(v);
        return;
      case Type::kVector6Int32:
        for (std::int32_t v : std::get<std::array<std::int32_t, 6>>(value)) I32(v);
        return;
      case Type::kVector6Uint32:
        for (std::uint32_t v : std::get<std::array<std::uint32_t, 6>>(value)) U32(v);
        return;
    }
  } catch (const std::bad_variant_access&) {
  }
  throw ProtocolError(std::string("RTDE: a value is not of type ") + TypeName(type));
}

void Reader::Need(size_t n) const {
  if (offset_ + n > bytes_.size()) {
    throw ProtocolError(what_ + ": " + std::to_string(offset_ + n - bytes_.size()) +
                        " bytes short");
  }
}

std::uint8_t Reader::U8() {
  Need(1);
  return bytes_[offset_++];
}

std::uint16_t Reader::U16() {
  Need(2);
  const std::uint16_t v = static_cast<std::uint16_t>((bytes_[offset_] << 8) | bytes_[offset_ + 1]);
  offset_ += 2;
  return v;
}

std::uint32_t Reader::U32() {
  Need(4);
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | bytes_[offset_++];
  return v;
}

std::uint64_t Reader::U64() {
  Need(8);
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | bytes_[offset_++];
  return v;
}

double Reader::F64() {
  const std::uint64_t bits = U64();
  double v = 0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

std::string Reader::Rest() {
  std::string text(bytes_.begin() + static_cast<std::ptrdiff_t>(offset_), bytes_.end());
  offset_ = bytes_.size();
  return text;
}

Value Reader::Get(Type type) {
  switch (type) {
    case Type::kBool:
      return U8() != 0;
    case Type::kUint8:
      return U8();
    case Type::kUint32:
      return U32();
    case Type::kUint64:
      return U64();
    case Type::kInt32:
      return I32();
    case Type::kDouble:
      return F64();
    case Type::kVector3d: {
      std::array<double, 3> v{};
      for (double& x : v) x = F64();
      return v;
    }
    case Type::kVector6d: {
      std::array<double, 6> v{};
      for (double& x : v) x = F64();
      return v;
    }
    case Type::kVector6Int32: {
      std::array<std::int32_t, 6> v{};
      for (std::int32_t& x : v) x = I32();
      return v;
    }
    case Type::kVector6Uint32: {
      std::array<std::uint32_t, 6> v{};
      for (std::uint32_t& x : v) x = U32();
      return v;
    }
  }
  throw ProtocolError(what_ + ": unknown type");
}

std::vector<std::uint8_t> Encode(std::uint8_t command, const std::vector<std::uint8_t>& payload) {
  if (payload.size() + 3 > 0xffff) {
    throw ProtocolError("RTDE: a payload of " + std::to_string(payload.size()) +
                        " bytes does not fit a packet");
  }
  Writer writer;
  writer.U16(static_cast<std::uint16_t>(payload.size() + 3));
  writer.U8(command);
  std::vector<std::uint8_t> bytes = writer.bytes();
  bytes.insert(bytes.end(), payload.begin(), payload.end());
  return bytes;
}

std::optional<Packet> TakePacket(std::vector<std::uint8_t>& buffer) {
  if (buffer.size() < 3) return std::nullopt;
  const size_t size = (static_cast<size_t>(buffer[0]) << 8) | buffer[1];
  if (size < 3)
    throw ProtocolError("RTDE: a packet of size " + std::to_string(size) +
                        " (below its 3-byte header)");
  if (buffer.size() < size) return std::nullopt;
  Packet packet;
  packet.command = buffer[2];
  packet.payload.assign(buffer.begin() + 3, buffer.begin() + static_cast<std::ptrdiff_t>(size));
  buffer.erase(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(size));
  return packet;
}

std::vector<std::string> SplitNames(const std::string& text) {
  std::vector<std::string> names;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const size_t end = comma == std::string::npos ? text.size() : comma;
    names.push_back(text.substr(start, end - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return names;
}

std::vector<std::uint8_t> EncodeTextMessage(const TextMessage& message) {
  Writer writer;
  const std::string text = message.message.substr(0, 255);
  const std::string source = message.source.substr(0, 255);
  writer.U8(static_cast<std::uint8_t>(text.size()));
  writer.Text(text);
  writer.U8(static_cast<std::uint8_t>(source.size()));
  writer.Text(source);
  writer.U8(message.level);
  return writer.bytes();
}

TextMessage DecodeTextMessage(const std::vector<std::uint8_t>& payload) {
  Reader reader(payload, "RTDE text message");
  TextMessage message;
  const std::uint8_t length = reader.U8();
  for (int i = 0; i < length; ++i) message.message.push_back(static_cast<char>(reader.U8()));
  const std::uint8_t source = reader.U8();
  for (int i = 0; i < source; ++i) message.source.push_back(static_cast<char>(reader.U8()));
  message.level = reader.U8();
  return message;
}

}  // namespace cairn::robot::ur::rtde
