//! The recorded-frame format (documented in `data/README.md`): a folder with
//!
//! * `camera.toml`: `f_px`, `width_px`, `height_px`, optional `cx_px`, `cy_px` (principal point,
//!   default the image centre), `section_px` (default 200), `video` (a file OpenCV reads, instead
//!   of `frames/`);
//! * `frames.csv`: a row per frame: `frame, t_s, p_rad_s, q_rad_s, r_rad_s, qw, qx, qy, qz`
//!   (body rates averaged over the interval from the previous frame, as a gyro integrated between
//!   frames gives; attitude body to NED at the frame),
//!   then optional `height_m`, the ground-truth `a11, a12, a21, a22, bx_px, by_px` of the
//!   displacement from the previous frame to this one (centred section coordinates), and the
//!   pose `x_ned_m, y_ned_m, z_ned_m`; an optional value is an empty cell;
//! * `frames/000000.png`, `frames/000001.png`, ...: 8-bit (or colour, converted) frames.
//!
//! Every error names the file, the row and the reason.

use crate::GrayImage;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    /// Body rate about x, rad/s.
    pub p_rad_s: f64,
    /// Body rate about y, rad/s.
    pub q_rad_s: f64,
    /// Body rate about z, rad/s.
    pub r_rad_s: f64,
    /// Attitude quaternion w (body to NED).
    pub qw: f64,
    /// Attitude quaternion x.
    pub qx: f64,
    /// Attitude quaternion y.
    pub qy: f64,
    /// Attitude quaternion z.
    pub qz: f64,
    /// Height above ground, m.
    pub height_m: Option<f64>,
    /// Truth `A_xx` from the previous frame.
    pub a11: Option<f64>,
    /// Truth `A_xy`.
    pub a12: Option<f64>,
    /// Truth `A_yx`.
    pub a21: Option<f64>,
    /// Truth `A_yy`.
    pub a22: Option<f64>,
    /// Truth `b_x`, px.
    pub bx_px: Option<f64>,
    /// Truth `b_y`, px.
    pub by_px: Option<f64>,
    /// Position north, m.
    pub x_ned_m: Option<f64>,
    /// Position east, m.
    pub y_ned_m: Option<f64>,
    /// Position down, m.
    pub z_ned_m: Option<f64>,
}

impl FrameRow {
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
    video: Option<opencv::videoio::VideoCapture>,
}

fn e(path: &Path, what: impl std::fmt::Display) -> String {
    format!("{}: {what}", path.display())
}

impl Sequence {
    /// Open and validate a sequence folder.
    pub fn open(dir: &Path) -> Result<Self, String> {
        let cam_path = dir.join("camera.toml");
        let text = std::fs::read_to_string(&cam_path)
            .map_err(|x| e(&cam_path, format!("cannot read: {x}")))?;
        let camera: Camera = toml::from_str(&text).map_err(|x| e(&cam_path, x.message()))?;
        if !(camera.f_px > 0.0 && camera.f_px.is_finite())
            || camera.width_px == 0
            || camera.height_px == 0
        {
            return Err(e(
                &cam_path,
                "f_px, width_px and height_px must be positive",
            ));
        }
        if camera.section_px < 32 || camera.section_px > camera.width_px.min(camera.height_px) {
            return Err(e(
                &cam_path,
                "section_px must be at least 32 and fit in the frame",
            ));
        }
        let csv_path = dir.join("frames.csv");
        let mut reader = csv::Reader::from_path(&csv_path).map_err(|x| e(&csv_path, x))?;
        let mut rows: Vec<FrameRow> = Vec::new();
        for (i, rec) in reader.deserialize::<FrameRow>().enumerate() {
            let line = i + 2;
            let r = rec.map_err(|x| e(&csv_path, format!("row {line}: {x}")))?;
            let finite = [
                r.t_s, r.p_rad_s, r.q_rad_s, r.r_rad_s, r.qw, r.qx, r.qy, r.qz,
            ]
            .iter()
            .all(|x| x.is_finite());
            if !finite {
                return Err(e(&csv_path, format!("row {line}: a value is not finite")));
            }
            let qn = (r.qw * r.qw + r.qx * r.qx + r.qy * r.qy + r.qz * r.qz).sqrt();
            if (qn - 1.0).abs() > 1e-3 {
                return Err(e(
                    &csv_path,
                    format!("row {line}: the quaternion's norm is {qn}, not 1"),
                ));
            }
            if r.frame as usize != i {
                return Err(e(
                    &csv_path,
                    format!(
                        "row {line}: frame {} where {i} was expected (missing frame?)",
                        r.frame
                    ),
                ));
            }
            if let Some(prev) = rows.last() {
                if r.t_s <= prev.t_s {
                    return Err(e(&csv_path, format!("row {line}: time does not increase")));
                }
            }
            rows.push(r);
        }
        if rows.len() < 2 {
            return Err(e(&csv_path, "needs at least two frames"));
        }
        let video = match &camera.video {
            Some(v) => {
                let p = dir.join(v);
                let cap = opencv::videoio::VideoCapture::from_file(
                    p.to_string_lossy().as_ref(),
                    opencv::videoio::CAP_ANY,
                )
                .map_err(|x| e(&p, x))?;
                if !cap.is_opened().unwrap_or(false) {
                    return Err(e(&p, "OpenCV cannot open this video"));
                }
                Some(cap)
            }
            None => None,
        };
        Ok(Self {
            dir: dir.to_owned(),
            camera,
            rows,
            video,
        })
    }

    /// Path of frame `i` in a PNG sequence.
    pub fn frame_path(&self, i: usize) -> PathBuf {
        self.dir.join("frames").join(format!("{i:06}.png"))
    }

    /// The next frame's central section (frames are read in order).
    pub fn section(&mut self, i: usize) -> Result<GrayImage, String> {
        let full = match &mut self.video {
            None => GrayImage::load_png(&self.frame_path(i))?,
            Some(cap) => {
                let mut m = opencv::core::Mat::default();
                let ok = cap.read(&mut m).map_err(|x| e(&self.dir, x))?;
                if !ok || m.empty() {
                    return Err(e(&self.dir, format!("video ended before frame {i}")));
                }
                let mut g = opencv::core::Mat::default();
                if m.channels() == 1 {
                    g = m;
                } else {
                    opencv::imgproc::cvt_color_def(&m, &mut g, opencv::imgproc::COLOR_BGR2GRAY)
                        .map_err(|x| e(&self.dir, x))?;
                }
                let data = g.data_bytes().map_err(|x| e(&self.dir, x))?.to_vec();
                GrayImage {
                    width: g.cols() as u32,
                    height: g.rows() as u32,
                    data,
                }
            }
        };
        let c = &self.camera;
        if (full.width, full.height) != (c.width_px, c.height_px) {
            return Err(format!(
                "{}: frame is {}x{}, camera.toml says {}x{}",
                self.frame_path(i).display(),
                full.width,
                full.height,
                c.width_px,
                c.height_px
            ));
        }
        let s = c.section_px;
        let cx = c.cx_px.unwrap_or((f64::from(c.width_px) - 1.0) / 2.0);
        let cy = c.cy_px.unwrap_or((f64::from(c.height_px) - 1.0) / 2.0);
        let x0 = (cx - (f64::from(s) - 1.0) / 2.0).round();
        let y0 = (cy - (f64::from(s) - 1.0) / 2.0).round();
        if x0 < 0.0 || y0 < 0.0 || x0 as u32 + s > full.width || y0 as u32 + s > full.height {
            return Err(e(
                &self.dir,
                "the section around the principal point leaves the frame",
            ));
        }
        let (x0, y0) = (x0 as usize, y0 as usize);
        let mut out = GrayImage::new(s, s);
        for r in 0..s as usize {
            let src = (y0 + r) * full.width as usize + x0;
            out.data[r * s as usize..(r + 1) * s as usize]
                .copy_from_slice(&full.data[src..src + s as usize]);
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
    pub fn create(dir: &Path, camera: &Camera) -> Result<Self, String> {
        std::fs::create_dir_all(dir.join("frames")).map_err(|x| e(dir, x))?;
        let text = toml::to_string(camera).map_err(|x| e(dir, x))?;
        ofsim::output::write_atomic(&dir.join("camera.toml"), text.as_bytes())
            .map_err(|x| e(dir, x))?;
        Ok(Self {
            dir: dir.to_owned(),
            rows: Vec::new(),
        })
    }

    /// Add a frame and its row (`row.frame` is set here).
    pub fn push(&mut self, frame: &GrayImage, mut row: FrameRow) -> Result<(), String> {
        row.frame = self.rows.len() as u32;
        frame.save_png(
            &self
                .dir
                .join("frames")
                .join(format!("{:06}.png", row.frame)),
        )?;
        self.rows.push(row);
        Ok(())
    }

    /// Write `frames.csv`.
    pub fn finish(self) -> Result<(), String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &self.rows {
            w.serialize(r).map_err(|x| e(&self.dir, x))?;
        }
        let bytes = w.into_inner().map_err(|x| e(&self.dir, x))?;
        ofsim::output::write_atomic(&self.dir.join("frames.csv"), &bytes)
            .map_err(|x| e(&self.dir, x))
    }
}
