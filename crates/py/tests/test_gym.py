"""The Gymnasium environment: Gymnasium's own checker, seeding bit for bit, and the paper's
law flown through it from what the vehicle senses lands the vehicle."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # installed by the test command

import ofuav  # noqa: E402
from ofuav.gym import ControllerPolicy, LandingEnv  # noqa: E402


def episode(env, seed, policy=None, max_steps=20000):
    obs, info = env.reset(seed=seed)
    policy = policy or ControllerPolicy(env)
    total, traj = 0.0, [obs]
    for _ in range(max_steps):
        obs, r, terminated, truncated, info = env.step(policy(info))
        total += r
        traj.append(obs)
        if terminated or truncated:
            return np.array(traj), total, info
    raise AssertionError("the episode did not end")


def test_gymnasium_checker_passes(root):
    from gymnasium.utils.env_checker import check_env

    env = LandingEnv(root / "data/scenarios/tracking.toml")
    check_env(env, skip_render_check=True)


def test_the_papers_law_through_the_env_lands(root):
    env = LandingEnv(root / "data/scenarios/noisy_tracking.toml")
    _, total, info = episode(env, seed=5)
    s = info["summary"]
    assert s["exit"] == "landed", s["exit_reason"]
    assert s["impact_speed_m_s"] < 0.5
    assert s["landing_error_m"] < 0.5
    assert total > 0  # the landing bonus outweighs the distance cost


def test_the_same_seed_gives_the_same_episode(root):
    env = LandingEnv(root / "data/scenarios/noisy_tracking.toml")
    a, ra, _ = episode(env, seed=9)
    b, rb, _ = episode(env, seed=9)
    c, _, _ = episode(env, seed=10)
    assert np.array_equal(a, b) and ra == rb
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_no_thrust_crashes_and_is_terminated(root):
    env = LandingEnv(root / "data/scenarios/tracking.toml")
    _, _, info = episode(env, seed=1, policy=lambda info: np.zeros(4, np.float32))
    assert info["summary"]["exit"] != "landed"


def test_a_non_finite_command_is_refused(root):
    env = LandingEnv(root / "data/scenarios/tracking.toml")
    env.reset(seed=1)
    stepper = env._stepper
    with pytest.raises(ValueError, match="finite"):
        stepper.command(float("nan"), [0.0, 0.0, 0.0])


def test_observations_are_what_the_vehicle_senses(root):
    env = LandingEnv(root / "data/scenarios/tracking.toml")
    obs, info = env.reset(seed=2)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    m = info["measurements"]
    assert set(m) == set(ofuav.gym.UPDATE_KEYS)
    # The target seen from the start: a unit bearing, flagged valid.
    assert obs[10] == 1.0 and abs(np.linalg.norm(obs[11:14]) - 1.0) < 1e-5


def test_vision_in_the_loop_through_the_env_lands(root):
    # The flow from rendered frames (klt, eq (28)): the observation is the estimator's.
    env = LandingEnv(root / "data/scenarios/vision_tracking.toml")
    _, _, info = episode(env, seed=3)
    s = info["summary"]
    assert s["exit"] == "landed", s["exit_reason"]
    assert s["impact_speed_m_s"] < 0.5 and s["landing_error_m"] < 0.5
    assert s["vision"]["frames"] > 400
