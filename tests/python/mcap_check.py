"""A run folder's flight.mcap read back by the mcap package (PyPI), an independent reader:
every channel with its schema, one /tf, /pose, /velocity_ned and /setpoint message per
log.csv row (positions equal to the log's), one /vision message and one PNG camera frame
(of the section's size) per vision.csv row, messages in time order; one target bearing per
log row with a target pixel, the pixel's own direction through the camera's focal length;
obstacle bearings unit vectors, and at least MIN_OBSTACLE_MESSAGES of them.

Usage: python mcap_check.py RUN_DIR [SECTION_PX [MIN_OBSTACLE_MESSAGES]]
"""

import base64
import csv
import json
import math
import struct
import sys
from collections import Counter

from mcap.reader import make_reader

SCHEMAS = {
    "/tf": "foxglove.FrameTransform",
    "/pose": "foxglove.PoseInFrame",
    "/velocity_ned": "foxglove.Vector3",
    "/flow/used_ned": "foxglove.Vector3",
    "/flow/true_ned": "foxglove.Vector3",
    "/flow/raw_ned": "foxglove.Vector3",
    "/setpoint": "ofuav.Setpoint",
    "/target/bearing_body": "foxglove.Vector3",
    "/obstacles/bearing_body": "ofuav.ObstacleBearings",
    "/vision": "ofuav.VisionFrame",
    "/camera/image": "foxglove.CompressedImage",
}


def png_size(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def unit(v):
    n = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    return [x / n for x in v]


def main(run, section_px=200, min_obstacle_messages=0):
    with open(f"{run}/log.csv") as f:
        log = list(csv.DictReader(f))
    with open(f"{run}/vision.csv") as f:
        vision = list(csv.DictReader(f))
    with open(f"{run}/flight.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert topics == SCHEMAS, topics
        counts, last_t, tf, targets, obstacles = Counter(), 0, [], [], []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert message.log_time >= last_t, "messages out of time order"
            last_t = message.log_time
            counts[channel.topic] += 1
            m = json.loads(message.data)
            if channel.topic == "/tf":
                tf.append(m["translation"])
            if channel.topic == "/target/bearing_body":
                targets.append([m["x"], m["y"], m["z"]])
            if channel.topic == "/obstacles/bearing_body":
                obstacles.extend(m["slots"])
            if channel.topic == "/camera/image":
                assert m["format"] == "png"
                assert png_size(base64.b64decode(m["data"])) == (section_px, section_px)
    for t in ("/tf", "/pose", "/velocity_ned", "/setpoint", "/flow/used_ned"):
        assert counts[t] == len(log), f"{t}: {counts[t]} messages, {len(log)} log rows"
    assert counts["/vision"] == len(vision), (counts["/vision"], len(vision))
    assert counts["/camera/image"] == len(vision), (counts["/camera/image"], len(vision))
    for row, t in zip(log, tf):
        for k, axis in (("x", "x_ned_m"), ("y", "y_ned_m"), ("z", "z_ned_m")):
            assert abs(t[k] - float(row[axis])) < 1e-9, (t, row[axis])
    with open(f"{run}/summary.json") as f:
        f_px = json.load(f)["provenance"]["scenario"]["camera"]["f_px"]
    pixels = [(float(r["target_u_px"]), float(r["target_v_px"])) for r in log if r["target_u_px"]]
    assert len(targets) == len(pixels), (len(targets), len(pixels))
    for b, (u, v) in zip(targets, pixels):
        want = unit([u, v, f_px])
        assert max(abs(x - y) for x, y in zip(b, want)) < 1e-9, (b, want)
    for o in obstacles:
        assert abs(math.sqrt(o["x"] ** 2 + o["y"] ** 2 + o["z"] ** 2) - 1.0) < 1e-6, o
    assert len(obstacles) >= min_obstacle_messages, (len(obstacles), min_obstacle_messages)
    print(f"  {run}/flight.mcap: {len(topics)} channels, {sum(counts.values())} messages, "
          f"{counts['/camera/image']} camera frames, every one as the run's files say")


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:4]))
