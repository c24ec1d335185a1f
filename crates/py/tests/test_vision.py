"""The estimators from numpy, against OpenCV's own Python bindings on the same recorded
frames: a plain GFTT + pyramidal LK + estimateAffine2D chain (what a vision engineer would
write with cv2) and ours agree with each other and with the recorded ground truth."""

import json

import cv2
import numpy as np
import pytest

import ofuav


def cv2_affine(prev, curr):
    """``A|b`` in centred section coordinates by cv2 alone."""
    pts = cv2.goodFeaturesToTrack(prev, maxCorners=200, qualityLevel=0.01, minDistance=7)
    nxt, st, _ = cv2.calcOpticalFlowPyrLK(
        prev, curr, pts, None, winSize=(21, 21), maxLevel=3,
        criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01),
    )
    ok = st.ravel() == 1
    m, _ = cv2.estimateAffine2D(pts[ok], nxt[ok], method=cv2.RANSAC, ransacReprojThreshold=1.0)
    a, b = m[:, :2], m[:, 2]
    c = (np.array(prev.shape[::-1], float) - 1.0) / 2.0
    return a, b + a @ c - c  # OpenCV's pixel coordinates to the section's centred ones


@pytest.mark.parametrize("name", ["translation", "rotation", "descent"])
@pytest.mark.parametrize("estimator", ["klt", "lk"])
def test_the_estimator_agrees_with_cv2_and_the_truth(root, name, estimator):
    seq = ofuav.Sequence(root / "data" / "sequences" / name)
    est = ofuav.Estimator(estimator)
    ours_err, cv2_err, between = [], [], []
    prev = seq.section(0)
    for i in range(1, len(seq)):
        curr = seq.section(i)
        truth = seq.truth(i)
        e = est.estimate(prev, curr)
        a_cv, b_cv = cv2_affine(prev, curr)
        assert e["a"].shape == (2, 2) and e["b_px"].shape == (2,)
        assert 0 <= e["quality"] <= 255 and e["inliers"] <= e["tracked"] <= e["features"]
        if truth is not None:
            ours_err.append(np.abs(e["b_px"] - truth[1]).max())
            cv2_err.append(np.abs(b_cv - truth[1]).max())
        between.append(np.abs(e["b_px"] - b_cv).max())
        prev = curr
    assert len(ours_err) >= 10
    # Both near the truth, ours at least as close as cv2's chain (medians, px), and the two
    # agree pair by pair.
    assert np.median(ours_err) < 0.1
    assert np.median(ours_err) <= np.median(cv2_err) + 0.02
    assert np.percentile(between, 90) < 0.3


def test_a_sequence_reads_as_numpy(root):
    seq = ofuav.Sequence(root / "data" / "sequences" / "translation")
    s = seq.camera["section_px"]
    assert seq.section(0).shape == (s, s) and seq.section(0).dtype == np.uint8
    assert seq.frame(0).shape == (seq.camera["height_px"], seq.camera["width_px"])
    assert len(seq.rows["t_s"]) == len(seq)
    assert seq.truth(0) is None or seq.truth(0)[0].shape == (2, 2)


def test_estimator_names_and_parameters():
    names = ofuav.estimator_names()
    assert names[0] == "klt" and set(names) == {"harris-rigid", "lk", "klt", "ecc", "lk-ecc"}
    for n in names:
        assert ofuav.Estimator(n).name == n


def test_estimator_params_tune_and_are_checked():
    est = ofuav.Estimator("lk-ecc", params={"max_corners": 90, "ecc_max_iterations": 7})
    p = json.loads(est.parameters_json())
    assert p["features"]["max_corners"] == 90 and p["ecc"]["max_iterations"] == 7
    # Those that name no parameter of the estimator are left: lk has no ECC.
    p = json.loads(ofuav.Estimator("lk", params={"ecc_epsilon": 1e-6}).parameters_json())
    assert p["ecc"] is None
    with pytest.raises(ValueError, match="unknown estimator parameter `max_corner`"):
        ofuav.Estimator("klt", params={"max_corner": 90})
    with pytest.raises(ValueError, match="`min_distance_px` = inf: must be 0 to 1024 px"):
        ofuav.Estimator("klt", params={"min_distance_px": float("inf")})
    with pytest.raises(ValueError, match="`lk_max_iterations` = 0"):
        ofuav.Estimator("klt", params={"lk_max_iterations": 0})
    # The re-match of the gray levels: at 2 gray levels by default; off (infinity, left out of
    # the parameters) when asked.
    assert json.loads(ofuav.Estimator("klt").parameters_json())["features"]["rematch_gap_gray"] == 2
    p = json.loads(ofuav.Estimator("klt", params={"rematch_gap_gray": float("inf")}).parameters_json())
    assert "rematch_gap_gray" not in p["features"]
    with pytest.raises(ValueError, match="`rematch_gap_gray` = NaN"):
        ofuav.Estimator("klt", params={"rematch_gap_gray": float("nan")})
