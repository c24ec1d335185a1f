//! The pyramidal Lucas-Kanade calls the estimators, their check and the obstacle detector
//! share: one pass with its settings, the image
//! pyramid, and points moved by a prior about a centre.

use crate::lens::SectionLens;
use crate::prior::Prior;
use opencv::core::{self, Mat, Point2f, Size, TermCriteria, Vector};
use opencv::video;

/// One Lucas-Kanade pass's settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pass {
    /// Window side, px.
    pub window_px: i32,
    /// Pyramid levels searched above the base.
    pub levels: i32,
    /// Iterations per level, at most.
    pub max_iterations: i32,
    /// Stop when the update is below this, px.
    pub epsilon_px: f64,
    /// Start from the points already in `next` (OpenCV's `OPTFLOW_USE_INITIAL_FLOW`).
    pub initial_flow: bool,
}

/// Track `pts` from `from` to `to` into `next`: the status of each point.
pub(crate) fn track(
    from: &impl core::ToInputArray,
    to: &impl core::ToInputArray,
    pts: &Vector<Point2f>,
    next: &mut Vector<Point2f>,
    pass: &Pass,
) -> opencv::Result<Vector<u8>> {
    let crit = TermCriteria::new(
        core::TermCriteria_COUNT + core::TermCriteria_EPS,
        pass.max_iterations,
        pass.epsilon_px,
    )?;
    let flags = if pass.initial_flow {
        video::OPTFLOW_USE_INITIAL_FLOW
    } else {
        0
    };
    let (mut st, mut err) = (Vector::<u8>::new(), Vector::<f32>::new());
    video::calc_optical_flow_pyr_lk(
        from,
        to,
        pts,
        next,
        &mut st,
        &mut err,
        Size::new(pass.window_px, pass.window_px),
        pass.levels,
        crit,
        flags,
        1e-4,
    )?;
    Ok(st)
}

/// The tracks `from[i] -> to[i]` whose forward pass (status `st`) and backward pass (status
/// `st_b`, landing at `back[i]`) both succeeded and whose backward track returns within
/// `max_fb_px` of where it started: the forward-backward check, as `(src, dst)`.
pub(crate) fn forward_backward_survivors(
    (from, to, back): (&Vector<Point2f>, &Vector<Point2f>, &Vector<Point2f>),
    (st, st_b): (&Vector<u8>, &Vector<u8>),
    max_fb_px: f32,
) -> opencv::Result<(Vector<Point2f>, Vector<Point2f>)> {
    let (mut src, mut dst) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
    for i in 0..from.len() {
        let (a, b, c) = (from.get(i)?, to.get(i)?, back.get(i)?);
        let fb = ((a.x - c.x).powi(2) + (a.y - c.y).powi(2)).sqrt();
        if st.get(i)? == 1 && st_b.get(i)? == 1 && fb <= max_fb_px {
            src.push(a);
            dst.push(b);
        }
    }
    Ok((src, dst))
}

/// The pyramid of `m` for windows of `window_px` and `levels` levels (with derivatives, its
/// own copy: it outlives the caller's frame).
pub(crate) fn pyramid(
    m: &impl core::ToInputArray,
    window_px: i32,
    levels: i32,
) -> opencv::Result<Vector<Mat>> {
    let mut pyr = Vector::<Mat>::new();
    video::build_optical_flow_pyramid(
        m,
        &mut pyr,
        Size::new(window_px, window_px),
        levels,
        true,
        core::BORDER_REFLECT_101,
        core::BORDER_CONSTANT,
        false,
    )?;
    Ok(pyr)
}

/// `pts` (image coordinates) moved by `m`, which acts on coordinates centred on `centre`: of
/// the ideal section of `lens` when given (a point the lens cannot undistort stays).
pub(crate) fn moved_about(
    pts: &Vector<Point2f>,
    m: &Prior,
    centre: (f64, f64),
    lens: Option<&SectionLens>,
) -> Vector<Point2f> {
    pts.iter()
        .map(|q| {
            let (x, y) = (f64::from(q.x), f64::from(q.y));
            let Some((x, y)) = lens.map_or(Some((x, y)), |l| l.to_ideal(x, y)) else {
                return q;
            };
            let (u, v) = m.apply(x - centre.0, y - centre.1);
            let (x, y) = (u + centre.0, v + centre.1);
            let (x, y) = lens.map_or((x, y), |l| l.from_ideal(x, y));
            Point2f::new(x as f32, y as f32)
        })
        .collect()
}
