//! Camera calibration files: OpenCV's (what `cv::FileStorage` writes after `calibrateCamera`
//! or `fisheye::calibrate`, and OpenCV's calibration sample) and ROS's `camera_info` YAML
//! (what `camera_calibration` writes), both read by OpenCV's own YAML parser.
//!
//! | key | OpenCV | ROS |
//! |---|---|---|
//! | image size | `image_width`, `image_height` | the same |
//! | `K` (3 x 3, row-major) | `camera_matrix` (`!!opencv-matrix`) | `camera_matrix: {rows, cols, data}` |
//! | distortion | `distortion_coefficients` (`k1 k2 p1 p2 [k3]`, or `k1 k2 k3 k4` with `fisheye_model: 1` or `distortion_model: fisheye`) | `distortion_coefficients: {rows, cols, data}` with `distortion_model: plumb_bob` or `equidistant` |
//!
//! Models beyond these (OpenCV's rational and thin-prism terms, ROS's `rational_polynomial`
//! with non-zero extra terms) are refused by name, never silently truncated. The lens is
//! checked over the image ([`ofio::Lens::validate`]).

use ofio::input::{read_text, InputError};
use ofio::{Distortion, Lens, LensError};
use opencv::core::{FileNode, FileStorage, FileStorage_FORMAT_YAML, FileStorage_MEMORY};
use opencv::prelude::*;
use std::fmt;
use std::path::{Path, PathBuf};

/// The largest calibration file read, bytes.
pub const MAX_CALIBRATION_BYTES: u64 = 1 << 20;

/// A calibration file's camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// The lens.
    pub lens: Lens,
    /// Image width, px.
    pub width_px: u32,
    /// Image height, px.
    pub height_px: u32,
}

/// A calibration file that cannot be used: the file and why.
#[derive(Debug)]
pub struct CalibrationError {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub kind: CalibrationErrorKind,
}

/// Why a calibration cannot be used.
#[derive(Debug)]
pub enum CalibrationErrorKind {
    /// It cannot be read.
    Read(InputError),
    /// OpenCV's parser refused it.
    Parse(String),
    /// A key is missing or has the wrong shape.
    Key {
        /// The key.
        key: &'static str,
        /// What it should be.
        expected: &'static str,
    },
    /// A distortion model this crate does not implement.
    Model(String),
    /// The lens is impossible.
    Lens(LensError),
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let CalibrationErrorKind::Read(e) = &self.kind {
            return e.fmt(f);
        }
        write!(f, "{}: ", self.path.display())?;
        match &self.kind {
            CalibrationErrorKind::Read(e) => e.fmt(f),
            CalibrationErrorKind::Parse(s) => write!(f, "not a YAML calibration: {s}"),
            CalibrationErrorKind::Key { key, expected } => {
                write!(f, "`{key}` must be {expected}")
            }
            CalibrationErrorKind::Model(m) => write!(
                f,
                "distortion model `{m}` is not supported (plumb_bob/radtan with k1 k2 p1 p2 \
                 [k3], or fisheye/equidistant with k1 k2 k3 k4)"
            ),
            CalibrationErrorKind::Lens(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for CalibrationError {}

/// Read a calibration file (OpenCV or ROS YAML).
pub fn read_calibration(path: &Path) -> Result<Calibration, CalibrationError> {
    let err = |kind| CalibrationError {
        path: path.to_owned(),
        kind,
    };
    let text =
        read_text(path, MAX_CALIBRATION_BYTES).map_err(|e| err(CalibrationErrorKind::Read(e)))?;
    parse_calibration(&text).map_err(err)
}

/// Parse a calibration's text (OpenCV or ROS YAML).
pub fn parse_calibration(text: &str) -> Result<Calibration, CalibrationErrorKind> {
    // OpenCV's parser wants its own header; ROS files have none.
    let text = if text.trim_start().starts_with("%YAML") {
        text.to_owned()
    } else {
        format!("%YAML:1.0\n---\n{text}")
    };
    let parse = |e: opencv::Error| CalibrationErrorKind::Parse(e.message);
    let fs =
        FileStorage::new(&text, FileStorage_MEMORY | FileStorage_FORMAT_YAML, "").map_err(parse)?;
    let root = fs.root(0).map_err(parse)?;
    let size = |key: &'static str| {
        number(&root, key)
            .filter(|v| {
                *v >= 1.0 && *v <= f64::from(ofio::image::MAX_IMAGE_SIDE_PX) && v.fract() == 0.0
            })
            .map(|v| v as u32)
            .ok_or(CalibrationErrorKind::Key {
                key,
                expected: "a whole number of pixels, 1 to 16384",
            })
    };
    let (width_px, height_px) = (size("image_width")?, size("image_height")?);
    let k = numbers(&root, "camera_matrix")
        .filter(|k| k.len() == 9)
        .ok_or(CalibrationErrorKind::Key {
            key: "camera_matrix",
            expected: "a 3 x 3 matrix",
        })?;
    if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(CalibrationErrorKind::Key {
            key: "camera_matrix",
            expected: "[fx 0 cx; 0 fy cy; 0 0 1] (no skew)",
        });
    }
    let lens = Lens {
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
        distortion: distortion(&root)?,
    };
    lens.validate(width_px, height_px)
        .map_err(CalibrationErrorKind::Lens)?;
    Ok(Calibration {
        lens,
        width_px,
        height_px,
    })
}

/// The distortion: its model from `distortion_model` or `fisheye_model`, its coefficients.
fn distortion(root: &FileNode) -> Result<Distortion, CalibrationErrorKind> {
    let model = text(root, "distortion_model");
    let fisheye = number(root, "fisheye_model").is_some_and(|v| v != 0.0);
    let d = match root.get("distortion_coefficients") {
        Ok(n) if !n.empty().unwrap_or(true) => values(&n).ok_or(CalibrationErrorKind::Key {
            key: "distortion_coefficients",
            expected: "a list of finite numbers (rows x cols of them, when given)",
        })?,
        _ => Vec::new(),
    };
    let at = |i: usize| d.get(i).copied().unwrap_or(0.0);
    let name = model.clone().unwrap_or_else(|| {
        if fisheye {
            "fisheye".into()
        } else {
            "plumb_bob".into()
        }
    });
    match name.as_str() {
        "plumb_bob" | "radtan" | "radial-tangential" | "rational_polynomial"
            if d.iter().skip(5).all(|c| *c == 0.0) =>
        {
            Ok(Distortion::Radtan {
                k1: at(0),
                k2: at(1),
                p1: at(2),
                p2: at(3),
                k3: at(4),
            })
        }
        "fisheye" | "equidistant" if d.len() <= 4 => Ok(Distortion::Fisheye {
            k1: at(0),
            k2: at(1),
            k3: at(2),
            k4: at(3),
        }),
        _ => Err(CalibrationErrorKind::Model(format!(
            "{name} with {} coefficients",
            d.len()
        ))),
    }
}

/// A number at `key`, if there is one.
fn number(root: &FileNode, key: &str) -> Option<f64> {
    let n = root.get(key).ok()?;
    (n.is_real().ok()? || n.is_int().ok()?).then(|| n.real().ok())?
}

/// A string at `key`, if there is one.
fn text(root: &FileNode, key: &str) -> Option<String> {
    let n = root.get(key).ok()?;
    n.is_string().ok()?.then(|| n.string().ok())?
}

/// The numbers of a matrix at `key`: an `!!opencv-matrix`, a ROS `{rows, cols, data}` or a
/// plain list.
fn numbers(root: &FileNode, key: &str) -> Option<Vec<f64>> {
    values(&root.get(key).ok()?)
}

/// The numbers of `n`: a list, or a matrix's `data` whose `rows` and `cols`, when given, count
/// them (a ROS file saying 2 x 3 over nine numbers is refused, not read as 3 x 3).
fn values(n: &FileNode) -> Option<Vec<f64>> {
    if n.is_map().ok()? {
        let data = values(&n.get("data").ok()?)?;
        let dim = |key: &str| -> Option<Option<usize>> {
            match n.get(key) {
                Ok(d) if !d.empty().unwrap_or(true) => {
                    let v = d.is_int().ok()?.then(|| d.to_i32().ok())??;
                    usize::try_from(v).ok().map(Some)
                }
                _ => Some(None),
            }
        };
        return match (dim("rows")?, dim("cols")?) {
            (Some(r), Some(c)) if r.checked_mul(c) != Some(data.len()) => None,
            _ => Some(data),
        };
    }
    if !n.is_seq().ok()? {
        return None;
    }
    let len = i32::try_from(n.size().ok()?).ok()?;
    (0..len)
        .map(|i| {
            let v = n.at(i).ok()?;
            (v.is_real().ok()? || v.is_int().ok()?).then(|| v.real().ok())?
        })
        .collect::<Option<Vec<f64>>>()
        .filter(|v| v.iter().all(|x| x.is_finite()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPENCV: &str = "%YAML:1.0
---
calibration_time: \"2024\"
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.2e+02, 0., 3.2e+02, 0., 5.21e+02, 2.4e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.8e-01, 7.4e-02, 1.0e-03, -2.0e-04, 0. ]
";

    const ROS: &str = "image_width: 752
image_height: 480
camera_name: cam0
camera_matrix:
  rows: 3
  cols: 3
  data: [458.654, 0, 367.215, 0, 457.296, 248.375, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [458.654, 0, 367.215, 0, 0, 457.296, 248.375, 0, 0, 0, 1, 0]
";

    #[test]
    fn opencv_and_ros_calibrations_are_read() {
        let c = parse_calibration(OPENCV).unwrap();
        assert_eq!((c.width_px, c.height_px), (640, 480));
        assert_eq!(
            (c.lens.fx_px, c.lens.fy_px, c.lens.cx_px, c.lens.cy_px),
            (520.0, 521.0, 320.0, 240.0)
        );
        assert_eq!(
            c.lens.distortion.coefficients(),
            vec![-0.28, 0.074, 1e-3, -2e-4, 0.0]
        );
        let r = parse_calibration(ROS).unwrap();
        assert_eq!((r.width_px, r.height_px), (752, 480));
        assert_eq!(r.lens.cx_px, 367.215);
        assert_eq!(r.lens.distortion.coefficients()[0], -0.28340811);
        let fisheye = ROS.replace("plumb_bob", "equidistant").replace(
            "cols: 5\n  data: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0]",
            "cols: 4\n  data: [-0.01, 0.002, 0, 0]",
        );
        let f = parse_calibration(&fisheye).unwrap();
        assert!(matches!(f.lens.distortion, Distortion::Fisheye { k1, .. } if k1 == -0.01));
    }

    #[test]
    fn bad_calibrations_say_what_is_wrong() {
        let no_k = OPENCV.replace("camera_matrix", "camera_matri");
        assert!(matches!(
            parse_calibration(&no_k),
            Err(CalibrationErrorKind::Key {
                key: "camera_matrix",
                ..
            })
        ));
        let rational = ROS.replace("plumb_bob", "rational_polynomial").replace(
            "cols: 5\n  data: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0]",
            "cols: 8\n  data: [-0.28, 0.07, 0, 0, 0, 0.1, 0, 0]",
        );
        let e = parse_calibration(&rational).unwrap_err();
        assert!(
            matches!(&e, CalibrationErrorKind::Model(m) if m.contains("rational_polynomial")),
            "{e:?}"
        );
        assert!(matches!(
            parse_calibration("image_width: [1, 2"),
            Err(CalibrationErrorKind::Parse(_)) | Err(CalibrationErrorKind::Key { .. })
        ));
        let folds = OPENCV.replace("-2.8e-01, 7.4e-02", "-9.0e-01, 0.0");
        assert!(matches!(
            parse_calibration(&folds),
            Err(CalibrationErrorKind::Lens(LensError::FoldsOver { .. }))
        ));
        let nan = OPENCV.replace("5.2e+02", ".nan");
        assert!(parse_calibration(&nan).is_err());
        // A matrix whose rows and cols do not count its numbers, in either format.
        for bad in [
            ROS.replacen("rows: 3", "rows: 2", 1),
            ROS.replace("rows: 1\n  cols: 5", "rows: 1\n  cols: 4"),
            OPENCV.replace("rows: 5", "rows: 4"),
            ROS.replacen("rows: 3", "rows: -3", 1),
        ] {
            let e = parse_calibration(&bad).unwrap_err();
            assert!(matches!(e, CalibrationErrorKind::Key { .. }), "{e:?}");
        }
        let e = read_calibration(Path::new("/nonexistent/cam.yaml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/cam.yaml"), "{e}");
    }
}
