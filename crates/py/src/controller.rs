//! ofcore's `Controller` from Python: parameters as a dict with ofcore's field names and units
//! (`k_p_m_s`, `validity.max_flow_1_s`, ...), any subset of them over the paper's defaults,
//! validated by ofcore; one `update` per control step with tuples or numpy arrays in, the
//! output and the status out.

use crate::errors;
use ofcore::affine_flow::AffineDisplacement;
use ofcore::controller::{
    Controller as Core, ControllerParams, FlowSample, FrameImu, Measurements, Mode, Output, Status,
};
use ofcore::obstacle_avoidance::ObstacleMeasurement;
use ofcore::{Attitude, Mat2, Vec2, Vec3};
use ofsim::scenario::CAPACITY;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Register the controller's classes and functions in `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_class::<ControllerOutput>()?;
    m.add_class::<ControllerStatus>()?;
    m.add_function(wrap_pyfunction!(controller_params_json, m)?)?;
    Ok(())
}

/// Parameters from JSON text (a map of any of ofcore's fields; the rest the paper's), as
/// ofcore's serde reads them, then validated: the error names the key.
pub fn params_from_json(json: &str) -> PyResult<ControllerParams<CAPACITY>> {
    let mut de = serde_json::Deserializer::from_str(json);
    let p: ControllerParams<CAPACITY> = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let (path, inner) = (e.path().to_string(), e.into_inner());
        match non_finite_at(json, inner.line(), inner.column()) {
            Some(token) => errors::param(format!("{path}: {token}: must be a finite number")),
            None => errors::param(format!("{path}: {inner}")),
        }
    })?;
    p.validate().map_err(errors::param)?;
    Ok(p)
}

/// The non-finite number (Python's `json` writes `NaN`, `Infinity`, `-Infinity`, which serde
/// refuses as "expected value") at `line`, `column` (from 1) of `json`, if that is what is
/// there.
fn non_finite_at(json: &str, line: usize, column: usize) -> Option<&'static str> {
    let text = json.lines().nth(line.checked_sub(1)?)?;
    let at = column.checked_sub(1)?;
    let rest = text.get(at..)?;
    // serde reads the sign of `-Infinity` as a number's and stops at the `I`.
    let signed = text.get(..at).is_some_and(|before| before.ends_with('-'));
    match () {
        _ if rest.starts_with("NaN") => Some("NaN"),
        _ if rest.starts_with("-Infinity") || (signed && rest.starts_with("Infinity")) => {
            Some("-Infinity")
        }
        _ if rest.starts_with("Infinity") => Some("Infinity"),
        _ => None,
    }
}

/// `ControllerParams` as JSON text: the paper's (`ControllerParams::paper()`) without an
/// argument, else `json`'s fields over them.
#[pyfunction]
#[pyo3(signature = (json=None))]
fn controller_params_json(json: Option<&str>) -> PyResult<String> {
    let p = match json {
        Some(j) => params_from_json(j)?,
        None => ControllerParams::<CAPACITY>::paper(),
    };
    serde_json::to_string(&p).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `obj` as JSON text: a str is taken as JSON already, anything else (a dict) is dumped by
/// Python's `json` (NaN and infinities as JSON's extensions, which serde refuses: a clear
/// error, not a silent NaN).
pub fn json_text(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = obj.extract::<String>() {
        return Ok(s);
    }
    obj.py()
        .import("json")?
        .call_method1("dumps", (obj,))?
        .extract()
}

/// The control mode of its name (ofcore's serde names).
fn mode_of(name: &str) -> PyResult<Mode> {
    match name {
        "tracking" => Ok(Mode::Tracking),
        "tracking_with_avoidance" => Ok(Mode::TrackingWithAvoidance),
        "constant_flow" => Ok(Mode::ConstantFlow),
        "hover" => Ok(Mode::Hover),
        _ => Err(PyValueError::new_err(format!(
            "mode {name:?}: not one of tracking, tracking_with_avoidance, constant_flow, hover"
        ))),
    }
}

fn attitude_of(q: [f32; 4], what: &str) -> PyResult<Attitude> {
    Attitude::from_wxyz(q)
        .map_err(|e| PyValueError::new_err(format!("{what} {q:?} is not a rotation: {e}")))
}

fn vec3(v: [f32; 3]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

/// A vector as a Python 3-tuple.
pub fn tuple3(v: &Vec3) -> (f32, f32, f32) {
    (v.x, v.y, v.z)
}

/// An affine flow sample: `(A, b_px, frame_dt_s)` with `A` 2 x 2 row-major.
type AffineIn = ([[f32; 2]; 2], [f32; 2], f32);
/// A frame IMU: `(omega_body_rad_s, attitude_wxyz)`.
type FrameImuIn = ([f32; 3], [f32; 4]);

/// The flow sample of `update`'s arguments: the NED flow, or an affine displacement (with its
/// frame IMU), or none. Both given is an error.
fn flow_of(
    w_ned_1_s: Option<[f32; 3]>,
    affine: Option<AffineIn>,
    frame_imu: Option<FrameImuIn>,
    quality: u8,
) -> PyResult<FlowSample> {
    match (w_ned_1_s, affine) {
        (Some(_), Some(_)) => Err(PyValueError::new_err(
            "give the flow as w_ned_1_s or as affine, not both",
        )),
        (Some(w), None) => Ok(FlowSample::Ned {
            w_ned_1_s: vec3(w),
            quality,
        }),
        (None, Some((a, b, frame_dt_s))) => {
            let frame_imu = match frame_imu {
                Some((omega, q)) => Some(FrameImu {
                    omega_body_rad_s: vec3(omega),
                    attitude: attitude_of(q, "frame_imu's attitude")?,
                }),
                None => None,
            };
            Ok(FlowSample::Affine {
                displacement: AffineDisplacement {
                    a: Mat2::new(a[0][0], a[0][1], a[1][0], a[1][1]),
                    b_px: Vec2::new(b[0], b[1]),
                },
                frame_dt_s,
                quality,
                frame_imu,
            })
        }
        (None, None) => Ok(FlowSample::Missing),
    }
}

/// An obstacle slot: `(bearing_body, w_ned_1_s)`.
type ObstacleIn = ([f32; 3], [f32; 3]);

/// Obstacle slots from a list: slot `i` is `None` or `(bearing_body, w_ned_1_s)`.
fn obstacles_of(
    list: Option<Vec<Option<ObstacleIn>>>,
) -> PyResult<[Option<ObstacleMeasurement>; CAPACITY]> {
    let mut slots = [None; CAPACITY];
    let list = list.unwrap_or_default();
    if list.len() > CAPACITY {
        return Err(PyValueError::new_err(format!(
            "{} obstacle slots given; the controller has {CAPACITY}",
            list.len()
        )));
    }
    for (slot, o) in slots.iter_mut().zip(list) {
        *slot = o.map(|(p, w)| ObstacleMeasurement {
            bearing_body: vec3(p),
            w_ned_1_s: vec3(w),
        });
    }
    Ok(slots)
}

/// ofcore's controller (`f32`, the firmware's code), with the simulator's obstacle capacity.
///
/// `Controller(params=None)`: `params` is a dict of any of `ControllerParams`' fields (ofcore's
/// names and units; nested tables as dicts), the others the paper's; refused with
/// `ParamError` when ofcore's validation refuses it.
#[pyclass(module = "ofuav._ofuav")]
pub struct Controller {
    core: Core<CAPACITY>,
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (params=None))]
    fn new(params: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let p = match params {
            Some(obj) => params_from_json(&json_text(obj)?)?,
            None => ControllerParams::paper(),
        };
        let core = Core::new(p).map_err(errors::param)?;
        Ok(Self { core })
    }

    /// The parameters in force, a dict (ofcore's names and units).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(self.core.params())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// Back to the state after construction.
    fn reset(&mut self) {
        self.core.reset();
    }

    /// The level-hover command (changes no state).
    fn hover_command(&self, py: Python<'_>) -> PyResult<ControllerOutput> {
        ControllerOutput::new(py, &self.core.hover_command())
    }

    /// One control step, `dt_s` after the previous. Every measurement may be missing (None):
    /// the controller holds and falls back as on the vehicle. Vectors are 3-tuples, lists or
    /// numpy arrays; the quaternion is `(w, x, y, z)`, body to NED.
    #[pyo3(signature = (
        dt_s, attitude_wxyz=None, omega_body_rad_s=None, w_ned_1_s=None, target_bearing_body=None,
        *, mode="tracking", flow_quality=255, affine=None, frame_imu=None, obstacles=None,
        height_m=None, flow_age_s=0.0, target_age_s=0.0
    ))]
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        py: Python<'_>,
        dt_s: f32,
        attitude_wxyz: Option<[f32; 4]>,
        omega_body_rad_s: Option<[f32; 3]>,
        w_ned_1_s: Option<[f32; 3]>,
        target_bearing_body: Option<[f32; 3]>,
        mode: &str,
        flow_quality: u8,
        affine: Option<AffineIn>,
        frame_imu: Option<FrameImuIn>,
        obstacles: Option<Vec<Option<ObstacleIn>>>,
        height_m: Option<f32>,
        flow_age_s: f32,
        target_age_s: f32,
    ) -> PyResult<ControllerOutput> {
        let meas = Measurements {
            attitude: attitude_wxyz
                .map(|q| attitude_of(q, "attitude_wxyz"))
                .transpose()?,
            omega_body_rad_s: omega_body_rad_s.map(vec3),
            flow: flow_of(w_ned_1_s, affine, frame_imu, flow_quality)?,
            target_bearing_body: target_bearing_body.map(vec3),
            obstacles: obstacles_of(obstacles)?,
            height_m,
            flow_age_s,
            target_age_s,
        };
        let out = self.core.update(&meas, mode_of(mode)?, dt_s);
        ControllerOutput::new(py, &out)
    }
}

/// One step's output: thrust, attitude setpoint, torque, the force before and after eq (22)'s
/// limits, the flow the law used, and the status.
#[pyclass(module = "ofuav._ofuav", frozen, get_all)]
pub struct ControllerOutput {
    /// `T`, N.
    thrust_n: f32,
    /// `(phi_c, theta_c, psi_c)`, rad.
    attitude_sp_rad: (f32, f32, f32),
    /// `Gamma`, body frame, N m.
    torque_body_nm: (f32, f32, f32),
    /// `u` as the law asked it, NED, N.
    force_ned_n: (f32, f32, f32),
    /// `u` after eq (22)'s limits, NED, N.
    force_limited_ned_n: (f32, f32, f32),
    /// The flow the law used, NED, 1/s.
    w_ned_1_s: (f32, f32, f32),
    /// What happened.
    status: Py<ControllerStatus>,
}

impl ControllerOutput {
    fn new(py: Python<'_>, o: &Output) -> PyResult<Self> {
        Ok(Self {
            thrust_n: o.thrust_n,
            attitude_sp_rad: tuple3(&o.attitude_sp_rad),
            torque_body_nm: tuple3(&o.torque_body_nm),
            force_ned_n: tuple3(&o.force_ned_n),
            force_limited_ned_n: tuple3(&o.force_limited_ned_n),
            w_ned_1_s: tuple3(&o.w_ned_1_s),
            status: Py::new(py, ControllerStatus::from(&o.status, o))?,
        })
    }
}

/// The status of every signal in one step (ofcore's `Status`, names as there).
#[pyclass(module = "ofuav._ofuav", frozen, get_all)]
pub struct ControllerStatus {
    /// `fresh`, `held` or `lost`.
    attitude: &'static str,
    /// `fresh`, `held` or `lost`.
    rates: &'static str,
    /// `fresh`, `held` or `lost`.
    flow: &'static str,
    /// `fresh`, `held` or `lost`.
    target: &'static str,
    /// `none`, `no_attitude`, `no_flow` or `no_target`.
    fallback: &'static str,
    /// Measurements refused this step as invalid.
    rejected: u8,
    /// The flow sample was refused by the innovation gate.
    flow_gated: bool,
    /// The flow sensor repeats its samples bit for bit.
    flow_stuck: bool,
    /// The flow is held near the ground, its vertical part from the measured height's rate.
    flow_z_from_height: bool,
    /// The ground flow, refused or lost while the target is seen, is replaced by the target's.
    flow_from_target: bool,
    /// Obstacle slots held this step.
    obstacles_held: u8,
    /// Obstacle slots lost this step.
    obstacles_lost: u8,
    /// Some enabled obstacle has `gamma < 0`.
    inside_influence_sphere: bool,
    /// A late sample was refused for its age.
    late_refused: bool,
    /// The inverse distance the delay stage predicts with, 1/m.
    kappa_1_m: f32,
    /// `dt_s` was not a positive finite number within the limit.
    bad_dt: bool,
    /// A non-finite output was replaced by level hover.
    internal_fault: bool,
    /// `k_I` in use, 1/s.
    k_i_1_s: f32,
    /// The flow-bias estimate, NED, 1/s.
    flow_bias_ned_1_s: (f32, f32, f32),
    /// Which of eq (22)'s limits acted: `not_upward`, `tilt`, `thrust_max`, `thrust_min`.
    saturation: Vec<&'static str>,
}

fn signal(s: ofcore::controller::SignalStatus) -> &'static str {
    use ofcore::controller::SignalStatus as S;
    match s {
        S::Fresh => "fresh",
        S::Held => "held",
        S::Lost => "lost",
    }
}

impl ControllerStatus {
    fn from(s: &Status, o: &Output) -> Self {
        use ofcore::controller::Fallback as F;
        let sat = &o.saturation;
        let saturation = [
            (sat.not_upward, "not_upward"),
            (sat.tilt, "tilt"),
            (sat.thrust_max, "thrust_max"),
            (sat.thrust_min, "thrust_min"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect();
        Self {
            attitude: signal(s.attitude),
            rates: signal(s.rates),
            flow: signal(s.flow),
            target: signal(s.target),
            fallback: match s.fallback {
                F::None => "none",
                F::NoAttitude => "no_attitude",
                F::NoFlow => "no_flow",
                F::NoTarget => "no_target",
            },
            rejected: s.rejected,
            flow_gated: s.flow_gated,
            flow_stuck: s.flow_stuck,
            flow_z_from_height: s.flow_z_from_height,
            flow_from_target: s.flow_from_target,
            obstacles_held: s.obstacles_held,
            obstacles_lost: s.obstacles_lost,
            inside_influence_sphere: s.inside_influence_sphere,
            late_refused: s.late_refused,
            kappa_1_m: s.kappa_1_m,
            bad_dt: s.bad_dt,
            internal_fault: s.internal_fault,
            k_i_1_s: s.k_i_1_s,
            flow_bias_ned_1_s: tuple3(&s.flow_bias_ned_1_s),
            saturation,
        }
    }
}
