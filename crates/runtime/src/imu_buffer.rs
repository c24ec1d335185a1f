//! The autopilot's IMU stream, remembered for a few seconds, so that each frame gets the IMU of
//! its own interval as ofcore's `FrameImu` wants it: the body rates averaged from the earlier
//! frame's exposure to the later's (the trapezoid over the samples between, the ends
//! interpolated), and the attitude at the later exposure (the nearest sample).
//!
//! Times are the autopilot's, µs since its boot (HIGHRES_IMU's `time_usec`,
//! ATTITUDE_QUATERNION's `time_boot_ms`).

use ofcore::{Attitude, Vec3};
use std::collections::VecDeque;

/// How much is remembered, µs (2 s).
pub const MEMORY_US: u64 = 2_000_000;

/// The bound on the samples held (2 s at 1 kHz, with room).
pub const MAX_SAMPLES: usize = 4096;

/// The IMU over a frame interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalImu {
    /// Body rates averaged over the interval, rad/s.
    pub mean_omega_body_rad_s: Vec3,
    /// Attitude at the interval's end.
    pub attitude: Attitude,
}

/// The remembered samples, oldest first.
#[derive(Debug, Clone, Default)]
pub struct ImuBuffer {
    rates: VecDeque<(u64, Vec3)>,
    attitudes: VecDeque<(u64, Attitude)>,
}

fn push_bounded<T>(q: &mut VecDeque<(u64, T)>, t_us: u64, x: T) {
    if let Some(&(newest, _)) = q.back() {
        if newest.saturating_sub(t_us) > MEMORY_US {
            // The clock went back beyond the memory: the autopilot restarted, or the newest
            // sample's time was corrupted (one stamped far ahead made every later sample look
            // out of order, and no frame had its IMU again). Start afresh.
            q.clear();
        } else if newest >= t_us {
            // A sample out of order or repeated: the stream's order is the clock's.
            return;
        }
    }
    q.push_back((t_us, x));
    while q.len() > MAX_SAMPLES || q.front().is_some_and(|(t, _)| t_us - *t > MEMORY_US) {
        q.pop_front();
    }
}

impl ImuBuffer {
    /// A gyro sample (finite ones only).
    pub fn push_rates(&mut self, t_us: u64, omega_body_rad_s: Vec3) {
        if omega_body_rad_s.iter().all(|x| x.is_finite()) {
            push_bounded(&mut self.rates, t_us, omega_body_rad_s);
        }
    }

    /// An attitude sample.
    pub fn push_attitude(&mut self, t_us: u64, attitude: Attitude) {
        push_bounded(&mut self.attitudes, t_us, attitude);
    }

    /// The newest sample's time, µs.
    pub fn latest_us(&self) -> Option<u64> {
        let a = self.rates.back().map(|(t, _)| *t);
        let b = self.attitudes.back().map(|(t, _)| *t);
        a.max(b)
    }

    /// Whether both streams, the rates and the attitude, have a sample at or after `t_us`
    /// (an interval ending there can then be had, if its start is in the memory).
    pub fn reaches(&self, t_us: u64) -> bool {
        let at_or_after = |newest: Option<u64>| newest.is_some_and(|t| t >= t_us);
        at_or_after(self.rates.back().map(|(t, _)| *t))
            && at_or_after(self.attitudes.back().map(|(t, _)| *t))
    }

    /// The rates at `t_us`, interpolated between the samples around it.
    fn rates_at(&self, t_us: u64) -> Option<Vec3> {
        let i = self.rates.partition_point(|(t, _)| *t < t_us);
        let after = self.rates.get(i)?;
        let before = i.checked_sub(1).and_then(|j| self.rates.get(j));
        Some(match before {
            Some((t0, w0)) if after.0 > *t0 => {
                let f = (t_us - t0) as f32 / (after.0 - t0) as f32;
                w0 + (after.1 - w0) * f
            }
            _ => after.1,
        })
    }

    /// The IMU of the interval from `t0_us` to `t1_us`; `None` when the samples do not cover
    /// it (the interval is older than the memory, or newer than the newest sample).
    pub fn interval(&self, t0_us: u64, t1_us: u64) -> Option<IntervalImu> {
        if t1_us <= t0_us {
            return None;
        }
        let (first, last) = (self.rates.front()?.0, self.rates.back()?.0);
        if t0_us < first || t1_us > last {
            return None;
        }
        let mut points: Vec<(u64, Vec3)> = vec![(t0_us, self.rates_at(t0_us)?)];
        points.extend(
            self.rates
                .iter()
                .filter(|(t, _)| *t > t0_us && *t < t1_us)
                .copied(),
        );
        points.push((t1_us, self.rates_at(t1_us)?));
        let integral = points.windows(2).fold(Vec3::zeros(), |acc, w| match w {
            [(ta, wa), (tb, wb)] => acc + (wa + wb) * (0.5 * (tb - ta) as f32),
            _ => acc,
        });
        Some(IntervalImu {
            mean_omega_body_rad_s: integral / (t1_us - t0_us) as f32,
            attitude: self.attitude_at(t1_us)?,
        })
    }

    /// The attitude of the sample nearest `t_us`.
    pub fn attitude_at(&self, t_us: u64) -> Option<Attitude> {
        let i = self.attitudes.partition_point(|(t, _)| *t < t_us);
        let after = self.attitudes.get(i);
        let before = i.checked_sub(1).and_then(|j| self.attitudes.get(j));
        match (before, after) {
            (Some(b), Some(a)) => Some(if t_us - b.0 <= a.0 - t_us { b.1 } else { a.1 }),
            (Some(b), None) => Some(b.1),
            (None, Some(a)) => Some(a.1),
            (None, None) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_interval_gets_the_mean_rate_and_its_end_attitude() {
        let mut b = ImuBuffer::default();
        // A ramp of the roll rate, 1 rad/s per s, sampled every 4 ms from t = 0
        for k in 0..500_u64 {
            let t = k * 4000;
            b.push_rates(t, Vec3::new(t as f32 * 1e-6, 0.0, 0.5));
            let roll = 0.5 * (t as f32 * 1e-6).powi(2);
            b.push_attitude(
                t,
                Attitude::from_euler_rad(roll, 0.0, 0.0).unwrap_or(Attitude::level()),
            );
        }
        // From 1.001 s to 1.041 s (not on a sample): the ramp's mean is its midpoint
        let i = b.interval(1_001_000, 1_041_000);
        let i = i.unwrap_or(IntervalImu {
            mean_omega_body_rad_s: Vec3::zeros(),
            attitude: Attitude::level(),
        });
        assert!((i.mean_omega_body_rad_s.x - 1.021).abs() < 1e-4, "{i:?}");
        assert!((i.mean_omega_body_rad_s.z - 0.5).abs() < 1e-6);
        let roll = i.attitude.euler_rad().0;
        assert!((roll - 0.5 * 1.04_f32.powi(2)).abs() < 1e-3, "{roll}");
        // Not covered: beyond the newest sample, or reversed
        assert!(b.interval(1_900_000, 2_100_000).is_none());
        assert!(b.interval(5, 4).is_none());
        // Out of order and NaN samples are ignored
        b.push_rates(10, Vec3::new(9.0, 9.0, 9.0));
        b.push_rates(2_000_000, Vec3::new(f32::NAN, 0.0, 0.0));
        assert_eq!(b.latest_us(), Some(1_996_000));
    }

    #[test]
    fn a_clock_that_jumps_back_beyond_the_memory_starts_the_stream_afresh() {
        let mut b = ImuBuffer::default();
        // One sample stamped far ahead (corrupted), then the stream as it was.
        for t in [0, 10_000, u64::MAX, 20_000, 30_000] {
            b.push_rates(t, Vec3::zeros());
            b.push_attitude(t, Attitude::level());
        }
        assert_eq!(b.latest_us(), Some(30_000));
        assert!(b.interval(20_000, 30_000).is_some());
        // An autopilot that restarts: its clock from zero again.
        for t in [5_000_000, 5_010_000, 1000, 11_000] {
            b.push_rates(t, Vec3::zeros());
            b.push_attitude(t, Attitude::level());
        }
        assert_eq!(b.latest_us(), Some(11_000));
        assert!(b.interval(1000, 11_000).is_some());
        assert!(b.interval(5_000_000, 5_010_000).is_none());
    }

    #[test]
    fn a_frame_waits_until_both_streams_reach_its_exposure() {
        let mut b = ImuBuffer::default();
        assert!(!b.reaches(0), "nothing yet");
        for t in [0, 10_000, 20_000] {
            b.push_rates(t, Vec3::zeros());
        }
        b.push_attitude(30_000, Attitude::level());
        // The attitude at 30 ms, the rates only to 20 ms: an exposure at 30 ms has no interval
        assert!(b.reaches(20_000) && !b.reaches(30_000));
        assert!(b.interval(0, 30_000).is_none());
        b.push_rates(30_000, Vec3::zeros());
        assert!(b.reaches(30_000) && b.interval(0, 30_000).is_some());
        assert!(!b.reaches(30_001));
    }
}
