//! A flight as MCAP for Foxglove (and any MCAP reader): JSON messages with JSON schemas, the
//! pose, attitude and camera frames in Foxglove's well-known schemas so that its 3D panel shows
//! the vehicle and its image panel the camera, the rest in schemas of ours that its plot panel
//! reads field by field.
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransform` | `ned` to `body`: position, attitude |
//! | `/pose` | `foxglove.PoseInFrame` | the same as a pose in `ned` |
//! | `/velocity_ned` | `foxglove.Vector3` | velocity, NED, m/s |
//! | `/flow/used_ned`, `/flow/true_ned`, `/flow/raw_ned` | `foxglove.Vector3` | the filtered flow the law uses, the truth `-v/d`, eq (28)'s raw measurement, 1/s |
//! | `/setpoint` | `ofuav.Setpoint` | the attitude setpoint (rad) and the thrust (N) |
//! | `/target/bearing_body` | `foxglove.Vector3` | the target's unit bearing in the body frame, when it is measured |
//! | `/obstacles/bearing_body` | `ofuav.ObstacleBearings` | each obstacle slot the controller measures or holds: its unit bearing in the body frame (`p_o` of eq (10)) |
//! | `/vision` | `ofuav.VisionFrame` | each frame's estimator figures and detections (`vision.csv`'s row) |
//! | `/camera/image` | `foxglove.CompressedImage` | each frame's section, PNG |
//!
//! Times are the simulation's, from 0 (`log_time` in ns).

use base64::Engine as _;
use mcap::records::MessageHeader;
use mcap::Writer;
use ofio::GrayImage;
use ofsim::camera::CameraParams;
use ofsim::frames::VisionRow;
use ofsim::log::LogRow;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::Cursor;

/// What goes into the file.
pub struct Flight<'a> {
    /// The log's rows.
    pub rows: &'a [LogRow],
    /// One row per frame measured (empty without vision).
    pub vision: &'a [VisionRow],
    /// The sections measured, with their times, s.
    pub frames: &'a [(f64, GrayImage)],
    /// The camera (for the target's bearing from its pixel).
    pub camera: CameraParams,
}

/// `{"sec", "nsec"}` of a time in seconds.
fn stamp(t_s: f64) -> Value {
    let ns = (t_s.max(0.0) * 1e9).round() as u64;
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

fn vec3(v: &ofsim::vehicle::V3) -> Value {
    json!({ "x": v.x, "y": v.y, "z": v.z })
}

/// A JSON schema of an object whose listed fields are numbers (and nested objects of numbers).
fn schema(title: &str, properties: Value) -> Vec<u8> {
    json!({ "title": title, "type": "object", "properties": properties })
        .to_string()
        .into_bytes()
}

fn number() -> Value {
    json!({ "type": "number" })
}

fn xyz() -> Value {
    json!({ "type": "object", "properties": { "x": number(), "y": number(), "z": number() } })
}

fn quaternion() -> Value {
    json!({ "type": "object", "properties": { "x": number(), "y": number(), "z": number(), "w": number() } })
}

fn time() -> Value {
    json!({ "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } })
}

/// The schemas: name and JSON schema.
fn schemas() -> Vec<(&'static str, Vec<u8>)> {
    let string = json!({ "type": "string" });
    vec![
        (
            "foxglove.FrameTransform",
            schema(
                "foxglove.FrameTransform",
                json!({ "timestamp": time(), "parent_frame_id": string, "child_frame_id": string,
                        "translation": xyz(), "rotation": quaternion() }),
            ),
        ),
        (
            "foxglove.PoseInFrame",
            schema(
                "foxglove.PoseInFrame",
                json!({ "timestamp": time(), "frame_id": string,
                        "pose": { "type": "object", "properties": { "position": xyz(), "orientation": quaternion() } } }),
            ),
        ),
        (
            "foxglove.Vector3",
            schema("foxglove.Vector3", xyz()["properties"].clone()),
        ),
        (
            "foxglove.CompressedImage",
            schema(
                "foxglove.CompressedImage",
                json!({ "timestamp": time(), "frame_id": string,
                        "data": { "type": "string", "contentEncoding": "base64" }, "format": string }),
            ),
        ),
        (
            "ofuav.Setpoint",
            schema(
                "ofuav.Setpoint",
                json!({ "roll_rad": number(), "pitch_rad": number(), "yaw_rad": number(), "thrust_n": number() }),
            ),
        ),
        (
            "ofuav.ObstacleBearings",
            schema(
                "ofuav.ObstacleBearings",
                json!({ "slots": { "type": "array", "items": { "type": "object", "properties": {
                    "slot": { "type": "integer" }, "x": number(), "y": number(), "z": number() } } } }),
            ),
        ),
        (
            "ofuav.VisionFrame",
            schema("ofuav.VisionFrame", json!({ "t_s": number() })),
        ),
    ]
}

/// The topics: name and schema.
const TOPICS: &[(&str, &str)] = &[
    ("/tf", "foxglove.FrameTransform"),
    ("/pose", "foxglove.PoseInFrame"),
    ("/velocity_ned", "foxglove.Vector3"),
    ("/flow/used_ned", "foxglove.Vector3"),
    ("/flow/true_ned", "foxglove.Vector3"),
    ("/flow/raw_ned", "foxglove.Vector3"),
    ("/setpoint", "ofuav.Setpoint"),
    ("/target/bearing_body", "foxglove.Vector3"),
    ("/obstacles/bearing_body", "ofuav.ObstacleBearings"),
    ("/vision", "ofuav.VisionFrame"),
    ("/camera/image", "foxglove.CompressedImage"),
];

/// The messages of one log row: (topic, message).
fn row_messages(r: &LogRow, camera: &CameraParams) -> Vec<(&'static str, Value)> {
    let q = nalgebra::UnitQuaternion::from_euler_angles(r.rpy_rad.x, r.rpy_rad.y, r.rpy_rad.z);
    let rot = json!({ "x": q.i, "y": q.j, "z": q.k, "w": q.w });
    let mut out = vec![
        (
            "/tf",
            json!({ "timestamp": stamp(r.t_s), "parent_frame_id": "ned", "child_frame_id": "body",
                    "translation": vec3(&r.pos_ned_m), "rotation": rot }),
        ),
        (
            "/pose",
            json!({ "timestamp": stamp(r.t_s), "frame_id": "ned",
                    "pose": { "position": vec3(&r.pos_ned_m), "orientation": rot } }),
        ),
        ("/velocity_ned", vec3(&r.vel_ned_m_s)),
        ("/flow/used_ned", vec3(&r.w_used_ned_1_s)),
        ("/flow/true_ned", vec3(&r.w_true_ned_1_s)),
        (
            "/setpoint",
            json!({ "roll_rad": r.rpy_sp_rad.x, "pitch_rad": r.rpy_sp_rad.y,
                    "yaw_rad": r.rpy_sp_rad.z, "thrust_n": r.thrust_n }),
        ),
    ];
    if let Some(w) = &r.w_raw_ned_1_s {
        out.push(("/flow/raw_ned", vec3(w)));
    }
    if let Some((u, v)) = r.target_px {
        // The pixel is from the principal point (the ideal pinhole's): image x along body x,
        // y along y, the optical axis along z.
        let b = ofsim::vehicle::V3::new(u, v, camera.f_px);
        out.push(("/target/bearing_body", vec3(&b.normalize())));
    }
    let slots: Vec<Value> = r
        .obstacle_dirs_ned
        .iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let b = q.inverse_transform_vector(d.as_ref()?);
            Some(json!({ "slot": i, "x": b.x, "y": b.y, "z": b.z }))
        })
        .collect();
    if !slots.is_empty() {
        out.push(("/obstacles/bearing_body", json!({ "slots": slots })));
    }
    out
}

fn vision_message(v: &VisionRow) -> Value {
    json!({
        "t_s": v.t_s, "flow_quality": v.flow_quality, "flow_tracked": v.flow_tracked,
        "flow_inliers": v.flow_inliers, "flow_residual_px": v.flow_residual_px,
        "flow_ms": v.flow_ms, "flow_failure": v.flow_failure,
        "target_confidence": v.target_confidence, "target_error_px": v.target_error_px,
        "target_error_rad": v.target_error_rad, "target_miss": v.target_miss,
        "obstacles": v.obstacles, "true_obstacles": v.true_obstacles,
        "nearest_obstacle_m": v.nearest_obstacle_m, "detect_ms": v.detect_ms,
        "exposure_gain": v.exposure_gain,
    })
}

/// A camera frame as `foxglove.CompressedImage` (PNG, base64 in JSON).
fn image_message(t_s: f64, img: &GrayImage) -> Result<Value, String> {
    let png = img.to_png().map_err(|e| e.to_string())?;
    let data = base64::engine::general_purpose::STANDARD.encode(png);
    Ok(json!({ "timestamp": stamp(t_s), "frame_id": "camera", "data": data, "format": "png" }))
}

/// Every message of the flight, in time order: (time s, topic, JSON).
fn messages(f: &Flight<'_>) -> Result<Vec<(f64, &'static str, Value)>, String> {
    let mut all: Vec<(f64, &'static str, Value)> = Vec::new();
    for r in f.rows {
        all.extend(
            row_messages(r, &f.camera)
                .into_iter()
                .map(|(t, m)| (r.t_s, t, m)),
        );
    }
    all.extend(
        f.vision
            .iter()
            .map(|v| (v.t_s, "/vision", vision_message(v))),
    );
    for (t, img) in f.frames {
        all.push((*t, "/camera/image", image_message(*t, img)?));
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(all)
}

/// The flight as an MCAP file's bytes (zstd chunks, with the summary section's index).
pub fn to_mcap(f: &Flight<'_>) -> Result<Vec<u8>, String> {
    write_messages(&messages(f)?, &[])
}

/// `messages` (time-ordered) on [`TOPICS`] and `extra` topics as an MCAP file's bytes.
fn write_messages(
    messages: &[(f64, &'static str, Value)],
    extra: &[(&'static str, &'static str)],
) -> Result<Vec<u8>, String> {
    let err = |e: mcap::McapError| e.to_string();
    let mut w = Writer::new(Cursor::new(Vec::new())).map_err(err)?;
    let mut schema_ids = BTreeMap::new();
    for (name, data) in schemas() {
        schema_ids.insert(name, w.add_schema(name, "jsonschema", &data).map_err(err)?);
    }
    let used: std::collections::BTreeSet<&str> = messages.iter().map(|m| m.1).collect();
    let mut channels = BTreeMap::new();
    for (topic, schema) in TOPICS.iter().chain(extra) {
        // A flight's file has every channel of the table; a recording's only those it fills.
        if !extra.is_empty() && !used.contains(topic) {
            continue;
        }
        let id = schema_ids.get(schema).copied().unwrap_or(0);
        let c = w
            .add_channel(id, topic, "json", &BTreeMap::new())
            .map_err(err)?;
        channels.insert(*topic, c);
    }
    let mut sequence = BTreeMap::<&str, u32>::new();
    for (t, topic, m) in messages {
        let seq = sequence.entry(topic).or_default();
        *seq += 1;
        let header = MessageHeader {
            channel_id: channels.get(topic).copied().unwrap_or(0),
            sequence: *seq,
            log_time: ns(*t),
            publish_time: ns(*t),
        };
        w.write_to_known_channel(&header, m.to_string().as_bytes())
            .map_err(err)?;
    }
    w.finish().map_err(err)?;
    Ok(w.into_inner().into_inner())
}

/// A recorded-frame folder as MCAP: `/tf` and `/pose` from each row's pose and attitude (when
/// recorded), `/camera/image` every frame, `/rates_body` (`foxglove.Vector3`, rad/s) the gyro.
pub fn recording_to_mcap(seq: &mut ofvision::recorded::Sequence) -> Result<Vec<u8>, String> {
    let mut all: Vec<(f64, &'static str, Value)> = Vec::new();
    let rows = seq.rows.clone();
    for (i, r) in rows.iter().enumerate() {
        if let (Some(p), Some(q)) = (r.position(), r.attitude_wxyz()) {
            let pos = json!({ "x": p[0], "y": p[1], "z": p[2] });
            let rot = json!({ "x": q[1], "y": q[2], "z": q[3], "w": q[0] });
            all.push((
                r.t_s,
                "/tf",
                json!({ "timestamp": stamp(r.t_s), "parent_frame_id": "ned", "child_frame_id": "body",
                        "translation": pos, "rotation": rot }),
            ));
            all.push((
                r.t_s,
                "/pose",
                json!({ "timestamp": stamp(r.t_s), "frame_id": "ned",
                        "pose": { "position": pos, "orientation": rot } }),
            ));
        }
        if let Some(w) = r.rates() {
            all.push((
                r.t_s,
                "/rates_body",
                json!({ "x": w[0], "y": w[1], "z": w[2] }),
            ));
        }
        let img = seq.section(i).map_err(|e| e.to_string())?;
        all.push((r.t_s, "/camera/image", image_message(r.t_s, &img)?));
    }
    write_messages(&all, &[("/rates_body", "foxglove.Vector3")])
}

/// `recording.mcap` of the recorded folder `dir` (being built), written into it.
pub fn write_recording_mcap(dir: &std::path::Path) -> Result<(), crate::exit::CliError> {
    use crate::exit::CliError;
    let mut seq = ofvision::recorded::Sequence::open(dir).map_err(CliError::refused)?;
    let bytes = recording_to_mcap(&mut seq).map_err(CliError::output)?;
    ofio::output::write_atomic(&dir.join("recording.mcap"), &bytes)?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A truth flight without frames: every row's pose and setpoint, no image, read back by
    /// the mcap crate's own reader.
    #[test]
    fn a_flight_reads_back_message_for_message() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/scenarios/tracking.toml");
        let sc = ofsim::scenario::Scenario::load(&p, &[]).unwrap();
        let mut rows = Vec::new();
        ofsim::sim::run(&sc, Some(&mut rows));
        let flight = Flight {
            rows: &rows,
            vision: &[],
            frames: &[],
            camera: sc.camera,
        };
        let bytes = to_mcap(&flight).unwrap();
        let mut counts = BTreeMap::<String, usize>::new();
        let mut last = 0;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            assert!(m.log_time >= last);
            last = m.log_time;
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            if m.channel.topic == "/tf" {
                assert_eq!(
                    m.channel.schema.as_ref().unwrap().name,
                    "foxglove.FrameTransform"
                );
                assert!(v["translation"]["z"].as_f64().unwrap() <= 0.0);
            }
            *counts.entry(m.channel.topic.clone()).or_default() += 1;
        }
        for t in [
            "/tf",
            "/pose",
            "/velocity_ned",
            "/setpoint",
            "/flow/used_ned",
        ] {
            assert_eq!(counts.get(t), Some(&rows.len()), "{t}");
        }
        assert_eq!(counts.get("/camera/image"), None);
    }

    /// A recording's file: a pose and a PNG frame per row.
    #[test]
    fn a_recording_has_a_pose_and_a_frame_per_row() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/scenarios/seq_descent.toml");
        let sc = ofsim::scenario::Scenario::load(&p, &[]).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let rec = ofloop::record::Recording {
            start_s: 0.0,
            frames: 5,
            pixel_noise: 2.0,
        };
        ofloop::record::record(&sc, &rec, dir.path()).unwrap();
        write_recording_mcap(dir.path()).unwrap();
        let bytes = std::fs::read(dir.path().join("recording.mcap")).unwrap();
        let mut counts = BTreeMap::<String, usize>::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            *counts.entry(m.unwrap().channel.topic.clone()).or_default() += 1;
        }
        for t in ["/tf", "/pose", "/rates_body", "/camera/image"] {
            assert_eq!(counts.get(t), Some(&5), "{t}");
        }
    }
}
