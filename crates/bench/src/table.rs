//! The statistics of flow-bench: the paper's Table I (mean and standard deviation of the error
//! of each term of `A|b`), the error of `w*` from eq (28), and the time per frame.

use crate::pairs::Pair;
use ofcore::affine_flow::{flow_from_affine, AffineDisplacement, AffineFlowParams};
use ofcore::{Attitude, Mat2, Vec2, Vec3};
use ofvision::prior::GyroPredictor;
use ofvision::recorded::{FrameRow, RecordedError, RecordedErrorKind, Sequence};
use ofvision::{AffineEstimator, Estimate, GrayImage};
use serde::Serialize;
use std::collections::BTreeMap;

/// Mean and standard deviation of `n` samples; both absent (`null` in JSON, "n/a" in the
/// tables) when there are none: a sequence without truth has no error, not an error of 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Stat {
    /// Mean.
    pub mean: Option<f64>,
    /// Standard deviation (population).
    pub std: Option<f64>,
    /// Samples.
    pub n: usize,
}

impl Stat {
    /// Of a sample.
    pub fn of(x: &[f64]) -> Self {
        let n = x.len();
        if n == 0 {
            return Self::default();
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        Self {
            mean: Some(mean),
            std: Some(var.sqrt()),
            n,
        }
    }

    /// The standard deviation, for tests and figures: `f64::NAN` when there is none.
    pub fn std_or_nan(&self) -> f64 {
        self.std.unwrap_or(f64::NAN)
    }
}

/// `x` in `format`, or "n/a".
fn or_na(x: Option<f64>, format: impl Fn(f64) -> String) -> String {
    x.map_or_else(|| "n/a".to_owned(), format)
}

/// One estimator on one or more sequences.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Estimator.
    pub estimator: String,
    /// Sequence(s).
    pub sequence: String,
    /// Errors of `A_xx, A_xy, A_yx, A_yy, b_x (px), b_y (px)` against the recorded truth.
    pub table_i: [Stat; 6],
    /// Errors of `w*` (eq (28), NED, 1/s) against `-v/d` from the recorded poses, per axis.
    pub w_error: [Stat; 3],
    /// The same for eq (28) on the true `A|b`: the first-order model's own error.
    pub w_error_model: [Stat; 3],
    /// Median time per frame, ms.
    pub ms_median: f64,
    /// Mean time per frame, ms (what a stream of frames costs, detection frames included).
    pub ms_mean: f64,
    /// 99th percentile time per frame, ms.
    pub ms_p99: f64,
    /// Frame pairs.
    pub pairs: usize,
    /// Failed estimates.
    pub failures: usize,
    /// Pairs not estimated because a frame of theirs could not be read (not in `pairs`).
    pub unreadable: usize,
    /// Estimates on the last pair's tracks instead of new corners (`klt`).
    pub reused_tracks: usize,
}

/// Errors collected over sequences before the statistics.
#[derive(Debug, Default, Clone)]
pub struct Collect {
    terms: [Vec<f64>; 6],
    w: [Vec<f64>; 3],
    w_model: [Vec<f64>; 3],
    ms: Vec<f64>,
    pairs: usize,
    failures: usize,
    unreadable: usize,
    unreadable_frames: BTreeMap<usize, String>,
    reused_tracks: usize,
    pair_log: Vec<Pair>,
}

/// A row's error in `frames.csv` (pair `i`'s later frame; the header is line 1).
fn row_error(seq: &Sequence, i: usize, kind: RecordedErrorKind) -> RecordedError {
    RecordedError {
        path: seq.dir.join("frames.csv"),
        row: Some(i + 2),
        kind,
    }
}

fn disp(a: [[f64; 2]; 2], b: [f64; 2]) -> AffineDisplacement {
    AffineDisplacement {
        a: Mat2::new(
            a[0][0] as f32,
            a[0][1] as f32,
            a[1][0] as f32,
            a[1][1] as f32,
        ),
        b_px: Vec2::new(b[0] as f32, b[1] as f32),
    }
}

impl Collect {
    /// Run `est` over every consecutive pair of `seq`, with the gyro prior of each pair (the
    /// mean of its two frames' rates and the last pair's translation,
    /// [`ofvision::prior::GyroPredictor`]) when `gyro_prior` and the recording has rates.
    /// Every pair's result is kept ([`Collect::pairs`]); errors are collected where the
    /// recording has truth, `w*` where it has rates and attitude. A frame whose own file cannot
    /// be read (missing, undecodable, of the wrong size) leaves the pairs beside it unestimated
    /// (counted in [`Row::unreadable`], each pair's failure saying why) and the rest is
    /// benched; an error of the folder's is returned.
    pub fn run(
        &mut self,
        est: &mut dyn AffineEstimator,
        seq: &mut Sequence,
        gyro_prior: bool,
    ) -> Result<(), RecordedError> {
        let name = seq.dir.file_name().map_or_else(
            || seq.dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let mut prev = self.read(seq, 0)?;
        let mut predictor = GyroPredictor::default();
        for i in 1..seq.rows.len() {
            let curr = self.read(seq, i)?;
            let (Some(&r0), Some(&r1)) = (seq.rows.get(i - 1), seq.rows.get(i)) else {
                break;
            };
            let (Some(p), Some(c)) = (&prev, &curr) else {
                predictor.observe(None);
                self.unreadable += 1;
                let bad = if prev.is_none() { i - 1 } else { i };
                let why = self.unreadable_frames.get(&bad).map_or("", String::as_str);
                let why = format!("frame {bad} could not be read: {why}");
                self.pair_log
                    .push(Pair::unread(est.name(), &name, (r1.frame, r1.t_s), why));
                prev = curr;
                continue;
            };
            let prior = match (gyro_prior, r0.rates(), r1.rates()) {
                (true, Some(w0), Some(w1)) => {
                    let omega = std::array::from_fn(|k| 0.5 * (w0[k] + w1[k]));
                    Some(predictor.predict(omega, r1.t_s - r0.t_s, seq.camera.f_px))
                }
                _ => None,
            };
            let t0 = std::time::Instant::now();
            let out = est.estimate_with(p, c, prior.as_ref());
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            predictor.observe(out.as_ref().ok());
            let mut pair = Pair::new(est.name(), &name, (r1.frame, r1.t_s, ms), &out);
            self.ms.push(ms);
            self.pairs += 1;
            match out {
                Ok(e) => {
                    self.reused_tracks += usize::from(e.reused_tracks);
                    self.errors(&e, &r0, &r1, seq, &mut pair)
                        .map_err(|k| row_error(seq, i, k))?;
                }
                Err(_) => self.failures += 1,
            }
            self.pair_log.push(pair);
            prev = curr;
        }
        Ok(())
    }

    /// Frame `i`'s section, or none when the frame's own file cannot be read (kept in
    /// [`Collect::unreadable_frames`]); an error of the folder's is returned.
    fn read(&mut self, seq: &mut Sequence, i: usize) -> Result<Option<GrayImage>, RecordedError> {
        match seq.section(i) {
            Ok(s) => Ok(Some(s)),
            Err(e) if e.is_frame_local() => {
                self.unreadable_frames.insert(i, e.to_string());
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    /// One estimate's `w*` (rates and attitude recorded) and errors (truth recorded).
    fn errors(
        &mut self,
        e: &Estimate,
        r0: &FrameRow,
        r1: &FrameRow,
        seq: &Sequence,
        pair: &mut Pair,
    ) -> Result<(), RecordedErrorKind> {
        let truth = r1.truth();
        if let Some((a, b)) = truth {
            let est_terms = [
                e.a[0][0], e.a[0][1], e.a[1][0], e.a[1][1], e.b_px[0], e.b_px[1],
            ];
            let true_terms = [a[0][0], a[0][1], a[1][0], a[1][1], b[0], b[1]];
            for (k, v) in self.terms.iter_mut().enumerate() {
                v.push(
                    est_terms.get(k).copied().unwrap_or(f64::NAN)
                        - true_terms.get(k).copied().unwrap_or(f64::NAN),
                );
            }
            (pair.truth_bx_px, pair.truth_by_px) = (Some(b[0]), Some(b[1]));
        }
        let (Some(w), Some(q)) = (r1.rates(), r1.attitude_wxyz()) else {
            return Ok(());
        };
        let dt = (r1.t_s - r0.t_s) as f32;
        let omega = Vec3::new(w[0] as f32, w[1] as f32, w[2] as f32);
        let att = Attitude::from_wxyz(q.map(|v| v as f32))
            .map_err(|_| RecordedErrorKind::Invalid("the quaternion is not a rotation in f32"))?;
        let params = AffineFlowParams {
            f_px: seq.camera.f_px as f32,
            ..AffineFlowParams::default()
        };
        let w_est = flow_from_affine(&e.displacement(), dt, &omega, &att, &params).ok();
        if let Some(w) = w_est {
            (pair.w_x_1_s, pair.w_y_1_s, pair.w_z_1_s) = (
                Some(f64::from(w[0])),
                Some(f64::from(w[1])),
                Some(f64::from(w[2])),
            );
        }
        let (Some(p0), Some(p1), Some((a, b))) = (r0.position(), r1.position(), truth) else {
            return Ok(());
        };
        let dt64 = f64::from(dt);
        let d = -(p0[2] + p1[2]) / 2.0;
        if !d.is_finite() || d <= 0.0 {
            // At or under the ground: the pair has no true translational flow.
            return Ok(());
        }
        let w_true: [f64; 3] = std::array::from_fn(|k| -(p1[k] - p0[k]) / dt64 / d);
        if let Some(w) = w_est {
            for (k, v) in self.w.iter_mut().enumerate() {
                v.push(f64::from(w[k]) - w_true[k]);
            }
        }
        if let Ok(w) = flow_from_affine(&disp(a, b), dt, &omega, &att, &params) {
            for (k, v) in self.w_model.iter_mut().enumerate() {
                v.push(f64::from(w[k]) - w_true[k]);
            }
        }
        Ok(())
    }

    /// Every pair's result, in order.
    pub fn pairs(&self) -> &[Pair] {
        &self.pair_log
    }

    /// The frames that could not be read, each with its error (the pairs beside them are not
    /// estimated and counted in [`Row::unreadable`]).
    pub fn unreadable_frames(&self) -> &BTreeMap<usize, String> {
        &self.unreadable_frames
    }

    /// Whether any pair had recorded truth.
    pub fn has_truth(&self) -> bool {
        self.terms.iter().any(|t| !t.is_empty())
    }

    /// The statistics.
    pub fn finish(&self, estimator: &str, sequence: &str) -> Row {
        let mut ms = self.ms.clone();
        ms.sort_by(|a, b| a.total_cmp(b));
        let pct = |p: f64| {
            ms.get(((ms.len() as f64 - 1.0) * p).round() as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        Row {
            estimator: estimator.into(),
            sequence: sequence.into(),
            table_i: std::array::from_fn(|k| Stat::of(&self.terms[k])),
            w_error: std::array::from_fn(|k| Stat::of(&self.w[k])),
            w_error_model: std::array::from_fn(|k| Stat::of(&self.w_model[k])),
            ms_median: pct(0.5),
            ms_mean: ms.iter().sum::<f64>() / ms.len().max(1) as f64,
            ms_p99: pct(0.99),
            pairs: self.pairs,
            failures: self.failures,
            unreadable: self.unreadable,
            reused_tracks: self.reused_tracks,
        }
    }

    /// Merge another collection's statistics (for the "all sequences" row; the pairs stay
    /// with their sequence).
    pub fn extend(&mut self, o: &Collect) {
        for k in 0..6 {
            self.terms[k].extend(&o.terms[k]);
        }
        for k in 0..3 {
            self.w[k].extend(&o.w[k]);
            self.w_model[k].extend(&o.w_model[k]);
        }
        self.ms.extend(&o.ms);
        self.pairs += o.pairs;
        self.failures += o.failures;
        self.unreadable += o.unreadable;
        self.reused_tracks += o.reused_tracks;
    }
}

/// The failed cell's note of the pairs not estimated, when there are any.
fn unread(n: usize) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" (+{n} unreadable)")
    }
}

/// The rows as the paper's Table I, in markdown.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| estimator | sequence | A_xx mean / std | A_xy | A_yx | A_yy | b_x px | b_y px | w* err std x/y/z (1/s) | eq (28) model err std | ms median | ms mean | ms p99 | failed | reused tracks |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let t: Vec<String> = r
            .table_i
            .iter()
            .map(|s| {
                let e = |v: f64| format!("{v:.2e}");
                format!("{} / {}", or_na(s.mean, e), or_na(s.std, e))
            })
            .collect();
        let w = |x: &[Stat; 3]| {
            let f = |v: f64| format!("{v:.4}");
            let [a, b, c] = x.map(|s| or_na(s.std, f));
            format!("{a} / {b} / {c}")
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {}/{}{} | {} |\n",
            r.estimator,
            r.sequence,
            t[0],
            t[1],
            t[2],
            t[3],
            t[4],
            t[5],
            w(&r.w_error),
            w(&r.w_error_model),
            r.ms_median,
            r.ms_mean,
            r.ms_p99,
            r.failures,
            r.pairs,
            unread(r.unreadable),
            r.reused_tracks
        );
    }
    s
}
