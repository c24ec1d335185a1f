//! The autopilot's MAVLink endpoints: one for the companion computer and one for the ground
//! station (as PX4 SITL opens one MAVLink instance for each), each a UDP server that answers
//! whoever last wrote to it.
//!
//! Out, as PX4 streams them on its onboard link: HEARTBEAT at 1 Hz (a PX4 helicopter; armed
//! flag and `custom_mode` of its mode), ATTITUDE_QUATERNION and HIGHRES_IMU every controller
//! step (100 Hz), LOCAL_POSITION_NED at 10 Hz, COMMAND_ACK for every command. In:
//! SET_ATTITUDE_TARGET (flown in Offboard), COMMAND_LONG (COMPONENT_ARM_DISARM, DO_SET_MODE
//! with PX4's main mode in `param2`, NAV_LAND), SET_MODE, TIMESYNC (answered on the
//! autopilot's clock, the simulation time).

use crate::autopilot::{Autopilot, FlightMode, Received};
use mavlink::dialects::common::{
    HighresImuUpdatedFlags, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult, MavState,
    MavType, ATTITUDE_QUATERNION_DATA, COMMAND_ACK_DATA, HEARTBEAT_DATA, HIGHRES_IMU_DATA,
    LOCAL_POSITION_NED_DATA, TIMESYNC_DATA,
};
use mavlink::{MavConnection, MavHeader};
use ofsim::sitl::PilotInput;
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;

type Conn = Arc<mavlink::Connection<MavMessage>>;

/// One endpoint and what arrives on it.
pub struct Endpoint {
    wire: Wire,
    seq: u8,
}

/// How an endpoint's messages travel.
enum Wire {
    /// A UDP server, a thread receiving.
    Udp(Conn, Receiver<MavMessage>),
    /// Handed over in lockstep ([`Endpoint::lockstep`]).
    Lockstep {
        sent: Vec<MavMessage>,
        received: Vec<MavMessage>,
    },
    /// Nobody: what is sent is dropped, nothing arrives.
    None,
}

impl Endpoint {
    /// A UDP server on `url` (`udpin:127.0.0.1:14540`).
    pub fn open(url: &str) -> std::io::Result<Self> {
        let conn: Conn = Arc::new(mavlink::connect::<MavMessage>(url)?);
        let (tx, inbox) = sync_channel(4096);
        let c = conn.clone();
        std::thread::spawn(move || loop {
            match c.recv() {
                // A full queue drops the message; a gone receiver (the flight ended) ends us.
                Ok((_, m)) => {
                    if let Err(std::sync::mpsc::TrySendError::Disconnected(_)) = tx.try_send(m) {
                        return;
                    }
                }
                Err(_) => std::thread::sleep(std::time::Duration::from_millis(1)),
            }
        });
        Ok(Self {
            wire: Wire::Udp(conn, inbox),
            seq: 0,
        })
    }

    /// An endpoint whose messages the caller takes ([`Endpoint::take_sent`]) and brings
    /// ([`Endpoint::deliver`]) between the simulation's steps.
    pub fn lockstep() -> Self {
        Self {
            wire: Wire::Lockstep {
                sent: Vec::new(),
                received: Vec::new(),
            },
            seq: 0,
        }
    }

    /// An endpoint nobody is at.
    pub fn none() -> Self {
        Self {
            wire: Wire::None,
            seq: 0,
        }
    }

    /// Send (a failure, with no peer yet, is no error of the autopilot's).
    pub fn send(&mut self, m: &MavMessage) {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        match &mut self.wire {
            Wire::Udp(conn, _) => {
                let _ = conn.send(&h, m);
            }
            Wire::Lockstep { sent, .. } => sent.push(m.clone()),
            Wire::None => {}
        }
    }

    /// What arrived since the last call.
    pub fn drain(&mut self) -> Vec<MavMessage> {
        match &mut self.wire {
            Wire::Udp(_, inbox) => inbox.try_iter().collect(),
            Wire::Lockstep { received, .. } => std::mem::take(received),
            Wire::None => Vec::new(),
        }
    }

    /// What was sent since the last call (a lockstep endpoint's; none otherwise).
    pub fn take_sent(&mut self) -> Vec<MavMessage> {
        match &mut self.wire {
            Wire::Lockstep { sent, .. } => std::mem::take(sent),
            _ => Vec::new(),
        }
    }

    /// Messages arriving (at a lockstep endpoint; dropped otherwise).
    pub fn deliver(&mut self, messages: Vec<MavMessage>) {
        if let Wire::Lockstep { received, .. } = &mut self.wire {
            received.extend(messages);
        }
    }
}

/// The heartbeat of the autopilot in its state.
pub fn heartbeat(a: &Autopilot) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if a.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: a.mode.custom_mode(),
        mavtype: MavType::MAV_TYPE_HELICOPTER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// This step's attitude and IMU messages.
pub fn imu_messages(x: &PilotInput) -> Vec<MavMessage> {
    let Some(imu) = x.imu else { return Vec::new() };
    let [w, i, j, k] = imu.attitude.wxyz();
    let o = imu.omega_body_rad_s;
    let ms = (x.t_s * 1e3).round() as u32;
    vec![
        MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
            time_boot_ms: ms,
            q1: w,
            q2: i,
            q3: j,
            q4: k,
            rollspeed: o.x as f32,
            pitchspeed: o.y as f32,
            yawspeed: o.z as f32,
        }),
        MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
            time_usec: (x.t_s * 1e6).round() as u64,
            xgyro: o.x as f32,
            ygyro: o.y as f32,
            zgyro: o.z as f32,
            fields_updated: HighresImuUpdatedFlags::HIGHRES_IMU_UPDATED_XGYRO
                | HighresImuUpdatedFlags::HIGHRES_IMU_UPDATED_YGYRO
                | HighresImuUpdatedFlags::HIGHRES_IMU_UPDATED_ZGYRO,
            ..HIGHRES_IMU_DATA::DEFAULT
        }),
    ]
}

/// LOCAL_POSITION_NED of the true state.
pub fn local_position(x: &PilotInput) -> MavMessage {
    let (p, v) = (x.pos_ned_m, x.vel_ned_m_s);
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: (x.t_s * 1e3).round() as u32,
        x: p.x as f32,
        y: p.y as f32,
        z: p.z as f32,
        vx: v.x as f32,
        vy: v.y as f32,
        vz: v.z as f32,
    })
}

/// Act on a message at simulation time `t_s`; the reply to send back, if any.
pub fn handle(a: &mut Autopilot, m: &MavMessage, t_s: f64) -> Option<MavMessage> {
    let ack = |command, ok: bool| {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result: if ok {
                MavResult::MAV_RESULT_ACCEPTED
            } else {
                MavResult::MAV_RESULT_DENIED
            },
        })
    };
    match m {
        MavMessage::SET_ATTITUDE_TARGET(s) => {
            a.on_setpoint(Received {
                t_s,
                q_wxyz: s.q,
                thrust: s.thrust,
            });
            None
        }
        MavMessage::COMMAND_LONG(c) => Some(match c.command {
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                a.armed = c.param1 >= 0.5;
                ack(c.command, true)
            }
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let mode = FlightMode::of_custom_mode(
                    ((c.param2 as u32) << 16) | ((c.param3 as u32) << 24),
                );
                let taken = mode.filter(|m| a.may_enter(*m, t_s));
                if let Some(mode) = taken {
                    a.set_mode(mode, t_s);
                }
                ack(c.command, taken.is_some())
            }
            MavCmd::MAV_CMD_NAV_LAND => {
                a.set_mode(FlightMode::Land, t_s);
                ack(c.command, true)
            }
            other => ack(other, false),
        }),
        // (deprecated since 2015, still sent by older ground stations)
        #[allow(deprecated)]
        MavMessage::SET_MODE(s) => {
            if let Some(mode) = FlightMode::of_custom_mode(s.custom_mode) {
                if a.may_enter(mode, t_s) {
                    a.set_mode(mode, t_s);
                }
            }
            None
        }
        MavMessage::TIMESYNC(t) if t.tc1 == 0 => Some(MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: (t_s * 1e9).round() as i64,
            ts1: t.ts1,
        })),
        _ => None,
    }
}
