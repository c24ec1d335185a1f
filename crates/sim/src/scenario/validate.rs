//! A scenario's checks: every number finite and in range, the sampling rates whole numbers of
//! physics steps, counts within their limits, Assumptions 2 and 4, and ofcore's own checks of
//! the controller parameters.

use super::error::ScenarioErrorKind as K;
use super::{Scenario, CAPACITY};
use crate::sensors::flow::{pixel_noise_ok, PIXEL_NOISE_RANGE};
use crate::sensors::FlowSensorMode;
use crate::world::SKID_HEIGHT_M;

/// The shortest physics step, s (1 us: a 1 MHz integration, far finer than the rigid body needs).
pub const MIN_DT_S: f64 = 1e-6;

/// The shortest positive actuator lag, in physics steps: RK4's stability bound on a
/// first-order lag is `dt / tau < 2.785`; half a step keeps a margin of 1.4.
pub const MIN_LAG_STEPS: f64 = 0.5;

/// The most physics steps of a run (1e8: 28 hours of flight at 1 kHz).
pub const MAX_STEPS: f64 = 1e8;

/// The longest sensor latency, s (10: far beyond any camera pipeline; a latency queue holds a
/// sample per step of it).
pub const MAX_LATENCY_S: f64 = 10.0;

/// The most starts of a sweep (1e7: a 3162 x 3162 grid, an hour on 2 cores).
pub const MAX_SWEEP_STARTS: usize = 10_000_000;

/// The farthest a start may be from the origin, m (the loop's divergence limit).
pub const MAX_START_DISTANCE_M: f64 = 1e4;

/// The fastest start, m/s: the speed of sound, far beyond any VTOL (an RMAX cruises at 20 m/s);
/// a start at 1e300 m/s flew as a run diverged at 0 s instead of being refused.
pub const MAX_START_SPEED_M_S: f64 = 340.0;

/// A failed check: the key (dotted) and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// The key.
    pub key: Option<String>,
    /// What is wrong.
    pub kind: K,
}

fn at(key: &str, kind: K) -> Invalid {
    Invalid {
        key: Some(key.to_owned()),
        kind,
    }
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn pos(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

fn nonneg(x: f64) -> bool {
    x >= 0.0 && x.is_finite()
}

impl Scenario {
    /// Check ranges, the sampling rates, the counts and Assumptions 2 and 4.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.validate_start_and_target()?;
        self.validate_obstacles()?;
        self.validate_timing()?;
        self.vehicle
            .validate()
            .map_err(|e| at(&format!("vehicle.{}", e.key()), K::Vehicle(e)))?;
        self.validate_integrable()?;
        self.camera
            .validate()
            .map_err(|e| at(&format!("camera.{}", e.key()), K::Camera(e)))?;
        self.validate_noise()?;
        self.validate_sensing()?;
        self.validate_wind()?;
        self.validate_sweep()?;
        self.faults
            .validate()
            .map_err(|(key, reason)| at(key, K::Invalid(reason)))?;
        if self.faults.exposure_step_rate > 0.0 && !self.needs_vision() {
            return Err(at(
                "faults.exposure_step_rate",
                K::Invalid(
                    "an exposure step changes the rendered frames, and this scenario measures \
                     nothing from frames (flow mode, sensing.target and sensing.obstacles are \
                     not `vision`)",
                ),
            ));
        }
        self.controller_params().map(|_| ()).map_err(|kind| {
            let key = match &kind {
                K::Controller(e) => e.field().map(|f| format!("controller.{f}")),
                K::Assumption(_) => Some("obstacles".to_owned()),
                _ => Some("controller".to_owned()),
            };
            Invalid { key, kind }
        })
    }

    fn validate_start_and_target(&self) -> Result<(), Invalid> {
        let i = &self.initial;
        for (key, v) in [
            ("initial.position_ned_m", &i.position_ned_m),
            ("initial.velocity_ned_m_s", &i.velocity_ned_m_s),
            ("initial.attitude_rpy_rad", &i.attitude_rpy_rad),
        ] {
            if !finite3(v) {
                return Err(at(key, K::Invalid("values must be finite")));
            }
        }
        let distance = i.position_ned_m.iter().map(|x| x * x).sum::<f64>().sqrt();
        if distance >= MAX_START_DISTANCE_M {
            return Err(at(
                "initial.position_ned_m",
                K::Invalid("the start must be within 1e4 m of the origin (the divergence limit)"),
            ));
        }
        let speed = i.velocity_ned_m_s.iter().map(|x| x * x).sum::<f64>().sqrt();
        if speed >= MAX_START_SPEED_M_S {
            return Err(at(
                "initial.velocity_ned_m_s",
                K::Invalid("the start's speed must be below 340 m/s (the speed of sound)"),
            ));
        }
        if -i.position_ned_m[2] <= SKID_HEIGHT_M {
            return Err(at(
                "initial.position_ned_m",
                K::Invalid("start must be above the skid height (0.2 m): z < -0.2"),
            ));
        }
        if i.attitude_rpy_rad[0].abs() >= 1.2 || i.attitude_rpy_rad[1].abs() >= 1.2 {
            return Err(at(
                "initial.attitude_rpy_rad",
                K::Invalid("roll and pitch must be below 1.2 rad"),
            ));
        }
        let t = &self.target.position_ned_m;
        if !finite3(t) || t[2] != 0.0 {
            return Err(at(
                "target.position_ned_m",
                K::Invalid("the target sits on the ground: z must be 0"),
            ));
        }
        Ok(())
    }

    fn validate_sensing(&self) -> Result<(), Invalid> {
        use crate::render::PadKind;
        use crate::sensors::vision::Source;
        let c = self.sensing.min_target_confidence;
        if !(0.0..=1.0).contains(&c) {
            return Err(at(
                "sensing.min_target_confidence",
                K::Invalid("a confidence is 0 to 1"),
            ));
        }
        if self.sensing.pad_corner_window_px > super::sensing::MAX_PAD_CORNER_WINDOW_PX {
            return Err(at(
                "sensing.pad_corner_window_px",
                K::Invalid("0 (sized to the marker) or a fixed window of 1 to 20 px"),
            ));
        }
        if self.sensing.target == Source::Vision && self.pad() == PadKind::None {
            return Err(at(
                "target.pad",
                K::Invalid("a target sensed from the frames needs a pad to see (nested_aruco)"),
            ));
        }
        Ok(())
    }

    fn validate_obstacles(&self) -> Result<(), Invalid> {
        if self.obstacles.len() > CAPACITY {
            return Err(at("obstacles", K::TooMany { limit: CAPACITY }));
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            let ok = finite3(&o.position_ned_m)
                && o.collision_radius_m >= 0.0
                && o.influence_radius_m > o.collision_radius_m
                && o.influence_radius_m.is_finite()
                && o.k_o_m_s2 >= 0.0
                && o.k_o_m_s2.is_finite();
            if !ok {
                return Err(at(
                    &format!("obstacles[{k}]"),
                    K::Invalid(
                        "needs a finite position, 0 <= collision radius < influence radius, k_o >= 0",
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The actuators' lags are integrated with the rigid body by RK4 at `sim.dt_s`, which is
    /// unstable for a lag shorter than `dt_s / 2.785` (0.3 ms at 1 kHz diverges at once): a
    /// positive time constant must be at least [`MIN_LAG_STEPS`] steps; 0 is an instant
    /// actuator. The quadratic drag likewise: its rate `2 k |v| / m` at the fastest start
    /// ([`MAX_START_SPEED_M_S`]) at most `1 / MIN_LAG_STEPS` per step (1e300 diverged at once).
    fn validate_integrable(&self) -> Result<(), Invalid> {
        let v = &self.vehicle;
        for (key, tau) in [
            ("vehicle.thrust_time_constant_s", v.thrust_time_constant_s),
            ("vehicle.torque_time_constant_s", v.torque_time_constant_s),
        ] {
            if tau > 0.0 && tau < MIN_LAG_STEPS * self.sim.dt_s {
                return Err(at(
                    key,
                    K::Invalid(
                        "a positive time constant must be at least half of sim.dt_s (RK4 \
                         diverges below it): 0 makes the actuator instant, or shorten sim.dt_s",
                    ),
                ));
            }
        }
        // The drag's rate, 2 k |v| / m at the fastest start, within the same bound.
        let drag_rate = 2.0 * v.drag_n_per_m2_s2 * MAX_START_SPEED_M_S / v.mass_kg;
        if drag_rate * self.sim.dt_s > 1.0 / MIN_LAG_STEPS {
            return Err(at(
                "vehicle.drag_n_per_m2_s2",
                K::Invalid(
                    "the drag must be integrable by RK4 at sim.dt_s up to 340 m/s: below \
                     mass_kg / (340 m/s dt_s) (276 at 1 kHz for 94 kg; 0.37 is an RMAX's)",
                ),
            ));
        }
        Ok(())
    }

    fn validate_timing(&self) -> Result<(), Invalid> {
        let c = &self.controller;
        for (key, v) in [
            ("controller.rate_hz", c.rate_hz),
            (
                "controller.attitude_response.omega_n_rad_s",
                c.attitude_response.omega_n_rad_s,
            ),
            (
                "controller.attitude_response.zeta",
                c.attitude_response.zeta,
            ),
            (
                "controller.attitude_response.max_angle_error_rad",
                c.attitude_response.max_angle_error_rad,
            ),
            ("sim.t_max_s", self.sim.t_max_s),
            ("sim.gravity_m_s2", self.sim.gravity_m_s2),
        ] {
            if !pos(v) {
                return Err(at(key, K::Invalid("must be a positive finite number")));
            }
        }
        if !(self.sim.dt_s >= MIN_DT_S && self.sim.dt_s.is_finite()) {
            return Err(at(
                "sim.dt_s",
                K::Invalid("must be at least 1e-6 s and finite"),
            ));
        }
        if self.sim.t_max_s / self.sim.dt_s > MAX_STEPS {
            return Err(at(
                "sim.t_max_s",
                K::Invalid("t_max_s / dt_s is above the 1e8 steps a run may take"),
            ));
        }
        self.steps_per("controller.rate_hz", c.rate_hz)?;
        self.steps_per("camera.rate_hz", self.camera.rate_hz)?;
        Ok(())
    }

    fn steps_per(&self, key: &str, rate_hz: f64) -> Result<usize, Invalid> {
        let n = 1.0 / (rate_hz * self.sim.dt_s);
        if !(0.999..=MAX_STEPS).contains(&n) || (n - n.round()).abs() > 1e-6 * n {
            return Err(at(
                key,
                K::Invalid("1 / (rate * sim.dt_s) must be a whole number of steps, at least 1"),
            ));
        }
        Ok(n.round() as usize)
    }

    fn validate_noise(&self) -> Result<(), Invalid> {
        for (key, v) in [
            ("latency.imu_s", self.latency.imu_s),
            ("latency.flow_s", self.latency.flow_s),
            ("latency.target_s", self.latency.target_s),
            ("latency.jitter_s", self.latency.jitter_s),
            ("latency.drop_late_s", self.latency.drop_late_s),
            ("imu.attitude_noise_rad", self.imu.attitude_noise_rad),
            ("imu.gyro_noise_rad_s", self.imu.gyro_noise_rad_s),
            ("imu.gyro_bias_sigma_rad_s", self.imu.gyro_bias_sigma_rad_s),
            ("detection.target_noise_px", self.detection.target_noise_px),
            (
                "detection.obstacle_bearing_noise_rad",
                self.detection.obstacle_bearing_noise_rad,
            ),
            (
                "detection.obstacle_flow_noise_1_s",
                self.detection.obstacle_flow_noise_1_s,
            ),
            ("sim.log_every_s", self.sim.log_every_s),
        ] {
            if !nonneg(v) {
                return Err(at(key, K::Invalid("must be a non-negative finite number")));
            }
        }
        for (key, v) in [
            ("latency.imu_s", self.latency.imu_s),
            ("latency.flow_s", self.latency.flow_s),
            ("latency.target_s", self.latency.target_s),
            ("latency.jitter_s", self.latency.jitter_s),
            ("latency.drop_late_s", self.latency.drop_late_s),
        ] {
            if v > MAX_LATENCY_S {
                return Err(at(key, K::Invalid("must be at most 10 s")));
            }
        }
        let l = &self.latency;
        if l.drop_late_s > 0.0 && l.drop_late_s < l.flow_s.max(l.target_s) {
            return Err(at(
                "latency.drop_late_s",
                K::Invalid("must be 0 (never drop) or at least latency.flow_s and latency.target_s: every frame would be dropped"),
            ));
        }
        match &self.flow {
            FlowSensorMode::Vision { pixel_noise, .. } if !pixel_noise_ok(*pixel_noise) => {
                Err(at("flow.pixel_noise", K::Invalid(PIXEL_NOISE_RANGE)))
            }
            FlowSensorMode::Noisy {
                paper_f_px,
                paper_frame_dt_s,
                ..
            } if !(pos(*paper_f_px) && pos(*paper_frame_dt_s)) => Err(at(
                "flow",
                K::Invalid("paper_f_px and paper_frame_dt_s must be positive"),
            )),
            _ => Ok(()),
        }
    }

    /// Wind acts on the vehicle through the drag only: wind without drag would silently do
    /// nothing, and is refused.
    fn validate_wind(&self) -> Result<(), Invalid> {
        let w = &self.wind;
        if !finite3(&w.steady_ned_m_s) {
            return Err(at(
                "wind.steady_ned_m_s",
                K::Invalid("values must be finite"),
            ));
        }
        if !nonneg(w.gust_sigma_m_s) {
            return Err(at(
                "wind.gust_sigma_m_s",
                K::Invalid("must be a non-negative finite number"),
            ));
        }
        if w.gust_sigma_m_s > 0.0 && !pos(w.gust_time_constant_s) {
            return Err(at(
                "wind.gust_time_constant_s",
                K::Invalid("gusts need a positive finite correlation time"),
            ));
        }
        let windy = w.gust_sigma_m_s > 0.0 || w.steady_ned_m_s.iter().any(|x| *x != 0.0);
        if windy && self.vehicle.drag_n_per_m2_s2 <= 0.0 {
            return Err(at(
                "vehicle.drag_n_per_m2_s2",
                K::Invalid(
                    "wind acts through the drag: set it (the RMAX's estimate is 0.37 N/(m/s)^2, 0.5 rho Cd A with rho 1.225 kg/m^3, Cd 1, A 0.6 m^2)",
                ),
            ));
        }
        Ok(())
    }

    fn validate_sweep(&self) -> Result<(), Invalid> {
        let Some(s) = &self.sweep else {
            return Ok(());
        };
        let finite = [s.x_m.min, s.x_m.max, s.y_m.min, s.y_m.max]
            .iter()
            .all(|x| x.is_finite());
        if !finite || s.x_m.count == 0 || s.y_m.count == 0 {
            return Err(at(
                "sweep",
                K::Invalid("axis bounds must be finite and counts at least 1"),
            ));
        }
        let starts = s.x_m.count.checked_mul(s.y_m.count);
        if starts.is_none_or(|n| n > MAX_SWEEP_STARTS) {
            return Err(at(
                "sweep",
                K::TooMany {
                    limit: MAX_SWEEP_STARTS,
                },
            ));
        }
        if !pos(s.altitude_m) || s.altitude_m <= SKID_HEIGHT_M {
            return Err(at(
                "sweep.altitude_m",
                K::Invalid("must be above the skid height (0.2 m) and finite"),
            ));
        }
        Ok(())
    }
}
