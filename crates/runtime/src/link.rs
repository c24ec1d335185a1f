//! The MAVLink side: what the autopilot's messages say (its mode, arming, attitude, IMU,
//! position, clock), and the messages the runtime sends (heartbeat, TIMESYNC,
//! SET_ATTITUDE_TARGET, the land request).
//!
//! The autopilot's clock is mapped to ours through TIMESYNC (both ways, ns): a request
//! `(tc1 = 0, ts1 = our now)` answered with `(tc1 = its now, ts1 = ours)` gives the offset
//! `tc1 - (ts1 + now) / 2` over a round trip; the estimate is the one of the shortest round trip
//! among the last [`SYNC_WINDOW`], each a reply to one of our last requests (its `ts1` ours).
//! Its requests are answered the same way.

use mavlink::dialects::common::{
    AttitudeTargetTypemask, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState, MavType,
    COMMAND_LONG_DATA, HEARTBEAT_DATA, SET_ATTITUDE_TARGET_DATA, TIMESYNC_DATA,
};
use ofcore::{Attitude, Vec3};

/// Round trips the clock estimate keeps.
pub const SYNC_WINDOW: usize = 16;

/// PX4's OFFBOARD main mode (`custom_mode >> 16 & 0xff`).
pub const PX4_MAIN_MODE_OFFBOARD: u32 = 6;
/// ArduCopter's GUIDED and GUIDED_NOGPS modes.
pub const ARDUCOPTER_GUIDED: [u32; 2] = [4, 20];

/// The autopilot's clock against ours.
#[derive(Debug, Clone, Default)]
pub struct TimeSync {
    /// `(round trip, offset)`, ns.
    samples: Vec<(i64, i64)>,
    /// Our last [`SYNC_WINDOW`] requests' stamps not answered yet, ns.
    requests: Vec<i64>,
}

impl TimeSync {
    /// A request stamped `ts1_ns` (ours) went out.
    pub fn requested(&mut self, ts1_ns: i64) {
        if self.requests.len() >= SYNC_WINDOW {
            self.requests.remove(0);
        }
        self.requests.push(ts1_ns);
    }

    /// A reply `(tc1, ts1)` to our request, received at `now_ns` (ours). Only a reply to one
    /// of our last requests counts, and once: a corrupted, repeated or hostile one is ignored
    /// (a TIMESYNC echoing a `ts1` we never sent, with a round trip of zero, was the shortest
    /// and set the offset for the next 16 s), as is a round trip not 0 to 1 s or numbers that
    /// overflow.
    pub fn reply(&mut self, tc1: i64, ts1: i64, now_ns: i64) {
        let Some(k) = self.requests.iter().position(|t| *t == ts1) else {
            return;
        };
        self.requests.remove(k);
        let Some(rtt) = now_ns.checked_sub(ts1) else {
            return;
        };
        if tc1 <= 0 || !(0..=1_000_000_000).contains(&rtt) {
            return;
        }
        // The request's midpoint, ts1 + rtt / 2, in range since both ends are.
        let Some(offset) = tc1.checked_sub(ts1 + rtt / 2) else {
            return;
        };
        if self.samples.len() >= SYNC_WINDOW {
            self.samples.remove(0);
        }
        self.samples.push((rtt, offset));
    }

    /// The offset (autopilot minus ours), ns, once a round trip is known.
    pub fn offset_ns(&self) -> Option<i64> {
        self.samples
            .iter()
            .min_by_key(|(rtt, _)| *rtt)
            .map(|(_, o)| *o)
    }
}

/// What the autopilot has told us.
#[derive(Debug, Clone, Default)]
pub struct Vehicle {
    /// Armed (its heartbeat's base mode).
    pub armed: bool,
    /// In OFFBOARD (PX4) or GUIDED (ArduPilot).
    pub offboard: bool,
    /// Its last heartbeat, our clock, s.
    pub heartbeat_s: Option<f64>,
    /// The last attitude, its time (µs) and rates.
    pub attitude: Option<(u64, Attitude, Vec3)>,
    /// Our clock at the last attitude, s.
    pub attitude_s: Option<f64>,
    /// LOCAL_POSITION_NED: position and velocity, NED, when it sends them.
    pub local: Option<(Vec3, Vec3)>,
}

/// Whether a heartbeat's mode is one the runtime may fly in.
pub fn flies_offboard(h: &HEARTBEAT_DATA) -> bool {
    match h.autopilot {
        MavAutopilot::MAV_AUTOPILOT_PX4 => (h.custom_mode >> 16) & 0xff == PX4_MAIN_MODE_OFFBOARD,
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => ARDUCOPTER_GUIDED.contains(&h.custom_mode),
        _ => false,
    }
}

/// Our heartbeat: an onboard controller, active.
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// A TIMESYNC request stamped `now_ns`.
pub fn timesync_request(now_ns: i64) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: 0,
        ts1: now_ns,
    })
}

/// The attitude setpoint: attitude and thrust, body rates ignored.
pub fn attitude_target(
    time_boot_ms: u32,
    q_wxyz: [f32; 4],
    thrust: f32,
    target: (u8, u8),
) -> MavMessage {
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: q_wxyz,
        body_roll_rate: 0.0,
        body_pitch_rate: 0.0,
        body_yaw_rate: 0.0,
        thrust,
        target_system: target.0,
        target_component: target.1,
        type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
            | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
            | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
    })
}

/// The land request (MAV_CMD_NAV_LAND, here).
pub fn land(target: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: f32::NAN,
        param5: f32::NAN,
        param6: f32::NAN,
        param7: f32::NAN,
        command: MavCmd::MAV_CMD_NAV_LAND,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clock_offset_is_the_shortest_round_trips() {
        let mut s = TimeSync::default();
        assert_eq!(s.offset_ns(), None);
        for ts1 in [1_000_000, 100_000_000, 1, 10, i64::MIN] {
            s.requested(ts1);
        }
        // Autopilot 5 s ahead: a 2 ms round trip answered at our 2 ms, then a 40 ms one whose
        // answer was delayed on the way back (its offset is 15 ms off)
        s.reply(5_002_000_000, 1_000_000, 3_000_000);
        s.reply(5_105_000_000, 100_000_000, 140_000_000);
        assert_eq!(s.offset_ns(), Some(5_000_000_000));
        // Nonsense (negative round trip, zero tc1) is ignored
        s.reply(0, 1, 2);
        s.reply(7, 10, 5);
        // Overflowing numbers are no sample (they panicked in a debug build).
        s.reply(i64::MAX, i64::MIN, 3_000_000);
        // A reply to no request of ours, or to one already answered, with a round trip of 0.
        s.reply(1, i64::MAX, i64::MAX);
        s.reply(1, 150_000_000, 150_000_000);
        s.reply(1, 1_000_000, 1_000_000);
        assert_eq!(s.offset_ns(), Some(5_000_000_000));
        // The requests remembered are the last SYNC_WINDOW.
        for k in 0..=SYNC_WINDOW as i64 {
            s.requested(k * 1000);
        }
        s.reply(9_000_000_000, 0, 0);
        assert_eq!(s.offset_ns(), Some(5_000_000_000));
        s.reply(9_000_000_000, 1000, 1000);
        assert_eq!(s.offset_ns(), Some(9_000_000_000 - 1000));
    }

    #[test]
    fn offboard_is_px4s_main_mode_6_or_ardupilots_guided() {
        let mut h = HEARTBEAT_DATA {
            custom_mode: 6 << 16,
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        };
        assert!(flies_offboard(&h));
        h.custom_mode = 3 << 16;
        assert!(!flies_offboard(&h));
        h.autopilot = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;
        h.custom_mode = 20;
        assert!(flies_offboard(&h));
    }
}
