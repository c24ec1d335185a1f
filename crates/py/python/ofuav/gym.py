"""A Gymnasium environment over ofuav's simulator: land the RMAX on the target it sees.

``LandingEnv(scenario)`` flies a scenario (``data/scenarios/tracking.toml`` by default) in
the simulator, one controller step per ``step``. The agent is the autopilot's offboard pilot
of the paper's Fig. 3: it receives what the vehicle measured and commands the collective
thrust and the attitude setpoint, which the scenario's attitude loop (eq (23)) flies until
the next controller step.

* **Observation** (``Box``, float32, 16): ``[roll, pitch, yaw]`` rad and ``[p, q, r]`` rad/s
  (the IMU), ``flow_valid`` and the flow ``w*`` NED 1/s (eq (28), before the controller's
  filter; zero when missing), ``target_valid`` and the target's unit bearing ``p`` in the
  body frame (zero when not seen), ``flow_age_s``, ``target_age_s``. What the paper's vehicle
  senses: no position, no height. ``info["measurements"]`` holds them with ofcore's names, as
  :meth:`ofuav.Controller.update` takes them, and ``info["pos_ned_m"]``,
  ``info["vel_ned_m_s"]`` the true state (for rewards and plots, not for the policy).
* **Action** (``Box``, float32, 4): thrust N in ``[0, max_thrust_n]`` and the attitude
  setpoint ``(phi, theta, psi)`` rad in ``[-max_tilt, max_tilt]`` (yaw in ``[-pi, pi]``).
* **Reward**: ``-dt * |horizontal distance to the target|`` each step; at the end +100 for a
  safe landing (exit ``landed``: under 0.5 m/s, no collision), -100 for a crash, a collision
  or a divergence. ``terminated`` at any exit, ``truncated`` at the scenario's time limit.
* **Seeding**: ``reset(seed=s)`` flies the scenario with ``seed = s`` (a new ground texture,
  new sensor noise); the same seed and actions give the same episode, bit for bit.

:class:`ControllerPolicy` flies the environment with ofcore's own controller (the paper's
law) from ``info["measurements"]``: the baseline a learnt policy is measured against.
"""

from __future__ import annotations

import json
import math
from typing import Any, Dict, Optional, Tuple

import numpy as np

from . import Controller, Scenario, _ofuav, load_scenario  # noqa: F401

try:  # Gymnasium when installed (pip install ofuav[gym]); the same API without it.
    import gymnasium as _gym
    from gymnasium import spaces as _spaces

    _Env = _gym.Env
except ImportError:  # pragma: no cover - exercised only without gymnasium
    _gym = None
    _spaces = None
    _Env = object

#: The observation's entries, in order.
OBSERVATION_NAMES = (
    "roll_rad", "pitch_rad", "yaw_rad",
    "p_body_rad_s", "q_body_rad_s", "r_body_rad_s",
    "flow_valid", "wx_ned_1_s", "wy_ned_1_s", "wz_ned_1_s",
    "target_valid", "px_body", "py_body", "pz_body",
    "flow_age_s", "target_age_s",
)
#: The action's entries, in order.
ACTION_NAMES = ("thrust_n", "roll_sp_rad", "pitch_sp_rad", "yaw_sp_rad")

#: The reward at a safe landing, and (negated) at a crash, collision or divergence.
TERMINAL_REWARD = 100.0


def _euler_zyx(q) -> Tuple[float, float, float]:
    """(roll, pitch, yaw) of a body-to-NED quaternion (w, x, y, z), ZYX."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def observation_vector(m: Dict[str, Any]) -> np.ndarray:
    """The observation vector of a step's measurements (:data:`OBSERVATION_NAMES`)."""
    att = m["attitude_wxyz"]
    rpy = _euler_zyx(att) if att is not None else (0.0, 0.0, 0.0)
    omega = m["omega_body_rad_s"] or (0.0, 0.0, 0.0)
    w = m["w_star_ned_1_s"]
    p = m["target_bearing_body"]
    if p is not None:
        n = math.sqrt(sum(c * c for c in p)) or 1.0
        p = tuple(c / n for c in p)
    return np.array(
        [*rpy, *omega,
         float(w is not None), *(w or (0.0, 0.0, 0.0)),
         float(p is not None), *(p or (0.0, 0.0, 0.0)),
         m["flow_age_s"], m["target_age_s"]],
        dtype=np.float32,
    )


#: The keys of a step's measurements that :meth:`ofuav.Controller.update` takes.
UPDATE_KEYS = (
    "attitude_wxyz", "omega_body_rad_s", "w_ned_1_s", "target_bearing_body", "flow_quality",
    "affine", "frame_imu", "obstacles", "height_m", "flow_age_s", "target_age_s",
)


class LandingEnv(_Env):
    """Land on the target from what the vehicle senses; see the module's documentation."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: Any = "data/scenarios/tracking.toml", overrides: Any = None):
        self._base = load_scenario(scenario, overrides)
        limits = self.controller_params()["command"]
        self.max_thrust_n = float(limits["max_thrust_n"])
        self.max_tilt_rad = float(limits["max_tilt_rad"])
        self.dt_s = 1.0 / self._base.controller_rate_hz
        self.target_ned_m = np.array(self._base.target_ned_m, dtype=float)
        self.mode = self._base.controller_mode
        self._stepper: Optional[Any] = None
        self._scenario: Optional[Scenario] = None
        self._obs: Optional[Dict[str, Any]] = None
        if _spaces is not None:
            inf = np.float32(np.inf)
            self.observation_space = _spaces.Box(-inf, inf, (len(OBSERVATION_NAMES),), np.float32)
            lo = np.array([0, -self.max_tilt_rad, -self.max_tilt_rad, -math.pi], np.float32)
            hi = np.array([self.max_thrust_n, self.max_tilt_rad, self.max_tilt_rad, math.pi],
                          np.float32)
            self.action_space = _spaces.Box(lo, hi, dtype=np.float32)

    def controller_params(self) -> Dict[str, Any]:
        """The controller parameters the scenario flies (ofcore's fields)."""
        return json.loads(self._base.controller_params_json())

    def _info(self, m: Dict[str, Any]) -> Dict[str, Any]:
        return {
            "t_s": m["t_s"],
            "pos_ned_m": np.array(m["pos_ned_m"]),
            "vel_ned_m_s": np.array(m["vel_ned_m_s"]),
            "measurements": {k: m[k] for k in UPDATE_KEYS},
        }

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        """A new episode: the scenario (with ``seed`` when given) from its start."""
        if _gym is not None:
            super().reset(seed=seed)
        sc = self._base
        if seed is not None:
            sc = self._base.with_seed(int(seed))
        self._scenario = sc
        self._stepper = _ofuav.Stepper(sc)
        self._obs = self._stepper.observe()
        if self._obs is None:
            raise RuntimeError(f"{sc.name}: the flight ended before its first step")
        return observation_vector(self._obs), self._info(self._obs)

    def step(self, action):
        """Fly ``action`` (thrust N, roll, pitch, yaw setpoint rad) to the next step."""
        if self._stepper is None or self._obs is None:
            raise RuntimeError("call reset() first")
        a = np.asarray(action, dtype=float).reshape(4)
        thrust = float(np.clip(a[0], 0.0, self.max_thrust_n))
        tilt = np.clip(a[1:3], -self.max_tilt_rad, self.max_tilt_rad)
        att = (float(tilt[0]), float(tilt[1]), float(a[3]))
        prev = self._obs
        obs = self._stepper.command(thrust, att)
        if obs is not None:
            self._obs = obs
            d = np.linalg.norm(np.array(obs["pos_ned_m"][:2]) - self.target_ned_m[:2])
            return observation_vector(obs), -self.dt_s * float(d), False, False, self._info(obs)
        summary = self.summary()
        exit_ = summary["exit"]
        reward = TERMINAL_REWARD if exit_ == "landed" else -TERMINAL_REWARD
        truncated = exit_ == "timeout"
        info = self._info(prev)
        info["summary"] = summary
        self._obs = None
        return observation_vector(prev), 0.0 if truncated else reward, not truncated, truncated, info

    def summary(self) -> Dict[str, Any]:
        """The ended episode's ``summary.json`` (a dict), as ``ofsim fly`` writes it."""
        text = None if self._stepper is None else self._stepper.summary_json
        if text is None:
            raise RuntimeError("the episode has not ended")
        return json.loads(text)

    def close(self):
        self._stepper = None


class ControllerPolicy:
    """ofcore's controller as a policy of :class:`LandingEnv`: ``policy(info)`` is the action
    the paper's law commands for a step's ``info["measurements"]``. ``params`` (a dict of
    ofcore's fields) default to the scenario's controller parameters."""

    def __init__(self, env: LandingEnv, params: Optional[Dict[str, Any]] = None):
        self._controller = Controller(params if params is not None else env.controller_params())
        self._dt = env.dt_s
        self._mode = env.mode

    def __call__(self, info: Dict[str, Any]) -> np.ndarray:
        out = self._controller.update(self._dt, mode=self._mode, **info["measurements"])
        return np.array([out.thrust_n, *out.attitude_sp_rad], dtype=np.float32)
