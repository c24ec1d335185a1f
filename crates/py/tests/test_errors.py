"""Bad input is an exception carrying the Rust message, never a NaN or a crash."""

import math
import os

import numpy as np
import pytest

import ofuav


def test_a_syntax_error_names_the_line():
    with pytest.raises(ofuav.ScenarioError, match="<string>:2: not valid TOML"):
        ofuav.load_scenario('name = "x"\nseed = = 3\n')


def test_an_unknown_key_is_refused_with_its_name(root):
    with pytest.raises(ofuav.ScenarioError, match="no_such_key"):
        ofuav.load_scenario(root / "data/scenarios/tracking.toml", {"sim.no_such_key": 1})


def test_a_bad_override_names_the_flag(root):
    with pytest.raises(ofuav.ScenarioError, match="--set"):
        ofuav.fly(root / "data/scenarios/tracking.toml", ["controller.k_p_m_s=-2"])


def test_a_missing_file_is_a_scenario_error():
    with pytest.raises(ofuav.ScenarioError, match="no_such.toml"):
        ofuav.load_scenario("no_such.toml")


def test_a_missing_scenario_is_named_once():
    with pytest.raises(ofuav.ScenarioError) as e:
        ofuav.load_scenario(os.fspath("/nonexistent/x.toml"))
    assert str(e.value).count("/nonexistent/x.toml") == 1, str(e.value)


def test_an_estimator_on_a_scenario_without_frames_is_refused(root):
    with pytest.raises(ofuav.ScenarioError, match="estimator does not apply"):
        ofuav.fly(root / "data/scenarios/tracking.toml", estimator="lk")


def test_controller_params_are_validated_by_ofcore():
    with pytest.raises(ofuav.ParamError, match="k_p_m_s"):
        ofuav.Controller({"k_p_m_s": -1.0})
    with pytest.raises(ofuav.ParamError, match="unknown field"):
        ofuav.Controller({"k_p": 1.0})
    with pytest.raises(ofuav.ParamError, match="k_p_m_s: NaN: must be a finite number"):
        ofuav.Controller({"k_p_m_s": math.nan})
    with pytest.raises(ofuav.ParamError, match="hold.flow_s: -Infinity"):
        ofuav.Controller({"hold": {"flow_s": -math.inf}})
    with pytest.raises(ofuav.ParamError, match="validity"):
        ofuav.controller_params({"validity": {"max_flow_1_s": "fast"}})


def test_params_round_trip_with_ofcore_names():
    p = ofuav.controller_params({"k_p_m_s": 3.0})
    assert p["k_p_m_s"] == 3.0
    assert ofuav.Controller(p).params == p
    assert ofuav.controller_params()["k_p_m_s"] == 2.5  # the paper's eq (21)


def test_measurements_that_are_not_numbers_are_rejected_not_propagated():
    c = ofuav.Controller()
    out = c.update(0.01, (1, 0, 0, 0), (0, 0, 0), (math.nan, 0, 0), (0, 0, 1))
    assert out.status.rejected >= 1
    assert all(math.isfinite(x) for x in (out.thrust_n, *out.attitude_sp_rad, *out.torque_body_nm))
    bad_dt = c.update(-1.0, (1, 0, 0, 0), (0, 0, 0))
    assert bad_dt.status.bad_dt
    assert math.isfinite(bad_dt.thrust_n)


def test_a_quaternion_that_is_no_rotation_is_an_error():
    with pytest.raises(ValueError, match="not a rotation"):
        ofuav.Controller().update(0.01, (2, 0, 0, 0))
    with pytest.raises(ValueError, match="mode"):
        ofuav.Controller().update(0.01, mode="landing")
    with pytest.raises(ValueError, match="not both"):
        ofuav.Controller().update(
            0.01, w_ned_1_s=(0, 0, 0), affine=(((1, 0), (0, 1)), (0, 0), 0.04)
        )


def test_estimator_errors_say_what_failed():
    flat = np.full((200, 200), 128, np.uint8)
    with pytest.raises(ofuav.EstimateError, match="corners|texture"):
        ofuav.estimate(flat, flat, "lk")
    with pytest.raises(ofuav.EstimateError, match="differ in size"):
        ofuav.estimate(flat, flat[:100], "lk")
    with pytest.raises(ValueError, match="uint8"):
        ofuav.estimate(flat.astype(np.float32), flat)
    with pytest.raises(ValueError, match="estimator"):
        ofuav.Estimator("sift")


def test_a_missing_sequence_is_a_recorded_error(tmp_path):
    with pytest.raises(ofuav.RecordedError):
        ofuav.Sequence(tmp_path / "nothing")


def test_a_campaign_of_no_runs_is_refused(root):
    with pytest.raises(ofuav.CampaignError, match="runs"):
        ofuav.campaign(root / "data/scenarios/tracking.toml", "nominal", runs=0)
    with pytest.raises(ValueError, match="profile"):
        ofuav.campaign(root / "data/scenarios/tracking.toml", "windy_tuesday", runs=1)
