//! The statistics of flow-bench: the paper's Table I (mean and standard deviation of the error
//! of each term of `A|b`), the error of `w*` from eq (28), and the time per frame.

use ofcore::affine_flow::{flow_from_affine, AffineDisplacement, AffineFlowParams};
use ofcore::{Attitude, Mat2, Vec2, Vec3};
use ofvision::prior::GyroPredictor;
use ofvision::recorded::{RecordedError, RecordedErrorKind, Sequence};
use ofvision::AffineEstimator;
use serde::Serialize;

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
    reused_tracks: usize,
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
    /// [`ofvision::prior::GyroPredictor`]) when `gyro_prior`.
    pub fn run(
        &mut self,
        est: &mut dyn AffineEstimator,
        seq: &mut Sequence,
        gyro_prior: bool,
    ) -> Result<(), RecordedError> {
        let mut prev = seq.section(0)?;
        let f_px = seq.camera.f_px as f32;
        let mut predictor = GyroPredictor::default();
        for i in 1..seq.rows.len() {
            let curr = seq.section(i)?;
            let (r0, r1) = (seq.rows[i - 1], seq.rows[i]);
            let t0 = std::time::Instant::now();
            let out = if gyro_prior {
                let omega = [
                    0.5 * (r0.p_rad_s + r1.p_rad_s),
                    0.5 * (r0.q_rad_s + r1.q_rad_s),
                    0.5 * (r0.r_rad_s + r1.r_rad_s),
                ];
                let prior = predictor.predict(omega, r1.t_s - r0.t_s, f64::from(f_px));
                let out = est.estimate_with(&prev, &curr, Some(&prior));
                predictor.observe(out.as_ref().ok());
                out
            } else {
                est.estimate(&prev, &curr)
            };
            self.ms.push(t0.elapsed().as_secs_f64() * 1e3);
            self.pairs += 1;
            let Ok(e) = out else {
                self.failures += 1;
                prev = curr;
                continue;
            };
            self.reused_tracks += usize::from(e.reused_tracks);
            if let Some((a, b)) = r1.truth() {
                let est_terms = [
                    e.a[0][0], e.a[0][1], e.a[1][0], e.a[1][1], e.b_px[0], e.b_px[1],
                ];
                let true_terms = [a[0][0], a[0][1], a[1][0], a[1][1], b[0], b[1]];
                for k in 0..6 {
                    self.terms[k].push(est_terms[k] - true_terms[k]);
                }
                let dt = (r1.t_s - r0.t_s) as f32;
                let omega = Vec3::new(r1.p_rad_s as f32, r1.q_rad_s as f32, r1.r_rad_s as f32);
                let att =
                    Attitude::from_wxyz([r1.qw as f32, r1.qx as f32, r1.qy as f32, r1.qz as f32])
                        .map_err(|_| RecordedError {
                        path: seq.dir.join("frames.csv"),
                        row: Some(i + 2),
                        kind: RecordedErrorKind::Invalid("the quaternion is not a rotation in f32"),
                    })?;
                let params = AffineFlowParams {
                    f_px,
                    ..AffineFlowParams::default()
                };
                if let (Some(p0), Some(p1)) = (r0.position(), r1.position()) {
                    let v = [
                        (p1[0] - p0[0]) / f64::from(dt),
                        (p1[1] - p0[1]) / f64::from(dt),
                        (p1[2] - p0[2]) / f64::from(dt),
                    ];
                    let d = -(p0[2] + p1[2]) / 2.0;
                    let w_true = [-v[0] / d, -v[1] / d, -v[2] / d];
                    if let Ok(w) = flow_from_affine(&e.displacement(), dt, &omega, &att, &params) {
                        for k in 0..3 {
                            self.w[k].push(f64::from(w[k]) - w_true[k]);
                        }
                    }
                    if let Ok(w) = flow_from_affine(&disp(a, b), dt, &omega, &att, &params) {
                        for k in 0..3 {
                            self.w_model[k].push(f64::from(w[k]) - w_true[k]);
                        }
                    }
                }
            }
            prev = curr;
        }
        Ok(())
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
            reused_tracks: self.reused_tracks,
        }
    }

    /// Merge another collection (for the "all sequences" row).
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
        self.reused_tracks += o.reused_tracks;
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
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {}/{} | {} |\n",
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
            r.reused_tracks
        );
    }
    s
}
