//! The runtime's clock: the wall clock on a vehicle, or a clock its caller moves on, so that a
//! test (or a replay) drives the loop's timing (the IMU wait, the heartbeat, TIMESYNC, the
//! watchdogs, the controller's rate) step by step, the same on any machine however loaded.
//!
//! Every time the runtime reads, and every frame's arrival and local exposure, is a
//! [`Duration`] since the clock's start.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The runtime's clock (cloned, the clones read the same time).
#[derive(Debug, Clone)]
pub struct Clock(Kind);

#[derive(Debug, Clone)]
enum Kind {
    /// The wall clock, from this start.
    Wall(Instant),
    /// Nanoseconds since the start, moved on by [`Clock::sleep`] only.
    Manual(Arc<AtomicU64>),
}

impl Clock {
    /// The wall clock, starting now.
    pub fn wall() -> Self {
        Self(Kind::Wall(Instant::now()))
    }

    /// A clock at zero that moves only when [`Clock::sleep`] is called on it or a clone.
    pub fn manual() -> Self {
        Self(Kind::Manual(Arc::new(AtomicU64::new(0))))
    }

    /// The time since the start.
    pub fn now(&self) -> Duration {
        match &self.0 {
            Kind::Wall(start) => start.elapsed(),
            Kind::Manual(ns) => Duration::from_nanos(ns.load(Ordering::SeqCst)),
        }
    }

    /// Wait `d`: the wall clock's thread sleeps; a manual clock moves on by `d` at once
    /// (saturating at about 584 years).
    pub fn sleep(&self, d: Duration) {
        match &self.0 {
            Kind::Wall(_) => std::thread::sleep(d),
            Kind::Manual(ns) => {
                let step = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
                let _ = ns.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |t| {
                    Some(t.saturating_add(step))
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manual_clock_moves_only_when_slept_on_and_its_clones_read_the_same() {
        let c = Clock::manual();
        let d = c.clone();
        assert_eq!(c.now(), Duration::ZERO);
        c.sleep(Duration::from_millis(3));
        d.sleep(Duration::from_micros(500));
        assert_eq!(c.now(), Duration::from_micros(3500));
        assert_eq!(d.now(), c.now());
        c.sleep(Duration::MAX);
        assert_eq!(c.now(), Duration::from_nanos(u64::MAX));
    }

    #[test]
    fn the_wall_clock_moves_on_its_own() {
        let c = Clock::wall();
        let t0 = c.now();
        c.sleep(Duration::from_millis(2));
        assert!(c.now() >= t0 + Duration::from_millis(2));
    }
}
