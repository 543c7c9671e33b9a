// The UR protocols (RTDE framing, the URScript subset) and the controller
// emulator, driven by Cairn's own clients on 127.0.0.1 (UR's own Python
// client is run against it by ur_rtde_client_test.py).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "engine/core/error.h"
#include "engine/robot/ur/emulator.h"
#include "engine/robot/ur/rtde.h"
#include "engine/robot/ur/tcp_socket.h"
#include "engine/robot/ur/ur_clients.h"
#include "engine/robot/ur/urscript.h"

namespace cairn::robot::ur {
namespace {

using namespace std::chrono_literals;

TEST(Rtde, PacketsRoundTripAndSplitAcrossReads) {
  rtde::Writer payload;
  payload.U16(2);
  std::vector<std::uint8_t> bytes = rtde::Encode(rtde::kRequestProtocolVersion, payload.bytes());
  ASSERT_EQ(bytes.size(), 5u);
  EXPECT_EQ(bytes[0], 0);
  EXPECT_EQ(bytes[1], 5);  // the size counts the 3-byte header
  EXPECT_EQ(bytes[2], 'V');
  std::vector<std::uint8_t> buffer(bytes.begin(), bytes.begin() + 4);
  EXPECT_FALSE(rtde::TakePacket(buffer).has_value());  // incomplete: waits
  buffer.push_back(bytes[4]);
  const std::optional<rtde::Packet> packet = rtde::TakePacket(buffer);
  ASSERT_TRUE(packet.has_value());
  EXPECT_EQ(packet->command, 'V');
  rtde::Reader reader(packet->payload, "test");
  EXPECT_EQ(reader.U16(), 2);
  EXPECT_TRUE(buffer.empty());
}

TEST(Rtde, ValuesAreBigEndianAndTyped) {
  rtde::Writer writer;
  writer.Put(rtde::Type::kDouble, 1.5);
  writer.Put(rtde::Type::kInt32, std::int32_t{-2});
  writer.Put(rtde::Type::kVector6d, std::array<double, 6>{1, 2, 3, 4, 5, 6});
  rtde::Reader reader(writer.bytes(), "test");
  EXPECT_EQ(std::get<double>(reader.Get(rtde::Type::kDouble)), 1.5);
  EXPECT_EQ(std::get<std::int32_t>(reader.Get(rtde::Type::kInt32)), -2);
  const auto six = std::get<std::array<double, 6>>(reader.Get(rtde::Type::kVector6d));
  EXPECT_EQ(six[5], 6.0);
  EXPECT_EQ(writer.bytes()[0], 0x3f);  // 1.5 = 0x3FF8000000000000, most significant first
}

TEST(Rtde, MalformedPacketsSayWhatIsWrong) {
  std::vector<std::uint8_t> tiny{0, 2, 'V'};
  try {
    rtde::TakePacket(tiny);
    FAIL() << "a packet of size 2 was accepted";
  } catch (const ProtocolError& error) {
    EXPECT_STREQ(error.what(), "RTDE: a packet of size 2 (below its 3-byte header)");
  }
  const std::vector<std::uint8_t> short_payload{0, 1};
  rtde::Reader reader(short_payload, "RTDE data package");
  try {
    reader.F64();
    FAIL();
  } catch (const ProtocolError& error) {
    EXPECT_STREQ(error.what(), "RTDE data package: 6 bytes short");
  }
  try {
    rtde::Writer writer;
    writer.Put(rtde::Type::kDouble, std::int32_t{1});
    FAIL();
  } catch (const ProtocolError& error) {
    EXPECT_STREQ(error.what(), "RTDE: a value is not of type DOUBLE");
  }
}

TEST(Urscript, WhatTheDriverWritesTheEmulatorReads) {
  const std::string program =
      urscript::Wrap("cairn_pick", {urscript::SetTcp({0, 0, 0.2, 0, 0, 0}),
                                    urscript::Movej({0.1, -1.5, 1.4, -1.5, -1.6, 0.2}, 0.14, 0.21),
                                    urscript::Movel({0.5, -0.2, 0.3, 3.14159, 0, 0}, 0.25, 0.1),
                                    urscript::SetToolDigitalOut(0, true), urscript::Sleep(1.2)});
  const urscript::Program parsed = urscript::Parse(program);
  EXPECT_EQ(parsed.name, "cairn_pick");
  ASSERT_EQ(parsed.calls.size(), 5u);
  EXPECT_EQ(parsed.calls[1].function, "movej");
  ASSERT_EQ(parsed.calls[1].positional[0].values.size(), 6u);
  EXPECT_EQ(parsed.calls[1].positional[0].values[2], 1.4);
  EXPECT_EQ(parsed.calls[1].named.at("v").number, 0.21);
  EXPECT_EQ(parsed.calls[2].positional[0].kind, urscript::Argument::Kind::kPose);
  EXPECT_TRUE(parsed.calls[3].positional[1].flag);
  EXPECT_EQ(parsed.calls[4].positional[0].number, 1.2);
}

TEST(Urscript, OutsideTheSubsetIsRefusedNamingTheLine) {
  const auto error_of = [](const std::string& text) {
    try {
      urscript::Parse(text);
    } catch (const ProtocolError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(error_of("def p():\n  movej([0,0,0,0,0,0])\n  servoj([0,0,0,0,0,0])\nend\n"),
            "URScript line 3: unsupported URScript function 'servoj' in 'servoj([0,0,0,0,0,0])'");
  EXPECT_EQ(error_of("def p():\n  movej([0,0,0,0,0,0])\n"), "URScript: def p() has no end");
  EXPECT_EQ(error_of("movel(p[1, 2, 3], a=1)\n"),
            "URScript line 1: a pose needs 6 numbers in 'movel(p[1, 2, 3], a=1)'");
  EXPECT_EQ(error_of("movej(q, a=1)\n"),
            "URScript line 1: unsupported expression 'q' (the subset takes literals only) in "
            "'movej(q, a=1)'");
  EXPECT_EQ(error_of("# a comment\n\nsleep(0.5)  # wait\n"), "accepted");
}

EmulatorOptions Fast() {
  EmulatorOptions options;
  options.model = Ur10();
  options.rtde_port = 0;
  options.script_port = 0;
  options.dashboard_port = 0;
  options.time_scale = 20.0;
  return options;
}

// Reads RTDE until the program ran and ended and the arm rests (the
// client may still hold packages from the motion: read through them).
ControllerState WaitIdle(const RtdeClient& rtde) {
  ControllerState state = rtde.Latest();
  bool played = false;
  int resting = 0;
  for (int i = 0; i < 100000 && resting < 3; ++i) {
    if (!rtde.WaitNewer(state.sequence, 1000ms, state)) break;
    played = played || state.runtime_state == rtde::kRuntimePlaying;
    const bool still =
        std::all_of(state.qd.begin(), state.qd.end(), [](double v) { return v == 0.0; });
    resting = played && state.runtime_state == rtde::kRuntimeStopped && still ? resting + 1 : 0;
  }
  return state;
}

TEST(UrEmulator, MovesAsScriptedAndReportsItOverRtde) {
  UrEmulator emulator(Fast());
  RtdeClient rtde("127.0.0.1", emulator.rtde_port(), 125, 2000ms);
  EXPECT_EQ(rtde.controller_version(), "3.15.7.106331");
  ScriptClient script("127.0.0.1", emulator.script_port(), 2000ms);
  const Joints target{0.3, -1.2, 1.1, -1.4, -1.5, 0.4};
  script.Send(urscript::Movej(target, 1.4, 1.05) + "\n");
  ControllerState state = WaitIdle(rtde);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(state.q[i], target[i], 1e-12) << "joint " << i + 1;
  const PoseError error =
      PoseDifference(PoseFromUr(state.tcp_pose), ForwardKinematics(Ur10(), target));
  EXPECT_LT(error.position, 1e-9);
  EXPECT_LT(error.angle, 1e-9);

  // movel: the TCP (with set_tcp) ends at the pose, having moved on the line.
  Eigen::Isometry3d goal = ForwardKinematics(Ur10(), target) * Eigen::Translation3d(0, 0, 0.2);
  goal.translation() += Eigen::Vector3d(0.05, -0.03, -0.04);
  script.Send(urscript::Wrap("line", {urscript::SetTcp({0, 0, 0.2, 0, 0, 0}),
                                      urscript::Movel(UrFromPose(goal), 0.5, 0.1)}));
  state = WaitIdle(rtde);
  // URScript carries 6 decimals (1 um): the pose arrives rounded to that.
  EXPECT_LT(PoseDifference(PoseFromUr(state.tcp_pose), goal).position, 2e-6);
}

TEST(UrEmulator, ProtectiveStopHaltsAndUnlocksOnlyAfterFiveSeconds) {
  EmulatorOptions options = Fast();
  options.faults.push_back(ParseInjection("protective-stop@0.5"));
  UrEmulator emulator(options);
  RtdeClient rtde("127.0.0.1", emulator.rtde_port(), 125, 2000ms);
  DashboardClient dashboard("127.0.0.1", emulator.dashboard_port(), 2000ms);
  ScriptClient script("127.0.0.1", emulator.script_port(), 2000ms);
  script.Send(urscript::Movej({1.0, -1.0, 1.0, -1.0, -1.0, 1.0}, 1.4, 1.05) + "\n");
  ControllerState state = rtde.Latest();
  for (int i = 0; i < 400 && state.safety_mode != rtde::kSafetyProtectiveStop; ++i) {
    rtde.WaitNewer(state.sequence, 1000ms, state);
  }
  ASSERT_EQ(state.safety_mode, rtde::kSafetyProtectiveStop);
  EXPECT_EQ(state.runtime_state, rtde::kRuntimeStopped);
  EXPECT_EQ(dashboard.Ask("safetystatus"), "Safetystatus: PROTECTIVE_STOP");
  EXPECT_EQ(dashboard.Ask("unlock protective stop"),
            "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of "
            "protective stop before unlocking");
  // A program sent now is refused, as the controller refuses it.
  const size_t errors = emulator.Snapshot().errors.size();
  script.Send("movej([0, -1.57, 1.57, -1.57, -1.57, 0])\n");
  for (int i = 0; i < 400 && emulator.Snapshot().errors.size() == errors; ++i) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GT(emulator.Snapshot().errors.size(), errors);
  EXPECT_EQ(emulator.Snapshot().errors.back(), "program refused: the robot is in PROTECTIVE_STOP");
  // 5 s of controller time after the stop (x20: a quarter second of wall time).
  const double stopped_at = emulator.Snapshot().robot_time;
  while (emulator.Snapshot().robot_time < stopped_at + 5.1) std::this_thread::sleep_for(5ms);
  EXPECT_EQ(dashboard.Ask("unlock protective stop"), "Protective stop releasing");
  EXPECT_EQ(dashboard.Ask("safetystatus"), "Safetystatus: NORMAL");
}

TEST(UrEmulator, DroppedConnectionIsSeenByTheClient) {
  EmulatorOptions options = Fast();
  options.faults.push_back(ParseInjection("drop@0.2"));
  UrEmulator emulator(options);
  RtdeClient rtde("127.0.0.1", emulator.rtde_port(), 125, 2000ms);
  ScriptClient script("127.0.0.1", emulator.script_port(), 2000ms);
  script.Send(urscript::Movej({1.0, -1.0, 1.0, -1.0, -1.0, 1.0}, 1.4, 1.05) + "\n");
  for (int i = 0; i < 200 && rtde.failure().empty(); ++i) std::this_thread::sleep_for(10ms);
  EXPECT_NE(rtde.failure().find("connection closed by the peer"), std::string::npos)
      << rtde.failure();
}

TEST(UrEmulator, BadSetupsAreOneLine) {
  UrEmulator emulator(Fast());
  try {
    UrEmulator second([&] {
      EmulatorOptions o = Fast();
      o.rtde_port = emulator.rtde_port();
      return o;
    }());
    FAIL() << "two emulators on one port";
  } catch (const ConnectionError& error) {
    EXPECT_EQ(std::string(error.what()),
              "port " + std::to_string(emulator.rtde_port()) + " on 127.0.0.1 is in use");
  }
  EmulatorOptions bad_rate = Fast();
  bad_rate.rate = 100;
  EXPECT_THROW(
      {
        try {
          UrEmulator e(bad_rate);
        } catch (const InputError& error) {
          EXPECT_STREQ(error.what(),
                       "--rate 100: a UR controller runs at 125 (CB3) or 500 (e-Series) Hz");
          throw;
        }
      },
      InputError);
  try {
    ParseInjection("meteor@3");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "--inject 'meteor@3': the fault must be protective-stop@T or drop@T (T: seconds, "
                 "or PROGRAM[#K]+seconds)");
  }
  const InjectedFault relative = ParseInjection("drop@cairn_carry#2+1.5");
  EXPECT_EQ(relative.kind, InjectedFault::Kind::kDrop);
  EXPECT_EQ(relative.program, "cairn_carry");
  EXPECT_EQ(relative.occurrence, 2);
  EXPECT_EQ(relative.at, 1.5);
  try {
    ParseInjection("drop@cairn_carry#0+1");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "--inject 'drop@cairn_carry#0+1': #K must be a count >= 1");
  }
}

TEST(UrClients, AddressesAndRefusedConnections) {
  const UrAddress plain = ParseUrAddress("ur://10.0.0.5");
  EXPECT_EQ(plain.host, "10.0.0.5");
  EXPECT_EQ(plain.rtde_port, 30004);
  EXPECT_EQ(plain.script_port, 30002);
  EXPECT_EQ(plain.dashboard_port, 29999);
  const UrAddress ports = ParseUrAddress("ur://127.0.0.1?rtde=1&script=2&dashboard=3");
  EXPECT_EQ(ports.rtde_port, 1);
  EXPECT_EQ(ports.dashboard_port, 3);
  try {
    ParseUrAddress("ur://127.0.0.1?rtde=x");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "--robot 'ur://127.0.0.1?rtde=x': 'x' is not a port (ur://HOST or "
                 "ur://HOST?rtde=P&script=P&dashboard=P)");
  }
  // A port nothing listens on: the listener is closed again at once.
  int free_port = 0;
  {
    TcpListener listener("127.0.0.1", 0);
    free_port = listener.port();
  }
  try {
    RtdeClient client("127.0.0.1", free_port, 125, 500ms);
    FAIL();
  } catch (const ConnectionError& error) {
    EXPECT_EQ(std::string(error.what()),
              "RTDE 127.0.0.1:" + std::to_string(free_port) + ": connection refused");
  }
}

}  // namespace
}  // namespace cairn::robot::ur
