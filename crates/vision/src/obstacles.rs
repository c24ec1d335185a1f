//! Obstacles from the frames: the regions of a wide view whose motion departs from the ground
//! plane's, and each region's affine displacement, from which ofcore's
//! [`ofcore::obstacle_flow::obstacle_from_region`] gives the bearing `p_o` and the flow `w_o` of
//! eq (10)-(12).
//!
//! ## Method
//!
//! The detector is fed the same view of every frame (the whole image, binned). It keeps up to
//! [`ObstacleParams::max_tracks`] corner tracks alive from frame to frame (pyramidal
//! Lucas-Kanade, forward-backward checked, started from the gyro prior), topping them up with
//! new corners away from the live ones. The ground is a plane: between a frame and the one
//! [`ObstacleParams::baseline_frames`] before it, every ground point moves by one homography.
//! It is fitted by RANSAC over the tracks that span the baseline; a track it leaves more than
//! [`ObstacleParams::residual_px`] away moves as something off the ground does. Such tracks,
//! clustered by image distance ([`ObstacleParams::cluster_px`], at least
//! [`ObstacleParams::min_features`] of them), are an obstacle's region; a region keeps its id
//! while it keeps most of its tracks. The region's displacement over the last frame interval is
//! the affine fit of its tracks about their centroid.
//!
//! Through a real lens ([`ObstacleDetector::with_lens`]) the tracks stay in the image as it is
//! and every position is undistorted into the ideal pinhole before it is fitted: the ground's
//! homography holds only there, and the regions come out in the ideal pinhole's pixels, as
//! eq (10)-(12) want them.
//!
//! ## What it sees and what it does not
//!
//! Parallax needs motion across the line of sight, or a difference of looming: an obstacle
//! dead ahead (at the focus of expansion) stands out only by expanding faster than the ground
//! behind it, which at 25 Hz and a few metres per second shows over the baseline from about
//! five to ten metres (the collision scenarios measure the first detections). An obstacle out
//! of the view, or too small to hold [`ObstacleParams::min_features`] corners, is not seen: it
//! is absent, as in the paper's assumptions.

use crate::lens::ImageLens;
use crate::param_range::{positive_limit, require, tracker, BadParameter};
use crate::photometric::normalise;
use crate::prior::Prior;
use crate::GrayImage;
use ofcore::affine_flow::AffineDisplacement;
use ofcore::obstacle_flow::ObstacleRegion;
use ofio::View;
use opencv::core::{self, Mat, Point2f, Scalar, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use std::collections::VecDeque;
use std::fmt;

/// The detector's parameters, with their sources.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleParams {
    /// Tracks kept alive. Default 200 (a 300 x 300 view holds that many 8 px apart).
    pub max_tracks: usize,
    /// Smallest distance between corners, view pixels. Default 8.
    pub min_distance_px: f64,
    /// Frames between the two the ground homography is fitted on. Default 6 (0.24 s at 25 Hz:
    /// six times the parallax of consecutive frames, while most tracks live that long).
    pub baseline_frames: usize,
    /// A track this far from the ground's homography over the baseline is off the ground,
    /// camera pixels. Default 2.5 (ground tracks fit it to about 0.3 px; RANSAC's threshold is
    /// 1 px).
    pub residual_px: f64,
    /// Fewest off-ground tracks that make a region. Default 6.
    pub min_features: usize,
    /// Off-ground tracks closer than this belong to one region, camera pixels. Default 60.
    pub cluster_px: f64,
    /// Lucas-Kanade window, view pixels, and levels. Default 9 and 3.
    pub lk_window_px: i32,
    /// See [`ObstacleParams::lk_window_px`].
    pub lk_levels: i32,
    /// Largest forward-backward error of a kept track, view pixels. Default 0.3.
    pub max_fb_error_px: f32,
    /// Frames in a row a region must be found in before it is reported. Default 3 (tracks that
    /// slide along an edge, the pad's cells near the ground, depart from the ground's
    /// homography for a frame or two; an obstacle does for as long as it is seen).
    pub min_frames: u32,
}

impl Default for ObstacleParams {
    fn default() -> Self {
        Self {
            max_tracks: 200,
            min_distance_px: 8.0,
            baseline_frames: 6,
            residual_px: 2.5,
            min_features: 6,
            cluster_px: 60.0,
            lk_window_px: 9,
            lk_levels: 3,
            max_fb_error_px: 0.3,
            min_frames: 3,
        }
    }
}

impl ObstacleParams {
    /// `Ok` when every field is in its range ([`crate::param_range`]); the first that is not,
    /// otherwise. [`ObstacleDetector::update`] checks it before any OpenCV call.
    pub fn check(&self) -> Result<(), BadParameter> {
        let (t, b, f) = (self.max_tracks, self.baseline_frames, self.min_features);
        require((1..=10_000).contains(&t), "max_tracks", t, "1 to 10000")?;
        require(
            (1..=1000).contains(&b),
            "baseline_frames",
            b,
            "1 to 1000 frames",
        )?;
        require((1..=10_000).contains(&f), "min_features", f, "1 to 10000")?;
        for (x, name) in [
            (self.residual_px, "residual_px"),
            (self.cluster_px, "cluster_px"),
        ] {
            require(positive_limit(x), name, x, "positive (inf: no limit)")?;
        }
        tracker(
            self.min_distance_px,
            self.lk_window_px,
            self.lk_levels,
            self.max_fb_error_px,
        )
    }
}

/// An obstacle's region in the last frame pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleDetection {
    /// The region's id: the same while it is tracked.
    pub id: u64,
    /// Its centre and affine displacement from the previous frame, camera pixels.
    pub region: ObstacleRegion,
    /// Tracks in the region.
    pub features: u32,
    /// The median of their departures from the ground's homography over the baseline, camera
    /// pixels.
    pub departure_px: f64,
    /// The median departure of all the tracks that span the baseline (the ground's fit),
    /// camera pixels.
    pub ground_residual_px: f64,
}

/// Why a frame could not be processed.
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleError {
    /// The view is not the one the detector was fed before, or its image does not match it.
    BadView(String),
    /// OpenCV failed.
    OpenCv(String),
    /// A parameter is outside its range ([`ObstacleParams::check`]).
    BadParameter(BadParameter),
}

impl fmt::Display for ObstacleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadView(s) => write!(f, "bad view: {s}"),
            Self::OpenCv(s) => write!(f, "OpenCV: {s}"),
            Self::BadParameter(p) => p.fmt(f),
        }
    }
}

impl std::error::Error for ObstacleError {}

impl From<opencv::Error> for ObstacleError {
    fn from(e: opencv::Error) -> Self {
        Self::OpenCv(e.to_string())
    }
}

/// A corner followed from frame to frame.
#[derive(Debug, Clone)]
struct Track {
    id: u64,
    /// Its positions, view pixels, oldest first (at most the baseline plus one).
    at: VecDeque<Point2f>,
}

/// A region, by the tracks it had last.
#[derive(Debug, Clone)]
struct Region {
    id: u64,
    tracks: Vec<u64>,
    /// Frames in a row it was found in.
    frames: u32,
}

/// The last frame, ready to track from.
struct Frame {
    pyramid: Vector<Mat>,
    view: View,
}

/// Finds obstacles in a stream of views.
pub struct ObstacleDetector {
    params: ObstacleParams,
    last: Option<Frame>,
    tracks: Vec<Track>,
    regions: Vec<Region>,
    next_id: u64,
    lens: Option<ImageLens>,
}

impl ObstacleDetector {
    /// A detector with `params`.
    pub fn new(params: ObstacleParams) -> Self {
        Self {
            params,
            last: None,
            tracks: Vec::new(),
            regions: Vec::new(),
            next_id: 0,
            lens: None,
        }
    }

    /// The same detector for views of a real camera's image: tracks undistorted through
    /// `lens` before they are fitted, regions in its ideal pinhole's pixels (none: a pinhole).
    pub fn with_lens(self, lens: Option<ImageLens>) -> Self {
        Self { lens, ..self }
    }

    /// The camera position (the ideal pinhole's, through the lens) of view pixel `q`.
    fn camera_px(&self, view: &View, q: &Point2f) -> Option<(f64, f64)> {
        let (u, v) = view.to_camera(f64::from(q.x), f64::from(q.y));
        match &self.lens {
            None => Some((u, v)),
            Some(l) => l.ideal(u, v),
        }
    }

    /// Forget every track (after a lost frame or a changed view).
    pub fn reset(&mut self) {
        self.last = None;
        self.tracks.clear();
        self.regions.clear();
    }

    /// The next frame (`image` showing `view`, the same view as before), with the image motion
    /// the rates predict since the last (`prior`, camera pixels about the principal point):
    /// the obstacles' regions in the last pair.
    pub fn update(
        &mut self,
        image: &GrayImage,
        view: &View,
        prior: Option<&Prior>,
    ) -> Result<Vec<ObstacleDetection>, ObstacleError> {
        self.params.check().map_err(ObstacleError::BadParameter)?;
        let n = image.width as usize * image.height as usize;
        if n == 0
            || image.data.len() != n
            || (image.width, image.height) != (view.width, view.height)
        {
            return Err(ObstacleError::BadView(format!(
                "{} x {} px with {} bytes for a {} x {} view",
                image.width,
                image.height,
                image.data.len(),
                view.width,
                view.height
            )));
        }
        if self.last.as_ref().is_some_and(|l| l.view != *view) {
            self.reset();
        }
        let norm = normalise(image);
        let m = Mat::new_rows_cols_with_data(image.height as i32, image.width as i32, &norm.data)?;
        let pyramid = self.pyramid(&m)?;
        if let Some(last) = self.last.take() {
            self.follow(&last, &pyramid, view, prior)?;
        }
        self.top_up(&m)?;
        self.last = Some(Frame {
            pyramid,
            view: *view,
        });
        self.regions(view)
    }

    fn pyramid(&self, m: &impl core::ToInputArray) -> Result<Vector<Mat>, ObstacleError> {
        let p = &self.params;
        Ok(crate::lk::pyramid(m, p.lk_window_px, p.lk_levels)?)
    }

    /// Move every track to this frame (dropping the lost ones).
    fn follow(
        &mut self,
        last: &Frame,
        pyramid: &Vector<Mat>,
        view: &View,
        prior: Option<&Prior>,
    ) -> Result<(), ObstacleError> {
        let from: Vector<Point2f> = self
            .tracks
            .iter()
            .filter_map(|t| t.at.back().copied())
            .collect();
        if from.is_empty() {
            return Ok(());
        }
        let to_view = |q: (f64, f64)| {
            Point2f::new(
                ((q.0 - view.u0) / view.step - 0.5) as f32,
                ((q.1 - view.v0) / view.step - 0.5) as f32,
            )
        };
        let moved = |pts: &Vector<Point2f>, m: &Prior| -> Vector<Point2f> {
            pts.iter()
                .map(|q| {
                    let Some((u, v)) = self.camera_px(view, &q) else {
                        return q;
                    };
                    let (x, y) = m.apply(u, v);
                    to_view(self.lens.map_or((x, y), |l| l.sensor(x, y)))
                })
                .collect()
        };
        let prior = prior.copied().filter(Prior::is_finite);
        let mut to = prior.map_or_else(|| from.clone(), |m| moved(&from, &m));
        let st = self.lk(&last.pyramid, pyramid, &from, &mut to)?;
        let mut back = prior
            .and_then(|m| m.inverse())
            .map_or_else(|| from.clone(), |inv| moved(&to, &inv));
        let st_b = self.lk(pyramid, &last.pyramid, &to, &mut back)?;
        let keep = self.params.baseline_frames + 1;
        let mut kept = Vec::with_capacity(self.tracks.len());
        for (i, mut t) in std::mem::take(&mut self.tracks).into_iter().enumerate() {
            let (Ok(a), Ok(b), Ok(c)) = (from.get(i), to.get(i), back.get(i)) else {
                continue;
            };
            let fb = ((a.x - c.x).powi(2) + (a.y - c.y).powi(2)).sqrt();
            let inside = b.x >= 0.0
                && b.y >= 0.0
                && b.x < view.width as f32 - 1.0
                && b.y < view.height as f32 - 1.0;
            if st.get(i)? == 1 && st_b.get(i)? == 1 && fb <= self.params.max_fb_error_px && inside {
                t.at.push_back(b);
                while t.at.len() > keep {
                    t.at.pop_front();
                }
                kept.push(t);
            }
        }
        self.tracks = kept;
        Ok(())
    }

    fn lk(
        &self,
        from: &Vector<Mat>,
        to: &Vector<Mat>,
        pts: &Vector<Point2f>,
        next: &mut Vector<Point2f>,
    ) -> Result<Vector<u8>, ObstacleError> {
        let pass = crate::lk::Pass {
            window_px: self.params.lk_window_px,
            levels: self.params.lk_levels,
            max_iterations: 10,
            epsilon_px: 0.03,
            initial_flow: true,
        };
        Ok(crate::lk::track(from, to, pts, next, &pass)?)
    }

    /// New corners away from the live tracks, up to the most tracks.
    fn top_up(
        &mut self,
        m: &(impl core::ToInputArray + MatTraitConst),
    ) -> Result<(), ObstacleError> {
        let p = self.params;
        let wanted = p.max_tracks.saturating_sub(self.tracks.len());
        // Top up only when a fifth of the tracks are gone (detection is the costly part).
        if wanted < p.max_tracks / 5 {
            return Ok(());
        }
        let mut mask = Mat::new_size_with_default(m.size()?, core::CV_8U, Scalar::all(255.0))?;
        for t in &self.tracks {
            if let Some(q) = t.at.back() {
                imgproc::circle(
                    &mut mask,
                    core::Point::new(q.x.round() as i32, q.y.round() as i32),
                    p.min_distance_px as i32,
                    Scalar::all(0.0),
                    -1,
                    imgproc::LINE_8,
                    0,
                )?;
            }
        }
        let mut pts = Vector::<Point2f>::new();
        imgproc::good_features_to_track(
            m,
            &mut pts,
            wanted as i32,
            0.01,
            p.min_distance_px,
            &mask,
            3,
            false,
            0.04,
        )?;
        for q in pts {
            self.tracks.push(Track {
                id: self.next_id,
                at: VecDeque::from([q]),
            });
            self.next_id += 1;
        }
        Ok(())
    }

    /// The off-ground regions of the tracks that span the baseline.
    /// The tracks that span the baseline (their indices), with their first and last camera
    /// positions.
    fn long_tracks(&self, view: &View) -> (Vec<usize>, Vector<Point2f>, Vector<Point2f>) {
        let pt = |q: Option<&Point2f>| {
            self.camera_px(view, q?)
                .map(|q| Point2f::new(q.0 as f32, q.1 as f32))
        };
        let (mut long, mut src, mut dst) = (Vec::new(), Vector::new(), Vector::new());
        for (i, t) in self.tracks.iter().enumerate() {
            if t.at.len() <= self.params.baseline_frames {
                continue;
            }
            if let (Some(a), Some(b)) = (pt(t.at.front()), pt(t.at.back())) {
                long.push(i);
                src.push(a);
                dst.push(b);
            }
        }
        (long, src, dst)
    }

    fn regions(&mut self, view: &View) -> Result<Vec<ObstacleDetection>, ObstacleError> {
        let p = self.params;
        let (at, src, dst) = self.long_tracks(view);
        let long: Vec<&Track> = at.iter().filter_map(|i| self.tracks.get(*i)).collect();
        if long.len() < 12 {
            self.regions.clear();
            return Ok(Vec::new());
        }
        let Some(residuals) = ground_departures(&src, &dst)? else {
            self.regions.clear();
            return Ok(Vec::new());
        };
        let mut sorted = residuals.clone();
        sorted.sort_by(f64::total_cmp);
        let ground = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        // Off the ground: beyond the fixed threshold and well beyond how well the ground fits.
        let threshold = p.residual_px.max(GROUND_MULTIPLE * ground);
        let off: Vec<(usize, f64)> = residuals
            .iter()
            .enumerate()
            .filter(|(_, r)| **r > threshold)
            .map(|(i, r)| (i, *r))
            .collect();
        let mut clusters: Vec<_> = merged(cluster(&off, &dst, p.cluster_px), &dst, p.cluster_px)
            .into_iter()
            .filter(|c| c.len() >= p.min_features)
            .collect();
        // The largest region claims its id first; an id goes to one region a frame.
        clusters.sort_by_key(|c| std::cmp::Reverse(c.len()));
        let mut out = Vec::new();
        let mut regions: Vec<Region> = Vec::new();
        for members in clusters {
            let ids: Vec<u64> = members
                .iter()
                .filter_map(|(i, _)| long.get(*i).map(|t| t.id))
                .collect();
            let known: Vec<&Region> = self
                .regions
                .iter()
                .filter(|r| regions.iter().all(|c| c.id != r.id))
                .collect();
            let (id, before) = region_id(&known, &mut self.next_id, &ids);
            let frames = before + 1;
            let mut departures: Vec<f64> = members.iter().map(|(_, r)| *r).collect();
            departures.sort_by(f64::total_cmp);
            let tracks: Vec<&Track> = members
                .iter()
                .filter_map(|(i, _)| long.get(*i).copied())
                .collect();
            let shown = frames >= p.min_frames;
            let cam = |q: &Point2f| self.camera_px(view, q);
            if let Some(region) = displacement(&tracks, cam)?.filter(|_| shown) {
                out.push(ObstacleDetection {
                    id,
                    region,
                    features: tracks.len() as u32,
                    departure_px: departures.get(departures.len() / 2).copied().unwrap_or(0.0),
                    ground_residual_px: ground,
                });
            }
            regions.push(Region {
                id,
                tracks: ids,
                frames,
            });
        }
        self.regions = regions;
        Ok(out)
    }
}

/// Each track's departure (px) from the ground plane's homography fitted (RANSAC) to all of
/// them from `src` to `dst`; none when no homography fits.
fn ground_departures(
    src: &Vector<Point2f>,
    dst: &Vector<Point2f>,
) -> Result<Option<Vec<f64>>, ObstacleError> {
    let h = calib3d::find_homography(src, dst, &mut core::no_array(), calib3d::RANSAC, 1.0)?;
    if h.rows() != 3 || h.cols() != 3 {
        return Ok(None);
    }
    let hm = |r: i32, c: i32| h.at_2d::<f64>(r, c).copied().unwrap_or(0.0);
    Ok(Some(
        (0..src.len())
            .filter_map(|i| {
                let (s, d) = (src.get(i).ok()?, dst.get(i).ok()?);
                let (x, y) = (f64::from(s.x), f64::from(s.y));
                let w = hm(2, 0) * x + hm(2, 1) * y + hm(2, 2);
                let (u, v) = (
                    (hm(0, 0) * x + hm(0, 1) * y + hm(0, 2)) / w,
                    (hm(1, 0) * x + hm(1, 1) * y + hm(1, 2)) / w,
                );
                Some(((u - f64::from(d.x)).powi(2) + (v - f64::from(d.y)).powi(2)).sqrt())
            })
            .collect(),
    ))
}

/// A track off the ground departs from the homography by more than this many times the
/// median departure of all the tracks (a fit poorer than usual, as when the ground's texture
/// changes with the scale, raises the bar with it).
const GROUND_MULTIPLE: f64 = 8.0;

/// The id of the region with tracks `ids` and the frames in a row it was found in before: a
/// known region's when it shares most of them, a new one from `next_id` otherwise.
fn region_id(regions: &[&Region], next_id: &mut u64, ids: &[u64]) -> (u64, u32) {
    let best = regions
        .iter()
        .map(|r| {
            (
                r.id,
                r.frames,
                ids.iter().filter(|i| r.tracks.contains(i)).count(),
            )
        })
        .max_by_key(|(_, _, shared)| *shared);
    match best {
        Some((id, frames, shared)) if 2 * shared >= ids.len().min(12) => (id, frames),
        _ => {
            *next_id += 1;
            (*next_id - 1, 0)
        }
    }
}

/// Single-linkage clusters of the tracks `off` (index, departure) by the distance of their last
/// positions `at`.
fn cluster(off: &[(usize, f64)], at: &Vector<Point2f>, link_px: f64) -> Vec<Vec<(usize, f64)>> {
    let pos = |i: usize| {
        at.get(i)
            .map_or((f64::NAN, f64::NAN), |q| (f64::from(q.x), f64::from(q.y)))
    };
    let mut label: Vec<Option<usize>> = vec![None; off.len()];
    let mut next = 0;
    for start in 0..off.len() {
        if label.get(start).copied().flatten().is_some() {
            continue;
        }
        let mut stack = vec![start];
        if let Some(l) = label.get_mut(start) {
            *l = Some(next);
        }
        while let Some(k) = stack.pop() {
            let Some(&(ik, _)) = off.get(k) else { continue };
            let a = pos(ik);
            for (j, (ij, _)) in off.iter().enumerate() {
                let b = pos(*ij);
                let near = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() <= link_px;
                if near && label.get(j).copied().flatten().is_none() {
                    if let Some(l) = label.get_mut(j) {
                        *l = Some(next);
                    }
                    stack.push(j);
                }
            }
        }
        next += 1;
    }
    let mut out = vec![Vec::new(); next];
    for (k, l) in label.iter().enumerate() {
        if let (Some(l), Some(o)) = (l, off.get(k)) {
            if let Some(c) = out.get_mut(*l) {
                c.push(*o);
            }
        }
    }
    out
}

/// Clusters merged while two overlap: their centres closer than their rms radii plus `link_px`
/// (a near sphere's corners spread wider than the link, and one obstacle is one region).
fn merged(
    mut clusters: Vec<Vec<(usize, f64)>>,
    at: &Vector<Point2f>,
    link_px: f64,
) -> Vec<Vec<(usize, f64)>> {
    let shape = |c: &[(usize, f64)]| {
        let pts: Vec<(f64, f64)> = c
            .iter()
            .filter_map(|(i, _)| at.get(*i).ok().map(|q| (f64::from(q.x), f64::from(q.y))))
            .collect();
        let n = pts.len().max(1) as f64;
        let m = pts
            .iter()
            .fold((0.0, 0.0), |a, q| (a.0 + q.0 / n, a.1 + q.1 / n));
        let r2 = pts
            .iter()
            .map(|q| (q.0 - m.0).powi(2) + (q.1 - m.1).powi(2))
            .sum::<f64>()
            / n;
        (m, r2.sqrt())
    };
    loop {
        let shapes: Vec<_> = clusters.iter().map(|c| shape(c)).collect();
        let pair = (0..clusters.len()).find_map(|i| {
            (i + 1..clusters.len()).find_map(|j| {
                let ((a, ra), (b, rb)) = (shapes.get(i)?, shapes.get(j)?);
                let d = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
                (d < ra + rb + link_px).then_some((i, j))
            })
        });
        let Some((i, j)) = pair else {
            return clusters;
        };
        let moved = clusters.swap_remove(j);
        if let Some(c) = clusters.get_mut(i) {
            c.extend(moved);
        }
    }
}

/// The affine displacement of `tracks` over their last step, about their centroid in the
/// previous frame (camera pixels, `cam` of the view's), or `None` when they do not fit one.
fn displacement(
    tracks: &[&Track],
    cam: impl Fn(&Point2f) -> Option<(f64, f64)>,
) -> Result<Option<ObstacleRegion>, ObstacleError> {
    let pairs: Vec<((f64, f64), (f64, f64))> = tracks
        .iter()
        .filter_map(|t| {
            let n = t.at.len();
            Some((cam(t.at.get(n.checked_sub(2)?)?)?, cam(t.at.get(n - 1)?)?))
        })
        .collect();
    let n = pairs.len() as f64;
    if pairs.len() < 4 {
        return Ok(None);
    }
    let c = pairs
        .iter()
        .fold((0.0, 0.0), |a, (s, _)| (a.0 + s.0 / n, a.1 + s.1 / n));
    let pt = |q: (f64, f64)| Point2f::new((q.0 - c.0) as f32, (q.1 - c.1) as f32);
    let src: Vector<Point2f> = pairs.iter().map(|(s, _)| pt(*s)).collect();
    let dst: Vector<Point2f> = pairs.iter().map(|(_, d)| pt(*d)).collect();
    let m = calib3d::estimate_affine_2d(
        &src,
        &dst,
        &mut core::no_array(),
        calib3d::RANSAC,
        1.0,
        2000,
        0.99,
        10,
    )?;
    if m.rows() != 2 || m.cols() != 3 {
        return Ok(None);
    }
    let g = |r: i32, k: i32| m.at_2d::<f64>(r, k).copied().unwrap_or(f64::NAN) as f32;
    let region = ObstacleRegion {
        centre_px: ofcore::Vec2::new(c.0 as f32, c.1 as f32),
        displacement: AffineDisplacement {
            a: ofcore::Mat2::new(g(0, 0), g(0, 1), g(1, 0), g(1, 1)),
            b_px: ofcore::Vec2::new(g(0, 2), g(1, 2)),
        },
    };
    let finite = [g(0, 0), g(0, 1), g(0, 2), g(1, 0), g(1, 1), g(1, 2)]
        .iter()
        .all(|x| x.is_finite());
    Ok(finite.then_some(region))
}
