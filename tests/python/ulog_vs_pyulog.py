"""ofvision import-ulog against pyulog, an independent ULog reader (PX4's own, from PyPI).

For a log, the samples ofuav read (``--samples``: gyro, attitude, position) must be pyulog's,
value for value as float32 and timestamp for timestamp (after the same filter: non-finite
values and timestamps that go back are left out), and every row of the imported
``frames.csv`` must be what the module doc of ``ofloop::ulog`` says, recomputed here from
pyulog's arrays: the mean gyro over each frame interval, the attitude slerped at the frame,
the position interpolated (to 1e-12).

Usage: python ulog_vs_pyulog.py LOG.ulg FRAMES.csv SAMPLES_DIR
"""

import csv
import math
import sys

import numpy as np
from pyulog import ULog

MAX_GAP_US = 0.5e6


def keep(ts, values):
    """The samples the import keeps: finite, with increasing timestamps."""
    out_t, out_v, last = [], [], None
    for t, v in zip(ts, values):
        if not np.all(np.isfinite(v)):
            continue
        if last is not None and t <= last:
            continue
        out_t.append(int(t))
        out_v.append(v)
        last = t
    return np.array(out_t, dtype=np.uint64), np.array(out_v, dtype=np.float32)


def topic(ulog, name, fields):
    d = [x for x in ulog.data_list if x.name == name and x.multi_id == 0]
    if not d:
        return None
    d = d[0].data
    return d["timestamp"], np.stack([d[f] for f in fields], axis=1).astype(np.float32)


def read_samples(path):
    with open(path) as f:
        rows = list(csv.reader(f))[1:]
    t = np.array([int(r[0]) for r in rows], dtype=np.uint64)
    v = np.array([[np.float32(x) for x in r[1:]] for r in rows], dtype=np.float32)
    return t, v


def same_samples(what, ours, theirs):
    (t0, v0), (t1, v1) = ours, theirs
    assert len(t0) == len(t1), f"{what}: {len(t0)} samples, pyulog {len(t1)}"
    assert np.array_equal(t0, t1), f"{what}: timestamps differ"
    # NaN (no dist_bottom) compares equal to NaN here.
    assert np.array_equal(v0, v1, equal_nan=True), f"{what}: values differ"
    print(f"  {what}: {len(t0)} samples identical to pyulog's")


def slerp(qa, qb, f):
    qa, qb = qa / np.linalg.norm(qa), qb / np.linalg.norm(qb)
    d = float(np.dot(qa, qb))
    if d < 0.0:  # nalgebra's slerp takes the short way: the same rotation
        qb, d = -qb, -d
    if d > 1.0 - 1e-12:  # nearly the same rotation: the normalised lerp is slerp here
        q = qa + f * (qb - qa)
        return q / np.linalg.norm(q)
    th = math.acos(min(1.0, d))
    return (math.sin((1 - f) * th) * qa + math.sin(f * th) * qb) / math.sin(th)


def around(t, ts):
    i = int(np.searchsorted(ts, t, side="right"))
    if i == 0:
        return None
    if ts[i - 1] == t:
        return i - 1, i - 1, 0.0
    if i >= len(ts) or float(ts[i] - ts[i - 1]) > MAX_GAP_US:
        return None
    return i - 1, i, float(t - ts[i - 1]) / float(ts[i] - ts[i - 1])


def check_frames(frames, gyro, att, pos):
    times = [round(float(r["t_s"]) * 1e6) for r in frames]
    worst = 0.0
    for k, r in enumerate(frames):
        t = times[k]
        step = times[k] - times[k - 1] if k > 0 else times[1] - times[0]
        lo = np.searchsorted(gyro[0], t - step, side="right")
        hi = np.searchsorted(gyro[0], t, side="right")
        if hi > lo:
            mean = gyro[1][lo:hi].astype(np.float64).mean(axis=0)
            got = np.array([float(r[c]) for c in ("p_rad_s", "q_rad_s", "r_rad_s")])
            e = float(np.max(np.abs(got - mean)))
            worst = max(worst, e)
        else:
            assert r["p_rad_s"] == "", f"frame {k}: rates without a gyro sample"
        a = around(t, att[0])
        if a is not None:
            q = slerp(att[1][a[0]].astype(np.float64), att[1][a[1]].astype(np.float64), a[2])
            got = np.array([float(r[c]) for c in ("qw", "qx", "qy", "qz")])
            e = float(min(np.max(np.abs(got - q)), np.max(np.abs(got + q))))
            worst = max(worst, e)
        else:
            assert r["qw"] == "", f"frame {k}: an attitude across a gap"
        p = around(t, pos[0]) if pos is not None else None
        if p is not None:
            a0, b0 = pos[1][p[0]].astype(np.float64), pos[1][p[1]].astype(np.float64)
            x = a0 + p[2] * (b0 - a0)
            got = np.array([float(r[c]) for c in ("x_ned_m", "y_ned_m", "z_ned_m")])
            worst = max(worst, float(np.max(np.abs(got - x[:3]))))
    # 1e-12: double rounding (the log's values are float32, resolution 6e-8 relative).
    assert worst < 1e-12, f"frames.csv differs from pyulog's recomputation by {worst}"
    print(f"  frames.csv: {len(frames)} frames, largest difference {worst:.1e}")


def main(log, frames_csv, samples):
    ulog = ULog(log, ["sensor_combined", "vehicle_attitude", "vehicle_local_position"])
    gyro = keep(*topic(ulog, "sensor_combined", [f"gyro_rad[{i}]" for i in range(3)]))
    att = keep(*topic(ulog, "vehicle_attitude", [f"q[{i}]" for i in range(4)]))
    lp = [x for x in ulog.data_list if x.name == "vehicle_local_position"]
    pos = None
    if lp:
        d = lp[0].data
        db = d["dist_bottom"] if "dist_bottom" in d else np.full(len(d["x"]), np.nan)
        db = np.where(np.isfinite(db), db, np.nan)
        xyz = np.stack([d["x"], d["y"], d["z"]], axis=1).astype(np.float32)
        ts, kept = keep(d["timestamp"], xyz)
        dbs = dict(zip(d["timestamp"].astype(np.uint64).tolist(), db.astype(np.float32)))
        pos = (ts, np.concatenate([kept, np.array([[dbs[int(t)]] for t in ts], dtype=np.float32)], axis=1))
    print(log)
    same_samples("gyro", read_samples(f"{samples}/gyro.csv"), gyro)
    same_samples("attitude", read_samples(f"{samples}/attitude.csv"), att)
    if pos is not None:
        same_samples("position", read_samples(f"{samples}/position.csv"), pos)
    with open(frames_csv) as f:
        frames = list(csv.DictReader(f))
    check_frames(frames, gyro, att, pos)


if __name__ == "__main__":
    main(*sys.argv[1:4])
