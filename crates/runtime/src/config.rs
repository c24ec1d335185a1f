//! The runtime's configuration: one TOML file, every key optional except what names the link
//! and the camera, unknown keys refused, every number checked with the key in the error.
//!
//! ```toml
//! [link]
//! url = "udpout:127.0.0.1:14540"   # the mavlink crate's address: udpin/udpout/tcpin/tcpout/serial
//! [camera]
//! source = "stream:127.0.0.1:5600" # stream:HOST:PORT (ofsitl's frame stream), folder:PATH,
//!                                  # device:N, file:PATH, gst:PIPELINE (OpenCV VideoCapture)
//! f_px = 300.0
//! [controller]                     # ofcore's ControllerParams, as in a scenario
//! k_p_m_s = 2.5
//! ```

use ofcore::controller::ControllerParams;
use ofcore::obstacle_avoidance::DEFAULT_OBSTACLE_CAPACITY;
use serde::Deserialize;
use std::fmt;
use std::path::Path;

/// The largest configuration file, bytes.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The largest hover thrust, N (1e7: a 1000 t vehicle; the thrust goes to ofcore in f32, where
/// 1e300 is infinite).
pub const MAX_HOVER_THRUST_N: f64 = 1e7;

/// The MAVLink link to the autopilot.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// The mavlink crate's address (`udpout:127.0.0.1:14540`, `serial:/dev/ttyS1:921600`).
    pub url: String,
    /// Our system id. Ours: 1 (the vehicle's, as a companion computer).
    #[serde(default = "one")]
    pub system_id: u8,
    /// Our component id. Ours: 191 (MAV_COMP_ID_ONBOARD_COMPUTER).
    #[serde(default = "companion")]
    pub component_id: u8,
    /// The autopilot's system id: where setpoints go, and the only system whose messages are
    /// read. Ours: 1.
    #[serde(default = "one")]
    pub target_system: u8,
    /// The autopilot's component id (likewise). Ours: 1 (MAV_COMP_ID_AUTOPILOT1).
    #[serde(default = "one")]
    pub target_component: u8,
}

fn one() -> u8 {
    1
}
fn companion() -> u8 {
    191
}

/// The camera.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Where frames come from (module doc).
    pub source: String,
    /// Focal length, px (the pinhole the estimators measure in).
    pub f_px: f64,
    /// Side of the central section the flow is estimated on, px. Paper: 200.
    #[serde(default = "section")]
    pub section_px: u32,
    /// Time from exposure to the frame's arrival, s, for sources stamped on our clock
    /// (VideoCapture, folders: their exposure is arrival minus this, mapped to the autopilot's
    /// clock through TIMESYNC; the frame stream carries the autopilot's exposure time itself).
    /// Ours: 0.03.
    #[serde(default = "capture_delay")]
    pub capture_delay_s: f64,
}

fn section() -> u32 {
    200
}
fn capture_delay() -> f64 {
    0.03
}

/// Thrust in N to MAVLink's normalised thrust.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thrust {
    /// The thrust that holds the vehicle in hover, N. Ours: the RMAX's weight, 94 kg x g.
    pub hover_thrust_n: f64,
    /// The normalised thrust (0-1) that holds it in hover (PX4's `MPC_THR_HOVER`). Ours: 0.5.
    pub hover_normalized: f64,
}

impl Default for Thrust {
    fn default() -> Self {
        Self {
            hover_thrust_n: 94.0 * 9.80665,
            hover_normalized: 0.5,
        }
    }
}

/// The watchdogs and the envelope.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Safety {
    /// No frame for this long: hover, s. Ours: 0.25 (six frames at 25 Hz).
    pub frame_timeout_s: f64,
    /// No IMU (attitude) for this long: hover, s. Ours: 0.1.
    pub imu_timeout_s: f64,
    /// No heartbeat from the autopilot for this long: the link is lost, s. Ours: 1.5
    /// (MAVLink's three missed 1 Hz heartbeats, less margin).
    pub link_timeout_s: f64,
    /// This many failed flow estimates in a row: hover. Those ofcore flies through on the
    /// target's flow (its `Status::flow_from_target`, over the pad) do not count: the count
    /// restarts at each step that flies it. Ours: 100 (4 s at 25 Hz: ofcore's own loss of
    /// flow, its hold and its 2 s climb, comes first; near the ground the pad fills the
    /// section for about 2 s, which ofcore flies through).
    pub max_failed_estimates: u32,
    /// How long a hover lasts before the runtime asks the autopilot to land and hands it back,
    /// s. Ours: 3.
    pub hover_then_land_s: f64,
    /// Highest altitude above the start's ground (from LOCAL_POSITION_NED when the autopilot
    /// sends it), m. Ours: 40.
    pub max_altitude_m: f64,
    /// Highest speed (same source), m/s. Ours: 8.
    pub max_speed_m_s: f64,
    /// Stream a priming setpoint (the vehicle's attitude at hover thrust) while armed outside
    /// OFFBOARD with every input live, so that PX4 takes the switch to OFFBOARD (the safety
    /// module's Standby).
    /// Ours: false (nothing outside OFFBOARD; ArduPilot's GUIDED needs no priming).
    pub prime_offboard: bool,
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            frame_timeout_s: 0.25,
            imu_timeout_s: 0.1,
            link_timeout_s: 1.5,
            max_failed_estimates: 100,
            hover_then_land_s: 3.0,
            max_altitude_m: 40.0,
            max_speed_m_s: 8.0,
            prime_offboard: false,
        }
    }
}

/// The vision layer.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vision {
    /// The estimator (`ofvision` names: klt, lk, ecc, lk-ecc, harris-rigid). Ours: klt. (The
    /// obstacles are sensed when a `controller.obstacles` slot is enabled.)
    pub estimator: String,
    /// OpenCV's worker threads for the vision (0: OpenCV's choice, every core). Ours: 1, the
    /// measured latency's (README): on a companion computer the other cores serve the camera,
    /// the link and the logs.
    pub opencv_threads: u32,
    /// Parameters over the estimator's defaults, by ofvision's names (`[vision.estimator_params]`
    /// `max_corners = 120`, as `flow-bench --param` and a scenario's `flow.estimator_params`).
    /// Ours: none.
    pub estimator_params: std::collections::BTreeMap<String, f64>,
}

impl Default for Vision {
    fn default() -> Self {
        Self {
            estimator: "klt".into(),
            opencv_threads: 1,
            estimator_params: std::collections::BTreeMap::new(),
        }
    }
}

impl Vision {
    /// The estimator, built with its parameters; the key and the reason when a name is not an
    /// estimator or a parameter, or a value is out of its range.
    pub fn build(&self) -> Result<Box<dyn ofvision::AffineEstimator>, (String, String)> {
        let kind: ofvision::EstimatorKind =
            self.estimator
                .parse()
                .map_err(|e: ofvision::estimators::UnknownEstimator| {
                    ("vision.estimator".to_owned(), e.to_string())
                })?;
        let key = |name: &str| format!("vision.estimator_params.{name}");
        let tuning = self
            .estimator_params
            .iter()
            .try_fold(ofvision::estimators::Tuning::new(), |t, (k, v)| {
                t.set(k, *v)
            })
            .map_err(|e| (key(&e.0), e.to_string()))?;
        kind.build_tuned(&tuning).map_err(|e| match e {
            ofvision::EstimateError::BadParameter(p) => (
                key(p.name),
                format!("must be {} (is {})", p.allowed, p.value),
            ),
            e => ("vision.estimator".to_owned(), e.to_string()),
        })
    }
}

/// Everything.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuntimeConfig {
    /// The link.
    pub link: Link,
    /// The camera.
    pub camera: Camera,
    /// Controller rate, Hz, 1 to 1000. Ours: 100.
    #[serde(default = "rate")]
    pub rate_hz: f64,
    /// The controller's parameters (ofcore's names; the paper's for what is absent).
    #[serde(default)]
    pub controller: ControllerParams<DEFAULT_OBSTACLE_CAPACITY>,
    /// The thrust mapping.
    #[serde(default)]
    pub thrust: Thrust,
    /// Watchdogs and envelope.
    #[serde(default)]
    pub safety: Safety,
    /// The vision layer.
    #[serde(default)]
    pub vision: Vision,
}

fn rate() -> f64 {
    100.0
}

/// Why a configuration is refused.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file.
    pub file: String,
    /// The line in the file, from 1, when known.
    pub line: Option<usize>,
    /// The key, dotted (`safety.max_speed_m_s`), when one is at fault.
    pub key: Option<String>,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": {k}")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for ConfigError {}

/// Parse `text`; on error the dotted key at fault (a missing key named under its table), the
/// line (from 1) where toml saw it, and the reason.
fn parse(text: &str) -> Result<RuntimeConfig, (Option<String>, Option<usize>, String)> {
    ofio::toml_input::parse_toml(text).map_err(|e| (e.key, e.line, e.reason))
}

impl RuntimeConfig {
    /// Read and check a configuration file (a regular file of at most [`MAX_CONFIG_BYTES`]).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = ofio::input::read_text(path, MAX_CONFIG_BYTES).map_err(|e| ConfigError {
            file: file.clone(),
            line: None,
            key: None,
            reason: e.reason(),
        })?;
        Self::from_toml(&text, &file)
    }

    /// Parse and check a configuration; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        let c: Self = parse(text).map_err(|(key, line, reason)| ConfigError {
            file: file.into(),
            line,
            key,
            reason,
        })?;
        c.check().map_err(|(key, reason)| ConfigError {
            file: file.into(),
            line: None,
            key: Some(key.into()),
            reason: reason.into(),
        })?;
        c.vision.build().map_err(|(key, reason)| ConfigError {
            file: file.into(),
            line: None,
            key: Some(key),
            reason,
        })?;
        Ok(c)
    }

    /// The checks of every value (the key at fault and why); [`crate::Runtime::start`] runs
    /// them again on a configuration built or changed in code.
    pub(crate) fn check(&self) -> Result<(), (&'static str, &'static str)> {
        let pos = |x: f64| x > 0.0 && x.is_finite();
        let s = &self.safety;
        if !ofio::image::FOCAL_LENGTH_RANGE_PX.contains(&self.camera.f_px) {
            return Err(("camera.f_px", "must be 1 to 1e6 px"));
        }
        if self.thrust.hover_thrust_n > MAX_HOVER_THRUST_N {
            return Err(("thrust.hover_thrust_n", "must be at most 1e7 N"));
        }
        let positive = [
            (self.thrust.hover_thrust_n, "thrust.hover_thrust_n"),
            (s.frame_timeout_s, "safety.frame_timeout_s"),
            (s.imu_timeout_s, "safety.imu_timeout_s"),
            (s.link_timeout_s, "safety.link_timeout_s"),
            (s.hover_then_land_s, "safety.hover_then_land_s"),
            (s.max_altitude_m, "safety.max_altitude_m"),
            (s.max_speed_m_s, "safety.max_speed_m_s"),
        ];
        if let Some((_, key)) = positive.iter().find(|(x, _)| !pos(*x)) {
            return Err((key, "must be a positive finite number"));
        }
        self.check_ranges()?;
        self.controller.validate().map_err(|e| {
            (
                e.field().unwrap_or("controller"),
                "refused by ofcore's validation",
            )
        })
    }

    fn check_ranges(&self) -> Result<(), (&'static str, &'static str)> {
        let c = &self.camera;
        let checks = [
            (
                c.section_px >= 16,
                "camera.section_px",
                "must be at least 16 px",
            ),
            (
                c.capture_delay_s >= 0.0 && c.capture_delay_s < 1.0,
                "camera.capture_delay_s",
                "must be in [0, 1) s",
            ),
            (
                (1.0..=1000.0).contains(&self.rate_hz),
                "rate_hz",
                "must be 1 to 1000 Hz",
            ),
            (
                self.thrust.hover_normalized > 0.0 && self.thrust.hover_normalized < 1.0,
                "thrust.hover_normalized",
                "must be in (0, 1)",
            ),
            (
                self.safety.max_failed_estimates >= 1,
                "safety.max_failed_estimates",
                "must be at least 1",
            ),
            (
                self.vision
                    .estimator
                    .parse::<ofvision::EstimatorKind>()
                    .is_ok(),
                "vision.estimator",
                "names no ofvision estimator (klt, lk, ecc, lk-ecc, harris-rigid)",
            ),
            (
                self.vision.opencv_threads <= 256,
                "vision.opencv_threads",
                "must be at most 256 (0: OpenCV's choice)",
            ),
        ];
        match checks.iter().find(|(ok, _, _)| !ok) {
            Some((_, key, why)) => Err((key, why)),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[link]\nurl = \"udpout:127.0.0.1:14540\"\n[camera]\nsource = \"stream:127.0.0.1:5600\"\nf_px = 300.0\n";

    #[test]
    fn a_minimal_file_takes_our_defaults_and_bad_values_name_their_key() {
        let c = RuntimeConfig::from_toml(MINIMAL, "rt.toml").unwrap_or_else(|e| {
            unreachable!("{e}");
        });
        assert_eq!(c.rate_hz, 100.0);
        assert_eq!(c.vision.estimator, "klt");
        assert_eq!(c.controller, ControllerParams::paper());
        for (extra, key) in [
            ("rate_hz = -1.0\n", "rate_hz"),
            // Its period would overflow a Duration (it panicked the runtime's loop).
            ("rate_hz = 1e-300\n", "rate_hz"),
            (
                "[thrust]\nhover_normalized = 1.5\n",
                "thrust.hover_normalized",
            ),
            ("[safety]\nimu_timeout_s = nan\n", "safety.imu_timeout_s"),
            (
                "[thrust]\nhover_thrust_n = 1e300\n",
                "thrust.hover_thrust_n",
            ),
            ("[vision]\nestimator = \"magic\"\n", "vision.estimator"),
            (
                "[vision.estimator_params]\nmax_corner = 9\n",
                "vision.estimator_params.max_corner",
            ),
            (
                "[vision.estimator_params]\nlk_window_px = 1\n",
                "vision.estimator_params.lk_window_px",
            ),
            (
                "[vision]\nopencv_threads = 100000\n",
                "vision.opencv_threads",
            ),
            (
                "[[controller.obstacles]]\nenabled = true\nalpha = 1.5\nk_o_m_s2 = 21.0\n",
                "obstacles",
            ),
            ("[controller]\nk_p_m_s = 0.0\n", "k_p_m_s"),
        ] {
            let text = if extra.starts_with('[') {
                format!("{MINIMAL}{extra}")
            } else {
                format!("{extra}{MINIMAL}")
            };
            let e = RuntimeConfig::from_toml(&text, "rt.toml").err();
            assert_eq!(e.and_then(|e| e.key), Some(key.to_owned()), "{extra}");
        }
        let e = RuntimeConfig::from_toml(&format!("{MINIMAL}bogus = 1\n"), "rt.toml").err();
        assert!(e.is_some_and(|e| e.reason.contains("bogus")));
        // A focal length outside 1 to 1e6 px (1e300 is infinite in ofcore's f32).
        for f in ["1e300", "1e-300", "0.5"] {
            let text = MINIMAL.replace("f_px = 300.0", &format!("f_px = {f}"));
            let e = RuntimeConfig::from_toml(&text, "rt.toml").err();
            assert_eq!(e.and_then(|e| e.key), Some("camera.f_px".to_owned()), "{f}");
        }
    }

    #[test]
    fn parse_errors_name_the_line_and_the_key() {
        let err = |text: &str| match RuntimeConfig::from_toml(text, "rt.toml") {
            Ok(_) => unreachable!("accepted: {text}"),
            Err(e) => e,
        };
        let e = err("");
        assert_eq!(e.key.as_deref(), Some("link"), "{e}");
        let e = err(&MINIMAL.replace("source", "sauce"));
        assert!(e.to_string().contains("camera"), "{e}");
        let e = err(&format!("{MINIMAL}[thrust]\nhover_normalized = \"half\"\n"));
        assert_eq!(e.key.as_deref(), Some("thrust.hover_normalized"), "{e}");
        assert_eq!(e.line, Some(MINIMAL.lines().count() + 2), "{e}");
        let e = err(&format!("{MINIMAL}[thrust\n"));
        assert_eq!(e.line, Some(MINIMAL.lines().count() + 1), "{e}");
        assert!(e
            .to_string()
            .starts_with(&format!("rt.toml:{}: ", e.line.unwrap_or(0))));
    }
}
