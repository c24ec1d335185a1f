"""ofuav from Python: the controller, the simulator and the estimators of ofuav.

Vision-guided VTOL UAV flight control after Treil, Mouyon, Hamel, Piquereau and Watanabe
(ONERA), *Target Tracking and Obstacle Avoidance for a VTOL UAV using Optical Flow*. Every
number is computed by the Rust crates (ofcore, ofsim, ofvision): the bindings add no law.

* :class:`Controller` -- ofcore's controller (``f32``, the firmware's code): ``update`` per
  control step, tuples or numpy arrays in, thrust, attitude setpoint, torque and status out.
* :func:`fly`, :func:`campaign` -- a scenario (a file, TOML text or a dict, with overrides) on
  the rigid-body RMAX; the summary and the log as numpy arrays (pandas when present).
* :class:`Estimator`, :func:`estimate`, :class:`Sequence` -- the OpenCV affine-flow estimators
  on uint8 images, recorded-frame folders.
* :mod:`ofuav.gym` -- a Gymnasium environment over the simulator.

Frames and units are ofcore's: NED, FRD body, SI; names carry them (``w_ned_1_s``).
Errors are exceptions (``ScenarioError``, ``ParamError``, ... all ``ValueError``) carrying
the Rust message.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence as Seq, Union

import numpy as np

from . import _ofuav
from ._ofuav import (
    CampaignError,
    Controller,
    ControllerOutput,
    ControllerStatus,
    EstimateError,
    Estimator,
    ParamError,
    RecordedError,
    Scenario,
    ScenarioError,
    estimator_names,
)

__version__ = _ofuav.__version__
#: The version and commit the native module was built from (as in every provenance block).
BUILD = _ofuav.__build__

__all__ = [
    "BUILD",
    "CampaignError",
    "Controller",
    "ControllerOutput",
    "ControllerStatus",
    "EstimateError",
    "Estimator",
    "Flight",
    "ParamError",
    "RecordedError",
    "Scenario",
    "ScenarioError",
    "Sequence",
    "campaign",
    "controller_params",
    "estimate",
    "estimator_names",
    "fly",
    "load_scenario",
]

ScenarioLike = Union[Scenario, str, "os.PathLike[str]", Mapping[str, Any]]
Overrides = Union[None, Mapping[str, Any], Iterable[str]]


def controller_params(overrides: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """``ControllerParams`` as a dict: the paper's, or ``overrides``' fields over them.

    Names and units are ofcore's (``k_p_m_s``, ``validity.max_flow_1_s``); ofcore validates
    them and refuses unknown keys (:class:`ParamError`, naming the key).
    """
    text = None if overrides is None else json.dumps(dict(overrides), allow_nan=True)
    return json.loads(_ofuav.controller_params_json(text))


def _toml_literal(value: Any) -> str:
    """A Python value as the TOML text of an override's value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_toml_literal(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"override value {value!r}: not a bool, number, string, list or dict")


def _override_args(overrides: Overrides) -> List[str]:
    """Overrides as ``--set`` takes them: ``KEY=VALUE`` strings, from a dict or a list."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [f"{k}={_toml_literal(v)}" for k, v in overrides.items()]
    if isinstance(overrides, str):
        return [overrides]
    return [str(o) for o in overrides]


def load_scenario(scenario: ScenarioLike, overrides: Overrides = None) -> Scenario:
    """A scenario from a file (a path), TOML text (a str holding ``=``), or a dict of its
    tables, with ``overrides`` (a dict ``{"controller.k_p_m_s": 3.0}`` or ``--set`` strings)
    applied. Checked as ``ofsim`` checks it: :class:`ScenarioError` names the key and line."""
    sets = _override_args(overrides)
    if isinstance(scenario, Scenario):
        if sets:
            raise ValueError("overrides apply when a scenario is read: pass its path or text")
        return scenario
    if isinstance(scenario, Mapping):
        return Scenario.from_json(json.dumps(scenario), "<dict>", sets)
    if isinstance(scenario, os.PathLike):
        return Scenario.load(os.fspath(scenario), sets)
    if isinstance(scenario, str):
        if "=" in scenario or "\n" in scenario:
            return Scenario.from_toml(scenario, "<string>", sets)
        return Scenario.load(scenario, sets)
    raise TypeError(f"a scenario is a path, TOML text, a dict or a Scenario, not {type(scenario)}")


def _numeric_columns(columns: Seq[str], rows: Seq[Seq[str]]) -> Dict[str, Any]:
    """Text columns as float64 arrays where every cell is a number or empty (NaN), else as
    lists of strings."""
    out: Dict[str, Any] = {}
    for j, name in enumerate(columns):
        cells = [r[j] for r in rows]
        try:
            out[name] = np.array([float(c) if c != "" else math.nan for c in cells])
        except ValueError:
            out[name] = cells
    return out


@dataclass
class Flight:
    """One flight: ``summary`` (``summary.json`` as a dict, provenance included), ``log`` (the
    columns of ``log.csv``, float64 arrays, NaN for an empty cell) and ``vision`` (the columns
    of ``vision.csv``, empty without vision in the loop)."""

    summary: Dict[str, Any]
    summary_json: str
    log: Dict[str, np.ndarray]
    vision: Dict[str, Any] = field(default_factory=dict)

    @property
    def landed_safely(self) -> bool:
        """Touched down under 0.5 m/s without a collision (exit ``landed``: the CLI's exit 0)."""
        return self.summary.get("exit") == "landed"

    def to_pandas(self):  # pragma: no cover - pandas optional
        """The log as a pandas DataFrame (pandas must be installed)."""
        import pandas as pd

        return pd.DataFrame(self.log)


def fly(
    scenario: ScenarioLike,
    overrides: Overrides = None,
    *,
    log: bool = True,
    estimator: Optional[str] = None,
) -> Flight:
    """Fly a scenario once, as ``ofsim fly`` (or, with vision in the loop, ``ofvision fly``)
    does: the same scenario and seed give the same flight as the CLI, bit for bit. The GIL is
    released while it flies."""
    sc = load_scenario(scenario, overrides)
    flown = _ofuav.fly(sc, log, estimator)
    cols, rows = flown.vision_log()
    return Flight(
        summary=json.loads(flown.summary_json),
        summary_json=flown.summary_json,
        log=dict(flown.log()),
        vision=_numeric_columns(cols, rows),
    )


def campaign(
    scenario: ScenarioLike,
    profiles: Union[str, Seq[str]] = ("nominal",),
    runs: int = 100,
    levels: Optional[Seq[float]] = None,
    overrides: Overrides = None,
) -> Dict[str, Any]:
    """A Monte Carlo campaign on every core (the GIL released): ``runs`` seeded runs per
    profile and level (default: each profile's own level). Returns the JSON ``ofsim campaign
    --out`` writes, as a dict: its ``profiles`` (success rate, worst impact, failures with the
    command that replays each) and its ``provenance``."""
    sc = load_scenario(scenario, overrides)
    names = [profiles] if isinstance(profiles, str) else list(profiles)
    lv = None if levels is None else [float(x) for x in levels]
    return json.loads(_ofuav.campaign(sc, names, int(runs), lv))


def estimate(prev: np.ndarray, curr: np.ndarray, estimator: Optional[str] = None) -> Dict[str, Any]:
    """``A|b`` between two uint8 images with a fresh estimator (``klt`` by default): a dict
    with ``a`` (2x2), ``b_px`` (2), ``quality`` (0-255) and the counts. For a stream of frames
    keep one :class:`Estimator` (``klt`` reuses its tracks)."""
    return Estimator(estimator).estimate(_gray(prev), _gray(curr))


def _gray(img: np.ndarray) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim != 2:
        raise ValueError(f"an image is a 2-D uint8 array, not {a.ndim}-D {a.dtype}")
    return a


class Sequence:
    """A recorded-frame folder (``data/README.md``'s format): ``camera`` (``camera.toml``),
    ``rows`` (``frames.csv``'s columns as float64 arrays, NaN where not recorded), frames and
    sections as uint8 arrays, and the ground-truth ``A|b`` where recorded."""

    def __init__(self, path: Union[str, "os.PathLike[str]"]):
        self._seq = _ofuav.Sequence(os.fspath(path))
        self.camera: Dict[str, Any] = json.loads(self._seq.camera_json())
        rows = json.loads(self._seq.rows_json())
        keys = list(rows[0].keys()) if rows else []
        self.rows: Dict[str, np.ndarray] = {
            k: np.array([math.nan if r[k] is None else float(r[k]) for r in rows]) for k in keys
        }

    def __len__(self) -> int:
        return len(self._seq)

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` whole (a video's frames are read in order)."""
        return self._seq.frame(i)

    def section(self, i: int) -> np.ndarray:
        """Frame ``i``'s central section, what the estimators measure."""
        return self._seq.section(i)

    def truth(self, i: int) -> Optional[tuple]:
        """The true ``(A, b_px)`` from frame ``i - 1`` to ``i``, or None where not recorded."""
        r = self.rows
        names = ["a11", "a12", "a21", "a22", "bx_px", "by_px"]
        if not all(n in r for n in names):
            return None
        v = [r[n][i] for n in names]
        if any(math.isnan(x) for x in v):
            return None
        return np.array([[v[0], v[1]], [v[2], v[3]]]), np.array([v[4], v[5]])
