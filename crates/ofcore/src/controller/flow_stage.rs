//! The flow stage: a sample through eq (28), the validity bounds, the stuck and innovation
//! gates, the low-pass filter that follows eq (28), and the hold.

use super::delay_stage::DelayStage;
use super::flow_derotation::flow_of_sample;
use super::flow_gates::{GateVerdict, InnovationGate, StuckDetector};
use super::hold::Held;
use super::imu_stage::ImuNow;
use super::measurements::FlowSample;
use super::params::ControllerParams;
use super::status::Status;
use crate::low_pass::LowPass3;
use crate::{all_finite, Vec3};

/// The flow pipeline's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FlowStage {
    filter: LowPass3,
    /// Time since the last sample the filter took, s (its `dt`).
    since_filtered_s: f32,
    held: Held<Vec3>,
    stuck: StuckDetector,
    gate: InnovationGate,
}

impl FlowStage {
    pub const fn new(cutoff_hz: f32) -> Self {
        Self {
            filter: LowPass3::new(cutoff_hz),
            since_filtered_s: 0.0,
            held: Held::empty(),
            stuck: StuckDetector::new(),
            gate: InnovationGate::new(),
        }
    }

    /// Time since the last valid filtered flow, s (the no-flow fallback's clock).
    pub fn age_s(&self) -> f32 {
        self.held.age_s()
    }

    /// This step's sample (`age_s` old) in; the filtered flow in force (fresh, or held for
    /// `hold_s`) out, NED, 1/s.
    #[allow(clippy::too_many_arguments)]
    pub fn update<const N: usize>(
        &mut self,
        sample: &FlowSample,
        age_s: f32,
        imu: &ImuNow,
        dt_s: f32,
        hold_s: f32,
        p: &ControllerParams<N>,
        delay: &mut DelayStage,
        status: &mut Status,
    ) -> Option<Vec3> {
        self.since_filtered_s += dt_s;
        let (w_raw, refused) = flow_of_sample(sample, imu, &p.validity, &p.affine);
        status.reject(refused);
        let w_valid = w_raw.filter(|w| all_finite(w) && w.norm() <= p.validity.max_flow_1_s);
        status.reject(w_raw.is_some() && w_valid.is_none());
        let w_gated = w_valid.and_then(|w| self.gates(w, age_s, p, delay, status));
        let w_filtered = w_gated.and_then(|w| {
            let dt = self.since_filtered_s;
            self.since_filtered_s = 0.0;
            self.filter.update(&w, dt)
        });
        let (w, s) = self.held.step(w_filtered, dt_s, hold_s);
        status.flow = s;
        w
    }

    /// The stuck check on the sample as measured, its prediction to the present, then the
    /// innovation gate; a sample taken goes to the delay stage's `kappa` regression.
    fn gates<const N: usize>(
        &mut self,
        w: Vec3,
        age_s: f32,
        p: &ControllerParams<N>,
        delay: &mut DelayStage,
        status: &mut Status,
    ) -> Option<Vec3> {
        let v = &p.validity;
        let (w, stuck) = self.stuck.check(w, v.max_identical_flow_samples);
        status.flow_stuck = stuck;
        status.reject(stuck);
        let w_measured = w?;
        let w = delay.flow_now(w_measured, age_s, status)?;
        // The filter's last sample is `since_filtered_s` old (this step's `dt` included).
        let stale = self.since_filtered_s > v.max_gate_reference_age_s;
        let verdict = self.gate.check(
            &w,
            self.filter.value(),
            stale,
            v.max_flow_innovation_1_s,
            v.gate_reopen_after,
        );
        if verdict != GateVerdict::Refused {
            delay.took_flow(w_measured, age_s);
        }
        match verdict {
            GateVerdict::Pass => Some(w),
            GateVerdict::Reopened => {
                self.filter.reset();
                Some(w)
            }
            GateVerdict::Refused => {
                status.flow_gated = true;
                status.reject(true);
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Attitude;

    fn imu() -> ImuNow {
        ImuNow {
            attitude: Some(Attitude::level()),
            r_body_to_ned: Some(crate::Mat3::identity()),
            rates: Some(Vec3::zeros()),
        }
    }

    fn ned(x: f32) -> FlowSample {
        FlowSample::Ned {
            w_ned_1_s: Vec3::new(x, 0.0, 0.0),
            quality: 255,
        }
    }

    /// One 0.01 s step with a fresh sample (age 0), the usual hold.
    fn step(
        f: &mut FlowStage,
        sample: &FlowSample,
        p: &ControllerParams<1>,
        d: &mut DelayStage,
        st: &mut Status,
    ) -> Option<Vec3> {
        f.update(sample, 0.0, &imu(), 0.01, p.hold.flow_s, p, d, st)
    }

    #[test]
    fn the_filter_integrates_over_the_time_since_its_last_sample() {
        // GIVEN a 2 Hz filter and samples 0.04 s apart, with controller steps of 0.01 s between
        let p = ControllerParams::<1>::paper();
        let mut f = FlowStage::new(p.flow_cutoff_hz);
        let mut st = Status::default();
        let mut d = DelayStage::new(p.delay);
        assert_eq!(
            step(&mut f, &ned(0.0), &p, &mut d, &mut st),
            Some(Vec3::zeros())
        );
        for _ in 0..3 {
            step(&mut f, &FlowSample::Missing, &p, &mut d, &mut st);
        }
        // THEN the next sample is filtered with dt = 0.04 s
        let w = step(&mut f, &ned(0.3), &p, &mut d, &mut st).unwrap();
        let gain = LowPass3::new(2.0).gain(0.04);
        assert!((w.x - 0.3 * gain).abs() < 1e-6, "{w:?}");
    }

    #[test]
    fn the_gate_compares_only_with_a_filtered_flow_younger_than_its_bound() {
        // GIVEN a filtered flow of 0 and a sample 1 1/s away (twice the gate)
        let p = ControllerParams::<1>::paper();
        let after_gap = |gap_steps: usize| {
            let mut f = FlowStage::new(p.flow_cutoff_hz);
            let mut st = Status::default();
            let mut d = DelayStage::new(p.delay);
            step(&mut f, &ned(0.0), &p, &mut d, &mut st);
            for _ in 0..gap_steps {
                step(&mut f, &FlowSample::Missing, &p, &mut d, &mut st);
            }
            let w = step(&mut f, &ned(1.0), &p, &mut d, &mut st);
            (w, st.flow_gated)
        };
        // THEN a few frames after the filter's last sample it is an outlier, refused (the held
        // flow stands)
        assert_eq!(after_gap(7), (Some(Vec3::zeros()), true));
        // AND past `max_gate_reference_age_s` (0.25 s) it restarts the filter
        let (w, gated) = after_gap(30);
        assert_eq!((w, gated), (Some(Vec3::new(1.0, 0.0, 0.0)), false));
    }

    #[test]
    fn too_large_a_flow_is_refused_and_counted() {
        let p = ControllerParams::<1>::paper();
        let mut f = FlowStage::new(p.flow_cutoff_hz);
        let mut st = Status::default();
        let mut d = DelayStage::new(p.delay);
        assert_eq!(step(&mut f, &ned(11.0), &p, &mut d, &mut st), None);
        assert_eq!(st.rejected, 1);
    }
}
