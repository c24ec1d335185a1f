//! The one controller a firmware loop calls every step (the paper's Fig. 3 minus the vehicle).
//!
//! ```text
//! measurements ──► validation / hold ──► flow (eq 28 + low-pass, or given) ─ bias ──┐
//!                                        target bearing R p ─► bias observer ───────┼─► law of the mode ─► u
//!                                        obstacle gamma_i (eq 13/18) ────────┘   (9) (13) (18) (29)
//! u ──► command mapping (22) ──► thrust T, (phi_c, theta_c, psi_c) ──► attitude loop (23) ──► torque
//! ```
//!
//! The laws fly on the flow less the estimate of [`crate::flow_bias_observer`] (ours, not the
//! paper's): the part of a constant flow bias across the line of sight, observed from the target
//! bearing's kinematics. `flow_bias: FlowBiasObserverParams::DISABLED` flies the paper's law on
//! the measured flow.
//!
//! An affine flow sample is derotated by eq (28) with the IMU of its own frames when it carries
//! one ([`FrameImu`], also ours), else with this step's attitude and rates (the paper's reading,
//! exact only when the sample is used the moment its frames are taken).
//!
//! A PX4-style pure struct: [`Controller::new`] with validated [`ControllerParams`],
//! [`Controller::update`] once per step with the [`Measurements`] of that step, the [`Mode`] and
//! the time since the previous call; [`Controller::reset`] before a new flight. No I/O, no clock,
//! no allocation, no panic.
//!
//! `update` is a pipeline of stages, each a module with its own tests, in this order (the order
//! matters: each stage sees what the earlier ones decided):
//!
//! | stage | module | what |
//! |---|---|---|
//! | time step | here | a `dt_s` outside `(0, max_dt_s]` integrates nothing ([`Status::bad_dt`]) |
//! | IMU | `imu_stage` | attitude and rates, validated and held |
//! | delay | `delay_stage` | the last step remembered (its thrust, attitude, flow) for [`crate::delay_prediction`]; `1/d` propagated |
//! | height | `height_stage` | the measured height validated, held between frames, and its rate ([`crate::height_flow`]) |
//! | flow | `flow_stage` (with `flow_derotation`, `flow_gates`, `delay_stage`) | eq (28) with the sample's own IMU, validity bounds, stuck sensor, the sample's age checked and the sample predicted to the present, innovation gate, the low-pass filter, the hold |
//! | target | `target_stage` (with `delay_stage`) | `R p` with the attitude of its exposure, predicted to the present, held; the `k_I` latch |
//! | bias | [`crate::flow_bias_observer`] | the flow less the bias estimate |
//! | obstacles | `obstacle_stage` | the `gamma_i` integrators and the repulsion |
//! | law | `law` | the mode's law or its fallback, `k_P` scaled down near the ground when the flow is late ([`DelayCompensation::max_gain_age`]) |
//! | output | `output_guard` | eq (22), eq (23), and the guard that every output is finite |
//!
//! # What the controller does with missing or invalid measurements
//!
//! Every measurement may be absent (`None`, [`FlowSample::Missing`]) or invalid: a NaN or
//! infinite component, a zero bearing, a flow above `validity.max_flow_1_s`, a rate above
//! `validity.max_rate_rad_s`, a flow quality below `validity.min_flow_quality`, an affine sample
//! that eq (28) refuses, a flow sample farther than `validity.max_flow_innovation_1_s` from the
//! filtered flow (an outlier: [`Status::flow_gated`]; after `validity.gate_reopen_after` refusals in
//! a row, or when the filtered flow is older than `validity.max_gate_reference_age_s`, the
//! filter restarts on the new sample), a flow sample repeated bit for bit
//! `validity.max_identical_flow_samples` times (a stuck sensor: [`Status::flow_stuck`]), a flow
//! sample or bearing whose age ([`Measurements::flow_age_s`], [`Measurements::target_age_s`]) is
//! not a number in `[0, delay.max_age_s]`, reaches beyond the remembered steps, or is older than
//! the last one taken (out of order: [`Status::late_refused`]). Invalid is treated as absent and
//! counted in [`Status`]. Then:
//!
//! | signal | within its hold time | after the hold time (or never seen) |
//! |---|---|---|
//! | attitude | last valid attitude | **level hover**: level setpoint at hover thrust, torque from rate damping only ([`Fallback::NoAttitude`]) |
//! | body rates | last valid rates | rates taken as zero in eq (23); affine flow samples without their [`FrameImu`] refused (they cannot be derotated) |
//! | flow | last filtered flow | **climb, then level hover**: `u = -m (g + a) e_z` for `no_flow.climb_s`, then `-m g e_z`: a descent it can no longer measure is arrested, then the vehicle coasts; [`Fallback::NoFlow`]. Below `no_flow.hold_below_m` of measured height ([`Measurements::height_m`], the pad's) the flow is held instead for as long as that height is: no climb in the last decimetres; a held flow older than the last height (a frame whose flow was refused while the pad was seen) takes its vertical component from the height's rate, `w_z = d(ln h)/dt` ([`crate::height_flow`], [`Status::flow_z_from_height`]), so that a held flow that read a climb does not fly a fall as one. Below `no_flow.from_target_below_m` (5 m by default) a flow refused or lost while the target is seen is replaced by the target's, `w_xy = q_dot + w_z q` ([`crate::target_flow`], [`Status::flow_from_target`]): no fallback while the target and its height are measured |
//! | target | last NED direction `R p` | **brake to hover and climb to search**: `u = -m g e_z + m k_P (w - c e_z)` drives `v` to zero horizontally and the height up by `c = target_search.climb_flow_1_s` a second for `target_search.climb_s`, widening the view until the target is back, then `u = -m g e_z + m k_P w` ([`Fallback::NoTarget`], [`TargetSearch`]); the climb's time is a budget that tracking earns back a second for a second, so that glimpses of the target do not re-arm it |
//! | obstacle `i` | `gamma_i` frozen, last NED direction repels | no repulsion from it |
//! | height (constant flow) | — | flow damping holds the vertical speed at zero |
//!
//! A `dt_s` that is not a positive number up to `validity.max_dt_s` integrates nothing, ages
//! nothing, and is flagged ([`Status::bad_dt`]). The outputs are finite whatever the inputs (property-tested); a
//! last check replaces any non-finite output by the level-hover command and flags
//! [`Status::internal_fault`] (never seen in tests).

mod delay_stage;
mod flow_derotation;
mod flow_gates;
mod flow_stage;
mod height_stage;
mod hold;
mod imu_stage;
mod law;
mod measurements;
mod obstacle_stage;
mod output_guard;
mod params;
#[cfg(feature = "serde")]
mod params_serde;
mod search_budget;
mod status;
mod target_stage;

pub use measurements::{FlowSample, FrameImu, Measurements, Mode};
pub use params::{
    ControllerParams, DelayCompensation, HoldTimes, IntegralGain, NoFlowFallback, ParamError,
    TargetSearch, Validity, MAX_FLOW_BIAS_OMEGA_RAD_S, MAX_LAW_FORCE_N, MAX_LAW_TORQUE_NM,
};
pub use status::{Fallback, Output, SignalStatus, Status};

use crate::constant_flow::ConstantFlow;
use crate::flow_bias_observer::FlowBiasObserver;
use crate::obstacle_avoidance::{ObstacleAvoidance, DEFAULT_OBSTACLE_CAPACITY};
use crate::target_flow::TargetFlow;
use delay_stage::{DelayStage, PreviousStep};
use flow_stage::FlowStage;
use height_stage::HeightStage;
use imu_stage::ImuStage;
use law::LawInputs;
use search_budget::SearchBudget;
use target_stage::TargetStage;

/// The controller. `N` obstacle slots (default [`DEFAULT_OBSTACLE_CAPACITY`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    params: ControllerParams<N>,
    imu: ImuStage,
    flow: FlowStage,
    target: TargetStage,
    flow_bias: FlowBiasObserver,
    obstacles: ObstacleAvoidance<N>,
    constant_flow: ConstantFlow,
    /// How long the target search may still climb.
    search: SearchBudget,
    delay: DelayStage,
    /// The measured height, held between frames, and its rate (the no-flow fallback's
    /// near-ground hold and the held flow's vertical part there).
    height: HeightStage,
    /// The flow the target's bearing and the height's rate give (flown in place of a ground
    /// flow refused while the target is seen, `no_flow.from_target_below_m`).
    target_flow: TargetFlow,
    /// The last step's thrust and flow (the delay stage's memory of it).
    prev: PreviousStep,
}

impl<const N: usize> Controller<N> {
    /// A controller with validated parameters.
    pub fn new(params: ControllerParams<N>) -> Result<Self, ParamError> {
        params.validate()?;
        let obstacles = ObstacleAvoidance::new(
            &params.obstacles,
            params.hold.obstacle_s,
            params.validity.max_flow_1_s,
        )
        .map_err(|error| ParamError::Obstacle { index: 0, error })?;
        Ok(Self {
            params,
            imu: ImuStage::new(),
            flow: FlowStage::new(params.flow_cutoff_hz),
            target: TargetStage::new(&params.k_i),
            flow_bias: FlowBiasObserver::new(params.flow_bias),
            obstacles,
            constant_flow: ConstantFlow::new(
                params.constant_flow,
                params.mass_kg,
                params.gravity_m_s2,
                params.k_p_m_s,
            ),
            search: SearchBudget::new(&params.target_search),
            delay: DelayStage::new(params.delay),
            height: HeightStage::new(params.flow_cutoff_hz),
            target_flow: TargetFlow::new(params.flow_cutoff_hz),
            prev: first_step(&params),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams<N> {
        &self.params
    }

    /// The obstacle integrators (for logging `gamma_i`).
    pub fn obstacles(&self) -> &ObstacleAvoidance<N> {
        &self.obstacles
    }

    /// `int w_y dt` of the constant-flow mode.
    pub fn constant_flow_integral(&self) -> f32 {
        self.constant_flow.integral_w_y()
    }

    /// The level-hover command (hover thrust, a level setpoint, no torque), flagged
    /// [`Fallback::NoAttitude`]: what a caller flies in a step it cannot call
    /// [`update`](Self::update) for (a measurement it cannot decode, say). Changes no state.
    pub fn hover_command(&self) -> Output {
        let status = Status {
            fallback: Fallback::NoAttitude,
            ..Status::default()
        };
        let z = crate::Vec3::zeros();
        let hover = law::hover_force_ned(&self.params);
        output_guard::guarded(&self.params, hover, None, z, z, status)
    }

    /// Back to the state after [`new`](Self::new): integrators at their initial values, filters
    /// and held values cleared, `k_I` unlatched.
    pub fn reset(&mut self) {
        let p = &self.params;
        self.imu = ImuStage::new();
        self.flow = FlowStage::new(p.flow_cutoff_hz);
        self.target = TargetStage::new(&p.k_i);
        self.flow_bias.reset();
        self.obstacles.reset();
        self.constant_flow.reset();
        self.search = SearchBudget::new(&p.target_search);
        self.delay.reset();
        self.height = HeightStage::new(p.flow_cutoff_hz);
        self.target_flow.reset();
        self.prev = first_step(p);
    }

    /// One control step. `dt_s` is the time since the previous call, s.
    pub fn update(&mut self, meas: &Measurements<N>, mode: Mode, dt_s: f32) -> Output {
        let p = &self.params;
        let mut status = Status::default();
        let dt_ok = dt_s > 0.0 && dt_s <= p.validity.max_dt_s;
        status.bad_dt = !dt_ok;
        let dt = if dt_ok { dt_s } else { 0.0 };
        let imu = self.imu.update(
            meas.attitude,
            meas.omega_body_rad_s,
            dt,
            &p.hold,
            &p.validity,
            &mut status,
        );
        self.delay.begin(&self.prev, imu.attitude.as_ref(), dt, p);
        let height = self.height.update(meas.height_m, dt, p, &mut status);
        let w = self.flow.update(
            &meas.flow,
            meas.flow_age_s,
            &imu,
            dt,
            law::flow_hold_s(p, height.held_m),
            p,
            &mut self.delay,
            &mut status,
        );
        let r = imu.r_body_to_ned.as_ref();
        let target = self.target.update(
            meas.target_bearing_body,
            meas.target_age_s,
            r,
            &p.k_i,
            dt,
            p.hold.target_s,
            &mut self.delay,
            &mut status,
        );
        status.kappa_1_m = self.delay.kappa_1_m();
        // The laws fly on the flow less the estimated bias.
        let bias = self
            .flow_bias
            .update(w.as_ref(), target.fresh_dir_ned.as_ref(), dt);
        status.flow_bias_ned_1_s = bias;
        let w = w.map(|w| w - bias);
        let w = law::near_ground_flow(p, w, self.flow.age_s(), &height, &mut status);
        let from_target =
            self.target_flow
                .update(target.fresh_dir_ned, height.w_z_1_s, dt, p.hold.target_s);
        let ages = (self.flow.age_s(), self.target.age_s());
        let w = law::flow_from_target(p, w, from_target, ages, &height, &mut status);
        status.k_i_1_s = self.target.k_i_1_s();
        let repulsion = obstacle_stage::repulsion(
            &mut self.obstacles,
            &meas.obstacles,
            r,
            p.mass_kg,
            dt,
            &mut status,
        );
        let inputs = LawInputs {
            has_attitude: imu.attitude.is_some(),
            w_ned_1_s: w,
            target_dir_ned: target.dir_ned,
            k_i_1_s: status.k_i_1_s,
            repulsion_ned_n: repulsion,
            height_m: height.fresh_m,
            flow_age_s: self.flow.age_s(),
            target_age_s: self.target.age_s(),
            k_p_scale: self.delay.k_p_scale(p.k_p_m_s),
        };
        let laws = (&mut self.constant_flow, &mut self.search);
        let (u, fallback) = law::command_force(p, mode, &inputs, laws, dt);
        status.fallback = fallback;
        let w_used = w.unwrap_or_else(crate::Vec3::zeros);
        let out = output_guard::guarded(p, u, imu.attitude, imu.omega_or_zero(), w_used, status);
        self.prev = PreviousStep {
            thrust_n: out.thrust_n,
            w_ned_1_s: w_used,
        };
        out
    }
}

/// What the delay stage takes the step before the first to have flown: hover, no flow.
fn first_step<const N: usize>(p: &ControllerParams<N>) -> PreviousStep {
    PreviousStep {
        thrust_n: p.mass_kg * p.gravity_m_s2,
        w_ned_1_s: crate::Vec3::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::affine_flow::AffineDisplacement;
    use crate::obstacle_avoidance::{ObstacleError, ObstacleMeasurement, ObstacleParams};
    use crate::{all_finite, Attitude, Vec3};

    fn ctrl() -> Controller<2> {
        Controller::new(ControllerParams::paper()).unwrap()
    }

    fn good() -> Measurements<2> {
        let mut m = Measurements::none();
        m.attitude = Some(Attitude::level());
        m.omega_body_rad_s = Some(Vec3::zeros());
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::zeros(),
            quality: 255,
        };
        m.target_bearing_body = Some(Vec3::new(-1.0, -1.0, 1.0));
        m
    }

    #[test]
    fn latches_k_i_from_the_first_line_of_sight() {
        // GIVEN the paper's start: target at 1/sqrt(3) from the vertical
        let mut c = ctrl();
        let out = c.update(&good(), Mode::Tracking, 0.01);
        assert!((out.status.k_i_1_s - 0.25 * libm::sqrtf(3.0)).abs() < 1e-5);
        // THEN the force is -m g e_z + m k_P k_I R p
        let dir = Vec3::new(-1.0, -1.0, 1.0).normalize();
        let expected = Vec3::new(0.0, 0.0, -94.0 * crate::STANDARD_GRAVITY_M_S2)
            + dir * (94.0 * 2.5 * out.status.k_i_1_s);
        assert!((out.force_ned_n - expected).norm() < 1e-2);
        assert_eq!(out.status.fallback, Fallback::None);
        // k_I stays latched when the line of sight changes
        let mut m = good();
        m.target_bearing_body = Some(Vec3::z());
        let out2 = c.update(&m, Mode::Tracking, 0.01);
        assert_eq!(out2.status.k_i_1_s, out.status.k_i_1_s);
        c.reset();
        let out3 = c.update(&m, Mode::Tracking, 0.01);
        assert!((out3.status.k_i_1_s - 0.25).abs() < 1e-6);
    }

    #[test]
    fn missing_flow_is_held_then_climbs_then_hovers_level() {
        let g = crate::STANDARD_GRAVITY_M_S2;
        let mut c = ctrl();
        c.update(&good(), Mode::Tracking, 0.01);
        let mut m = good();
        m.flow = FlowSample::Missing;
        let out = c.update(&m, Mode::Tracking, 0.1);
        assert_eq!(out.status.flow, SignalStatus::Held);
        assert_eq!(out.status.fallback, Fallback::None);
        // Lost: level, climbing at 1 m/s^2 for 2 s ...
        let out = c.update(&m, Mode::Tracking, 0.2);
        assert_eq!(out.status.flow, SignalStatus::Lost);
        assert_eq!(out.status.fallback, Fallback::NoFlow);
        assert_eq!(out.attitude_sp_rad, Vec3::zeros());
        assert!((out.thrust_n - 94.0 * (g + 1.0)).abs() < 1e-2);
        // ... then hover thrust
        for _ in 0..25 {
            c.update(&m, Mode::Tracking, 0.1);
        }
        let out = c.update(&m, Mode::Tracking, 0.1);
        assert!((out.thrust_n - 94.0 * g).abs() < 1e-2);
    }

    #[test]
    fn glimpses_of_a_lost_target_do_not_keep_the_search_climbing() {
        // GIVEN a hover (no flow) whose target is seen for one step every 4 s, for 120 s
        let g = crate::STANDARD_GRAVITY_M_S2;
        let mut c = ctrl();
        let p = *c.params();
        let (dt, mut climbing_s) = (0.01, 0.0);
        let mut lost = good();
        lost.target_bearing_body = None;
        for k in 0..12_000 {
            let mut m = if k % 400 == 0 { good() } else { lost };
            // A hover's flow, never twice the same (a stuck sensor is refused).
            let w = 1e-4 * libm::sinf(k as f32);
            m.flow = FlowSample::Ned {
                w_ned_1_s: Vec3::new(w, -w, 0.0),
                quality: 255,
            };
            let out = c.update(&m, Mode::Tracking, dt);
            if out.status.fallback == Fallback::NoTarget && out.thrust_n > 94.0 * g + 1.0 {
                climbing_s += dt;
            }
        }
        // THEN the search climbs climb_s and what the glimpses (and their holds) earned back,
        // not after every glimpse again (the rule before the budget climbed 89.7 s here)
        let glimpses_s = 30.0 * (dt + p.hold.target_s);
        assert!(
            climbing_s >= p.target_search.climb_s - 0.05
                && climbing_s <= p.target_search.climb_s + glimpses_s + 0.05,
            "climbed {climbing_s} s"
        );
    }

    #[test]
    fn an_absurd_time_step_integrates_nothing() {
        // Found by the fuzzer: a finite dt of 9e37 s drove gamma to -1.8e35 and the repulsion
        // to infinity. Now it is a bad dt.
        let mut p = ControllerParams::<2>::paper();
        p.obstacles[0] = ObstacleParams {
            enabled: true,
            alpha: 0.1,
            k_o_m_s2: 21.0,
        };
        let mut c = Controller::new(p).unwrap();
        let mut m = good();
        m.obstacles[0] = Some(ObstacleMeasurement {
            bearing_body: Vec3::x(),
            w_ned_1_s: Vec3::new(-1.0, 0.0, 0.0),
        });
        c.update(&m, Mode::TrackingWithAvoidance, 0.01);
        let g = c.obstacles().gamma(0).unwrap();
        let out = c.update(&m, Mode::TrackingWithAvoidance, 9.47e37);
        assert!(out.status.bad_dt && !out.status.internal_fault);
        assert_eq!(c.obstacles().gamma(0), Some(g));
    }

    #[test]
    fn outliers_are_gated_and_the_gate_reopens() {
        let mut c = ctrl();
        let flow = |w: Vec3| FlowSample::Ned {
            w_ned_1_s: w,
            quality: 255,
        };
        let mut m = good();
        m.flow = flow(Vec3::new(0.1, 0.0, 0.0));
        c.update(&m, Mode::Tracking, 0.04);
        // One wild sample: refused, the filtered flow unchanged
        m.flow = flow(Vec3::new(3.0, 0.0, 0.0));
        let out = c.update(&m, Mode::Tracking, 0.04);
        assert!(out.status.flow_gated);
        let filtered = |o: &Output| o.w_ned_1_s + o.status.flow_bias_ned_1_s;
        assert!((filtered(&out).x - 0.1).abs() < 1e-6);
        // A real jump that persists: accepted after gate_reopen_after refusals
        let mut accepted = false;
        for _ in 0..6 {
            let out = c.update(&m, Mode::Tracking, 0.04);
            accepted |= !out.status.flow_gated && (filtered(&out).x - 3.0).abs() < 1e-6;
        }
        assert!(accepted, "the gate never re-opened");
    }

    #[test]
    fn near_the_ground_a_lost_flow_is_held_while_the_height_is_measured() {
        let mut p = ControllerParams::<2>::paper();
        assert_eq!(p.no_flow.hold_below_m, 0.5);
        let mut c = Controller::new(p).unwrap();
        let mut m = good();
        m.height_m = Some(0.3);
        let before = c.update(&m, Mode::Tracking, 0.01);
        m.flow = FlowSample::Missing;
        // Heights every fourth step (a 25 Hz camera, a 100 Hz loop): held between them.
        for k in 0..300 {
            m.height_m = (k % 4 == 0).then_some(0.3);
            let out = c.update(&m, Mode::Tracking, 0.01);
            assert_eq!(out.status.flow, SignalStatus::Held, "step {k}");
            assert_eq!(out.status.fallback, Fallback::None, "step {k}");
            assert!((out.thrust_n - before.thrust_n).abs() < 1e-3, "step {k}");
        }
        // The height above the threshold, or no longer measured: the usual fallback.
        for height_m in [Some(0.8), None] {
            let mut c = Controller::new(p).unwrap();
            let mut m = good();
            m.height_m = Some(0.3);
            c.update(&m, Mode::Tracking, 0.01);
            m.flow = FlowSample::Missing;
            m.height_m = height_m;
            let mut out = c.update(&m, Mode::Tracking, 0.01);
            for _ in 0..150 {
                out = c.update(&m, Mode::Tracking, 0.01);
            }
            assert_eq!(out.status.fallback, Fallback::NoFlow, "{height_m:?}");
        }
        // Off: the height changes nothing.
        p.no_flow.hold_below_m = 0.0;
        let mut c = Controller::new(p).unwrap();
        let mut m = good();
        m.height_m = Some(0.3);
        c.update(&m, Mode::Tracking, 0.01);
        m.flow = FlowSample::Missing;
        let out = c.update(&m, Mode::Tracking, 0.3);
        assert_eq!(out.status.fallback, Fallback::NoFlow);
    }

    /// Hover on a zero flow at 0.3 m, then the flow lost while the pad's heights (every fourth
    /// 0.01 s step) change at `h_dot_m_s`; the outputs of the 30 steps after the loss.
    fn held_near_the_ground(p: ControllerParams<2>, h_dot_m_s: f32) -> [Output; 30] {
        let mut c = Controller::new(p).unwrap();
        let mut m = good();
        for k in 0..8 {
            m.height_m = (k % 4 == 0).then_some(0.3);
            c.update(&m, Mode::Tracking, 0.01);
        }
        m.flow = FlowSample::Missing;
        core::array::from_fn(|k| {
            m.height_m = (k % 4 == 0).then_some(0.3 + h_dot_m_s * (k + 1) as f32 * 0.01);
            c.update(&m, Mode::Tracking, 0.01)
        })
    }

    #[test]
    fn a_flow_held_near_the_ground_takes_its_vertical_part_from_the_height() {
        // GIVEN hover at 0.3 m on a zero flow, then the flow lost
        let p = ControllerParams::<2>::paper();
        let hover = held_near_the_ground(p, 0.0);
        let falling = held_near_the_ground(p, -0.25);
        let climbing = held_near_the_ground(p, 0.25);
        // THEN a steady height keeps the held zero flow and the hover thrust
        assert!(hover
            .iter()
            .all(|o| o.w_ned_1_s.norm() < 1e-6 && o.status.flow_z_from_height));
        // AND a fall the height shows is flown as one: w_z negative (w = -v/d), towards
        // h_dot / h (-1.1 1/s at the end: 0.25 m/s at 0.23 m) behind the flow's filter, and
        // more thrust than hover; a climb the other way
        let (f, c, h) = (&falling[29], &climbing[29], &hover[29]);
        assert!(f.status.flow_z_from_height && f.status.flow == SignalStatus::Held);
        assert!(
            f.w_ned_1_s.z < -0.7 && f.w_ned_1_s.z > -1.1,
            "{:?}",
            f.w_ned_1_s
        );
        assert!(
            c.w_ned_1_s.z > 0.5 && c.w_ned_1_s.z < 0.7,
            "{:?}",
            c.w_ned_1_s
        );
        let push_n = 0.5 * p.mass_kg * p.k_p_m_s * 0.5;
        assert!(
            f.thrust_n > h.thrust_n + push_n,
            "{} {}",
            f.thrust_n,
            h.thrust_n
        );
        assert!(
            c.thrust_n < h.thrust_n - push_n,
            "{} {}",
            c.thrust_n,
            h.thrust_n
        );
        // AND the lateral components stay the held ones
        assert_eq!(
            (f.w_ned_1_s.x, f.w_ned_1_s.y),
            (h.w_ned_1_s.x, h.w_ned_1_s.y)
        );
        // AND above hold_below_m, or with the hold off, the flow's vertical part is not
        // replaced
        for below in [0.2, 0.0] {
            let mut p = p;
            p.no_flow.hold_below_m = below;
            let out = held_near_the_ground(p, -0.25);
            assert!(out.iter().all(|o| !o.status.flow_z_from_height), "{below}");
        }
    }

    #[test]
    fn between_frames_the_flow_held_near_the_ground_stands_as_measured() {
        // GIVEN the flow and the pad's height from the same 25 Hz frames, a 100 Hz loop, the
        // heights falling at 0.25 m/s and the flow reading it
        let mut c = ctrl();
        let mut m = good();
        let flow = |h: f32| FlowSample::Ned {
            w_ned_1_s: Vec3::new(0.0, 0.0, -0.25 / h),
            quality: 255,
        };
        for k in 0..40 {
            let h = 0.4 - 0.25 * k as f32 * 0.01;
            let frame = k % 4 == 0;
            m.height_m = frame.then_some(h);
            m.flow = if frame { flow(h) } else { FlowSample::Missing };
            let out = c.update(&m, Mode::Tracking, 0.01);
            // THEN between frames the flow is held as measured, never replaced
            let held = if frame {
                SignalStatus::Fresh
            } else {
                SignalStatus::Held
            };
            assert_eq!(out.status.flow, held, "step {k}");
            assert!(!out.status.flow_z_from_height, "step {k}");
        }
    }

    #[test]
    fn a_stuck_flow_sensor_is_refused() {
        let mut c = ctrl();
        let mut m = good();
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.05, 0.02, 0.01),
            quality: 255,
        };
        let mut stuck = false;
        for _ in 0..20 {
            stuck |= c.update(&m, Mode::Tracking, 0.04).status.flow_stuck;
        }
        assert!(stuck);
        // A changing sample is accepted again
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.051, 0.02, 0.01),
            quality: 255,
        };
        assert!(!c.update(&m, Mode::Tracking, 0.04).status.flow_stuck);
    }

    #[test]
    fn lost_target_brakes_on_the_flow() {
        let mut c = ctrl();
        let mut m = good();
        m.target_bearing_body = None;
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.2, 0.0, 0.0),
            quality: 255,
        };
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert_eq!(out.status.fallback, Fallback::NoTarget);
        // Moving north: the braking force points south
        assert!(out.force_ned_n.x < 0.0);
    }

    #[test]
    fn invalid_measurements_are_rejected_and_counted() {
        let mut c = ctrl();
        let mut m = good();
        m.omega_body_rad_s = Some(Vec3::new(f32::NAN, 0.0, 0.0));
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(100.0, 0.0, 0.0),
            quality: 255,
        };
        m.target_bearing_body = Some(Vec3::zeros());
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert_eq!(out.status.rejected, 3);
        assert_eq!(out.status.fallback, Fallback::NoFlow);
        assert!(out.thrust_n.is_finite());
        // quality 0 refused
        let mut m = good();
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::zeros(),
            quality: 0,
        };
        assert_eq!(c.update(&m, Mode::Tracking, 0.01).status.rejected, 1);
    }

    #[test]
    fn no_attitude_gives_level_hover_with_rate_damping() {
        let mut c = ctrl();
        let mut m = good();
        m.attitude = None;
        m.omega_body_rad_s = Some(Vec3::new(0.1, 0.0, 0.0));
        let out = c.update(&m, Mode::TrackingWithAvoidance, 0.01);
        assert_eq!(out.status.fallback, Fallback::NoAttitude);
        assert!(out.torque_body_nm.x < 0.0);
        assert!(f32::NAN.is_nan() && !c.update(&m, Mode::Tracking, f32::NAN).thrust_n.is_nan());
    }

    #[test]
    fn affine_flow_goes_through_eq_28_and_the_filter() {
        let mut params = ControllerParams::<2>::paper();
        params.flow_cutoff_hz = 0.0;
        let mut c = Controller::new(params).unwrap();
        let att = Attitude::level();
        let v = Vec3::new(1.0, 0.5, 0.5);
        let omega = Vec3::new(0.05, -0.02, 0.1);
        let disp =
            AffineDisplacement::first_order(&att, &v, &omega, 10.0, params.affine.f_px, 0.04);
        let mut m = good();
        m.omega_body_rad_s = Some(omega);
        m.flow = FlowSample::Affine {
            displacement: disp,
            frame_dt_s: 0.04,
            quality: 200,
            frame_imu: None,
        };
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert!(
            (out.w_ned_1_s + v / 10.0).norm() < 1e-4,
            "{:?}",
            out.w_ned_1_s
        );
        // Without rates an affine sample cannot be derotated
        let mut c = Controller::new(params).unwrap();
        m.omega_body_rad_s = None;
        assert_eq!(
            c.update(&m, Mode::Tracking, 0.01).status.flow,
            SignalStatus::Lost
        );
    }

    #[test]
    fn a_late_affine_sample_is_derotated_with_its_own_frame_imu() {
        let mut params = ControllerParams::<2>::paper();
        params.flow_cutoff_hz = 0.0;
        // GIVEN a sample taken while turning at omega_then, tilted, arriving when the vehicle
        // turns the other way and is level
        let att_then = Attitude::from_wxyz([0.995, 0.0998, 0.0, 0.0]).unwrap();
        let v = Vec3::new(1.0, 0.5, 0.5);
        let omega_then = Vec3::new(0.3, -0.2, 0.1);
        let disp = AffineDisplacement::first_order(
            &att_then,
            &v,
            &omega_then,
            10.0,
            params.affine.f_px,
            0.04,
        );
        let mut m = good();
        m.attitude = Some(Attitude::level());
        m.omega_body_rad_s = Some(Vec3::new(-0.3, 0.2, 0.0));
        let sample = |frame_imu| FlowSample::Affine {
            displacement: disp,
            frame_dt_s: 0.04,
            quality: 200,
            frame_imu,
        };
        // WHEN it comes with the IMU of its frames THEN eq (28) gives -v/d
        m.flow = sample(Some(FrameImu {
            omega_body_rad_s: omega_then,
            attitude: att_then,
        }));
        let w = Controller::new(params)
            .unwrap()
            .update(&m, Mode::Tracking, 0.01)
            .w_ned_1_s;
        assert!((w + v / 10.0).norm() < 1e-3, "{w:?}");
        // (with this step's IMU instead the rotation is removed wrongly: off by far more)
        m.flow = sample(None);
        let w_now = Controller::new(params)
            .unwrap()
            .update(&m, Mode::Tracking, 0.01)
            .w_ned_1_s;
        assert!((w_now + v / 10.0).norm() > 0.1, "{w_now:?}");
        // AND a frame IMU with a NaN or wild rate is refused, never turned into a flow
        for bad in [f32::NAN, f32::INFINITY, 1e6] {
            m.flow = sample(Some(FrameImu {
                omega_body_rad_s: Vec3::new(bad, 0.0, 0.0),
                attitude: att_then,
            }));
            let mut c = Controller::new(params).unwrap();
            let out = c.update(&m, Mode::Tracking, 0.01);
            assert_eq!(out.status.flow, SignalStatus::Lost, "{bad}");
            assert!(all_finite(&out.w_ned_1_s) && out.thrust_n.is_finite());
        }
    }

    #[test]
    fn late_samples_are_predicted_and_refused_when_too_old_or_out_of_order() {
        let flow = |x: f32| FlowSample::Ned {
            w_ned_1_s: Vec3::new(x, 0.0, 0.0),
            quality: 255,
        };
        // GIVEN a controller that has flown 0.2 s on samples 0.1 s old (the first ten
        // refused: its history did not reach back that far yet)
        let mut c = ctrl();
        let mut m = good();
        m.flow_age_s = 0.1;
        let refused = (0..20)
            .filter(|k| {
                // (changing, or the stuck-sensor check would refuse it first)
                m.flow = flow(1e-3 * *k as f32);
                c.update(&m, Mode::Tracking, 0.01).status.late_refused
            })
            .count();
        assert_eq!(refused, 9);
        // WHEN the next sample 0.1 s old arrives THEN it is taken
        m.flow = flow(0.0);
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert!(!out.status.late_refused && out.status.flow == SignalStatus::Fresh);
        // AND one exposed before it (out of order) is refused, as are bad ages
        for (k, age) in [0.2, -0.01, f32::NAN, f32::INFINITY, 0.31]
            .into_iter()
            .enumerate()
        {
            m.flow = flow(0.01 * k as f32);
            m.flow_age_s = age;
            let out = c.update(&m, Mode::Tracking, 0.01);
            assert!(out.status.late_refused, "{age}");
            assert_eq!(out.status.flow, SignalStatus::Held, "{age}");
            assert!(out.is_finite());
        }
        // AND a target bearing beyond the history is refused too
        m.flow = FlowSample::Missing;
        m.target_age_s = 0.29;
        let mut fresh = Controller::<2>::new(ControllerParams::paper()).unwrap();
        let out = fresh.update(&m, Mode::Tracking, 0.01);
        assert!(out.status.late_refused && out.status.target == SignalStatus::Lost);
    }

    #[test]
    fn disabled_compensation_ignores_ages() {
        let mut p = ControllerParams::<2>::paper();
        p.delay = DelayCompensation::DISABLED;
        let mut late = Controller::new(p).unwrap();
        let mut now = Controller::new(p).unwrap();
        let mut m = good();
        for k in 0..50 {
            m.flow = FlowSample::Ned {
                w_ned_1_s: Vec3::new(0.01 * k as f32, 0.0, -0.1),
                quality: 255,
            };
            m.flow_age_s = 0.0;
            m.target_age_s = 0.0;
            let a = now.update(&m, Mode::Tracking, 0.01);
            m.flow_age_s = 5.0;
            m.target_age_s = f32::NAN;
            assert_eq!(late.update(&m, Mode::Tracking, 0.01), a);
        }
    }

    #[test]
    fn bad_params_are_refused() {
        let mut p = ControllerParams::<2>::paper();
        p.mass_kg = 0.0;
        assert_eq!(Controller::new(p).err(), Some(ParamError::Mass));
        let mut p = ControllerParams::<2>::paper();
        p.obstacles[1] = ObstacleParams {
            enabled: true,
            alpha: 1.5,
            k_o_m_s2: 21.0,
        };
        assert_eq!(
            Controller::new(p).err(),
            Some(ParamError::Obstacle {
                index: 1,
                error: ObstacleError::BadAlpha
            })
        );
        let mut p = ControllerParams::<2>::paper();
        p.hold.flow_s = f32::NAN;
        assert_eq!(Controller::new(p).err(), Some(ParamError::HoldTimes));
    }

    /// A vehicle at `v` m/s from 2 m above and beside the target, level, its bearing and
    /// height every fourth 0.01 s step (a 25 Hz camera, a 100 Hz loop), the ground flow lost
    /// after the first frame; the outputs of the 80 steps after the loss and the true flow at
    /// the last.
    fn flown_over_the_target(p: ControllerParams<2>, v: Vec3) -> ([Output; 80], Vec3) {
        let mut c = Controller::new(p).unwrap();
        let mut x = Vec3::new(-0.6, 0.4, -2.0);
        let mut m = good();
        m.flow = FlowSample::Ned {
            w_ned_1_s: -v / -x.z,
            quality: 255,
        };
        let mut step = |m: &mut Measurements<2>, k: usize, x: &mut Vec3| {
            let frame = k.is_multiple_of(4);
            m.target_bearing_body = frame.then_some(-*x);
            m.height_m = frame.then_some(-x.z);
            let out = c.update(m, Mode::Tracking, 0.01);
            *x += v * 0.01;
            out
        };
        step(&mut m, 0, &mut x);
        m.flow = FlowSample::Missing;
        let out = core::array::from_fn(|k| step(&mut m, k + 1, &mut x));
        (out, -v / -x.z)
    }

    #[test]
    fn a_ground_flow_lost_over_the_target_is_flown_from_the_target() {
        // GIVEN the target flow on below 5 m (ours), a descent at 0.4 m/s drifting 0.2 m/s sideways
        let mut p = ControllerParams::<2>::paper();
        assert_eq!(
            p.no_flow.from_target_below_m, 5.0,
            "on below 5 m by default"
        );
        let v = Vec3::new(0.2, -0.1, 0.4);
        let (out, truth) = flown_over_the_target(p, v);
        // THEN once two bearings are differenced the law flies the target's flow, no fallback
        assert!(out[8..].iter().all(|o| o.status.flow_from_target
            && o.status.fallback == Fallback::None
            && o.status.flow != SignalStatus::Fresh));
        // AND it is -v/h within a tenth (the filter's lag of h falling 20 %)
        let w = out[79].w_ned_1_s;
        assert!((w - truth).norm() < 0.1 * truth.norm(), "{w:?} {truth:?}");
        // Off, or above the height: the no-flow fallback, as before
        for below in [0.0, 1.0] {
            p.no_flow.from_target_below_m = below;
            let (out, _) = flown_over_the_target(p, v);
            assert!(out.iter().all(|o| !o.status.flow_from_target), "{below}");
            assert_eq!(out[79].status.fallback, Fallback::NoFlow, "{below}");
        }
        // A bad height bound is refused.
        p.no_flow.from_target_below_m = f32::NAN;
        assert_eq!(Controller::new(p).err(), Some(ParamError::NoFlowFallback));
    }
}
