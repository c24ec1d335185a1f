//! The failure detector for an estimate that is not a fit of tracks (ECC's dense alignment):
//! corners of `prev` are tracked into `curr` from where the estimate puts them, forward and
//! backward, and the tracks that survive are fitted as `lk` fits them: the estimate stands
//! when that fit is judged good and agrees with the estimate where the tracks are, rms, to a
//! quarter of a pixel or one and a half times the fit's own residual (not at the section's corners: the true motion is not affine, a rotation brings
//! perspective, and an affine fit to corners and one to every pixel may differ by a pixel
//! there). The quality falls with the disagreement, to 0 at the gap allowed.

use super::fit::{corners, fit, FitStats};
use super::{mat, FeatureParams};
use crate::lens::SectionLens;
use crate::photometric::normalise;
use crate::prior::Prior;
use crate::{Estimate, EstimateError, GrayImage};
use opencv::core::{self, Point2f, Vector};

/// Lucas-Kanade's window and levels for the check: from a right estimate the tracks move a
/// fraction of a pixel; from a wrong one they wander or fail.
const WINDOW_PX: i32 = 9;
const LEVELS: i32 = 1;

/// The evidence for `e` from `prev` to `curr` (same size): the fit of the checking tracks
/// (to be judged) and the agreement, 1 (none) to 0 (the gap allowed), or the refusal when it
/// disagrees with `e`. With a `lens`, `e` is in its ideal section, and so are the tracks'
/// fit and the gap.
pub(super) fn verify(
    prev: &GrayImage,
    curr: &GrayImage,
    e: &Estimate,
    p: &FeatureParams,
    lens: Option<&SectionLens>,
) -> Result<(FitStats, f64), EstimateError> {
    let (n0, n1) = (normalise(prev), normalise(curr));
    let (m0, m1) = (mat(&n0)?, mat(&n1)?);
    let p0 = corners(&m0, p, false)?;
    let model = Prior {
        a: e.a,
        b_px: e.b_px,
    };
    let c = (
        (f64::from(prev.width) - 1.0) / 2.0,
        (f64::from(prev.height) - 1.0) / 2.0,
    );
    let (src, dst) = checking_tracks((&m0, &m1), &p0, &model, c, p, lens)?;
    let features = p0.len() as u32;
    let tracked = src.len() as u32;
    let lost = FitStats {
        features,
        tracked,
        inliers: 0,
        residual_px: f64::INFINITY,
        corner_sigma_px: f64::INFINITY,
    };
    if tracked < p.min_inliers {
        return Ok((lost, 0.0));
    }
    let (tracks_fit, stats, _) = fit(&src, &dst, p, false, (prev.width, prev.height), lens)?;
    // Where the tracks are, the estimate and the tracks' own fit must agree.
    let fa = Prior {
        a: tracks_fit.a,
        b_px: tracks_fit.b_px,
    };
    let (mut sq, mut n) = (0.0, 0u32);
    for q in &src {
        let (x, y) = (f64::from(q.x), f64::from(q.y));
        let Some((x, y)) = lens.map_or(Some((x, y)), |l| l.to_ideal(x, y)) else {
            continue;
        };
        let (u, v) = (x - c.0, y - c.1);
        let (a, b) = (model.apply(u, v), fa.apply(u, v));
        sq += (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2);
        n += 1;
    }
    let gap = (sq / f64::from(n.max(1))).sqrt();
    // The tracks' fit is itself only as affine as the motion: allow the estimate to differ
    // from it by as much as it misses its own tracks.
    let allowed = MIN_GAP_PX.max(GAP_PER_RESIDUAL * stats.residual_px);
    if gap > allowed {
        return Err(EstimateError::Rejected(format!(
            "where its tracks are, the tracks' own fit is {gap:.2} px from it (rms; {allowed:.2} allowed)"
        )));
    }
    Ok((FitStats { features, ..stats }, 1.0 - gap / allowed))
}

/// The corners `p0` of the first frame tracked into the second from where `model` (acting on
/// coordinates centred on `c`) puts them, and back: the pairs that survive the
/// forward-backward check.
fn checking_tracks(
    (m0, m1): (&impl core::ToInputArray, &impl core::ToInputArray),
    p0: &Vector<Point2f>,
    model: &Prior,
    c: (f64, f64),
    p: &FeatureParams,
    lens: Option<&SectionLens>,
) -> Result<(Vector<Point2f>, Vector<Point2f>), EstimateError> {
    let mut p1 = crate::lk::moved_about(p0, model, c, lens);
    let st = lk(m0, m1, p0, &mut p1)?;
    let mut back = model.inverse().map_or_else(
        || p0.clone(),
        |inv| crate::lk::moved_about(&p1, &inv, c, lens),
    );
    let st_b = lk(m1, m0, &p1, &mut back)?;
    let tracks = (p0, &p1, &back);
    let survivors = crate::lk::forward_backward_survivors(tracks, (&st, &st_b), p.max_fb_error_px);
    Ok(survivors?)
}

/// How far, rms over its tracks, the estimate may always be from the checking tracks' own fit,
/// px.
const MIN_GAP_PX: f64 = 0.25;
/// How far beyond that, in units of the tracks' fit residual (the share of the motion that is
/// not affine: a rotation's perspective).
const GAP_PER_RESIDUAL: f64 = 1.5;

fn lk(
    from: &impl core::ToInputArray,
    to: &impl core::ToInputArray,
    pts: &Vector<Point2f>,
    next: &mut Vector<Point2f>,
) -> Result<Vector<u8>, EstimateError> {
    let pass = crate::lk::Pass {
        window_px: WINDOW_PX,
        levels: LEVELS,
        max_iterations: 10,
        epsilon_px: 0.03,
        initial_flow: true,
    };
    Ok(crate::lk::track(from, to, pts, next, &pass)?)
}
