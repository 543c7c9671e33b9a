#!/usr/bin/env python3
"""UR's own RTDE client (tests/robot/ur_rtde_client, unchanged) against
`cairn robot emulate`: the emulator must serve a real client of the
controller, not only Cairn's driver.

Usage: ur_rtde_client_test.py CAIRN_BINARY WORK_DIR
Exits 0 when every check holds; prints the first failed check otherwise.
"""
import json
import math
import os
import socket
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "ur_rtde_client"))
import rtde  # noqa: E402  (UR's client)

CAIRN, WORK = sys.argv[1], sys.argv[2]
os.makedirs(WORK, exist_ok=True)
PORTS = os.path.join(WORK, "ports.json")
RECORD = os.path.join(WORK, "record.jsonl")


def check(condition, what):
    if not condition:
        print("FAILED: " + what)
        sys.exit(1)
    print("ok: " + what)


def line_socket(port):
    sock = socket.create_connection(("127.0.0.1", port), timeout=2)
    return sock, sock.makefile("r")


if os.path.exists(PORTS):
    os.remove(PORTS)
emulator = subprocess.Popen(
    [CAIRN, "robot", "emulate", "--rtde-port", "0", "--script-port", "0", "--dashboard-port", "0",
     "--time-scale", "10", "--ports-file", PORTS, "--record", RECORD],
    stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
try:
    for _ in range(200):
        if os.path.exists(PORTS):
            break
        time.sleep(0.02)
    ports = json.load(open(PORTS))

    # The handshake as UR's client does it: protocol version 2, the
    # controller version, an output recipe with its types, an input recipe.
    con = rtde.RTDE("127.0.0.1", ports["rtde"])
    con.connect()
    check(con.is_connected(), "UR's client negotiates protocol version 2")
    check(con.get_controller_version() == (3, 15, 7, 106331), "controller version 3.15.7.106331")
    names = ["timestamp", "actual_q", "actual_TCP_pose", "robot_mode", "safety_mode", "runtime_state",
             "actual_digital_output_bits"]
    types = ["DOUBLE", "VECTOR6D", "VECTOR6D", "INT32", "INT32", "UINT32", "UINT64"]
    check(con.send_output_setup(names, types, frequency=125), "output recipe with the controller's types")
    inputs = con.send_input_setup(["speed_slider_mask", "speed_slider_fraction"], ["UINT32", "DOUBLE"])
    check(inputs is not None, "input recipe accepted")
    check(con.send_start(), "synchronisation starts")

    first = con.receive()
    check(first.robot_mode == 7 and first.safety_mode == 1, "RUNNING and NORMAL at power-up")
    stamps = []
    while len(stamps) < 30:
        package = con.receive_buffered()
        if package is not None:
            stamps.append(package.timestamp)
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    check(all(abs(d - 1 / 125) < 1e-9 for d in steps),
          "packages every 8 ms of controller time (125 Hz)")

    # A URScript move on the secondary interface; RTDE shows it run and end.
    target = [0.1, -1.5, 1.4, -1.5, -1.6, 0.2]
    script = socket.create_connection(("127.0.0.1", ports["script"]), timeout=2)
    script.sendall(("movej([%s], a=1.4, v=1.05)\n" % ", ".join(str(v) for v in target)).encode())
    played = False
    deadline = time.time() + 20
    state = first
    while time.time() < deadline:
        state = con.receive()
        if state.runtime_state == 2:
            played = True
        if played and state.runtime_state == 1:
            break
    check(played and state.runtime_state == 1, "runtime_state PLAYING, then STOPPED")
    check(max(abs(a - b) for a, b in zip(state.actual_q, target)) < 1e-9, "actual_q at the movej target")
    fk = json.loads(subprocess.check_output([CAIRN, "robot", "fk", "--joints",
                                             ",".join(str(v) for v in target), "--unit", "rad", "--json"]))
    check(max(abs(a - b) for a, b in zip(state.actual_TCP_pose, fk["flange_pose"])) < 1e-9,
          "actual_TCP_pose is the arm's forward kinematics")

    script.sendall(b"set_tool_digital_out(0, True)\n")
    for _ in range(200):
        state = con.receive()
        if state.actual_digital_output_bits & (1 << 16):
            break
    check(state.actual_digital_output_bits & (1 << 16), "tool digital output 0 is bit 16")
    check(con.send_pause(), "synchronisation pauses")
    con.disconnect()

    # An unknown output field: the controller answers NOT_FOUND, and UR's
    # client refuses the recipe.
    bad = rtde.RTDE("127.0.0.1", ports["rtde"])
    bad.connect()
    try:
        bad.send_output_setup(["timestamp", "no_such_field"], frequency=125)
        refused = False
    except ValueError as error:
        refused = "NOT_FOUND" in str(error)
    check(refused, "an unknown field comes back NOT_FOUND")
    bad.disconnect()

    # The dashboard server's greeting and answers.
    sock, lines = line_socket(ports["dashboard"])
    check(lines.readline().strip() == "Connected: Universal Robots Dashboard Server", "dashboard greeting")
    for command, answer in [("robotmode", "Robotmode: RUNNING"), ("safetystatus", "Safetystatus: NORMAL"),
                            ("get robot model", "UR10"), ("no such command", "could not understand: 'no such command'")]:
        sock.sendall((command + "\n").encode())
        got = lines.readline().strip()
        check(got == answer, "dashboard '%s' -> '%s' (got '%s')" % (command, answer, got))
    sock.close()
finally:
    emulator.terminate()
    emulator.wait(timeout=10)
print("all checks passed")
