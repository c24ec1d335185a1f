//! Frames without truth: the estimators against each other, and each fit against its own
//! tracks. Two estimators that disagree on a pair cannot both be right; a residual far above
//! the tracking noise says a fit does not describe its tracks.

use crate::pairs::Pair;
use crate::table::Stat;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Two estimators on the pairs of one sequence that both estimated.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    /// Sequence.
    pub sequence: String,
    /// The first estimator.
    pub first: String,
    /// The second.
    pub second: String,
    /// `|b_1 - b_2|`, px.
    pub b_difference_px: Stat,
    /// The largest `|A_1 - A_2|` term.
    pub a_difference: Stat,
}

/// One estimator's fits on their own tracks, on one sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SelfConsistency {
    /// Sequence.
    pub sequence: String,
    /// Estimator.
    pub estimator: String,
    /// The fit's RMS residual on its inliers, px.
    pub residual_px: Stat,
    /// Inliers over tracks.
    pub inlier_share: Stat,
    /// Pairs, and refused estimates.
    pub pairs: usize,
    /// See [`SelfConsistency::pairs`].
    pub failures: usize,
}

/// The consistency tables of a bench.
#[derive(Debug, Clone, Serialize)]
pub struct Consistency {
    /// Every pair of estimators on every sequence.
    pub agreement: Vec<Agreement>,
    /// Every estimator on every sequence.
    pub own_tracks: Vec<SelfConsistency>,
}

/// The pairs grouped by sequence and estimator, each frame's result at hand.
type Grouped<'a> = BTreeMap<&'a str, BTreeMap<&'a str, BTreeMap<u32, &'a Pair>>>;

/// The pairs grouped, those not estimated (a frame unreadable: no time) left out.
fn grouped(pairs: &[Pair]) -> Grouped<'_> {
    let mut g: Grouped<'_> = BTreeMap::new();
    for p in pairs.iter().filter(|p| p.ms.is_some()) {
        g.entry(p.sequence.as_str())
            .or_default()
            .entry(p.estimator.as_str())
            .or_default()
            .insert(p.frame, p);
    }
    g
}

/// The consistency of `pairs` (every estimator's pairs of every sequence).
pub fn consistency(pairs: &[Pair]) -> Consistency {
    let mut out = Consistency {
        agreement: Vec::new(),
        own_tracks: Vec::new(),
    };
    for (seq, by_est) in grouped(pairs) {
        let ests: Vec<(&str, &BTreeMap<u32, &Pair>)> =
            by_est.iter().map(|(k, v)| (*k, v)).collect();
        for (i, a) in ests.iter().enumerate() {
            for b in ests.iter().skip(i + 1) {
                out.agreement.push(agree(seq, *a, *b));
            }
            out.own_tracks.push(own(seq, a.0, a.1));
        }
    }
    out
}

fn agree(
    seq: &str,
    (a, pa): (&str, &BTreeMap<u32, &Pair>),
    (b, pb): (&str, &BTreeMap<u32, &Pair>),
) -> Agreement {
    let (mut db, mut da) = (Vec::new(), Vec::new());
    for (frame, p) in pa {
        let (Some((a1, b1)), Some((a2, b2))) = (p.a_b(), pb.get(frame).and_then(|q| q.a_b()))
        else {
            continue;
        };
        db.push((b1[0] - b2[0]).hypot(b1[1] - b2[1]));
        da.push((0..4).map(|k| (a1[k] - a2[k]).abs()).fold(0.0, f64::max));
    }
    Agreement {
        sequence: seq.into(),
        first: a.into(),
        second: b.into(),
        b_difference_px: Stat::of(&db),
        a_difference: Stat::of(&da),
    }
}

fn own(seq: &str, est: &str, pairs: &BTreeMap<u32, &Pair>) -> SelfConsistency {
    let residual: Vec<f64> = pairs.values().filter_map(|p| p.residual_px).collect();
    let share: Vec<f64> = pairs
        .values()
        .filter_map(|p| match (p.inliers, p.tracked) {
            (Some(i), Some(t)) if t > 0 => Some(f64::from(i) / f64::from(t)),
            _ => None,
        })
        .collect();
    SelfConsistency {
        sequence: seq.into(),
        estimator: est.into(),
        residual_px: Stat::of(&residual),
        inlier_share: Stat::of(&share),
        pairs: pairs.len(),
        failures: pairs.values().filter(|p| p.failure.is_some()).count(),
    }
}

/// `mean / std (n)` of a statistic, or "n/a (n = 0)".
fn stat(s: &Stat, digits: usize) -> String {
    match (s.mean, s.std) {
        (Some(m), Some(d)) => format!("{m:.digits$} / {d:.digits$} (n = {})", s.n),
        _ => "n/a (n = 0)".into(),
    }
}

/// The two tables in markdown.
pub fn markdown(c: &Consistency) -> String {
    let mut s = String::from(
        "| sequence | estimators | \\|b1 - b2\\| px mean / std | max \\|A1 - A2\\| mean / std |\n|---|---|---|---|\n",
    );
    for a in &c.agreement {
        let _ = writeln!(
            s,
            "| {} | {} vs {} | {} | {} |",
            a.sequence,
            a.first,
            a.second,
            stat(&a.b_difference_px, 3),
            stat(&a.a_difference, 5)
        );
    }
    s += "\n| sequence | estimator | residual on its inliers px mean / std | inlier share mean / std | refused |\n|---|---|---|---|---|\n";
    for o in &c.own_tracks {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {}/{} |",
            o.sequence,
            o.estimator,
            stat(&o.residual_px, 3),
            stat(&o.inlier_share, 3),
            o.failures,
            o.pairs
        );
    }
    s
}
