//! Each frame pair's result, as flow-bench's per-pair CSV and JSON: what the estimator returned
//! (or why it refused), what it cost, `w*` from eq (28) when the recording has the IMU, and the
//! recorded truth when there is one.

use ofvision::{Estimate, EstimateError};
use serde::Serialize;

/// One estimator on one frame pair. Flat, so that the CSV has a column per field; an absent
/// value is an empty cell (CSV) or `null` (JSON).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pair {
    /// Estimator.
    pub estimator: String,
    /// Sequence (the folder's name).
    pub sequence: String,
    /// The later frame of the pair.
    pub frame: u32,
    /// Its time, s.
    pub t_s: f64,
    /// The estimate's time, ms (none when a frame of the pair could not be read: nothing was
    /// estimated, and the failure says which frame).
    pub ms: Option<f64>,
    /// `A_xx` of eq (24).
    pub a11: Option<f64>,
    /// `A_xy`.
    pub a12: Option<f64>,
    /// `A_yx`.
    pub a21: Option<f64>,
    /// `A_yy`.
    pub a22: Option<f64>,
    /// `b_x`, px.
    pub bx_px: Option<f64>,
    /// `b_y`, px.
    pub by_px: Option<f64>,
    /// Quality 0-255.
    pub quality: Option<u8>,
    /// Features the estimate started from.
    pub features: Option<u32>,
    /// Tracks that survived the forward-backward check.
    pub tracked: Option<u32>,
    /// Inliers of the fit.
    pub inliers: Option<u32>,
    /// RMS of the fit's residuals on its inliers, px (its consistency with its own tracks).
    pub residual_px: Option<f64>,
    /// The standard error predicted at the section's worst corner, px.
    pub corner_sigma_px: Option<f64>,
    /// Estimated on the last pair's tracks (`klt`).
    pub reused_tracks: bool,
    /// Why the estimate was refused.
    pub failure: Option<String>,
    /// `w*` of eq (28), NED, 1/s, x (when the recording has rates and attitude).
    pub w_x_1_s: Option<f64>,
    /// `w*`, y.
    pub w_y_1_s: Option<f64>,
    /// `w*`, z.
    pub w_z_1_s: Option<f64>,
    /// The recorded truth `b_x`, px.
    pub truth_bx_px: Option<f64>,
    /// The recorded truth `b_y`, px.
    pub truth_by_px: Option<f64>,
}

impl Pair {
    /// A pair's row from the estimator's answer.
    pub fn new(
        estimator: &str,
        sequence: &str,
        (frame, t_s, ms): (u32, f64, f64),
        out: &Result<Estimate, EstimateError>,
    ) -> Self {
        let e = out.as_ref().ok();
        let a = |i: usize, j: usize| e.map(|e| e.a[i][j]);
        Self {
            estimator: estimator.into(),
            sequence: sequence.into(),
            frame,
            t_s,
            ms: Some(ms),
            a11: a(0, 0),
            a12: a(0, 1),
            a21: a(1, 0),
            a22: a(1, 1),
            bx_px: e.map(|e| e.b_px[0]),
            by_px: e.map(|e| e.b_px[1]),
            quality: e.map(|e| e.quality),
            features: e.map(|e| e.features),
            tracked: e.map(|e| e.tracked),
            inliers: e.map(|e| e.inliers),
            residual_px: e.map(|e| e.residual_px),
            corner_sigma_px: e.map(|e| e.corner_sigma_px),
            reused_tracks: e.is_some_and(|e| e.reused_tracks),
            failure: out.as_ref().err().map(ToString::to_string),
            w_x_1_s: None,
            w_y_1_s: None,
            w_z_1_s: None,
            truth_bx_px: None,
            truth_by_px: None,
        }
    }

    /// A pair that was not estimated because one of its frames could not be read: `why`.
    pub fn unread(estimator: &str, sequence: &str, (frame, t_s): (u32, f64), why: String) -> Self {
        Self {
            ms: None,
            failure: Some(why),
            ..Self::new(
                estimator,
                sequence,
                (frame, t_s, 0.0),
                &Err(EstimateError::BadFrame(String::new())),
            )
        }
    }

    /// `A` and `b` when the estimate succeeded.
    pub fn a_b(&self) -> Option<([f64; 4], [f64; 2])> {
        Some((
            [self.a11?, self.a12?, self.a21?, self.a22?],
            [self.bx_px?, self.by_px?],
        ))
    }
}

/// The pairs as CSV (a header, then a row per pair).
pub fn to_csv(pairs: &[Pair]) -> Result<Vec<u8>, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for p in pairs {
        w.serialize(p).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}
