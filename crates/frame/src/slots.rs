//! The controller's obstacle slots as a vision layer's detections fill them, for whoever turns
//! a [`crate::FrameReport`] into measurements (the simulator's vision in the loop, the flight
//! runtime).
//!
//! A new obstacle takes the first slot never used; an obstacle seen again under a new id (after
//! it was lost) takes back the slot whose last direction is within [`SAME_OBSTACLE_RAD`] of its
//! own, and with it that slot's `gamma`; past the slots, an obstacle has none (the caller
//! counts and ignores it).

use nalgebra::Vector3;
use std::collections::HashMap;

/// Within this angle (NED) of a lost slot's last direction, a newly seen obstacle is that slot's
/// obstacle again, rad (10 deg).
pub const SAME_OBSTACLE_RAD: f64 = 0.1745;

/// The slots' assignment.
#[derive(Debug, Clone)]
pub struct ObstacleSlots {
    /// Slots in use.
    count: usize,
    ids: HashMap<u64, usize>,
    /// Each slot's last direction (NED), once used.
    last_dir: Vec<Option<Vector3<f64>>>,
}

impl ObstacleSlots {
    /// `count` slots, `0..count`.
    pub fn new(count: usize) -> Self {
        Self {
            count,
            ids: HashMap::new(),
            last_dir: vec![None; count],
        }
    }

    /// The slot of obstacle `id` (the vision layer's) seen along `dir_ned`, if it has one or
    /// one is free.
    pub fn slot_of(&mut self, id: u64, dir_ned: &Vector3<f64>) -> Option<usize> {
        let slot = match self.ids.get(&id) {
            Some(s) => *s,
            None => {
                let dir = dir_ned.normalize();
                let again =
                    (0..self.count).find(|s| {
                        self.last_dir.get(*s).copied().flatten().is_some_and(|d| {
                            d.dot(&dir).clamp(-1.0, 1.0).acos() <= SAME_OBSTACLE_RAD
                        })
                    });
                let fresh =
                    (0..self.count).find(|s| self.last_dir.get(*s).copied().flatten().is_none());
                let s = again.or(fresh)?;
                self.ids.retain(|_, v| *v != s);
                self.ids.insert(id, s);
                s
            }
        };
        if let Some(d) = self.last_dir.get_mut(slot) {
            *d = Some(dir_ned.normalize());
        }
        Some(slot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lost_obstacle_seen_again_takes_back_its_slot_and_the_rest_wait() {
        let mut s = ObstacleSlots::new(2);
        let x = Vector3::new(1.0, 0.0, 0.0);
        let y = Vector3::new(0.0, 1.0, 0.0);
        assert_eq!(s.slot_of(7, &x), Some(0));
        assert_eq!(s.slot_of(8, &y), Some(1));
        // Id 7 again: its slot, whatever its direction now
        assert_eq!(s.slot_of(7, &(x + 0.5 * y)), Some(0));
        // A new id 5 deg from slot 1's last direction: slot 1's obstacle again
        let near_y = Vector3::new(0.0872, 0.9962, 0.0);
        assert_eq!(s.slot_of(9, &near_y), Some(1));
        // Id 8 again along y: its direction is slot 1's again, so slot 1 (from id 9)
        assert_eq!(s.slot_of(8, &y), Some(1));
        assert_eq!(
            s.slot_of(9, &near_y),
            Some(1),
            "id 9 is again the new id there"
        );
        // A third obstacle, far from both: no slot left
        assert_eq!(s.slot_of(10, &Vector3::new(0.0, 0.0, 1.0)), None);
    }
}
