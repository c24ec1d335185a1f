"""An independent peer on the wire: pymavlink (PyPI) plays the autopilot for ofrt and checks its
messages and that it obeys a mode change.

    python pymavlink_peer.py OFRT_BINARY SCRATCH_DIR

1. Armed, in POSCTL: ofrt sends its heartbeat (an onboard controller) and no setpoint.
2. Switched to OFFBOARD: SET_ATTITUDE_TARGET at the runtime's 100 Hz (80-120 a second), body
   rates ignored (type_mask 7), a unit quaternion, thrust in [0, 1], addressed to us; TIMESYNC
   requests answered. Camera frames of a still, textured ground reach it at 25 Hz on the frame
   stream (`offrame::wire`, stamped on our clock): ofrt engages only with its IMU and its
   frames live.
3. Switched back to POSCTL: not one setpoint more past 0.1 s.
4. ofrt ends by itself and its log lands: its run.mcap, read by the mcap package, holds each
   setpoint received on the wire (attitude and thrust, in order), a frame and its section for
   each row of frames.csv, and the attitudes, IMU samples and heartbeats we sent.
"""
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import Counter

import numpy as np

from mcap.reader import make_reader
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

PX4_POSCTL = 3 << 16
PX4_OFFBOARD = 6 << 16


def free_port(kind):
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def serve_frames(listener, t0, stop):
    """The frame stream of offrame::wire: a 320 x 320 textured ground, still, at 25 Hz, each
    frame stamped with its exposure on the autopilot's clock (µs since t0)."""
    rng = np.random.default_rng(7)
    image = np.kron(rng.integers(0, 256, (80, 80), dtype=np.uint8), np.ones((4, 4), np.uint8))
    listener.settimeout(0.2)
    while not stop.is_set():
        try:
            conn, _ = listener.accept()
        except socket.timeout:
            continue
        with conn:
            try:
                while not stop.is_set():
                    exposure_us = int((time.monotonic() - t0) * 1e6)
                    header = b"OFFR" + bytes([1, 0, 0, 0]) + struct.pack("<QII", exposure_us, 320, 320)
                    conn.sendall(header + image.tobytes())
                    time.sleep(0.04)
            except OSError:
                continue


def main():
    ofrt, scratch = sys.argv[1], sys.argv[2]
    os.makedirs(scratch, exist_ok=True)
    port = free_port(socket.SOCK_DGRAM)
    frames = free_port(socket.SOCK_STREAM)
    config = os.path.join(scratch, "peer.toml")
    with open(config, "w") as f:
        f.write(f'[link]\nurl = "udpout:127.0.0.1:{port}"\n[camera]\nsource = "stream:127.0.0.1:{frames}"\nf_px = 300.0\n')
    ap = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1, dialect="common")
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", frames))
    listener.listen(1)
    t0 = time.monotonic()
    stop = threading.Event()
    server = threading.Thread(target=serve_frames, args=(listener, t0, stop), daemon=True)
    server.start()
    out = os.path.join(scratch, "rt")
    shutil.rmtree(out, ignore_errors=True)
    # ofrt ends by itself after 12 s (the checks take about 10.5 s), so that its log lands.
    rt = subprocess.Popen([ofrt, config, "--duration", "12", "--out", out],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    failures = []
    try:
        state = {"mode": PX4_POSCTL, "last_hb": -1.0, "attitudes": 0, "heartbeats": 0}
        seen = []  # (time, message)

        def pump(until):
            while time.monotonic() - t0 < until:
                now = time.monotonic() - t0
                if now - state["last_hb"] >= 1.0:
                    send_heartbeat(now)
                ap.mav.attitude_quaternion_send(int(now * 1e3), 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                state["attitudes"] += 1
                ap.mav.highres_imu_send(int(now * 1e6), 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0b111111)
                end = time.monotonic() + 0.01
                while time.monotonic() < end:
                    m = ap.recv_match(blocking=True, timeout=max(0.0, end - time.monotonic()))
                    if m is None:
                        continue
                    seen.append((time.monotonic() - t0, m))
                    if m.get_type() == "TIMESYNC" and m.tc1 == 0:
                        ap.mav.timesync_send(int((time.monotonic() - t0) * 1e9), m.ts1)

        def send_heartbeat(now):
            ap.mav.heartbeat_send(mav.MAV_TYPE_HELICOPTER, mav.MAV_AUTOPILOT_PX4,
                                  mav.MAV_MODE_FLAG_SAFETY_ARMED | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                  state["mode"], mav.MAV_STATE_ACTIVE)
            state["last_hb"] = now
            state["heartbeats"] += 1

        def of(kind, a, b):
            return [(t, m) for t, m in seen if m.get_type() == kind and a <= t < b]

        # 1. Armed, not in OFFBOARD
        pump(3.0)
        hbs = of("HEARTBEAT", 0.0, 3.0)
        if len(hbs) < 2 or any(m.type != mav.MAV_TYPE_ONBOARD_CONTROLLER for _, m in hbs):
            failures.append(f"runtime heartbeats in 3 s: {[(m.type, m.autopilot) for _, m in hbs]}")
        if of("SET_ATTITUDE_TARGET", 0.0, 3.0):
            failures.append("setpoints outside OFFBOARD")
        # 2. OFFBOARD
        state["mode"] = PX4_OFFBOARD
        send_heartbeat(time.monotonic() - t0)
        pump(6.0)
        sps = of("SET_ATTITUDE_TARGET", 4.0, 6.0)
        rate = len(sps) / 2.0
        if not 80 <= rate <= 120:
            failures.append(f"setpoint rate {rate} Hz")
        for _, m in sps:
            q = m.q
            n = sum(x * x for x in q) ** 0.5
            if m.type_mask != 7 or abs(n - 1) > 1e-3 or not 0.0 <= m.thrust <= 1.0 or m.target_system != 1:
                failures.append(f"a bad setpoint: {m}")
                break
        if not of("TIMESYNC", 0.0, 6.0):
            failures.append("no TIMESYNC request")
        # 3. Back to POSCTL
        state["mode"] = PX4_POSCTL
        switched = time.monotonic() - t0
        send_heartbeat(switched)
        pump(switched + 1.5)
        late = of("SET_ATTITUDE_TARGET", switched + 0.1, switched + 2.0)
        if late:
            failures.append(f"{len(late)} setpoints after the switch away from OFFBOARD")
        print(f"pymavlink peer: {len(hbs)} runtime heartbeats in 3 s, {rate:.0f} setpoints/s in OFFBOARD, "
              f"{len(of('SET_ATTITUDE_TARGET', switched, switched + 0.1))} in the 0.1 s after the switch, {len(late)} later")
        rt.wait(timeout=30)
        wire = [m for _, m in of("SET_ATTITUDE_TARGET", 0.0, 1e9)]
        failures.extend(check_log(out, wire, state))
    finally:
        rt.kill()
        rt.wait()
        stop.set()
        server.join()
        listener.close()
    if failures:
        for f in failures:
            print("FAIL:", f)
        sys.exit(1)


def check_log(out, wire, sent):
    """ofrt's run.mcap (read by the mcap package) against the wire: one /setpoint/attitude and
    one step with `sent` for each SET_ATTITUDE_TARGET pymavlink received, the same attitudes
    and thrusts in the same order; one /runtime/frame for each row of frames.csv."""
    failures = []
    path = os.path.join(out, "run.mcap")
    if not os.path.isfile(path):
        return [f"no {path}: the log did not land"]
    steps, attitudes, frames, inputs, sections = [], [], 0, Counter(), 0
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            m = json.loads(message.data)
            if channel.topic == "/runtime/step" and m["sent"] is not None:
                steps.append(m["sent"])
            elif channel.topic == "/setpoint/attitude":
                attitudes.append([m["w"], m["x"], m["y"], m["z"]])
            elif channel.topic == "/runtime/frame":
                frames += 1
            elif channel.topic == "/camera/section":
                pixels = base64.b64decode(m["data"])
                if m["encoding"] != "mono8" or len(pixels) != m["width"] * m["height"]:
                    failures.append(f"a bad section: {m['width']} x {m['height']}, {len(pixels)} bytes")
                sections += 1
            elif channel.topic.startswith("/input/"):
                inputs[channel.topic] += 1
                if channel.topic == "/input/attitude" and m["q"]["w"] != 1.0:
                    failures.append(f"an attitude we did not send: {m}")
    if not len(steps) == len(attitudes) == len(wire):
        failures.append(f"MCAP: {len(steps)} steps sent, {len(attitudes)} attitudes; the wire: {len(wire)}")
    for s, q, w in zip(steps, attitudes, wire):
        if max(abs(a - b) for a, b in zip(q, w.q)) > 1e-6 or abs(s["thrust"] - w.thrust) > 1e-6:
            failures.append(f"MCAP setpoint {s} / {q} against the wire's {w}")
            break
    with open(os.path.join(out, "frames.csv")) as f:
        rows = len(f.readlines()) - 1
    if rows != frames or frames == 0 or sections != frames:
        failures.append(f"{frames} frames and {sections} sections in run.mcap, {rows} in frames.csv")
    # What we sent, but for the few before ofrt's first packet told pymavlink where to send.
    expect = {"/input/attitude": sent["attitudes"], "/input/imu": sent["attitudes"],
              "/input/heartbeat": sent["heartbeats"]}
    for topic, n in expect.items():
        if not 0.9 * n - 2 <= inputs[topic] <= n:
            failures.append(f"{inputs[topic]} messages on {topic} in run.mcap, {n} sent")
    print(f"pymavlink peer: run.mcap holds the {len(wire)} setpoints seen on the wire, {frames} frames "
          f"with their sections, and the inputs {dict(inputs)}")
    return failures


if __name__ == "__main__":
    main()
