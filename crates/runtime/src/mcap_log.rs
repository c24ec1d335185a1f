//! The run's log as MCAP (`run.mcap` beside the CSV files): every controller step and every
//! frame, JSON messages with JSON schemas that Foxglove's plot panel reads field by field, and
//! the setpoint's attitude on `/setpoint/attitude` as `foxglove.Quaternion`.
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/runtime/step` | `ofuav.RuntimeStep` | `steps.csv`'s row: the state, ofcore's command and status, the setpoint sent (null when none), the measurement's age |
//! | `/runtime/frame` | `ofuav.RuntimeFrame` | `frames.csv`'s row: timings, the flow's quality or failure, the target or why it was missed, the obstacles |
//! | `/setpoint/attitude` | `foxglove.Quaternion` | the attitude sent in SET_ATTITUDE_TARGET, each setpoint |
//! | `/input/attitude` | `ofuav.AttitudeInput` | each ATTITUDE_QUATERNION: its time (autopilot, ms), quaternion, rates (rad/s) |
//! | `/input/imu` | `ofuav.ImuInput` | each HIGHRES_IMU or SCALED_IMU: its time (autopilot, µs) and the gyros (rad/s) |
//! | `/input/heartbeat` | `ofuav.HeartbeatInput` | each autopilot heartbeat: armed, in OFFBOARD/GUIDED, its custom mode |
//! | `/input/local_position` | `ofuav.LocalPositionInput` | each LOCAL_POSITION_NED (the envelope's input), m and m/s |
//! | `/camera/section` | `foxglove.RawImage` | each frame's central section (what the flow is estimated on), mono8 |
//!
//! Times (`log_time`, ns) are the runtime's clock from its start. Chunks are not compressed:
//! compressing one in the control loop would cost a frame's latency.

use crate::rows::{FrameRow, StepRow};
use base64::Engine as _;
use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use ofio::GrayImage;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// A message from the autopilot or the camera, as it came in.
#[derive(Debug, Clone, Copy)]
pub enum Input<'a> {
    /// ATTITUDE_QUATERNION.
    Attitude {
        /// Its time, autopilot ms.
        time_boot_ms: u32,
        /// `[w, x, y, z]`.
        q_wxyz: [f32; 4],
        /// Body rates, rad/s.
        rates_rad_s: [f32; 3],
    },
    /// HIGHRES_IMU or SCALED_IMU.
    Imu {
        /// Its time, autopilot µs.
        time_us: u64,
        /// Gyros, rad/s.
        gyro_rad_s: [f32; 3],
    },
    /// The autopilot's HEARTBEAT.
    Heartbeat {
        /// Armed.
        armed: bool,
        /// In OFFBOARD (PX4) or GUIDED (ArduPilot).
        offboard: bool,
        /// Its custom mode.
        custom_mode: u32,
    },
    /// LOCAL_POSITION_NED.
    LocalPosition {
        /// Position, NED, m.
        position_ned_m: [f32; 3],
        /// Velocity, NED, m/s.
        velocity_ned_m_s: [f32; 3],
    },
    /// A frame's central section.
    Section {
        /// Its exposure, autopilot µs.
        exposure_us: u64,
        /// The pixels.
        image: &'a GrayImage,
    },
}

/// The topics, their schemas' names and schemas.
fn channels() -> [(&'static str, &'static str, Value); 8] {
    let num = || json!({ "type": "number" });
    let text = || json!({ "type": "string" });
    let xyz = || json!({ "type": "object", "properties": { "x": num(), "y": num(), "z": num() } });
    let step = json!({ "title": "ofuav.RuntimeStep", "type": "object", "properties": {
        "t_s": num(), "state": text(), "thrust_n": num(), "attitude_sp_rad": xyz(),
        "w_ned_1_s": xyz(), "fallback": num(), "rejected": num(), "kappa_1_m": num(),
        "sent": { "type": ["object", "null"], "properties": {
            "qw": num(), "qx": num(), "qy": num(), "qz": num(), "thrust": num() } },
        "measurement_age_ms": { "type": ["number", "null"] }, "flow_z_from_height": { "type": "boolean" },
        "flow_from_target": { "type": "boolean" } } });
    let frame = json!({ "title": "ofuav.RuntimeFrame", "type": "object", "properties": {
        "t_s": num(), "exposure_us": num(), "arrival_to_measured_ms": num(), "views_ms": num(),
        "estimate_ms": num(), "detect_ms": num(), "flow_quality": { "type": ["number", "null"] },
        "flow_failure": { "type": ["string", "null"] },
        "target_px": { "type": ["object", "null"], "properties": { "u": num(), "v": num() } },
        "target_confidence": { "type": ["number", "null"] },
        "target_miss": { "type": ["string", "null"] },
        "pad_height_m": { "type": ["number", "null"] }, "obstacles": num(),
        "obstacles_measured": num() } });
    let quaternion = || {
        json!({ "title": "foxglove.Quaternion", "type": "object", "properties": {
        "x": num(), "y": num(), "z": num(), "w": num() } })
    };
    let object = |title: &str, properties: Value| json!({ "title": title, "type": "object", "properties": properties });
    let attitude = object(
        "ofuav.AttitudeInput",
        json!({ "time_boot_ms": num(), "q": quaternion(), "rates_rad_s": xyz() }),
    );
    let imu = object(
        "ofuav.ImuInput",
        json!({ "time_us": num(), "gyro_rad_s": xyz() }),
    );
    let boolean = || json!({ "type": "boolean" });
    let heartbeat = object(
        "ofuav.HeartbeatInput",
        json!({ "armed": boolean(), "offboard": boolean(), "custom_mode": num() }),
    );
    let local = object(
        "ofuav.LocalPositionInput",
        json!({ "position_ned_m": xyz(), "velocity_ned_m_s": xyz() }),
    );
    let time = json!({ "type": "object", "properties": {
        "sec": { "type": "integer" }, "nsec": { "type": "integer" } } });
    let raw = object(
        "foxglove.RawImage",
        json!({ "timestamp": time, "frame_id": text(), "width": num(), "height": num(),
            "encoding": text(), "step": num(),
            "data": { "type": "string", "contentEncoding": "base64" } }),
    );
    [
        ("/runtime/step", "ofuav.RuntimeStep", step),
        ("/runtime/frame", "ofuav.RuntimeFrame", frame),
        ("/setpoint/attitude", "foxglove.Quaternion", quaternion()),
        ("/input/attitude", "ofuav.AttitudeInput", attitude),
        ("/input/imu", "ofuav.ImuInput", imu),
        ("/input/heartbeat", "ofuav.HeartbeatInput", heartbeat),
        ("/input/local_position", "ofuav.LocalPositionInput", local),
        ("/camera/section", "foxglove.RawImage", raw),
    ]
}

/// A step's message.
pub fn step_message(r: &StepRow) -> Value {
    let [roll, pitch, yaw] = r.attitude_sp_rad;
    let [x, y, z] = r.w_ned_1_s;
    let sent = r.sent.map(|s| {
        let [qw, qx, qy, qz] = s.q_wxyz;
        json!({ "qw": qw, "qx": qx, "qy": qy, "qz": qz, "thrust": s.thrust })
    });
    json!({
        "t_s": r.t_s, "state": r.state, "thrust_n": r.thrust_n,
        "attitude_sp_rad": { "x": roll, "y": pitch, "z": yaw },
        "w_ned_1_s": { "x": x, "y": y, "z": z }, "fallback": r.fallback, "rejected": r.rejected,
        "kappa_1_m": r.kappa_1_m, "sent": sent, "measurement_age_ms": r.measurement_age_ms,
        "flow_z_from_height": r.flow_z_from_height, "flow_from_target": r.flow_from_target,
    })
}

/// A frame's message.
pub fn frame_message(r: &FrameRow) -> Value {
    json!({
        "t_s": r.t_s, "exposure_us": r.exposure_us,
        "arrival_to_measured_ms": r.arrival_to_measured_ms, "views_ms": r.views_ms,
        "estimate_ms": r.estimate_ms, "detect_ms": r.detect_ms, "flow_quality": r.flow_quality,
        "flow_failure": r.flow_failure,
        "target_px": r.target_px.map(|(u, v)| json!({ "u": u, "v": v })),
        "target_confidence": r.target_confidence, "target_miss": r.target_miss,
        "pad_height_m": r.pad_height_m, "obstacles": r.obstacles, "obstacles_measured": r.obstacles_measured,
    })
}

/// An input's channel (in the order of the module doc's table) and message.
pub fn input_message(input: &Input<'_>) -> (usize, Value) {
    let xyz = |v: [f32; 3]| json!({ "x": v[0], "y": v[1], "z": v[2] });
    match *input {
        Input::Attitude {
            time_boot_ms,
            q_wxyz: [w, x, y, z],
            rates_rad_s,
        } => (
            3,
            json!({ "time_boot_ms": time_boot_ms, "q": { "w": w, "x": x, "y": y, "z": z },
                "rates_rad_s": xyz(rates_rad_s) }),
        ),
        Input::Imu {
            time_us,
            gyro_rad_s,
        } => (
            4,
            json!({ "time_us": time_us, "gyro_rad_s": xyz(gyro_rad_s) }),
        ),
        Input::Heartbeat {
            armed,
            offboard,
            custom_mode,
        } => (
            5,
            json!({ "armed": armed, "offboard": offboard, "custom_mode": custom_mode }),
        ),
        Input::LocalPosition {
            position_ned_m,
            velocity_ned_m_s,
        } => (
            6,
            json!({ "position_ned_m": xyz(position_ned_m),
                "velocity_ned_m_s": xyz(velocity_ned_m_s) }),
        ),
        Input::Section { exposure_us, image } => (
            7,
            json!({
                "timestamp": { "sec": exposure_us / 1_000_000, "nsec": exposure_us % 1_000_000 * 1000 },
                "frame_id": "camera", "width": image.width, "height": image.height,
                "encoding": "mono8", "step": image.width,
                "data": base64::engine::general_purpose::STANDARD.encode(&image.data),
            }),
        ),
    }
}

/// The MCAP file being written.
pub struct McapLog {
    writer: Writer<BufWriter<File>>,
    /// Channel ids in the module doc's order, and each one's next sequence number.
    ids: [(u16, u32); 8],
}

impl McapLog {
    /// Start `path`.
    pub fn create(path: &Path) -> Result<Self, String> {
        let err = |e: mcap::McapError| format!("{}: {e}", path.display());
        let file = File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut writer = WriteOptions::new()
            .compression(None)
            .profile("")
            .create(BufWriter::new(file))
            .map_err(err)?;
        let mut ids = [(0, 0); 8];
        for (slot, (topic, name, schema)) in ids.iter_mut().zip(channels()) {
            let schema = writer
                .add_schema(name, "jsonschema", schema.to_string().as_bytes())
                .map_err(err)?;
            let id = writer
                .add_channel(schema, topic, "json", &BTreeMap::new())
                .map_err(err)?;
            *slot = (id, 0);
        }
        Ok(Self { writer, ids })
    }

    fn write(&mut self, channel: usize, t_s: f64, message: &Value) {
        let Some((id, seq)) = self.ids.get_mut(channel) else {
            return;
        };
        let ns = (t_s.max(0.0) * 1e9).round() as u64;
        let header = MessageHeader {
            channel_id: *id,
            sequence: *seq,
            log_time: ns,
            publish_time: ns,
        };
        *seq = seq.wrapping_add(1);
        // A failed write (a full disk) leaves the folder unfinished: `finish` reports it.
        let _ = self
            .writer
            .write_to_known_channel(&header, message.to_string().as_bytes());
    }

    /// A step: its row, and its attitude setpoint when one was sent.
    pub fn step(&mut self, r: &StepRow) {
        self.write(0, r.t_s, &step_message(r));
        if let Some(s) = r.sent {
            let [w, x, y, z] = s.q_wxyz;
            self.write(2, r.t_s, &json!({ "x": x, "y": y, "z": z, "w": w }));
        }
    }

    /// A frame's row.
    pub fn frame(&mut self, r: &FrameRow) {
        self.write(1, r.t_s, &frame_message(r));
    }

    /// An input, received at `t_s` (our clock).
    pub fn input(&mut self, t_s: f64, input: &Input<'_>) {
        let (channel, message) = input_message(input);
        self.write(channel, t_s, &message);
    }

    /// Write the summary and the footer, and flush.
    pub fn finish(mut self) -> Result<(), String> {
        self.writer.finish().map_err(|e| e.to_string())?;
        self.writer.into_inner().flush().map_err(|e| e.to_string())
    }
}
