//! PX4 flight logs (ULog) in: the IMU and attitude of a real flight as the recorded-frame CSV
//! (ofvision's `frames.csv`), aligned to frame times, and a replay that renders frames along
//! the flight over the simulator's ground, so that estimators and eq (28)'s derotation are
//! benched on real motion with real IMU noise, vibration, jitter and dropouts.
//!
//! The log is read by `yule_log` (a maintained streaming ULog reader): `sensor_combined`
//! (`gyro_rad`, body FRD, rad/s), `vehicle_attitude` (`q`, body FRD to NED, `[w, x, y, z]`:
//! PX4's convention is ours) and, when logged, `vehicle_local_position` (`x, y, z` NED, m, and
//! `dist_bottom`, m). For each frame time `t_k`:
//!
//! * the rates are the mean of the gyro samples in `(t_(k-1), t_k]` (what a gyro integrated
//!   between frames gives, as `frames.csv` wants; the first frame uses the interval before it);
//!   none when the interval holds no sample (a dropout);
//! * the attitude is the slerp of the two attitude samples around `t_k`; none when they are
//!   more than [`MAX_GAP_S`] apart;
//! * the position and `dist_bottom` are interpolated linearly, with the same rule.
//!
//! Samples with a non-finite value, or a value beyond what `frames.csv` may hold (a rate beyond
//! [`MAX_RATE_RAD_S`], a position beyond [`MAX_POSITION_M`]: a sensor's glitch), are left out
//! and counted ([`Imported::skipped`]); a `dist_bottom` beyond it is taken as absent.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use ofio::input::{read_regular, InputError};
use ofvision::recorded::{FrameRow, MAX_POSITION_M, MAX_RATE_RAD_S};
use std::fmt;
use std::io::Cursor;
use std::path::Path;
/// The largest log read, bytes (2 GiB: hours of PX4 logging).
pub const MAX_LOG_BYTES: u64 = 2 << 30;

/// The widest gap between two samples interpolated across, s: wider is a dropout.
pub const MAX_GAP_S: f64 = 0.5;

/// The most frames an import or replay makes.
pub const MAX_FRAMES: usize = 1_000_000;

/// The topics read, as the derive macros map them (public inside this private module: the
/// macros' generated code needs it).
mod topics {
    use yule_log::{ULogData, ULogMessages};

    #[derive(ULogMessages)]
    pub enum Logged {
        SensorCombined(SensorCombined),
        VehicleAttitude(VehicleAttitude),
        VehicleLocalPosition(VehicleLocalPosition),
    }

    #[derive(ULogData)]
    pub struct SensorCombined {
        pub timestamp: u64,
        pub gyro_rad: Vec<f32>,
    }

    #[derive(ULogData)]
    pub struct VehicleAttitude {
        pub timestamp: u64,
        pub q: Vec<f32>,
    }

    #[derive(ULogData)]
    pub struct VehicleLocalPosition {
        pub timestamp: u64,
        pub x: f32,
        pub y: f32,
        pub z: f32,
        pub dist_bottom: Option<f32>,
    }
}

use topics::Logged;

/// A sample: the log's timestamp (us) and its values.
pub type Sample<const N: usize> = (u64, [f32; N]);

/// What a log gives, in the log's order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Imported {
    /// `sensor_combined.gyro_rad`, rad/s, body FRD.
    pub gyro: Vec<Sample<3>>,
    /// `vehicle_attitude.q`, `[w, x, y, z]`, body FRD to NED.
    pub attitude: Vec<Sample<4>>,
    /// `vehicle_local_position`: `x, y, z` NED (m) and `dist_bottom` (m, NaN when absent).
    pub position: Vec<Sample<4>>,
    /// Samples left out for a non-finite value, a value beyond its range (module doc) or a
    /// timestamp that goes back.
    pub skipped: usize,
    /// The log ends inside a message (a log cut short, as a power loss leaves it): read up to
    /// its last whole message, whose timestamp (us) this is.
    pub truncated_at_us: Option<u64>,
}

/// Why a log could not be used.
#[derive(Debug)]
pub enum UlogError {
    /// The file could not be read (missing, not a regular file, too large).
    Read(InputError),
    /// The ULog parser refused it.
    Parse(String),
    /// A topic the import needs is not in the log.
    Missing(&'static str),
    /// A setting out of range, or frame times outside the log.
    Invalid(String),
    /// A replay's folder could not be written.
    Write(ofvision::recorded::RecordedError),
}

impl fmt::Display for UlogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read(e) => e.fmt(f),
            Self::Parse(e) => write!(f, "not a ULog file PX4 writes: {e}"),
            Self::Missing(t) => write!(f, "the log has no `{t}` samples"),
            Self::Invalid(r) => f.write_str(r),
            Self::Write(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for UlogError {}

/// `values` as an array of `N` finite numbers, or none.
fn finite<const N: usize>(values: &[f32]) -> Option<[f32; N]> {
    let a: [f32; N] = values.get(..N)?.try_into().ok()?;
    a.iter().all(|v| v.is_finite()).then_some(a)
}

/// `values` as an array of `N` numbers each within `max` of 0 (so finite), or none.
fn within<const N: usize>(values: &[f32], max: f64) -> Option<[f32; N]> {
    finite::<N>(values).filter(|a| a.iter().all(|v| f64::from(v.abs()) <= max))
}

/// Push `(t, v)` when it is finite and does not go back in time; count it otherwise.
fn push<const N: usize>(to: &mut Vec<Sample<N>>, t: u64, v: Option<[f32; N]>, skipped: &mut usize) {
    match v {
        Some(v) if to.last().is_none_or(|l| l.0 < t) => to.push((t, v)),
        _ => *skipped += 1,
    }
}

/// Read a log's gyro, attitude and position samples.
pub fn read(path: &Path) -> Result<Imported, UlogError> {
    let mut bytes = read_regular(path, MAX_LOG_BYTES).map_err(UlogError::Read)?;
    let whole = whole_messages(&bytes);
    let cut = whole < bytes.len();
    bytes.truncate(whole);
    let parse = |e: &dyn fmt::Display| UlogError::Parse(format!("{}: {e}", path.display()));
    let stream = Logged::stream(Cursor::new(bytes)).map_err(|e| parse(&e))?;
    let mut out = Imported::default();
    for m in stream {
        match m.map_err(|e| parse(&e))? {
            Logged::SensorCombined(s) => {
                let rates = within(&s.gyro_rad, MAX_RATE_RAD_S);
                push(&mut out.gyro, s.timestamp, rates, &mut out.skipped);
            }
            Logged::VehicleAttitude(a) => {
                let q = finite::<4>(&a.q).filter(|q| q.iter().map(|v| v * v).sum::<f32>() > 0.5);
                push(&mut out.attitude, a.timestamp, q, &mut out.skipped);
            }
            Logged::VehicleLocalPosition(p) => {
                let d = p.dist_bottom.map(|d| within::<1>(&[d], MAX_POSITION_M));
                let d = d.flatten().map_or(f32::NAN, |[d]| d);
                let v = within::<3>(&[p.x, p.y, p.z], MAX_POSITION_M).map(|[x, y, z]| [x, y, z, d]);
                push(&mut out.position, p.timestamp, v, &mut out.skipped);
            }
        }
    }
    if cut {
        out.truncated_at_us = Some(last_timestamp(&out));
    }
    if cut && (out.gyro.is_empty() || out.attitude.is_empty()) {
        return Err(UlogError::Invalid(format!(
            "the log ends inside a message after {whole} bytes (cut short?), before both \
             `sensor_combined` and `vehicle_attitude` were logged"
        )));
    }
    if out.gyro.is_empty() {
        return Err(UlogError::Missing("sensor_combined"));
    }
    if out.attitude.is_empty() {
        return Err(UlogError::Missing("vehicle_attitude"));
    }
    Ok(out)
}

/// The length of `bytes` up to the end of its last whole message: a ULog is a 16-byte header,
/// then messages of a 3-byte header (`u16` payload size, little-endian, and a type byte) and
/// their payload. A log cut inside a message (a power loss) is read up to the message before:
/// the parser would otherwise decode the cut message from a partly filled buffer.
fn whole_messages(bytes: &[u8]) -> usize {
    const FILE_HEADER: usize = 16;
    let mut at = FILE_HEADER;
    while let Some(&[lo, hi, _]) = bytes.get(at..at + 3) {
        let end = at + 3 + usize::from(u16::from_le_bytes([lo, hi]));
        if end > bytes.len() {
            break;
        }
        at = end;
    }
    at.min(bytes.len())
}

/// The latest timestamp read, us.
fn last_timestamp(log: &Imported) -> u64 {
    let last = |s: Option<u64>| s.unwrap_or(0);
    last(log.gyro.last().map(|s| s.0))
        .max(last(log.attitude.last().map(|s| s.0)))
        .max(last(log.position.last().map(|s| s.0)))
}

/// The frame times (log clock, us): `frames` at `rate_hz` from `start_s` after the log's IMU
/// and attitude both begin, or given (a video's frame timestamps).
#[derive(Debug, Clone, PartialEq)]
pub enum FrameTimes {
    /// A fixed rate.
    Rate {
        /// Frames per second.
        rate_hz: f64,
        /// The first frame, s after the IMU and the attitude both begin.
        start_s: f64,
        /// Frames (at most to the log's end when `None`).
        frames: Option<usize>,
    },
    /// Each frame's timestamp, us in the log's clock, increasing.
    Given(Vec<u64>),
}

/// The timestamps of `times` inside the span where both the gyro and the attitude are logged.
pub fn frame_times(log: &Imported, times: &FrameTimes) -> Result<Vec<u64>, UlogError> {
    let (Some(g0), Some(a0), Some(g1), Some(a1)) = (
        log.gyro.first(),
        log.attitude.first(),
        log.gyro.last(),
        log.attitude.last(),
    ) else {
        return Err(UlogError::Missing("sensor_combined or vehicle_attitude"));
    };
    let (lo, hi) = (g0.0.max(a0.0), g1.0.min(a1.0));
    let out: Vec<u64> = match times {
        FrameTimes::Rate {
            rate_hz,
            start_s,
            frames,
        } => {
            if !(rate_hz.is_finite() && (0.1..=1000.0).contains(rate_hz)) {
                return Err(UlogError::Invalid(
                    "the frame rate must be 0.1 to 1000 Hz".into(),
                ));
            }
            if !(start_s.is_finite() && *start_s >= 0.0) {
                return Err(UlogError::Invalid(
                    "the start must be a non-negative number of seconds".into(),
                ));
            }
            let first = lo as f64 + start_s * 1e6;
            let n = frames.unwrap_or(MAX_FRAMES).min(MAX_FRAMES);
            (0..n)
                .map(|k| first + k as f64 * 1e6 / rate_hz)
                .take_while(|t| *t <= hi as f64)
                .map(|t| t.round() as u64)
                .collect()
        }
        FrameTimes::Given(t) if t.len() > MAX_FRAMES => {
            return Err(UlogError::Invalid(format!(
                "{} frame times: at most {MAX_FRAMES}",
                t.len()
            )));
        }
        FrameTimes::Given(t) => t.clone(),
    };
    if out.windows(2).any(|w| w[0] >= w[1]) {
        return Err(UlogError::Invalid("frame times must increase".into()));
    }
    match (out.first(), out.last()) {
        (Some(&f), Some(&l)) if f >= lo && l <= hi && out.len() >= 2 => Ok(out),
        _ => Err(UlogError::Invalid(format!(
            "fewer than two frames inside the log's IMU and attitude span ({:.3} to {:.3} s)",
            lo as f64 * 1e-6,
            hi as f64 * 1e-6
        ))),
    }
}

/// The mean gyro rate over `(from, to]`, rad/s, or none without a sample.
fn mean_rate(gyro: &[Sample<3>], from: u64, to: u64) -> Option<[f64; 3]> {
    let start = gyro.partition_point(|s| s.0 <= from);
    let end = gyro.partition_point(|s| s.0 <= to);
    let inside = gyro.get(start..end)?;
    if inside.is_empty() {
        return None;
    }
    let n = inside.len() as f64;
    Some(std::array::from_fn(|k| {
        inside.iter().map(|s| f64::from(s.1[k])).sum::<f64>() / n
    }))
}

/// The two samples around `t` (no more than [`MAX_GAP_S`] apart) and the fraction of the way.
fn around<const N: usize>(s: &[Sample<N>], t: u64) -> Option<(&Sample<N>, &Sample<N>, f64)> {
    let i = s.partition_point(|x| x.0 <= t);
    let a = s.get(i.checked_sub(1)?)?;
    if a.0 == t {
        return Some((a, a, 0.0));
    }
    let b = s.get(i)?;
    let gap = (b.0 - a.0) as f64;
    (gap * 1e-6 <= MAX_GAP_S).then(|| (a, b, (t - a.0) as f64 / gap))
}

/// The attitude at `t`, slerped.
pub fn attitude_at(att: &[Sample<4>], t: u64) -> Option<UnitQuaternion<f64>> {
    let (a, b, f) = around(att, t)?;
    let q = |s: &Sample<4>| {
        let v = s.1.map(f64::from);
        UnitQuaternion::from_quaternion(Quaternion::new(v[0], v[1], v[2], v[3]))
    };
    let (qa, mut qb) = (q(a), q(b));
    // q and -q are one rotation: interpolate the short way (and never between q and -q, whose
    // normalised lerp passes through zero).
    if qa.coords.dot(&qb.coords) < 0.0 {
        qb = UnitQuaternion::new_unchecked(-qb.into_inner());
    }
    // Slerp refuses two rotations too close to divide by the sine of their half angle: there
    // the normalised lerp is the same to rounding. nalgebra's slerp leaves the norm 1e-10 off
    // between nearly equal rotations: renormalise.
    let q = qa
        .try_slerp(&qb, f, 1e-9)
        .unwrap_or_else(|| qa.nlerp(&qb, f));
    Some(UnitQuaternion::new_normalize(*q.quaternion()))
}

/// The position (NED, m) and `dist_bottom` (m, NaN when absent) at `t`, interpolated.
fn position_at(pos: &[Sample<4>], t: u64) -> Option<(Vector3<f64>, f64)> {
    let (a, b, f) = around(pos, t)?;
    let v: [f64; 4] = std::array::from_fn(|k| {
        let (x, y) = (f64::from(a.1[k]), f64::from(b.1[k]));
        x + f * (y - x)
    });
    Some((Vector3::new(v[0], v[1], v[2]), v[3]))
}

/// `frames.csv`'s rows at the frame times `times` (us): rates, attitude, position and height
/// where the log has them (see the module doc).
pub fn frame_rows(log: &Imported, times: &[u64]) -> Vec<FrameRow> {
    let step = |k: usize| match (times.get(k), k.checked_sub(1).and_then(|j| times.get(j))) {
        (Some(&t), Some(&p)) => t - p,
        (Some(_), None) => times.get(1).zip(times.first()).map_or(0, |(b, a)| b - a),
        _ => 0,
    };
    times
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let rates = mean_rate(&log.gyro, t.saturating_sub(step(k)), t);
            let q = attitude_at(&log.attitude, t).map(|q| *q.quaternion());
            let p = position_at(&log.position, t);
            FrameRow {
                frame: u32::try_from(k).unwrap_or(u32::MAX),
                t_s: t as f64 * 1e-6,
                p_rad_s: rates.map(|r| r[0]),
                q_rad_s: rates.map(|r| r[1]),
                r_rad_s: rates.map(|r| r[2]),
                qw: q.map(|q| q.w),
                qx: q.map(|q| q.i),
                qy: q.map(|q| q.j),
                qz: q.map(|q| q.k),
                height_m: p.map(|p| p.1).filter(|d| d.is_finite()),
                a11: None,
                a12: None,
                a21: None,
                a22: None,
                bx_px: None,
                by_px: None,
                x_ned_m: p.map(|p| p.0.x),
                y_ned_m: p.map(|p| p.0.y),
                z_ned_m: p.map(|p| p.0.z),
            }
        })
        .collect()
}

/// Every row as the reader checks it ([`FrameRow::check`]): the first it would refuse, named
/// by its frame (the import's own filters leave none for frame times that increase).
pub fn check_rows(rows: &[FrameRow]) -> Result<(), String> {
    for (k, r) in rows.iter().enumerate() {
        r.check(k, k.checked_sub(1).and_then(|j| rows.get(j)))
            .map_err(|e| format!("frame {k}: {e} (frames.csv would not read back)"))?;
    }
    Ok(())
}

/// The rows as `frames.csv`, checked first ([`check_rows`]).
pub fn to_csv(rows: &[FrameRow]) -> Result<Vec<u8>, String> {
    check_rows(rows)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// What to replay of a log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Replay {
    /// The first frame, s after the IMU and the attitude both begin.
    pub start_s: f64,
    /// Frames (to the log's end, at most [`MAX_FRAMES`], when `None`).
    pub frames: Option<usize>,
    /// The flight is lifted so that its lowest point in the window is this high over the
    /// simulator's ground, m (a log's local z is relative to its take-off point). Ours: 2 m.
    pub min_height_m: f64,
    /// Sensor noise, gray levels, 1 sigma.
    pub pixel_noise: f64,
}

/// Render `rep`'s window of `log` with `sc`'s camera, ground texture and seed into the folder
/// `dir` (which the caller stages), in the recorded-frame format: the log's own gyro rates
/// and attitude in `frames.csv`, the lifted position, and the true `A|b` of every pair. Returns
/// the frames written.
pub fn replay(
    sc: &ofsim::scenario::Scenario,
    log: &Imported,
    rep: &Replay,
    dir: &Path,
) -> Result<usize, UlogError> {
    if !(rep.min_height_m.is_finite() && rep.min_height_m >= 0.5) {
        return Err(UlogError::Invalid(
            "the minimum height must be at least 0.5 m".into(),
        ));
    }
    if !ofsim::sensors::flow::pixel_noise_ok(rep.pixel_noise) {
        return Err(UlogError::Invalid(format!(
            "the pixel noise {}",
            ofsim::sensors::flow::PIXEL_NOISE_RANGE
        )));
    }
    let times = frame_times(
        log,
        &FrameTimes::Rate {
            rate_hz: sc.camera.rate_hz,
            start_s: rep.start_s,
            frames: rep.frames,
        },
    )?;
    let rows = frame_rows(log, &times);
    let poses = poses(&rows, rep.min_height_m)?;
    write_replay(sc, rep, &rows, &poses, dir)?;
    Ok(rows.len())
}

type Pose = (UnitQuaternion<f64>, Vector3<f64>);

/// Each frame's attitude and lifted position; an error names the first frame without them.
fn poses(rows: &[FrameRow], min_height_m: f64) -> Result<Vec<Pose>, UlogError> {
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        let (Some(q), Some(p)) = (r.attitude_wxyz(), r.position()) else {
            return Err(UlogError::Invalid(format!(
                "no attitude or local position at {:.3} s (frame {}): the replay needs both",
                r.t_s, r.frame
            )));
        };
        let q = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
        out.push((q, Vector3::new(p[0], p[1], p[2])));
    }
    let lowest = out.iter().map(|p| p.1.z).fold(f64::NEG_INFINITY, f64::max);
    for p in &mut out {
        p.1.z -= lowest + min_height_m;
    }
    Ok(out)
}

fn write_replay(
    sc: &ofsim::scenario::Scenario,
    rep: &Replay,
    rows: &[FrameRow],
    poses: &[Pose],
    dir: &Path,
) -> Result<(), UlogError> {
    let frames = rows.iter().zip(poses).map(|(row, (q, pos))| {
        let mut row = *row;
        (row.x_ned_m, row.y_ned_m, row.z_ned_m) = (Some(pos.x), Some(pos.y), Some(pos.z));
        row.height_m = Some(-pos.z);
        (row, *q, *pos)
    });
    crate::record::write_sequence(sc, rep.pixel_noise, frames, dir).map_err(UlogError::Write)
}

/// The samples read, as three CSVs (`gyro.csv`: `timestamp_us, x, y, z` rad/s;
/// `attitude.csv`: `timestamp_us, w, x, y, z`; `position.csv`: `timestamp_us, x, y, z,
/// dist_bottom` m), each value as the log's f32 printed to round-trip: what the import used,
/// for inspection and for checks against another reader.
pub fn samples_csv(log: &Imported) -> [(&'static str, String); 3] {
    fn table<const N: usize>(header: &str, s: &[Sample<N>]) -> String {
        let mut out = String::from(header);
        for (t, v) in s {
            out += &t.to_string();
            for x in v {
                out += &format!(",{x}");
            }
            out.push('\n');
        }
        out
    }
    [
        ("gyro.csv", table("timestamp_us,x,y,z\n", &log.gyro)),
        (
            "attitude.csv",
            table("timestamp_us,w,x,y,z\n", &log.attitude),
        ),
        (
            "position.csv",
            table("timestamp_us,x,y,z,dist_bottom\n", &log.position),
        ),
    ]
}
