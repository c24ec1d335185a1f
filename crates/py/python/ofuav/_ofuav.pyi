"""Type stubs of the native module (ofpy, pyo3). Use the package ``ofuav``: it wraps these."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str
__build__: str

Vec3 = Tuple[float, float, float]

class ScenarioError(ValueError): ...
class ParamError(ValueError): ...
class EstimateError(ValueError): ...
class RecordedError(ValueError): ...
class CampaignError(ValueError): ...

def controller_params_json(json: Optional[str] = None) -> str: ...

class ControllerStatus:
    """ofcore's ``Status``: every signal's state, the fallback, what was refused."""
    attitude: str
    rates: str
    flow: str
    target: str
    fallback: str
    rejected: int
    flow_gated: bool
    flow_stuck: bool
    flow_z_from_height: bool
    flow_from_target: bool
    obstacles_held: int
    obstacles_lost: int
    inside_influence_sphere: bool
    late_refused: bool
    kappa_1_m: float
    bad_dt: bool
    internal_fault: bool
    k_i_1_s: float
    flow_bias_ned_1_s: Vec3
    saturation: List[str]

class ControllerOutput:
    """One step's output: thrust N, attitude setpoint rad, torque N m, forces N, flow 1/s."""
    thrust_n: float
    attitude_sp_rad: Vec3
    torque_body_nm: Vec3
    force_ned_n: Vec3
    force_limited_ned_n: Vec3
    w_ned_1_s: Vec3
    status: ControllerStatus

class Controller:
    """ofcore's controller. ``params``: a dict of any of ``ControllerParams``' fields."""
    def __init__(self, params: Optional[Dict[str, Any]] = None) -> None: ...
    @property
    def params(self) -> Dict[str, Any]: ...
    def reset(self) -> None: ...
    def hover_command(self) -> ControllerOutput: ...
    def update(
        self,
        dt_s: float,
        attitude_wxyz: Optional[Sequence[float]] = None,
        omega_body_rad_s: Optional[Sequence[float]] = None,
        w_ned_1_s: Optional[Sequence[float]] = None,
        target_bearing_body: Optional[Sequence[float]] = None,
        *,
        mode: str = "tracking",
        flow_quality: int = 255,
        affine: Optional[Tuple[Sequence[Sequence[float]], Sequence[float], float]] = None,
        frame_imu: Optional[Tuple[Sequence[float], Sequence[float]]] = None,
        obstacles: Optional[List[Optional[Tuple[Sequence[float], Sequence[float]]]]] = None,
        height_m: Optional[float] = None,
        flow_age_s: float = 0.0,
        target_age_s: float = 0.0,
    ) -> ControllerOutput: ...

class Scenario:
    """A scenario parsed and checked as ``ofsim`` does it."""
    @staticmethod
    def load(path: str, overrides: List[str] = ...) -> "Scenario": ...
    @staticmethod
    def from_toml(text: str, name: str = ..., overrides: List[str] = ...) -> "Scenario": ...
    @staticmethod
    def from_json(json: str, name: str = ..., overrides: List[str] = ...) -> "Scenario": ...
    def with_seed(self, seed: int) -> "Scenario": ...
    name: str
    seed: int
    needs_vision: bool
    controller_mode: str
    controller_rate_hz: float
    target_ned_m: Vec3
    def controller_params_json(self) -> str: ...
    def to_json(self) -> str: ...

class Flown:
    summary_json: str
    def log(self) -> Dict[str, npt.NDArray[np.float64]]: ...
    def vision_log(self) -> Tuple[List[str], List[List[str]]]: ...

def fly(scenario: Scenario, log: bool = True, estimator: Optional[str] = None) -> Flown: ...
def campaign(
    scenario: Scenario, profiles: List[str], runs: int, levels: Optional[List[float]] = None
) -> str: ...

def estimator_names() -> List[str]: ...

class Estimator:
    """One of ofvision's estimators (``klt`` by default)."""
    def __init__(
        self, name: Optional[str] = None, params: Optional[Dict[str, float]] = None
    ) -> None: ...
    name: str
    def parameters_json(self) -> str: ...
    def estimate(
        self, prev: npt.NDArray[np.uint8], curr: npt.NDArray[np.uint8]
    ) -> Dict[str, Any]: ...

class Sequence:
    def __init__(self, path: str) -> None: ...
    def __len__(self) -> int: ...
    def camera_json(self) -> str: ...
    def rows_json(self) -> str: ...
    def frame(self, i: int) -> npt.NDArray[np.uint8]: ...
    def section(self, i: int) -> npt.NDArray[np.uint8]: ...

class Stepper:
    """A flight stepped one controller step at a time (``ofuav.gym``'s engine)."""
    def __init__(self, scenario: Scenario) -> None: ...
    def observe(self) -> Optional[Dict[str, Any]]: ...
    def command(
        self, thrust_n: float, attitude_sp_rad: Sequence[float]
    ) -> Optional[Dict[str, Any]]: ...
    done: bool
    summary_json: Optional[str]
