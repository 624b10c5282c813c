"""Benchmark of pitch-foxglove: its CPU while a realtime vehicle publishes at 1 kHz, with no client
and with one WebSocket client subscribed to every channel (every message forwarded), and with
max_rate_hz = 50 (a browser's view). Prints ONE Markdown section.

Per case: a vehicle_node (realtime, flat road, no brake: /sprung/pitch and /clock every step...
as the graph publishes them) and pitch-foxglove in their own ROS domain; after a settling second,
the CPU time of the pitch-foxglove process (user + system, /proc) over --duration-s of wall time,
in % of one core, and the messages the client received per second.

    python bench/bench_foxglove.py [--duration-s 10]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import subprocess
import sys
import threading
import time

from websockets.sync.client import connect

from bench_recorder import _cpu_s  # CPU time of a process from /proc (bench/ is on sys.path)

DOMAIN = 213  # outside the tests' 1..100, run_cmd's 101..200 and the other benches'
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]


def _env() -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")


def _port(proc: subprocess.Popen, timeout_s: float = 30.0) -> int:
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        m = re.search(r"serving \d+ topics on ws://[\d.]+:(\d+)", line)
        if m:
            return int(m.group(1))
        if not line and proc.poll() is not None:
            break
    raise SystemExit("pitch-foxglove did not start")


def run_case(client: bool, max_rate_hz: float, duration_s: float) -> dict:
    env = _env()
    fox = subprocess.Popen(["pitch-foxglove", "--ros-args", "-p", "port:=0",
                            "-p", f"max_rate_hz:={max_rate_hz}"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    received: dict[int, int] = {}  # subscription id (= channel index) -> messages
    topics: list[str] = []
    stop = threading.Event()
    with contextlib.ExitStack() as stack:
        stack.callback(_stop, fox)
        port = _port(fox)
        threading.Thread(target=lambda: [None for _ in fox.stdout], daemon=True).start()
        if client:
            ws = stack.enter_context(connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS,
                                             open_timeout=10, max_size=None))
            while True:
                msg = json.loads(ws.recv(timeout=10))
                if msg["op"] == "advertise":
                    break
            topics = [c["topic"] for c in msg["channels"]]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": c["id"]} for i, c in enumerate(msg["channels"])]}))

            def read() -> None:
                while not stop.is_set():
                    try:
                        data = ws.recv(timeout=0.2)
                    except TimeoutError:
                        continue
                    except Exception:  # noqa: BLE001 - closed at the end
                        return
                    if isinstance(data, bytes):
                        sub = int.from_bytes(data[1:5], "little")
                        received[sub] = received.get(sub, 0) + 1
            reader = threading.Thread(target=read, daemon=True)
            reader.start()
            stack.callback(reader.join, 5)
            stack.callback(stop.set)
        vehicle = subprocess.Popen(["vehicle_node", "--ros-args", "-p", "road_input:=flat",
                                    "-p", "brake_input:=none"], env=env,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        stack.callback(_stop, vehicle)
        time.sleep(3.0)  # discovery, matching, the history burst
        c0, n0, t0 = _cpu_s(fox.pid), dict(received), time.monotonic()
        time.sleep(duration_s)
        c1, n1, t1 = _cpu_s(fox.pid), dict(received), time.monotonic()
        rates = {topics[k]: (v - n0.get(k, 0)) / (t1 - t0) for k, v in n1.items()}
        return {"cpu_pct": 100.0 * (c1 - c0) / (t1 - t0), "rates": rates}


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(2)  # SIGINT: a clean stop
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=10.0)
    args = ap.parse_args()
    cases = [("no client", False, 0.0), ("one client, every message", True, 0.0),
             ("one client, max_rate_hz = 50", True, 50.0)]
    rows = [(name, run_case(client, rate, args.duration_s)) for name, client, rate in cases]
    print("## pitch-foxglove at 1 kHz (bench/bench_foxglove.py)")
    print()
    print(f"A realtime vehicle_node (1 kHz /sprung/pitch, /clock every 10 steps, /vehicle/state "
          f"at 50 Hz, /vehicle/state_batch at 100 Hz); pitch-foxglove serving every graph topic; "
          f"CPU of the pitch-foxglove process over {args.duration_s:g} s:")
    print()
    print("| case | CPU (% of one core) | messages/s to the client (per topic) |")
    print("|---|---|---|")
    for name, r in rows:
        per = ", ".join(f"{t} {v:.0f}" for t, v in sorted(r["rates"].items()) if v) or "-"
        print(f"| {name} | {r['cpu_pct']:.1f} | {sum(r['rates'].values()):.0f} ({per}) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
