"""The bindings fly what the command lines fly: the same scenario and seed give the same
``summary.json`` byte for byte and the same ``log.csv``, number for number; campaigns the
same JSON."""

import csv
import json
import math
import subprocess

import numpy as np
import pytest

import ofuav
from conftest import tool


def read_log(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {
        name: np.array([math.nan if r[j] == "" else float(r[j]) for r in body])
        for j, name in enumerate(header)
    }


def assert_same_log(ours, theirs):
    assert list(ours) == list(theirs)
    for name in theirs:
        a, b = ours[name], theirs[name]
        assert a.shape == b.shape, name
        # Bit for bit: NaN exactly where the CSV cell is empty, every other value equal.
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.array_equal(a[~np.isnan(a)], b[~np.isnan(b)]), name


@pytest.mark.parametrize(
    "scenario, sets",
    [
        ("tracking.toml", ["seed=3"]),
        ("noisy_tracking.toml", ["seed=11", "controller.k_p_m_s=3.0"]),
        ("avoidance_collision.toml", []),
        ("latency_tracking.toml", []),
    ],
)
def test_fly_is_bit_identical_to_ofsim_fly(root, tmp_path, scenario, sets):
    path = root / "data" / "scenarios" / scenario
    out = tmp_path / "run"
    cmd = [str(tool("ofsim")), "fly", str(path), "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode in (0, 1), done.stderr
    flight = ofuav.fly(str(path), sets)
    assert flight.summary_json.encode() == (out / "summary.json").read_bytes()
    assert_same_log(flight.log, read_log(out / "log.csv"))


def test_overrides_as_a_dict_are_the_set_flags(root):
    path = root / "data" / "scenarios" / "noisy_tracking.toml"
    a = ofuav.fly(path, {"seed": 11, "controller.k_p_m_s": 3.0})
    b = ofuav.fly(str(path), ["seed=11", "controller.k_p_m_s=3.0"])
    assert a.summary == b.summary


def test_a_dict_and_toml_text_fly_as_the_file(root):
    import tomllib

    path = root / "data" / "scenarios" / "tracking.toml"
    text = path.read_text()
    from_file = ofuav.fly(str(path)).summary
    from_text = ofuav.fly(text).summary
    from_dict = ofuav.fly(tomllib.loads(text)).summary
    for s in (from_text, from_dict):
        assert s["impact_speed_m_s"] == from_file["impact_speed_m_s"]
        assert s["flight_time_s"] == from_file["flight_time_s"]
        assert s["provenance"]["scenario"] == from_file["provenance"]["scenario"]


def test_vision_fly_is_bit_identical_to_ofvision_fly(root, tmp_path):
    path = root / "data" / "scenarios" / "vision_tracking.toml"
    out = tmp_path / "run"
    done = subprocess.run(
        [str(tool("ofvision")), "fly", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert done.returncode in (0, 1), done.stderr
    flight = ofuav.fly(str(path))
    assert flight.summary_json.encode() == (out / "summary.json").read_bytes()
    assert_same_log(flight.log, read_log(out / "log.csv"))
    # The vision log: every column but the wall-clock times (`*_ms`).
    with open(out / "vision.csv", newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert list(flight.vision) == header
    for j, name in enumerate(header):
        if name.endswith("_ms"):
            continue
        cells = [r[j] for r in rows[1:]]
        ours = flight.vision[name]
        if isinstance(ours, list):
            assert ours == cells, name
        else:
            theirs = np.array([math.nan if c == "" else float(c) for c in cells])
            assert np.array_equal(np.isnan(ours), np.isnan(theirs)), name
            assert np.array_equal(ours[~np.isnan(ours)], theirs[~np.isnan(theirs)]), name


def test_campaign_is_the_json_of_ofsim_campaign(root, tmp_path):
    path = root / "data" / "scenarios" / "noisy_tracking.toml"
    out = tmp_path / "campaign.json"
    done = subprocess.run(
        [
            str(tool("ofsim")), "campaign", str(path), "--runs", "24",
            "--profiles", "nominal,latency_jitter", "--quiet",
            "--out", str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    ours = ofuav.campaign(str(path), ["nominal", "latency_jitter"], runs=24)
    assert ours == json.loads(out.read_text())
    assert ours["profiles"][0]["runs"] == 24
