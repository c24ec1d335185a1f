//! The recorded-frame format (documented in `data/README.md`): a folder with
//!
//! * `camera.toml`: `f_px`, `width_px`, `height_px`, optional `cx_px`, `cy_px` (principal point,
//!   default the image centre), `section_px` (default 200), `video` (a file OpenCV reads, instead
//!   of `frames/`);
//! * `frames.csv`: a row per frame: `frame, t_s`, then optional `p_rad_s, q_rad_s, r_rad_s`
//!   (body rates averaged over the interval from the previous frame, as a gyro integrated between
//!   frames gives), `qw, qx, qy, qz` (attitude body to NED at the frame), `height_m`, the ground-truth `a11, a12, a21, a22, bx_px, by_px` of the
//!   displacement from the previous frame to this one (centred section coordinates), and the
//!   pose `x_ned_m, y_ned_m, z_ned_m`; an optional value is an empty cell or a column left out
//!   (frames alone need only `frame, t_s`);
//! * `frames/000000.png`, `frames/000001.png`, ...: 8-bit (or colour, converted) frames; or
//!   `frames/000000.jpg`, ... (`.jpeg` too), as a camera saves them, told by the first frame's
//!   name.
//!
//! Every error names the file, the row (the CSV's line), the column and the reason
//! ([`RecordedError`]).
//! Every file is read only if it is a regular file within its size limit.

use crate::GrayImage;
use ofio::input::{read_regular, read_text};
use ofio::output::{write_atomic, OutputError};
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The largest `camera.toml` read, bytes.
pub const MAX_CAMERA_BYTES: u64 = 64 << 10;

/// The largest `frames.csv` read, bytes (256 MiB: millions of frames).
pub const MAX_FRAMES_CSV_BYTES: u64 = 256 << 20;

/// What is wrong with a recorded folder.
#[derive(Debug)]
pub enum RecordedErrorKind {
    /// A file could not be read (missing, not a regular file, too large).
    Read(ofio::input::InputError),
    /// `camera.toml` is not valid (TOML, a key that does not exist, a wrong type).
    Camera(String),
    /// A value out of range.
    Invalid(&'static str),
    /// A CSV row that does not parse.
    Csv(String),
    /// A frame number out of sequence.
    MissingFrame {
        /// The number expected.
        expected: usize,
        /// The number found.
        found: u32,
    },
    /// The quaternion's norm is not within 1e-3 of one.
    QuaternionNorm(f64),
    /// Fewer than two frames.
    TooFewFrames,
    /// A video that OpenCV cannot open or that ends early.
    Video(String),
    /// A frame of another size than `camera.toml` says.
    FrameSize {
        /// The frame's (width, height).
        found: (u32, u32),
        /// `camera.toml`'s.
        expected: (u32, u32),
    },
    /// A frame image that cannot be read.
    Image(ofio::ImageError),
    /// A file could not be written.
    Output(OutputError),
    /// The calibration file `camera.toml` names cannot be used.
    Calibration(crate::calibration::CalibrationError),
    /// The lens is impossible or cannot be inverted over the frame.
    Lens(ofio::LensError),
}

/// An error in a recorded folder: the file, the row (line of `frames.csv`, from 1) when there
/// is one, and what is wrong.
#[derive(Debug)]
pub struct RecordedError {
    /// The file (or the folder).
    pub path: PathBuf,
    /// The line of `frames.csv`.
    pub row: Option<usize>,
    /// What is wrong.
    pub kind: RecordedErrorKind,
}

impl fmt::Display for RecordedErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read(e) => e.fmt(f),
            Self::Camera(e) | Self::Csv(e) | Self::Video(e) => f.write_str(e),
            Self::Invalid(r) => f.write_str(r),
            Self::MissingFrame { expected, found } => write!(
                f,
                "frame {found} where {expected} was expected (missing frame?)"
            ),
            Self::QuaternionNorm(n) => write!(f, "the quaternion's norm is {n}, not 1"),
            Self::TooFewFrames => f.write_str("needs at least two frames"),
            Self::FrameSize { found, expected } => write!(
                f,
                "frame is {}x{}, camera.toml says {}x{}",
                found.0, found.1, expected.0, expected.1
            ),
            Self::Image(e) => e.fmt(f),
            Self::Output(e) => e.fmt(f),
            Self::Calibration(e) => e.fmt(f),
            Self::Lens(e) => write!(f, "[lens]: {e}"),
        }
    }
}

impl fmt::Display for RecordedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // A read or decode error already names its file.
        if let RecordedErrorKind::Read(e) | RecordedErrorKind::Image(ofio::ImageError::Input(e)) =
            &self.kind
        {
            return e.fmt(f);
        }
        if let RecordedErrorKind::Image(e @ ofio::ImageError::Decode { .. }) = &self.kind {
            return e.fmt(f);
        }
        write!(f, "{}", self.path.display())?;
        if let Some(r) = self.row {
            write!(f, ": row {r}")?;
        }
        write!(f, ": {}", self.kind)
    }
}

impl std::error::Error for RecordedError {}

impl RecordedError {
    /// Whether an error of [`Sequence::section`] is its frame's own (an image missing,
    /// undecodable or of the wrong size, a video frame that cannot be read), so that the frames
    /// around it can still be read; otherwise it is the folder's (its section, say).
    pub fn is_frame_local(&self) -> bool {
        matches!(
            self.kind,
            RecordedErrorKind::Image(_)
                | RecordedErrorKind::FrameSize { .. }
                | RecordedErrorKind::Video(_)
        )
    }
}

fn e(path: &Path, kind: RecordedErrorKind) -> RecordedError {
    RecordedError {
        path: path.to_owned(),
        row: None,
        kind,
    }
}

fn at_row(path: &Path, row: usize, kind: RecordedErrorKind) -> RecordedError {
    RecordedError {
        path: path.to_owned(),
        row: Some(row),
        kind,
    }
}

/// `camera.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Focal length, px.
    pub f_px: f64,
    /// Frame width, px.
    pub width_px: u32,
    /// Frame height, px.
    pub height_px: u32,
    /// Principal point x, px (default: the centre).
    #[serde(default)]
    pub cx_px: Option<f64>,
    /// Principal point y, px (default: the centre).
    #[serde(default)]
    pub cy_px: Option<f64>,
    /// Side of the central section, px.
    #[serde(default = "default_section")]
    pub section_px: u32,
    /// A video file (relative to the folder) in place of `frames/`.
    #[serde(default)]
    pub video: Option<String>,
    /// The real lens the frames were taken through (`fx_px, fy_px, cx_px, cy_px` and the
    /// distortion, as a scenario's `[camera.lens]`); `f_px` is then the ideal pinhole the
    /// estimates are in, and `cx_px`, `cy_px` above are not given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lens: Option<ofio::Lens>,
    /// An OpenCV or ROS calibration YAML (relative to the folder) giving the lens instead.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<String>,
}

fn default_section() -> u32 {
    200
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameRow {
    /// Frame index, from 0, consecutive.
    pub frame: u32,
    /// Time, s, increasing.
    pub t_s: f64,
    /// Body rate about x, rad/s (the three rates are given together or not at all).
    #[serde(default)]
    pub p_rad_s: Option<f64>,
    /// Body rate about y, rad/s.
    #[serde(default)]
    pub q_rad_s: Option<f64>,
    /// Body rate about z, rad/s.
    #[serde(default)]
    pub r_rad_s: Option<f64>,
    /// Attitude quaternion w (body to NED; the four given together or not at all).
    #[serde(default)]
    pub qw: Option<f64>,
    /// Attitude quaternion x.
    #[serde(default)]
    pub qx: Option<f64>,
    /// Attitude quaternion y.
    #[serde(default)]
    pub qy: Option<f64>,
    /// Attitude quaternion z.
    #[serde(default)]
    pub qz: Option<f64>,
    /// Height above ground, m.
    #[serde(default)]
    pub height_m: Option<f64>,
    /// Truth `A_xx` from the previous frame.
    #[serde(default)]
    pub a11: Option<f64>,
    /// Truth `A_xy`.
    #[serde(default)]
    pub a12: Option<f64>,
    /// Truth `A_yx`.
    #[serde(default)]
    pub a21: Option<f64>,
    /// Truth `A_yy`.
    #[serde(default)]
    pub a22: Option<f64>,
    /// Truth `b_x`, px.
    #[serde(default)]
    pub bx_px: Option<f64>,
    /// Truth `b_y`, px.
    #[serde(default)]
    pub by_px: Option<f64>,
    /// Position north, m.
    #[serde(default)]
    pub x_ned_m: Option<f64>,
    /// Position east, m.
    #[serde(default)]
    pub y_ned_m: Option<f64>,
    /// Position down, m.
    #[serde(default)]
    pub z_ned_m: Option<f64>,
}

impl FrameRow {
    /// The body rates `[p, q, r]`, rad/s, when recorded.
    pub fn rates(&self) -> Option<[f64; 3]> {
        Some([self.p_rad_s?, self.q_rad_s?, self.r_rad_s?])
    }

    /// The attitude quaternion `[w, x, y, z]` (body to NED), when recorded.
    pub fn attitude_wxyz(&self) -> Option<[f64; 4]> {
        Some([self.qw?, self.qx?, self.qy?, self.qz?])
    }

    /// The ground-truth `A|b` from the previous frame, when recorded.
    pub fn truth(&self) -> Option<([[f64; 2]; 2], [f64; 2])> {
        Some((
            [[self.a11?, self.a12?], [self.a21?, self.a22?]],
            [self.bx_px?, self.by_px?],
        ))
    }

    /// The position, when recorded.
    pub fn position(&self) -> Option<[f64; 3]> {
        Some([self.x_ned_m?, self.y_ned_m?, self.z_ned_m?])
    }
}

/// A recorded sequence.
#[derive(Debug)]
pub struct Sequence {
    /// Its folder.
    pub dir: PathBuf,
    /// The camera.
    pub camera: Camera,
    /// The rows, validated.
    pub rows: Vec<FrameRow>,
    /// The lens, from `[lens]` or the calibration file (none: a pinhole).
    pub lens: Option<ofio::Lens>,
    /// The frames' file extension: `png`, or `jpg`/`jpeg` when the first frame is one.
    pub frame_ext: &'static str,
    video: Option<opencv::videoio::VideoCapture>,
}

/// The extensions a frame file may have, in the order they are looked for.
pub const FRAME_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// The extension of `dir`'s frames: that of the first frame found (`png` when none is, so
/// that a missing frame is named as the format's PNG).
fn frame_ext(dir: &Path) -> &'static str {
    FRAME_EXTENSIONS
        .into_iter()
        .find(|ext| dir.join("frames").join(format!("000000.{ext}")).is_file())
        .unwrap_or("png")
}

/// `camera.toml`'s checks: positive finite focal length, sides up to ofio's limit, a section of
/// 32 px or more inside the frame, a principal point inside the frame.
fn check_camera(c: &Camera) -> Result<(), &'static str> {
    let side = |s: u32| (1..=ofio::image::MAX_IMAGE_SIDE_PX).contains(&s);
    let focal = ofio::image::FOCAL_LENGTH_RANGE_PX.contains(&c.f_px);
    if !(focal && side(c.width_px) && side(c.height_px)) {
        return Err("f_px must be 1 to 1e6 px, width_px and height_px 1 to 16384");
    }
    if c.section_px < 32 || c.section_px > c.width_px.min(c.height_px) {
        return Err("section_px must be at least 32 and fit in the frame");
    }
    let inside =
        |p: Option<f64>, n: u32| p.is_none_or(|p| p.is_finite() && p >= 0.0 && p <= f64::from(n));
    if !(inside(c.cx_px, c.width_px) && inside(c.cy_px, c.height_px)) {
        return Err("cx_px and cy_px must be finite and inside the frame");
    }
    Ok(())
}

/// The lens of `camera.toml`: its `[lens]`, or its calibration file, checked over the frame.
fn read_lens(dir: &Path, camera: &Camera) -> Result<Option<ofio::Lens>, RecordedError> {
    let path = dir.join("camera.toml");
    let invalid = |r| e(&path, RecordedErrorKind::Invalid(r));
    if (camera.lens.is_some() || camera.calibration.is_some())
        && (camera.cx_px.is_some() || camera.cy_px.is_some())
    {
        return Err(invalid(
            "cx_px and cy_px are the lens's when a lens or a calibration is given",
        ));
    }
    let lens = match (&camera.lens, &camera.calibration) {
        (Some(_), Some(_)) => return Err(invalid("give a [lens] or a calibration, not both")),
        (Some(l), None) => Some(*l),
        (None, Some(file)) => {
            let c = crate::calibration::read_calibration(&dir.join(file))
                .map_err(|x| e(&path, RecordedErrorKind::Calibration(x)))?;
            if (c.width_px, c.height_px) != (camera.width_px, camera.height_px) {
                return Err(invalid(
                    "the calibration's image size is not camera.toml's width_px x height_px",
                ));
            }
            Some(c.lens)
        }
        (None, None) => None,
    };
    if let Some(l) = &lens {
        l.validate(camera.width_px, camera.height_px)
            .map_err(|x| e(&path, RecordedErrorKind::Lens(x)))?;
    }
    Ok(lens)
}

fn read_camera(dir: &Path) -> Result<Camera, RecordedError> {
    let path = dir.join("camera.toml");
    let text =
        read_text(&path, MAX_CAMERA_BYTES).map_err(|x| e(&path, RecordedErrorKind::Read(x)))?;
    let camera: Camera = ofio::toml_input::parse_toml(&text)
        .map_err(|x| e(&path, RecordedErrorKind::Camera(x.to_string())))?;
    check_camera(&camera).map_err(|r| e(&path, RecordedErrorKind::Invalid(r)))?;
    Ok(camera)
}

/// The largest body rate a row may give, rad/s: far beyond any gyro's range (a 2000 deg/s
/// MEMS gyro reads 35 rad/s).
pub const MAX_RATE_RAD_S: f64 = 1e3;
/// The largest term of a true `A` a row may give: a pair whose frames still overlap has terms
/// near 1 (the ground's scale between two frames).
pub const MAX_TRUE_A: f64 = 1e3;
/// The largest true `b` a row may give, px: beyond any frame's side (16384 px).
pub const MAX_TRUE_B_PX: f64 = 1e6;
/// The farthest position a row may give, m, per axis.
pub const MAX_POSITION_M: f64 = 1e7;

/// The largest `|t_s|` a row may give, s: past Unix time (1.8e9 s) by a factor of five, where an
/// f64 still resolves 2 us.
pub const MAX_TIME_S: f64 = 1e10;

/// A row's values within their physical ranges, so that no statistic of them overflows (a
/// true `b` of 1e300 px made a std of `inf`).
fn check_ranges(r: &FrameRow) -> Result<(), RecordedErrorKind> {
    let within = |v: &[Option<f64>], max: f64| v.iter().flatten().all(|x| x.abs() <= max);
    if !within(&[r.p_rad_s, r.q_rad_s, r.r_rad_s], MAX_RATE_RAD_S) {
        return Err(RecordedErrorKind::Invalid(
            "a body rate is beyond 1e3 rad/s (p_rad_s, q_rad_s, r_rad_s are rad/s)",
        ));
    }
    if !within(&[r.a11, r.a12, r.a21, r.a22], MAX_TRUE_A) {
        return Err(RecordedErrorKind::Invalid(
            "a true A term is beyond 1e3 (a11..a22 map one frame to the next: near 1)",
        ));
    }
    if !within(&[r.bx_px, r.by_px], MAX_TRUE_B_PX) {
        return Err(RecordedErrorKind::Invalid("a true b is beyond 1e6 px"));
    }
    if r.t_s.abs() > MAX_TIME_S {
        return Err(RecordedErrorKind::Invalid(
            "a time is beyond 1e10 s (t_s is s: Unix time is 1.8e9)",
        ));
    }
    if !within(&[r.x_ned_m, r.y_ned_m, r.z_ned_m], MAX_POSITION_M) {
        return Err(RecordedErrorKind::Invalid(
            "a position is beyond 1e7 m (x_ned_m, y_ned_m, z_ned_m are m)",
        ));
    }
    Ok(())
}

impl FrameRow {
    /// The reader's checks of this row as row `index` (from 0) after `prev`: every value finite
    /// and within its range ([`MAX_TIME_S`], [`MAX_RATE_RAD_S`], [`MAX_TRUE_A`],
    /// [`MAX_TRUE_B_PX`], [`MAX_POSITION_M`]), the rates and the quaternion whole or absent,
    /// the quaternion of unit norm, `frame` equal to `index`, time increasing. Writers check
    /// with it, so that what they write reads back.
    pub fn check(&self, index: usize, prev: Option<&FrameRow>) -> Result<(), RecordedErrorKind> {
        check_row(self, index, prev)
    }
}

/// One row's checks (`i` its index): every value finite and in range ([`check_ranges`]), the
/// rates and the quaternion whole or absent, the quaternion of unit norm, frames consecutive,
/// time increasing.
fn check_row(r: &FrameRow, i: usize, prev: Option<&FrameRow>) -> Result<(), RecordedErrorKind> {
    let optional = [
        r.p_rad_s, r.q_rad_s, r.r_rad_s, r.qw, r.qx, r.qy, r.qz, r.height_m, r.a11, r.a12, r.a21,
        r.a22, r.bx_px, r.by_px, r.x_ned_m, r.y_ned_m, r.z_ned_m,
    ];
    if !r.t_s.is_finite() || optional.iter().flatten().any(|x| !x.is_finite()) {
        return Err(RecordedErrorKind::Invalid("a value is not finite"));
    }
    check_ranges(r)?;
    let rates = [r.p_rad_s, r.q_rad_s, r.r_rad_s];
    if r.rates().is_none() && rates.iter().any(Option::is_some) {
        return Err(RecordedErrorKind::Invalid(
            "p_rad_s, q_rad_s and r_rad_s are given together or not at all",
        ));
    }
    let quat = [r.qw, r.qx, r.qy, r.qz];
    match r.attitude_wxyz() {
        None if quat.iter().any(Option::is_some) => {
            return Err(RecordedErrorKind::Invalid(
                "qw, qx, qy and qz are given together or not at all",
            ));
        }
        Some(q) => {
            let qn = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if (qn - 1.0).abs() > 1e-3 {
                return Err(RecordedErrorKind::QuaternionNorm(qn));
            }
        }
        None => {}
    }
    if r.frame as usize != i {
        return Err(RecordedErrorKind::MissingFrame {
            expected: i,
            found: r.frame,
        });
    }
    if prev.is_some_and(|p| r.t_s <= p.t_s) {
        return Err(RecordedErrorKind::Invalid("time does not increase"));
    }
    Ok(())
}

/// A CSV error as the column it is in and the reason, without the csv crate's own numbering
/// (the caller names the file and the line).
fn csv_reason(x: &csv::Error, headers: &csv::StringRecord) -> String {
    match x.kind() {
        csv::ErrorKind::Deserialize { err, .. } => {
            let reason = match err.kind() {
                csv::DeserializeErrorKind::Message(m) => m.clone(),
                csv::DeserializeErrorKind::ParseFloat(e) => format!("not a number ({e})"),
                csv::DeserializeErrorKind::ParseInt(e) => format!("not an integer ({e})"),
                other => other.to_string(),
            };
            match err.field().and_then(|k| headers.get(k as usize)) {
                Some(name) => format!("column `{name}`: {reason}"),
                None => reason,
            }
        }
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} fields where the header has {expected_len}"),
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_owned(),
        _ => x.to_string(),
    }
}

fn read_rows(dir: &Path) -> Result<Vec<FrameRow>, RecordedError> {
    let path = dir.join("frames.csv");
    let bytes = read_regular(&path, MAX_FRAMES_CSV_BYTES)
        .map_err(|x| e(&path, RecordedErrorKind::Read(x)))?;
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let headers = reader
        .headers()
        .map_err(|x| {
            at_row(
                &path,
                1,
                RecordedErrorKind::Csv(csv_reason(&x, &csv::StringRecord::new())),
            )
        })?
        .clone();
    for need in ["frame", "t_s"] {
        if !headers.iter().any(|h| h == need) {
            return Err(at_row(
                &path,
                1,
                RecordedErrorKind::Csv(format!("no column `{need}`")),
            ));
        }
    }
    let mut rows: Vec<FrameRow> = Vec::new();
    for (i, rec) in reader.deserialize::<FrameRow>().enumerate() {
        let line = i + 2;
        let r = rec.map_err(|x| {
            let line = x.position().map_or(line, |p| p.line() as usize);
            at_row(
                &path,
                line,
                RecordedErrorKind::Csv(csv_reason(&x, &headers)),
            )
        })?;
        check_row(&r, i, rows.last()).map_err(|k| at_row(&path, line, k))?;
        rows.push(r);
    }
    if rows.len() < 2 {
        return Err(e(&path, RecordedErrorKind::TooFewFrames));
    }
    Ok(rows)
}

fn open_video(dir: &Path, name: &str) -> Result<opencv::videoio::VideoCapture, RecordedError> {
    let p = dir.join(name);
    if !p.is_file() {
        return Err(e(&p, RecordedErrorKind::Video("not a regular file".into())));
    }
    let video = |x: String| e(&p, RecordedErrorKind::Video(x));
    let cap = opencv::videoio::VideoCapture::from_file(
        p.to_string_lossy().as_ref(),
        opencv::videoio::CAP_ANY,
    )
    .map_err(|x| video(x.to_string()))?;
    if !cap.is_opened().unwrap_or(false) {
        return Err(video("OpenCV cannot open this video".into()));
    }
    Ok(cap)
}

impl Sequence {
    /// Open and validate a sequence folder.
    pub fn open(dir: &Path) -> Result<Self, RecordedError> {
        let camera = read_camera(dir)?;
        let lens = read_lens(dir, &camera)?;
        let rows = read_rows(dir)?;
        let video = camera
            .video
            .as_deref()
            .map(|v| open_video(dir, v))
            .transpose()?;
        Ok(Self {
            dir: dir.to_owned(),
            frame_ext: frame_ext(dir),
            camera,
            rows,
            lens,
            video,
        })
    }

    /// The image pixel of the section's top-left pixel: the `section_px` square around the
    /// principal point, rounded to whole pixels.
    pub fn section_origin(&self) -> (f64, f64) {
        let c = &self.camera;
        let s = f64::from(c.section_px);
        let (cx, cy) = match &self.lens {
            Some(l) => (l.cx_px, l.cy_px),
            None => (
                c.cx_px.unwrap_or((f64::from(c.width_px) - 1.0) / 2.0),
                c.cy_px.unwrap_or((f64::from(c.height_px) - 1.0) / 2.0),
            ),
        };
        (
            (cx - (s - 1.0) / 2.0).round(),
            (cy - (s - 1.0) / 2.0).round(),
        )
    }

    /// The lens the estimators measure this sequence's sections through (none: a pinhole;
    /// [`crate::AffineEstimator::set_lens`]).
    pub fn section_lens(&self) -> Option<crate::lens::SectionLens> {
        let s = self.camera.section_px;
        self.lens.map(|lens| crate::lens::SectionLens {
            lens,
            origin_px: self.section_origin(),
            section_px: (s, s),
            f_ideal_px: self.camera.f_px,
        })
    }

    /// Path of frame `i` in a sequence of image files (of [`Sequence::frame_ext`]).
    pub fn frame_path(&self, i: usize) -> PathBuf {
        self.dir
            .join("frames")
            .join(format!("{i:06}.{}", self.frame_ext))
    }

    /// Frame `i` whole (frames are read in order).
    pub fn frame(&mut self, i: usize) -> Result<GrayImage, RecordedError> {
        let Some(cap) = &mut self.video else {
            let p = self.frame_path(i);
            return GrayImage::load(&p).map_err(|x| e(&p, RecordedErrorKind::Image(x)));
        };
        let video = |x: String| e(&self.dir, RecordedErrorKind::Video(x));
        let mut m = opencv::core::Mat::default();
        let ok = cap.read(&mut m).map_err(|x| video(x.to_string()))?;
        if !ok || m.empty() {
            return Err(video(format!("video ended before frame {i}")));
        }
        let mut g = opencv::core::Mat::default();
        if m.channels() == 1 {
            g = m;
        } else {
            opencv::imgproc::cvt_color_def(&m, &mut g, opencv::imgproc::COLOR_BGR2GRAY)
                .map_err(|x| video(x.to_string()))?;
        }
        let data = g.data_bytes().map_err(|x| video(x.to_string()))?.to_vec();
        let (w, h) = (
            u32::try_from(g.cols()).unwrap_or(0),
            u32::try_from(g.rows()).unwrap_or(0),
        );
        GrayImage::from_raw(w, h, data).map_err(|x| e(&self.dir, RecordedErrorKind::Image(x)))
    }

    /// Frame `i`'s central section (frames are read in order).
    pub fn section(&mut self, i: usize) -> Result<GrayImage, RecordedError> {
        let full = self.frame(i)?;
        let c = &self.camera;
        if (full.width, full.height) != (c.width_px, c.height_px) {
            return Err(e(
                &self.frame_path(i),
                RecordedErrorKind::FrameSize {
                    found: (full.width, full.height),
                    expected: (c.width_px, c.height_px),
                },
            ));
        }
        let s = c.section_px;
        let (x0, y0) = self.section_origin();
        if x0 < 0.0
            || y0 < 0.0
            || x0 + f64::from(s) > f64::from(full.width)
            || y0 + f64::from(s) > f64::from(full.height)
        {
            return Err(e(
                &self.dir,
                RecordedErrorKind::Invalid(
                    "the section around the principal point leaves the frame",
                ),
            ));
        }
        let (x0, y0, s) = (x0 as usize, y0 as usize, s as usize);
        let w = full.width as usize;
        let mut out = GrayImage::new(s as u32, s as u32);
        for (r, row) in out.data.chunks_mut(s).enumerate() {
            let src = (y0 + r) * w + x0;
            if let Some(from) = full.data.get(src..src + s) {
                row.copy_from_slice(from);
            }
        }
        Ok(out)
    }
}

/// Writes a PNG sequence.
pub struct SequenceWriter {
    dir: PathBuf,
    rows: Vec<FrameRow>,
}

impl SequenceWriter {
    /// Create the folder and write `camera.toml`.
    pub fn create(dir: &Path, camera: &Camera) -> Result<Self, RecordedError> {
        let text = toml::to_string(camera)
            .map_err(|x| e(dir, RecordedErrorKind::Camera(x.to_string())))?;
        write_atomic(&dir.join("camera.toml"), text.as_bytes())
            .map_err(|x| e(dir, RecordedErrorKind::Output(x)))?;
        Ok(Self {
            dir: dir.to_owned(),
            rows: Vec::new(),
        })
    }

    /// Add a frame and its row (`row.frame` is set here).
    ///
    /// The row is checked as the reader checks it ([`FrameRow::check`]): a row the reader would
    /// refuse (a value beyond its range, time that does not increase) is refused here, naming
    /// its line of `frames.csv`, and nothing of that frame is written.
    pub fn push(&mut self, frame: &GrayImage, mut row: FrameRow) -> Result<(), RecordedError> {
        let index = self.rows.len();
        row.frame = u32::try_from(index).unwrap_or(u32::MAX);
        row.check(index, self.rows.last()).map_err(|k| {
            // Line 1 is the header.
            at_row(&self.dir.join("frames.csv"), index + 2, k)
        })?;
        let p = self
            .dir
            .join("frames")
            .join(format!("{:06}.png", row.frame));
        frame
            .save_png(&p)
            .map_err(|x| e(&p, RecordedErrorKind::Image(x)))?;
        self.rows.push(row);
        Ok(())
    }

    /// Write `frames.csv`.
    pub fn finish(self) -> Result<(), RecordedError> {
        let csv_err = |x: String| e(&self.dir, RecordedErrorKind::Csv(x));
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &self.rows {
            w.serialize(r).map_err(|x| csv_err(x.to_string()))?;
        }
        let bytes = w.into_inner().map_err(|x| csv_err(x.to_string()))?;
        write_atomic(&self.dir.join("frames.csv"), &bytes)
            .map_err(|x| e(&self.dir, RecordedErrorKind::Output(x)))
    }
}
