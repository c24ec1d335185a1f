//! The target from the frames: a landing pad of nested ArUco markers, found in a view of the
//! image, its centre as a camera pixel with a confidence, and a tracker that says which view
//! of the next frame to look in.
//!
//! ## The pad
//!
//! [`PadSpec`] lists the pad's markers (DICT_4X4_50 ids and sides). The default,
//! [`PadSpec::nested_aruco`], is three markers centred on one another, each eight times smaller
//! than the one around it (4 m, 0.5 m, 62.5 mm): the 4 m marker is read from the paper's start,
//! 35 m from the pad, and the 62.5 mm one fills a third of the image at the 0.2 m skid height,
//! where the whole image covers 0.6 m of ground. Every marker's centre is the pad's centre, so
//! whichever markers are whole in the view give the target.
//!
//! ## A detection
//!
//! [`PadDetector::detect`] runs OpenCV's `aruco::detectMarkers` on a view (each marker's
//! corners refined to subpixel over a window sized to its cells: [`MIN_SUBPIX_MODULE_PX`]) and
//! keeps the markers of the pad. Each gives the pad's centre as the intersection
//! of its diagonals (the image of a square's centre under perspective). The pad's markers lie
//! in one plane about one centre, so all of them show the same pixels a metre: a smaller
//! marker whose scale is more than [`SCALE_TOLERANCE`] off the largest's, or which is under
//! [`MIN_READABLE_SIDE_PX`] view pixels, is a false reading inside a larger marker's pattern
//! (DICT_4X4_50's codes recur in its cells: in ofsitl's frames id 0 was read at 28 px inside a
//! 137 px id 45, where the true id 0 is 17 px) and is set aside. A detection is refused ([`TargetMiss`]) when no pad marker is found, when one id is
//! found twice, or when the markers kept disagree on the centre by more than a tenth of the
//! smallest one's side: the controller then gets no target measurement and holds (ofcore's
//! documented hold and fallback). The centre is the side-weighted mean of the markers' centres.
//!
//! Confidence, 0 to 1: `min(1, (s - 12) / 28)` for the largest marker of side `s` view pixels
//! (a marker is decoded from about 12 px; from 40 px its corners are good to a tenth of a
//! pixel), plus 0.25 for each further marker that agrees, at most 1.
//!
//! ## Noisy views
//!
//! A view whose sensor noise, measured on the view itself ([`crate::noise_level`]), is above
//! [`DENOISE_ABOVE_GRAY`] is smoothed by a 3 x 3 median before the search: noise breaks the
//! markers' edges into many small contours, each a candidate OpenCV warps and decodes, so that
//! on noisy views the search grew slow and missed the pad (`vision_all_tracking` at 20 gray
//! levels of pixel noise: the frame's detection, pad and obstacles, 20-21 ms median, the pad
//! missed in 20 of 430 frames, its centre 4.9 px off at the 99th percentile; smoothed, 9-14
//! ms, no miss, 2.1 px). A median keeps the cells' edges where a Gaussian would round them.
//! Views at the simulator's nominal noise are searched as they are.
//!
//! ## Tracking
//!
//! [`PadTracker`] plans each frame's [`View`]: around the predicted centre, wide enough for the
//! largest marker that fits in [`MAX_TRACKED_SIDE_PX`] with a margin for the motion between
//! frames, binned so that the view is at most [`MAX_VIEW_PX`] across; after a miss it searches
//! the whole image, coarse to fine (binned by 3, 2, then 1). A camera delivers the whole
//! image; cropping and binning it to the plan costs nothing next to detecting on all of it.

use crate::lens::ImageLens;
use crate::param_range::{require, BadParameter};
use crate::GrayImage;
use ofio::View;
use opencv::core::{self, Mat, Point2f, Vector};
use opencv::prelude::*;
use std::fmt;

/// One marker of a pad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadMarker {
    /// Its id in DICT_4X4_50.
    pub id: i32,
    /// Its side, the black border included, m.
    pub side_m: f64,
}

/// The markers of a pad, all centred on the pad's centre, largest first.
#[derive(Debug, Clone, PartialEq)]
pub struct PadSpec {
    /// The markers.
    pub markers: Vec<PadMarker>,
}

impl PadSpec {
    /// The nested pad: ids 16, 45 and 0 of DICT_4X4_50, 4 m, 0.5 m and 62.5 mm (ofsim's
    /// `nested_aruco` pad draws it).
    pub fn nested_aruco() -> Self {
        Self {
            markers: vec![
                PadMarker {
                    id: 16,
                    side_m: 4.0,
                },
                PadMarker {
                    id: 45,
                    side_m: 0.5,
                },
                PadMarker {
                    id: 0,
                    side_m: 0.0625,
                },
            ],
        }
    }

    /// `Ok` for 1 to 50 markers of distinct ids of DICT_4X4_50 (0 to 49), each side positive
    /// and at most 1000 m; the first that is not, otherwise. [`PadDetector::new`] checks it.
    pub fn check(&self) -> Result<(), BadParameter> {
        let n = self.markers.len();
        require((1..=50).contains(&n), "markers", n, "1 to 50 markers")?;
        for (i, m) in self.markers.iter().enumerate() {
            require(
                (0..50).contains(&m.id),
                "markers.id",
                m.id,
                "0 to 49 (DICT_4X4_50)",
            )?;
            let twice = self.markers.iter().skip(i + 1).any(|o| o.id == m.id);
            require(!twice, "markers.id", m.id, "distinct: each id once")?;
            let s = m.side_m;
            require(
                s > 0.0 && s <= 1000.0,
                "markers.side_m",
                s,
                "above 0 and at most 1000 m",
            )?;
        }
        Ok(())
    }

    fn side_of(&self, id: i32) -> Option<f64> {
        self.markers.iter().find(|m| m.id == id).map(|m| m.side_m)
    }
}

/// The pad found in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetDetection {
    /// The pad's centre, camera pixels from the principal point (image x, y); through a lens
    /// ([`PadDetector::with_lens`]), the ideal pinhole's.
    pub pixel: (f64, f64),
    /// The pad's centre in the view's own coordinates (sensor pixels from the image centre;
    /// `pixel` without a lens): where the tracker frames its next view.
    pub sensor_px: (f64, f64),
    /// Confidence, 0 to 1 (module doc).
    pub confidence: f64,
    /// Pad markers found (and agreeing).
    pub markers: u32,
    /// The side of the largest marker found, camera pixels.
    pub largest_side_px: f64,
    /// The pad's scale: camera pixels a metre of pad at the largest marker's distance.
    pub px_per_m: f64,
}

/// Why a frame gave no target.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetMiss {
    /// No marker of the pad in the view.
    NotFound {
        /// Markers of other ids found.
        others: u32,
    },
    /// The markers found do not make one pad (an id twice, or centres apart).
    Ambiguous(String),
    /// The view cannot be searched (empty, or its buffer does not match its size).
    BadView(String),
    /// OpenCV failed.
    OpenCv(String),
    /// The pad's spec is outside its range ([`PadSpec::check`]).
    BadParameter(BadParameter),
}

impl fmt::Display for TargetMiss {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFound { others: 0 } => f.write_str("no pad marker in the view"),
            Self::NotFound { others } => {
                write!(
                    f,
                    "no pad marker in the view ({others} markers of other ids)"
                )
            }
            Self::Ambiguous(s) => write!(f, "ambiguous pad: {s}"),
            Self::BadView(s) => write!(f, "bad view: {s}"),
            Self::OpenCv(s) => write!(f, "OpenCV: {s}"),
            Self::BadParameter(p) => p.fmt(f),
        }
    }
}

impl std::error::Error for TargetMiss {}

impl From<opencv::Error> for TargetMiss {
    fn from(e: opencv::Error) -> Self {
        Self::OpenCv(e.to_string())
    }
}

/// A marker of the pad found in a view, in camera pixels.
#[derive(Debug, Clone, Copy)]
struct Found {
    side_m: f64,
    centre: (f64, f64),
    side_px: f64,
    /// The side in the view's own pixels.
    view_side_px: f64,
}

/// Markers as OpenCV returns them: each one's four corners, and the ids.
type Markers = (Vector<Vector<Point2f>>, Vector<i32>);

/// A marker's module (one of the six cells across it, the black border's included), view
/// pixels, from which its corners are refined to subpixel by `cornerSubPix` over a window sized
/// to its cells; smaller markers keep the corners OpenCV's contour refinement gives.
///
/// OpenCV 4.6 refines every marker over one fixed window (`cornerRefinementWinSize`, 5 px each
/// way): on a marker of 40 view pixels, the size the tracker frames it at, a window turned
/// against the marker's edges reaches past its border cell (inside, onto the code's cells;
/// outside, past the white quiet zone onto the ground) and the corner is pulled onto their
/// edges, at any yaw but about 0. An axis-aligned window of half-width `w` reaches
/// `w (|cos t| + |sin t|)` along a marker edge at angle `t`, so the window here is the largest
/// that stays within 0.9 of a module of the corner with a pixel to spare for the corner's first
/// guess: `w = floor(0.9 m / s - 1)`, `s = |cos t| + |sin t|` measured from the corners, 2 to 5
/// px (5 for the tracked marker axis-aligned, as OpenCV's; 3 at 45 deg).
///
/// Measured on 200 seeded views from 10 to 35 m at random yaw, the 4 m marker framed as the
/// tracker frames it (`cargo run --release -p ofvision --example pad_corners`): the pad's centre
/// 0.049 px from the truth at the median, 0.10 at the 90th percentile, 0.20 at most; with
/// OpenCV's fixed window 0.49, 2.9 and 4.9; with contour refinement alone 0.093, 0.21 and 0.35.
/// In the whole image binned by 3 (`-- 15 35 3`), where the search finds the marker 11 to 27 px
/// across, contour refinement is the better (0.36 px median against 1.2 for the fixed window),
/// so small markers keep it. OpenCV 4.9 made a change of the same kind
/// (`relativeCornerRefinmentWinSize`).
pub const MIN_SUBPIX_MODULE_PX: f32 = 4.0;

/// A marker's corners refined to subpixel by `cornerSubPix` over a window sized to its cells,
/// when its module (a sixth of its side) is at least [`MIN_SUBPIX_MODULE_PX`] (whose doc says
/// why, and how well); as found otherwise.
fn refined(
    image: &impl core::ToInputArray,
    corners: Vector<Point2f>,
) -> Result<Vector<Point2f>, opencv::Error> {
    let p: Vec<Point2f> = corners.iter().collect();
    // Each edge's length and its extent along the image axes (|dx| + |dy|).
    let edge = |i: usize| match (p.get(i), p.get((i + 1) % 4)) {
        (Some(a), Some(b)) => (
            (a.x - b.x).hypot(a.y - b.y),
            (a.x - b.x).abs() + (a.y - b.y).abs(),
        ),
        _ => (f32::NAN, f32::NAN),
    };
    let (len, extent) = (0..4)
        .map(edge)
        .fold((0.0, 0.0), |(l, e), (a, b)| (l + a, e + b));
    let module = len / 24.0;
    if p.len() != 4 || module.is_nan() || module < MIN_SUBPIX_MODULE_PX {
        return Ok(corners);
    }
    let spread = extent / len; // 1 for an axis-aligned marker, sqrt(2) at 45 deg
    let half = (0.9 * module / spread - 1.0).floor().clamp(2.0, 5.0) as i32;
    let mut out = corners;
    let stop = core::TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 | core::TermCriteria_Type::EPS as i32,
        30,
        0.1,
    )?;
    opencv::imgproc::corner_sub_pix(
        image,
        &mut out,
        core::Size::new(half, half),
        core::Size::new(-1, -1),
        stop,
    )?;
    Ok(out)
}

/// The sensor noise above which a view is smoothed (a 3 x 3 median) before its markers are
/// searched, gray levels (1 sigma, measured on the view: [`crate::noise_level`]). Three times
/// the simulator's nominal 2; every view of the shipped vision scenarios measures 2.5 or less,
/// so none is smoothed there. From `vision_all_tracking` at 7 to 20 gray levels of pixel noise
/// (module doc): the detection takes a third to a half less time, the pad is missed in 0
/// frames instead of 20 at 20 gray levels, and its centre is 0.02-0.03 px farther from the
/// truth (median) at 7-10.
pub const DENOISE_ABOVE_GRAY: f64 = 6.0;

/// Finds a pad in views.
pub struct PadDetector {
    spec: PadSpec,
    denoise_above_gray: f64,
    dictionary: core::Ptr<opencv::aruco::Dictionary>,
    params: core::Ptr<opencv::aruco::DetectorParameters>,
    /// OpenCV's fixed corner half-window, px, instead of the one sized to each marker.
    fixed_window_px: Option<i32>,
    lens: Option<ImageLens>,
}

impl PadDetector {
    /// A detector of `spec`'s markers.
    pub fn new(spec: PadSpec) -> Result<Self, TargetMiss> {
        spec.check().map_err(TargetMiss::BadParameter)?;
        let dictionary = opencv::aruco::get_predefined_dictionary(
            opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50,
        )?;
        let mut params = opencv::aruco::DetectorParameters::create()?;
        // Contour refinement here, then `cornerSubPix` over a window from each marker's size
        // (`refined`).
        params.set_corner_refinement_method(opencv::aruco::CORNER_REFINE_CONTOUR);
        Ok(Self {
            spec,
            denoise_above_gray: DENOISE_ABOVE_GRAY,
            dictionary,
            params,
            fixed_window_px: None,
            lens: None,
        })
    }

    /// The same detector refining corners as OpenCV 4.6 does, `cornerSubPix` over a fixed
    /// half-window of `px` view pixels for every marker (5: OpenCV's default, and this
    /// detector's before); `None`: the window sized to each marker ([`MIN_SUBPIX_MODULE_PX`]). A
    /// window outside 1 to 20 px is refused when [`PadDetector::detect`] runs.
    pub fn with_corner_window(mut self, px: Option<i32>) -> Self {
        self.fixed_window_px = px;
        if let Some(w) = px {
            self.params
                .set_corner_refinement_method(opencv::aruco::CORNER_REFINE_SUBPIX);
            self.params.set_corner_refinement_win_size(w);
        } else {
            self.params
                .set_corner_refinement_method(opencv::aruco::CORNER_REFINE_CONTOUR);
        }
        self
    }

    /// The same detector smoothing views whose noise is above `gray` levels instead of
    /// [`DENOISE_ABOVE_GRAY`] (infinity or NaN: never; 0: every view with any noise).
    pub fn with_denoise_above(self, gray: f64) -> Self {
        Self {
            denoise_above_gray: gray,
            ..self
        }
    }

    /// The same detector for views of a real camera's image: each view is resampled into the
    /// ideal pinhole ([`ImageLens::rectified`]) and the markers found there, so that their
    /// edges are straight and their diagonals meet at their centres (found in the distorted
    /// view, two corners of a 116 px marker 350 px off the axis of a k1 = -0.1 lens came out
    /// 1.7 view px off, the centre 5 px); the pixel is the ideal pinhole's (none: a pinhole).
    pub fn with_lens(self, lens: Option<ImageLens>) -> Self {
        Self { lens, ..self }
    }

    /// The pad.
    pub fn spec(&self) -> &PadSpec {
        &self.spec
    }

    /// The pad in `image`, which shows `view` of the camera's image.
    pub fn detect(&self, image: &GrayImage, view: &View) -> Result<TargetDetection, TargetMiss> {
        if let Some(w) = self.fixed_window_px {
            require((1..=20).contains(&w), "corner_window_px", w, "1 to 20 px")
                .map_err(TargetMiss::BadParameter)?;
        }
        let n = image.width as usize * image.height as usize;
        if n == 0 || image.data.len() != n {
            return Err(TargetMiss::BadView(format!(
                "{} x {} px with {} bytes",
                image.width,
                image.height,
                image.data.len()
            )));
        }
        let Some(lens) = self.lens else {
            return self.detect_in(image, view);
        };
        let (image, ideal) = lens
            .rectified(image, view)
            .ok_or_else(|| TargetMiss::BadView(format!("{view:?} cannot be undistorted")))?;
        let d = self.detect_in(&image, &ideal)?;
        Ok(TargetDetection {
            sensor_px: lens.sensor(d.pixel.0, d.pixel.1),
            ..d
        })
    }

    /// OpenCV's markers in `m`: their corners (`refined`) and ids.
    fn markers(&self, m: &impl core::ToInputArray) -> Result<Markers, TargetMiss> {
        let (mut corners, mut ids) = (Vector::<Vector<Point2f>>::new(), Vector::<i32>::new());
        opencv::aruco::detect_markers(
            m,
            &self.dictionary,
            &mut corners,
            &mut ids,
            &self.params,
            &mut core::no_array(),
        )?;
        if self.fixed_window_px.is_some() {
            return Ok((corners, ids));
        }
        let mut out = Vector::<Vector<Point2f>>::with_capacity(corners.len());
        for c in corners.iter() {
            out.push(refined(m, c)?);
        }
        Ok((out, ids))
    }

    /// The pad in the pinhole `image` of `view`.
    fn detect_in(&self, image: &GrayImage, view: &View) -> Result<TargetDetection, TargetMiss> {
        let src =
            Mat::new_rows_cols_with_data(image.height as i32, image.width as i32, &image.data)?;
        let (corners, ids) = match crate::noise_level::noise_sigma_gray(image) {
            Some(sigma) if sigma > self.denoise_above_gray => {
                let mut smooth = Mat::default();
                opencv::imgproc::median_blur(&src, &mut smooth, 3)?;
                self.markers(&smooth)?
            }
            _ => self.markers(&src)?,
        };
        let mut found = Vec::new();
        let mut others = 0;
        for (id, c) in ids.iter().zip(corners.iter()) {
            let Some(side_m) = self.spec.side_of(id) else {
                others += 1;
                continue;
            };
            if found.iter().any(|(i, _): &(i32, Found)| *i == id) {
                return Err(TargetMiss::Ambiguous(format!("marker {id} found twice")));
            }
            if let Some(f) = marker(&c, view, side_m) {
                found.push((id, f));
            }
        }
        combine(&found.iter().map(|(_, f)| *f).collect::<Vec<_>>(), others).map_err(|e| match e {
            TargetMiss::Ambiguous(why) => {
                let list: Vec<String> = found
                    .iter()
                    .map(|(id, f)| {
                        format!(
                            "{id} at ({:.1}, {:.1}) px, {:.1} px a side",
                            f.centre.0, f.centre.1, f.side_px
                        )
                    })
                    .collect();
                TargetMiss::Ambiguous(format!("{why}: {}", list.join("; ")))
            }
            e => e,
        })
    }
}

/// A marker's centre (its diagonals' intersection) and side in camera pixels, from its four
/// corners in view pixels; `None` for a degenerate quadrilateral.
fn marker(c: &Vector<Point2f>, view: &View, side_m: f64) -> Option<Found> {
    let p: Vec<(f64, f64)> = c
        .iter()
        .map(|q| view.to_camera(f64::from(q.x), f64::from(q.y)))
        .collect();
    let [a, b, cc, d] = <[(f64, f64); 4]>::try_from(p).ok()?;
    let centre = diagonals_crossing([a, b, cc, d])?;
    let len = |u: (f64, f64), v: (f64, f64)| ((u.0 - v.0).powi(2) + (u.1 - v.1).powi(2)).sqrt();
    let side_px = 0.25 * (len(a, b) + len(b, cc) + len(cc, d) + len(d, a));
    (side_px.is_finite() && centre.0.is_finite() && centre.1.is_finite()).then_some(Found {
        side_m,
        centre,
        side_px,
        view_side_px: side_px / view.step,
    })
}

/// Where the diagonals `a-c` and `b-d` of the quadrilateral `[a, b, c, d]` cross (a marker's
/// centre, in whatever pixels the corners are given); `None` when they are parallel.
pub fn diagonals_crossing([a, b, c, d]: [(f64, f64); 4]) -> Option<(f64, f64)> {
    // a + s (c - a) = b + t (d - b).
    let (r, q) = ((c.0 - a.0, c.1 - a.1), (d.0 - b.0, d.1 - b.1));
    let den = r.0 * q.1 - r.1 * q.0;
    if den.abs() < 1e-9 {
        return None;
    }
    let s = ((b.0 - a.0) * q.1 - (b.1 - a.1) * q.0) / den;
    Some((a.0 + s * r.0, a.1 + s * r.1))
}

/// The largest relative difference of a marker's pixels a metre from the largest marker's for
/// it to count as the same pad's (module doc): the perspective of a tilted view changes nested
/// markers' scales by a few per cent; false readings come at about half the scale.
pub const SCALE_TOLERANCE: f64 = 0.25;

/// The smallest side, view pixels, at which a marker smaller than the largest found counts: a
/// 4 x 4 code in its border is 6 cells across, and decoding needs 2 px a cell. Smaller readings
/// beside a larger marker are its cells read as a code (ofsitl's frames: "id 45" at 6 view px
/// inside id 16, whose 0.67 m cells are within [`SCALE_TOLERANCE`] of id 45's 0.5 m).
pub const MIN_READABLE_SIDE_PX: f64 = 12.0;

/// One pad from the markers found, or why not.
fn combine(found: &[Found], others: u32) -> Result<TargetDetection, TargetMiss> {
    let Some(largest) = found.iter().max_by(|a, b| a.side_px.total_cmp(&b.side_px)) else {
        return Err(TargetMiss::NotFound { others });
    };
    let scale = |f: &Found| f.side_px / f.side_m;
    let readable = |f: &Found| f.view_side_px >= MIN_READABLE_SIDE_PX;
    let found: Vec<Found> = found
        .iter()
        .filter(|f| {
            std::ptr::eq(*f, largest)
                || (readable(f) && (scale(f) / scale(largest) - 1.0).abs() <= SCALE_TOLERANCE)
        })
        .copied()
        .collect();
    let smallest = found
        .iter()
        .map(|f| f.side_px)
        .fold(f64::INFINITY, f64::min);
    let w: f64 = found.iter().map(|f| f.side_px).sum();
    let centre = found.iter().fold((0.0, 0.0), |acc, f| {
        (
            acc.0 + f.centre.0 * f.side_px / w,
            acc.1 + f.centre.1 * f.side_px / w,
        )
    });
    for f in &found {
        let off = ((f.centre.0 - centre.0).powi(2) + (f.centre.1 - centre.1).powi(2)).sqrt();
        if off > 0.1 * smallest {
            return Err(TargetMiss::Ambiguous(format!(
                "marker centres {off:.1} px apart (the smallest marker is {smallest:.1} px)"
            )));
        }
    }
    let base = ((largest.side_px - 12.0) / 28.0).clamp(0.0, 1.0);
    let confidence = (base + 0.25 * (found.len() as f64 - 1.0)).min(1.0);
    Ok(TargetDetection {
        pixel: centre,
        sensor_px: centre,
        confidence,
        markers: found.len() as u32,
        largest_side_px: largest.side_px,
        px_per_m: largest.side_px / largest.side_m,
    })
}

/// The largest marker side the tracker frames, camera pixels: a third of our 900 px image, so
/// that the marker stays whole while the vehicle turns.
pub const MAX_TRACKED_SIDE_PX: f64 = 300.0;

/// The largest view the tracker asks for, view pixels a side.
pub const MAX_VIEW_PX: u32 = 128;

/// The tracker's square view about a marker `side_px` camera pixels across, in an image whose
/// longer side is `image_px`: the marker's extent with its white quiet zone (8/6 of its side),
/// twice over for the motion between frames, plus 32 px, at most the image; binned so that it
/// is at most [`MAX_VIEW_PX`] view pixels across. `(step, view pixels a side)`.
pub fn tracked_window(side_px: f64, image_px: f64) -> (f64, u32) {
    let window = (2.0 * side_px * 8.0 / 6.0 + 32.0).min(image_px);
    let step = (window / f64::from(MAX_VIEW_PX)).max(1.0);
    (step, (window / step).ceil() as u32)
}

/// The smallest marker side the tracker frames, camera pixels (smaller markers of the pad are
/// not yet readable).
const MIN_TRACKED_SIDE_PX: f64 = 24.0;

/// The camera the tracker plans views of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageFrame {
    /// Image width, px.
    pub width_px: u32,
    /// Image height, px.
    pub height_px: u32,
}

/// What the tracker keeps between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    pixel: (f64, f64),
    px_per_m: f64,
}

/// Plans each frame's view of the pad and keeps the track.
pub struct PadTracker {
    detector: PadDetector,
    image: ImageFrame,
    track: Option<Track>,
    /// Searches since the track was lost (the search's binning cycles 3, 2, 1).
    searches: u32,
}

impl PadTracker {
    /// A tracker of `detector`'s pad in an image of `image`'s size.
    pub fn new(detector: PadDetector, image: ImageFrame) -> Self {
        Self {
            detector,
            image,
            track: None,
            searches: 0,
        }
    }

    /// True while the pad is tracked (the next view is a window around it).
    pub fn tracking(&self) -> bool {
        self.track.is_some()
    }

    /// The view to capture next, the pad predicted to have moved by `shift_px` (camera pixels:
    /// the image motion the rates predict over the frame interval) since the last detection.
    pub fn plan(&self, shift_px: (f64, f64)) -> View {
        let (w, h) = (
            f64::from(self.image.width_px),
            f64::from(self.image.height_px),
        );
        let Some(t) = self.track else {
            let step = [3.0, 2.0, 1.0][(self.searches % 3) as usize];
            return View {
                u0: -w / 2.0,
                v0: -h / 2.0,
                step,
                width: (w / step).floor().max(1.0) as u32,
                height: (h / step).floor().max(1.0) as u32,
            };
        };
        // The largest marker that fits; its extent with its white quiet zone (8/6 of its side),
        // twice over for the motion between frames, and a fixed margin.
        let sides = self
            .detector
            .spec
            .markers
            .iter()
            .map(|m| m.side_m * t.px_per_m);
        let side = sides
            .clone()
            .filter(|s| *s <= MAX_TRACKED_SIDE_PX)
            .fold(f64::NAN, f64::max);
        let side = if side.is_nan() {
            sides.fold(f64::INFINITY, f64::min)
        } else {
            side.max(MIN_TRACKED_SIDE_PX)
        };
        let (step, n) = tracked_window(side, w.max(h));
        let (cu, cv) = (t.pixel.0 + shift_px.0, t.pixel.1 + shift_px.1);
        let half = f64::from(n) * step / 2.0;
        View {
            u0: (cu - half).clamp(-w / 2.0, w / 2.0 - 2.0 * half),
            v0: (cv - half).clamp(-h / 2.0, h / 2.0 - 2.0 * half),
            step,
            width: n,
            height: n,
        }
    }

    /// Detect the pad in `image` (the view [`PadTracker::plan`] gave) and update the track:
    /// a detection starts or moves it, a miss drops it (the next view is a search).
    pub fn update(
        &mut self,
        image: &GrayImage,
        view: &View,
    ) -> Result<TargetDetection, TargetMiss> {
        let r = self.detector.detect(image, view);
        match &r {
            Ok(d) => {
                self.track = Some(Track {
                    pixel: d.sensor_px,
                    px_per_m: d.px_per_m,
                });
                self.searches = 0;
            }
            Err(_) => {
                if self.track.take().is_none() {
                    self.searches += 1;
                }
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn found(side_m: f64, centre: (f64, f64), side_px: f64) -> Found {
        Found {
            side_m,
            centre,
            side_px,
            view_side_px: side_px,
        }
    }

    #[test]
    fn a_reading_at_the_wrong_scale_is_set_aside_and_one_at_the_right_scale_must_agree() {
        // ofsitl's frame: id 45 (0.5 m) at 137.5 px, "id 0" (62.5 mm) read at 27.9 px (the
        // true one is 17 px) 14 px off the centre.
        let true_45 = found(0.5, (32.5, 45.5), 137.5);
        let false_0 = found(0.0625, (45.9, 51.7), 27.9);
        let d = combine(&[false_0, true_45], 0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((d.pixel, d.markers), ((32.5, 45.5), 1));
        assert!((d.px_per_m - 275.0).abs() < 1e-9);
        // At the pad's scale (17.2 px) the same offset is a second pad: refused.
        let off_0 = found(0.0625, (45.9, 51.7), 17.2);
        assert!(matches!(
            combine(&[off_0, true_45], 0),
            Err(TargetMiss::Ambiguous(_))
        ));
        // At the pad's scale and centre: both kept.
        let on_0 = found(0.0625, (32.6, 45.4), 17.2);
        let d = combine(&[on_0, true_45], 0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.markers, 2);
        // At the right scale but 6 view px across (a 3.8 px binning): a cell of the 4 m
        // marker read as id 45, set aside.
        let true_16 = found(4.0, (-274.6, -272.0), 172.1);
        let cell_45 = Found {
            view_side_px: 6.0,
            ..found(0.5, (-301.1, -271.2), 23.0)
        };
        let d = combine(&[cell_45, true_16], 0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((d.pixel, d.markers), ((-274.6, -272.0), 1));
    }
}
