"""pitch-foxglove as a Foxglove user meets it: a WebSocket client speaking the Foxglove WebSocket
protocol v1 (the foxglove.websocket.v1 spec; foxglove-sdk and foxglove_bridge >= 3 name the
subprotocol foxglove.sdk.v1, so the client offers both names, as the Foxglove app does) reads the
advertised channels, subscribes /sprung/pitch while a braking vehicle runs, and decodes
the CDR payloads with the ADVERTISED schema text (mcap_ros2's decoder, not our code); the values
are those the vehicle published to a plain rclpy subscriber. Plus the bad-input cases."""

import json
import re
import socket
import struct
import time

import pytest
from mcap_ros2._dynamic import generate_dynamic
from websockets.sync.client import connect

from graph_helpers import InProcessNode
from procs import RosProcess
from pitch_sim_pkg.contract.clock import STEP_NS
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS, PITCH_TOPIC
from pitch_sim_pkg.nodes.qos import stream_qos

pytestmark = pytest.mark.ros

#: The names a Foxglove client offers; the SDK's server accepts the second only (the same v1
#: messages under a new name: foxglove/ros-foxglove-bridge#382).
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
OP_MESSAGE_DATA = 0x01  # binary server opcode: u8 op, u32 subscription id, u64 log time, payload


def _start_foxglove(ros_env, *params):
    args = ["pitch-foxglove", "--ros-args", "-p", "port:=0"]
    for p in params:
        args += ["-p", p]
    proc = RosProcess(args, env=ros_env)
    port = int(proc.wait_for(r"serving \d+ topics on ws://127\.0\.0\.1:(\d+)", 30).group(1))
    return proc, port


def test_vehicle_topics_reach_a_participant_of_their_own(ros_env):
    """As pitch-record (nodes/participants.py): the vehicle's topics are subscribed by node
    pitch_foxglove, the others by pitch_foxglove_inputs, a DDS participant of its own."""
    with InProcessNode("foxglove_split_probe") as probe:
        fox, _ = _start_foxglove(ros_env)
        with fox:
            pitch, brake = probe.split_readers("pitch_foxglove")
            assert (pitch.node_name, brake.node_name) == ("pitch_foxglove", "pitch_foxglove_inputs")
            assert fox.stop() == 0, fox.output


def _json_until(ws, op: str, timeout_s: float) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        msg = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(msg, str) and json.loads(msg).get("op") == op:
            return json.loads(msg)


def test_live_pitch_decodes_with_the_advertised_schema_as_the_vehicle_published(ros_env):
    from pitch_msgs_pkg.msg import SprungPitch


    published: dict[int, tuple[float, float, float]] = {}
    received: list[tuple[int, bytes]] = []
    fox, port = _start_foxglove(ros_env)
    with fox, InProcessNode("foxglove_test") as t, \
            connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        info = _json_until(ws, "serverInfo", 10)
        assert info["name"] == "pitch_sim"
        adv = _json_until(ws, "advertise", 10)
        chans = {c["topic"]: c for c in adv["channels"]}
        assert set(chans) == set(GRAPH_TOPICS)
        ch = chans[PITCH_TOPIC]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == (
            "cdr", "pitch_msgs_pkg/msg/SprungPitch", "ros2msg")
        # the .msg file with its comments (units), then its dependencies as foxglove_bridge writes
        assert "positive pitch is NOSE-DOWN" in ch["schema"]
        assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in ch["schema"]
        assert "\nMSG: builtin_interfaces/Time\n" in ch["schema"]
        decode = generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ch["id"]}]}))

        t.node.create_subscription(
            SprungPitch, PITCH_TOPIC,
            lambda m: published.__setitem__(m.step, (m.pitch, m.pitch_rate, m.pitch_accel)),
            stream_qos(1000))
        with RosProcess(["brake_node", "--ros-args", "-p", "demand_time_s:=0.1"], env=ros_env), \
                RosProcess(["vehicle_node", "--ros-args", "-p", "end:=duration",
                            "-p", "duration_s:=5.0", "-p", "road_input:=flat"],
                           env=ros_env) as vehicle:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and vehicle.proc.poll() is None:
                try:
                    msg = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                if isinstance(msg, bytes):
                    op, sub_id, _log_ns = struct.unpack_from("<BIQ", msg)
                    assert (op, sub_id) == (OP_MESSAGE_DATA, 7)
                    received.append((sub_id, msg[13:]))
            assert vehicle.wait(timeout_s=30) == 0
        # the plain subscriber may match later than the server's (discovery on a loaded machine)
        t.wait_until(lambda: max(published, default=0) >= 4900, 10, "the plain subscriber's samples")
    assert fox.proc.returncode == 0, fox.output
    decoded = [decode(payload) for _, payload in received]
    steps = [m.step for m in decoded]
    print(f"{len(decoded)} messages over the WebSocket, {len(published)} to the rclpy subscriber")
    assert len(decoded) >= 1000  # the server matches the vehicle within ~1 s: 1 s of history
    assert steps == sorted(steps) and len(set(steps)) == len(steps)  # in order, no repeats
    for m in decoded:
        assert (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) == m.step * STEP_NS
        assert m.header.frame_id == "sprung_cg"
    common = [m for m in decoded if m.step in published]
    assert len(common) >= 500
    for m in common:
        assert (m.pitch, m.pitch_rate, m.pitch_accel) == published[m.step], m.step
    # the brake applied at 0.1 s (+ reaction and rise): the truck pitches nose-down (positive)
    assert max(m.pitch for m in common) > 1e-3


def test_max_rate_hz_thins_the_step_topics(ros_env):

    fox, port = _start_foxglove(ros_env, "max_rate_hz:=50.0", f"topics:=['{PITCH_TOPIC}']")
    got = []
    with fox, connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10) as ws:
        adv = _json_until(ws, "advertise", 10)
        assert [c["topic"] for c in adv["channels"]] == [PITCH_TOPIC]
        ws.send(json.dumps({"op": "subscribe",
                            "subscriptions": [{"id": 1, "channelId": adv["channels"][0]["id"]}]}))
        with RosProcess(["vehicle_node", "--ros-args", "-p", "end:=duration",
                         "-p", "duration_s:=4.0", "-p", "road_input:=flat",
                         "-p", "brake_input:=none"], env=ros_env) as vehicle:
            while vehicle.proc.poll() is None:
                try:
                    msg = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                if isinstance(msg, bytes):
                    got.append(struct.unpack_from("<BIQ", msg)[2])  # the server's log time (ns)
            assert vehicle.wait(timeout_s=30) == 0
    # 1 kHz thinned to <= 50 Hz: never two forwarded within 20 ms (1 ms for the two clocks)
    gaps_ms = [(b - a) * 1e-6 for a, b in zip(got, got[1:])]
    print(f"{len(got)} messages at max_rate_hz 50, smallest gap {min(gaps_ms, default=0):.1f} ms")
    assert len(got) >= 10  # the run lasts 4 s; the server may match the vehicle late
    assert min(gaps_ms) >= 19.0


def test_port_in_use_one_line_exit_2(ros_env):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with RosProcess(["pitch-foxglove", "--ros-args", "-p", f"port:={port}"], env=ros_env) as p:
            rc = p.wait(timeout_s=30)
    assert rc == 2
    lines = [line for line in p.output.splitlines() if line.strip()]
    assert len(lines) == 1 and re.search(rf"127\.0\.0\.1:{port}.*in use", lines[0]), p.output


@pytest.mark.parametrize("param, text", [
    ("topics:=['/sprung/pitch', '/no/such']", "'/no/such' is not a topic of the graph"),
    ("port:=70000", "port out of range"),
    ("max_rate_hz:=-1.0", "max_rate_hz = -1 Hz is out of range"),
])
def test_bad_parameter_one_line_exit_2(ros_env, param, text):
    with RosProcess(["pitch-foxglove", "--ros-args", "-p", param], env=ros_env) as p:
        rc = p.wait(timeout_s=30)
    assert rc == 2
    lines = [line for line in p.output.splitlines() if line.strip()]
    assert len(lines) == 1 and text in lines[0], p.output


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_pitch_graph_foxglove_serves_the_running_graph(ros_env):
    """pitch-graph --foxglove starts the live view before the vehicle: a client connected while
    the graph runs is offered /sprung/pitch and receives its messages."""
    port = _free_port()
    graph = RosProcess(["pitch-graph", "ride", "--no-record", "--duration-s", "30", "--foxglove",
                        "--foxglove-port", str(port)], env=ros_env)
    with graph:
        graph.wait_for(rf"live view on ws://127\.0\.0\.1:{port}", 60)
        # max_queue=None: the client keeps reading the socket after the test stops calling
        # recv() (with the default 16 queued frames of a 1 kHz stream it stops, never sees the
        # server's close frame, and the close waits out close_timeout: 10 s per run)
        with connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10,
                     max_queue=None) as ws:
            channels = {}
            deadline = time.monotonic() + 30
            while PITCH_TOPIC not in channels and time.monotonic() < deadline:
                adv = _json_until(ws, "advertise", max(0.1, deadline - time.monotonic()))
                channels.update({c["topic"]: c["id"] for c in adv["channels"]})
            assert PITCH_TOPIC in channels, channels
            ws.send(json.dumps({"op": "subscribe",
                                "subscriptions": [{"id": 1, "channelId": channels[PITCH_TOPIC]}]}))
            deadline = time.monotonic() + 30
            frames = 0
            while frames < 10 and time.monotonic() < deadline:
                msg = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
                if isinstance(msg, bytes) and msg[0] == OP_MESSAGE_DATA:
                    frames += 1
            assert frames == 10


def test_pitch_graph_foxglove_port_in_use_one_line_exit_2(ros_env):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with RosProcess(["pitch-graph", "braking", "--no-record", "--foxglove", "--foxglove-port",
                         str(port)], env=ros_env) as p:
            rc = p.wait(timeout_s=60)
    assert rc == 2
    assert re.search(rf"pitch-graph: pitch-foxglove did not start: .*{port}.*in use", p.output), p.output
