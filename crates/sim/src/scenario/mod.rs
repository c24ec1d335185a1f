//! Scenarios: TOML files (`data/scenarios/*.toml`), strictly parsed (unknown keys refused),
//! validated ([`Scenario::validate`]), and turned into ofcore's controller parameters. Errors name the
//! file or the `--set` override, the key and the reason ([`ScenarioError`]).
//!
//! The `[controller]` table is ofcore's [`ControllerParams`] itself, field by field, plus the
//! scenario's mode, rate and attitude response ([`ControllerSpec`]).

mod controller_spec;
mod error;
mod overrides;
mod sensing;
mod validate;

pub use controller_spec::{AttitudeResponse, ControllerSpec, DERIVED};
pub use error::{Origin, ScenarioError, ScenarioErrorKind};
pub use overrides::{apply as set_override, overrides, parse_set_args, Override};
pub use sensing::Sensing;
pub use validate::{Invalid, MAX_LATENCY_S, MAX_STEPS, MAX_SWEEP_STARTS, MIN_DT_S};

use crate::camera::CameraParams;
use crate::faults::Faults;
use crate::render::PadKind;
use crate::sensors::vision::Source;
use crate::sensors::{DetectionParams, FlowSensorMode, ImuParams};
use crate::vehicle::{VehicleModel, VehicleParams, V3};
use crate::world::{Obstacle, WindParams};
use ofcore::controller::ControllerParams;
use ofcore::obstacle_avoidance::{
    check_influence_spheres, InfluenceSphere, MergePolicy, ObstacleParams,
};
use ofio::input::error_key;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Obstacle slots of the simulated controller (ofcore's default capacity).
pub const CAPACITY: usize = ofcore::obstacle_avoidance::DEFAULT_OBSTACLE_CAPACITY;

/// The largest scenario file read, bytes (1 MiB: a scenario is a page of TOML).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Initial state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `xi(0)`, NED, m.
    pub position_ned_m: [f64; 3],
    /// `v(0)`, NED, m/s.
    #[serde(default)]
    pub velocity_ned_m_s: [f64; 3],
    /// Attitude `(roll, pitch, yaw)`, rad.
    #[serde(default)]
    pub attitude_rpy_rad: [f64; 3],
}

/// The target (on the ground).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// NED, m; `z` must be 0.
    pub position_ned_m: [f64; 3],
    /// The landing pad drawn there (`none`, `nested_aruco`). Default: `nested_aruco` when the
    /// target is sensed from the frames, `none` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pad: Option<PadKind>,
}

/// Sensor latencies, s (each a delay on that measurement), and how a late flow sample is
/// derotated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Latency {
    /// IMU, s. Paper: 0.
    pub imu_s: f64,
    /// Flow, s. Paper: 0.
    pub flow_s: f64,
    /// Target detection, s. Paper: 0.
    pub target_s: f64,
    /// Jitter of a frame's delay, s: the standard deviation of a normal draw (one per frame,
    /// from the scenario's seed) added to `flow_s` and `target_s` (the sum at least 0). A
    /// frame may then arrive after a later one (out of order). Paper: 0; real pipelines: a few
    /// ms (USB/CSI transfer and decoding; PX4's camera streams over UDP more).
    pub jitter_s: f64,
    /// A frame whose delay exceeds this is dropped (a pipeline that skips late frames); 0
    /// never drops. Ours: 0.
    pub drop_late_s: f64,
    /// An affine flow sample carries the IMU of its own frames (ofcore's `FrameImu`: for
    /// rendered frames the rates averaged over the frame interval, for the noisy sensor the
    /// rates it was formed with; the attitude at the later frame), as PX4's flow messages
    /// carry their integrated gyro, and eq (28) derotates with it. Ours: true. `false`
    /// derotates with the IMU of the step the sample arrives at, as the paper reads eq (28):
    /// the same without flow latency, wrong by the rotation of the delay with it.
    pub flow_frame_imu: bool,
}

impl Default for Latency {
    fn default() -> Self {
        Self {
            imu_s: 0.0,
            flow_s: 0.0,
            target_s: 0.0,
            jitter_s: 0.0,
            drop_late_s: 0.0,
            flow_frame_imu: true,
        }
    }
}

/// Integration and stopping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// RK4 step, s. Ours: 0.001 (1 kHz).
    pub dt_s: f64,
    /// Time limit, s.
    pub t_max_s: f64,
    /// Log period, s (0: every step).
    pub log_every_s: f64,
    /// Stop when the target leaves the field of view (the paper's simulator does).
    pub stop_when_target_leaves_view: bool,
    /// Gravity, m/s^2.
    pub gravity_m_s2: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt_s: 0.001,
            t_max_s: 120.0,
            log_every_s: 0.02,
            stop_when_target_leaves_view: true,
            gravity_m_s2: f64::from(ofcore::STANDARD_GRAVITY_M_S2),
        }
    }
}

/// A `min, max, count` range of a sweep axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of values (>= 1).
    pub count: usize,
}

impl Axis {
    /// The `i`-th value.
    pub fn value(&self, i: usize) -> f64 {
        if self.count <= 1 {
            self.min
        } else {
            self.min + (self.max - self.min) * i as f64 / (self.count - 1) as f64
        }
    }
}

/// A grid of initial positions (the field-of-view domain, Fig. 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// North offsets of the start, m.
    pub x_m: Axis,
    /// East offsets of the start, m.
    pub y_m: Axis,
    /// Height of the start, m.
    pub altitude_m: f64,
}

impl SweepSpec {
    /// Number of starts (saturating: validation refuses grids above [`MAX_SWEEP_STARTS`]).
    pub fn len(&self) -> usize {
        self.x_m.count.saturating_mul(self.y_m.count)
    }

    /// True when the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Start `i` (row-major over x then y), NED, m.
    pub fn start(&self, i: usize) -> [f64; 3] {
        let (ix, iy) = (i / self.y_m.count.max(1), i % self.y_m.count.max(1));
        [self.x_m.value(ix), self.y_m.value(iy), -self.altitude_m]
    }
}

/// A scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (file stem by convention).
    pub name: String,
    /// What it reproduces.
    #[serde(default)]
    pub description: String,
    /// The seed of every random draw.
    #[serde(default)]
    pub seed: u64,
    /// Initial state.
    pub initial: Initial,
    /// Target.
    #[serde(default)]
    pub target: Target,
    /// Obstacles (at most [`CAPACITY`]).
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Merge intersecting influence spheres (Assumption 4) instead of refusing them.
    #[serde(default)]
    pub merge_obstacles: bool,
    /// Controller: the mode, the rate, the attitude response and ofcore's parameters
    /// ([`ControllerSpec`]).
    #[serde(default)]
    pub controller: ControllerSpec,
    /// Vehicle model.
    #[serde(default)]
    pub vehicle_model: VehicleModel,
    /// Vehicle parameters.
    #[serde(default)]
    pub vehicle: VehicleParams,
    /// Wind.
    #[serde(default)]
    pub wind: WindParams,
    /// Camera.
    #[serde(default)]
    pub camera: CameraParams,
    /// IMU.
    #[serde(default)]
    pub imu: ImuParams,
    /// Flow sensor.
    #[serde(default)]
    pub flow: FlowSensorMode,
    /// Target and obstacle detection noise (sensed from the true geometry).
    #[serde(default)]
    pub detection: DetectionParams,
    /// What measures the target and the obstacles, and how frames are rendered.
    #[serde(default)]
    pub sensing: Sensing,
    /// Latencies.
    #[serde(default)]
    pub latency: Latency,
    /// Integration.
    #[serde(default)]
    pub sim: SimParams,
    /// A sweep of initial positions, for `ofsim sweep`.
    #[serde(default)]
    pub sweep: Option<SweepSpec>,
    /// Injected faults.
    #[serde(default)]
    pub faults: Faults,
}

impl Scenario {
    /// Parse TOML text; `file` names it in errors. `overrides` (`--set`) are applied before
    /// parsing; an error they cause names them.
    pub fn from_toml(
        text: &str,
        file: &str,
        overrides: &[Override],
    ) -> Result<Self, ScenarioError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| ScenarioError {
            line: e.span().map(|s| line_of(text, s.start)),
            ..ScenarioError::at(
                file,
                None,
                ScenarioErrorKind::Syntax(e.message().to_owned()),
            )
        })?;
        for o in overrides {
            set_override(&mut table, o)?;
        }
        let blame = |key: Option<String>, kind: ScenarioErrorKind| {
            let by = key.as_deref().and_then(|k| {
                overrides.iter().rev().find(|o| {
                    k == o.key
                        || k.starts_with(&format!("{}.", o.key))
                        || k.starts_with(&format!("{}[", o.key))
                })
            });
            ScenarioError {
                origin: by.map_or_else(
                    || Origin::File(file.to_owned()),
                    |o| Origin::Override(o.text()),
                ),
                line: key
                    .as_deref()
                    .and_then(|k| line_of_key_or_table(text, k))
                    .filter(|_| by.is_none()),
                key,
                kind,
            }
        };
        // `[controller]` apart, so that an error in it names its key.
        let controller = match table.remove("controller") {
            None => ControllerSpec::default(),
            Some(toml::Value::Table(c)) => {
                if let Some((key, set_by)) = controller_spec::derived_key_in(&c) {
                    let key = format!("controller.{key}");
                    return Err(blame(Some(key), ScenarioErrorKind::Derived { set_by }));
                }
                ControllerSpec::from_table(c).map_err(|e| {
                    let key = error_key(&format!("controller.{}", e.path), &e.message);
                    blame(key, classify(&e.message))
                })?
            }
            Some(_) => {
                let kind = ScenarioErrorKind::WrongType("[controller] must be a table".into());
                return Err(blame(Some("controller".into()), kind));
            }
        };
        let mut s: Scenario =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let path = e.path().to_string();
                let message = e.into_inner().message().to_owned();
                blame(error_key(&path, &message), classify(&message))
            })?;
        s.controller = controller;
        s.validate().map_err(|e| {
            let mut err = blame(e.key.clone(), e.kind);
            // A check that the overrides broke although none of them set its key (wind set,
            // the drag it needs not; a mass whose products overflow): if the file alone
            // passes, the overrides are to blame.
            let by_file = err.origin == Origin::File(file.to_owned());
            if by_file && !overrides.is_empty() && Self::from_toml(text, file, &[]).is_ok() {
                let all: Vec<String> = overrides.iter().map(Override::text).collect();
                err.origin = Origin::Override(all.join(" --set "));
                err.line = None;
            }
            err
        })?;
        Ok(s)
    }

    /// Read and parse a scenario file (a regular file of at most [`MAX_SCENARIO_BYTES`]).
    pub fn load(path: &Path, overrides: &[Override]) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = ofio::input::read_text(path, MAX_SCENARIO_BYTES)
            .map_err(|e| ScenarioError::at(&file, None, ScenarioErrorKind::Read(e.reason())))?;
        Self::from_toml(&text, &file, overrides)
    }

    /// Physics steps per controller step.
    pub fn controller_every(&self) -> usize {
        (1.0 / (self.controller.rate_hz * self.sim.dt_s))
            .round()
            .max(1.0) as usize
    }

    /// The pad at the target ([`Target::pad`], resolved).
    pub fn pad(&self) -> PadKind {
        self.target.pad.unwrap_or(match self.sensing.target {
            Source::Vision => PadKind::NestedAruco,
            Source::Truth => PadKind::None,
        })
    }

    /// True when some input is measured from rendered frames (the flow, the target or the
    /// obstacles): the run needs a vision layer (`sim::run_with_vision`).
    pub fn needs_vision(&self) -> bool {
        matches!(self.flow, FlowSensorMode::Vision { .. })
            || self.sensing.target == Source::Vision
            || self.sensing.obstacles == Source::Vision
    }

    /// Physics steps per camera frame.
    pub fn camera_every(&self) -> usize {
        (1.0 / (self.camera.rate_hz * self.sim.dt_s))
            .round()
            .max(1.0) as usize
    }
    /// The influence spheres after the Assumption 2/4 checks (merged if asked), with their
    /// `k_o` (the largest of a merged group's).
    pub fn influence_spheres(&self) -> Result<Vec<(InfluenceSphere, f64)>, ScenarioErrorKind> {
        let start = to_f32(&self.initial.position_ned_m);
        let target = to_f32(&self.target.position_ned_m);
        let mut spheres: Vec<InfluenceSphere> = self
            .obstacles
            .iter()
            .map(|o| InfluenceSphere {
                center_ned_m: to_f32(&o.position_ned_m),
                radius_m: o.influence_radius_m as f32,
            })
            .collect();
        let policy = if self.merge_obstacles {
            MergePolicy::Merge
        } else {
            MergePolicy::Refuse
        };
        let n = check_influence_spheres(&start, &target, &mut spheres, policy)
            .map_err(ScenarioErrorKind::Assumption)?;
        spheres.truncate(n);
        let k_o_max = self
            .obstacles
            .iter()
            .map(|o| o.k_o_m_s2)
            .fold(0.0, f64::max);
        Ok(spheres
            .into_iter()
            .map(|s| {
                // Each merged sphere keeps the largest k_o of the obstacles it holds.
                let k = self
                    .obstacles
                    .iter()
                    .filter(|o| s.contains(&to_f32(&o.position_ned_m)))
                    .map(|o| o.k_o_m_s2)
                    .fold(0.0, f64::max);
                (s, if k > 0.0 { k } else { k_o_max })
            })
            .collect())
    }

    /// ofcore's parameters for this scenario: the `[controller]` table's, with the fields the
    /// vehicle, the camera and the obstacles set ([`DERIVED`]).
    pub fn controller_params(&self) -> Result<ControllerParams<CAPACITY>, ScenarioErrorKind> {
        let c = &self.controller;
        let mut p = c.params;
        p.mass_kg = self.vehicle.mass_kg as f32;
        p.gravity_m_s2 = self.sim.gravity_m_s2 as f32;
        let j = self.vehicle.inertia_kg_m2;
        let r = &c.attitude_response;
        p.attitude_gains = ofcore::attitude_loop::AttitudeGains::from_response(
            &V3::from(j).cast::<f32>(),
            r.omega_n_rad_s as f32,
            r.zeta as f32,
        );
        p.attitude_gains.max_angle_error_rad = r.max_angle_error_rad as f32;
        p.command.max_thrust_n = self.vehicle.max_thrust_n as f32;
        p.affine.f_px = self.camera.f_px as f32;
        let start = V3::from(self.initial.position_ned_m);
        p.obstacles = [ObstacleParams::DISABLED; CAPACITY];
        for (slot, (sphere, k_o)) in p.obstacles.iter_mut().zip(self.influence_spheres()?) {
            let d0 = (sphere.center_ned_m.cast::<f64>() - start).norm();
            *slot = ObstacleParams {
                enabled: true,
                alpha: (f64::from(sphere.radius_m) / d0) as f32,
                k_o_m_s2: k_o as f32,
            };
        }
        p.validate().map_err(ScenarioErrorKind::Controller)?;
        Ok(p)
    }
}

fn to_f32(v: &[f64; 3]) -> ofcore::Vec3 {
    V3::from(*v).cast::<f32>()
}

/// The line (from 1) of byte `offset` of `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset).map_or(0, |t| t.matches('\n').count()) + 1
}

/// The line where `key` is set ([`line_of_key`]), else where its table is (a key inside an
/// inline table: `distortion = { model = "radtan", k9 = 1 }`).
fn line_of_key_or_table(text: &str, key: &str) -> Option<usize> {
    line_of_key(text, key).or_else(|| line_of_key(text, key.rsplit_once('.')?.0))
}

/// The line where the dotted `key` (`controller.k_p_m_s`) is set in `text`, when it is written
/// there as `name = ...` inside its table's section (or a dotted key of the root).
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let key = key.split('[').next().unwrap_or(key);
    let (table, name) = key.rsplit_once('.').unwrap_or(("", key));
    let mut section = String::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if let Some(h) = l.strip_prefix('[') {
            section = h
                .trim_start_matches('[')
                .trim_end_matches(']')
                .trim()
                .to_owned();
            continue;
        }
        let Some((k, _)) = l.split_once('=') else {
            continue;
        };
        let k = k.trim();
        let here = (section == table && k == name) || (section.is_empty() && k == key);
        if here {
            return Some(i + 1);
        }
    }
    None
}

/// The kind of a deserialisation error, from serde's message.
fn classify(message: &str) -> ScenarioErrorKind {
    if message.starts_with("unknown field") {
        ScenarioErrorKind::UnknownKey
    } else if message.starts_with("missing field") {
        ScenarioErrorKind::MissingKey
    } else {
        ScenarioErrorKind::WrongType(message.to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "name = \"t\"\n[initial]\nposition_ned_m = [20.0, 20.0, -20.0]\n";

    #[test]
    fn minimal_scenario_is_the_papers_defaults() {
        let s = Scenario::from_toml(MIN, "t.toml", &[]).unwrap();
        assert_eq!(s.controller.params.k_p_m_s, 2.5);
        // The scenario's controller is ofcore's paper parameters, but for what the vehicle sets.
        let p = s.controller_params().unwrap();
        assert_eq!(p.k_i, ofcore::controller::IntegralGain::PAPER);
        assert_eq!(p.validity, ofcore::controller::Validity::OURS);
        assert_eq!(s.controller_every(), 10);
        assert_eq!(s.camera_every(), 40);
    }

    #[test]
    fn a_missing_key_is_named_with_its_table() {
        let e = Scenario::from_toml("", "x.toml", &[]).unwrap_err();
        assert_eq!(e.kind, ScenarioErrorKind::MissingKey);
        assert_eq!(e.key.as_deref(), Some("name"), "{e}");
        let e = Scenario::from_toml("name = \"t\"\n[initial]\n", "x.toml", &[]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("initial.position_ned_m"), "{e}");
        assert!(
            e.to_string()
                .starts_with("x.toml: `initial.position_ned_m`: missing"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_the_file_the_key_and_the_reason() {
        let e = Scenario::from_toml(&format!("{MIN}bogus = 1\n"), "x.toml", &[]).unwrap_err();
        assert_eq!(e.kind, ScenarioErrorKind::UnknownKey);
        assert_eq!((e.key.as_deref(), e.line), (Some("initial.bogus"), Some(4)));
        assert!(
            e.to_string().starts_with("x.toml:4: `initial.bogus`"),
            "{e}"
        );
        // Inside an inline table serde reads whole (the lens's distortion, an internally
        // tagged enum): the key named, the line its table's.
        let lens = "[camera.lens]\nfx_px = 300.0\nfy_px = 300.0\ncx_px = 99.5\ncy_px = 99.5\n\
                    distortion = { model = \"radtan\", k1 = -0.1, k9 = 1.0 }\n";
        let e = Scenario::from_toml(&format!("{MIN}{lens}"), "x.toml", &[]).unwrap_err();
        assert_eq!(e.kind, ScenarioErrorKind::UnknownKey, "{e}");
        assert_eq!(
            (e.key.as_deref(), e.line),
            (Some("camera.lens.distortion.k9"), Some(9)),
            "{e}"
        );
        let set = |k: &str, v: &str| Scenario::from_toml(MIN, "x.toml", &overrides(&[(k, v)]));
        let e = set("sim.dt_s", "-1").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("sim.dt_s"));
        assert_eq!(e.origin, Origin::Override("sim.dt_s=-1".into()));
        let e = set("controller.rate_hz", "300").unwrap_err();
        assert!(
            matches!(e.kind, ScenarioErrorKind::Invalid(r) if r.contains("whole number")),
            "{e}"
        );
        let e = set("target.position_ned_m", "[0, 0, -1]").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("target.position_ned_m"));
        let e = set("controller.mode", "fly_to_the_moon").unwrap_err();
        assert!(
            matches!(&e.kind, ScenarioErrorKind::WrongType(m) if m.contains("unknown variant")),
            "{e}"
        );
        let e = set("controller.flow_bias.omega_rad_s", "-0.5").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("controller.flow_bias"));
        assert!(matches!(e.kind, ScenarioErrorKind::Controller(_)));
        let off = set("controller.flow_bias.omega_rad_s", "0").unwrap();
        assert_eq!(off.controller_params().unwrap().flow_bias.omega_rad_s, 0.0);
        // A field the vehicle sets is refused in [controller], naming where it is set.
        let e = set("controller.mass_kg", "50").unwrap_err();
        assert_eq!(
            e.kind,
            ScenarioErrorKind::Derived {
                set_by: "vehicle.mass_kg"
            }
        );
        // A type error in the file names the key and the line.
        let e = Scenario::from_toml(
            &format!("{MIN}[controller]\nk_p_m_s = \"2.5\"\n"),
            "y.toml",
            &[],
        )
        .unwrap_err();
        assert_eq!(
            (e.key.as_deref(), e.line),
            (Some("controller.k_p_m_s"), Some(5))
        );
        assert!(matches!(e.kind, ScenarioErrorKind::WrongType(_)), "{e}");
    }

    #[test]
    fn broken_assumptions_are_refused() {
        // An obstacle whose influence sphere holds the target (Assumption 2/4)
        let text = format!("{MIN}[[obstacles]]\nposition_ned_m = [0.0, 0.0, -0.3]\n");
        let e = Scenario::from_toml(&text, "a.toml", &[]).unwrap_err();
        assert!(matches!(e.kind, ScenarioErrorKind::Assumption(_)), "{e}");
        // Two intersecting spheres, refused unless merged
        let text = format!(
            "{MIN}[[obstacles]]\nposition_ned_m = [5.0, 5.0, -5.0]\n[[obstacles]]\nposition_ned_m = [5.5, 5.0, -5.0]\n"
        );
        let e = Scenario::from_toml(&text, "b.toml", &[]).unwrap_err();
        assert!(e.to_string().contains("Assumption 4"), "{e}");
        let s = Scenario::from_toml(&text, "b.toml", &overrides(&[("merge_obstacles", "true")]))
            .unwrap();
        let p = s.controller_params().unwrap();
        assert!(p.obstacles[0].enabled && !p.obstacles[1].enabled);
    }
}

#[cfg(test)]
mod round_trip {
    use super::*;

    #[test]
    fn a_scenario_serialises_back_to_itself() {
        let text = "name = \"t\"\n[initial]\nposition_ned_m = [4.0, 4.0, -20.0]\n[controller]\nmode = \"hover\"\nk_p_m_s = 3.0\n[controller.validity]\nmax_flow_1_s = 8.0\n";
        let s = Scenario::from_toml(text, "t.toml", &[]).unwrap();
        let again = toml::to_string(&s).unwrap();
        let back = Scenario::from_toml(&again, "again.toml", &[]).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.controller.params.validity.max_flow_1_s, 8.0);
    }

    /// A bound that is off (infinite) is written as `"inf"` in JSON (which has no infinity)
    /// and in TOML, and reads back as infinity from either, or from TOML's own `inf`.
    #[test]
    fn an_infinite_bound_serialises_back_to_itself() {
        let text = "name = \"t\"\n[initial]\nposition_ned_m = [4.0, 4.0, -20.0]\n[controller]\nmode = \"hover\"\n[controller.validity]\nmax_flow_innovation_1_s = inf\nmax_gate_reference_age_s = \"Infinity\"\n";
        let s = Scenario::from_toml(text, "t.toml", &[]).unwrap();
        let v = &s.controller.params.validity;
        assert_eq!(v.max_flow_innovation_1_s, f32::INFINITY);
        assert_eq!(v.max_gate_reference_age_s, f32::INFINITY);
        let json = serde_json::to_string(&s).unwrap();
        assert!(
            json.contains("\"max_flow_innovation_1_s\":\"inf\""),
            "{json}"
        );
        let back: Scenario = serde_json::from_str(&json).unwrap();
        assert_eq!(back, s);
        let again = toml::to_string(&s).unwrap();
        assert_eq!(Scenario::from_toml(&again, "again.toml", &[]).unwrap(), s);
        // Any other string is refused, naming what is expected.
        let bad = text.replace("\"Infinity\"", "\"huge\"");
        let e = Scenario::from_toml(&bad, "t.toml", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"inf\""), "{e}");
    }
}
