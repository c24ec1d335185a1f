//! Sweeps of initial positions (the field-of-view domain, Fig. 8): parallel with rayon, a
//! progress bar, `--shard K/N` so that a cluster's job array can split a sweep, and a merge of
//! the parts that checks every start is there exactly once.

use crate::output::write_atomic;
use crate::scenario::{Scenario, SweepSpec};
use crate::sim::{run, ExitStatus};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Shard `k` of `n` (0-based): the starts whose index is `k` modulo `n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0..n`.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Self = Self { k: 0, n: 1 };

    /// Parse `K/N` (0-based K).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard `{s}`: expected K/N, e.g. 0/4"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("shard `{s}`: K is not a number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("shard `{s}`: N is not a number"))?;
        if n == 0 || k >= n {
            return Err(format!("shard `{s}`: need 0 <= K < N"));
        }
        Ok(Self { k, n })
    }
}

/// One start of a sweep and how it ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Index of the start in the sweep.
    pub index: usize,
    /// Start north, m.
    pub x0_ned_m: f64,
    /// Start east, m.
    pub y0_ned_m: f64,
    /// Start down, m.
    pub z0_ned_m: f64,
    /// Exit status.
    pub exit: ExitStatus,
    /// Impact speed, m/s (landed only).
    pub impact_speed_m_s: Option<f64>,
    /// Landing error, m (landed only).
    pub landing_error_m: Option<f64>,
    /// Flight time, s.
    pub flight_time_s: f64,
}

impl SweepRow {
    /// In the field-of-view domain: the target stayed in view until a landing under 0.5 m/s.
    pub fn in_domain(&self) -> bool {
        self.exit == ExitStatus::Landed && self.impact_speed_m_s.is_some_and(|v| v < 0.5)
    }
}

/// Fly the starts of `spec` that belong to `shard`, in parallel.
pub fn run_sweep(base: &Scenario, spec: &SweepSpec, shard: Shard, progress: bool) -> Vec<SweepRow> {
    let indices: Vec<usize> = (0..spec.len()).filter(|i| i % shard.n == shard.k).collect();
    let bar = if progress {
        let b = ProgressBar::new(indices.len() as u64);
        if let Ok(style) =
            ProgressStyle::with_template("{bar:40} {pos}/{len} starts, {per_sec}, eta {eta}")
        {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    };
    let rows: Vec<SweepRow> = indices
        .par_iter()
        .map(|&index| {
            let mut sc = base.clone();
            sc.initial.position_ned_m = spec.start(index);
            sc.initial.velocity_ned_m_s = [0.0; 3];
            let s = run(&sc, None);
            bar.inc(1);
            let [x, y, z] = sc.initial.position_ned_m;
            SweepRow {
                index,
                x0_ned_m: x,
                y0_ned_m: y,
                z0_ned_m: z,
                exit: s.exit,
                impact_speed_m_s: s.impact_speed_m_s,
                landing_error_m: s.landing_error_m,
                flight_time_s: s.flight_time_s,
            }
        })
        .collect();
    bar.finish_and_clear();
    rows
}

/// Write rows as CSV, atomically.
pub fn write_rows(path: &Path, rows: &[SweepRow]) -> Result<(), String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    write_atomic(path, &bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// Read rows written by [`write_rows`]; an error names the file and the line.
pub fn read_rows(path: &Path) -> Result<Vec<SweepRow>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (i, rec) in r.deserialize().enumerate() {
        let row: SweepRow = rec.map_err(|e| format!("{}: row {}: {e}", path.display(), i + 2))?;
        rows.push(row);
    }
    Ok(rows)
}

/// Join shard files into one sweep, sorted by index; refuses duplicates and, when `expected` is
/// given, a missing start.
pub fn merge(parts: &[&Path], expected: Option<usize>) -> Result<Vec<SweepRow>, String> {
    let mut rows = Vec::new();
    for p in parts {
        rows.extend(read_rows(p)?);
    }
    rows.sort_by_key(|r| r.index);
    for w in rows.windows(2) {
        if let [a, b] = w {
            if a.index == b.index {
                return Err(format!("start {} appears twice in the parts", a.index));
            }
        }
    }
    if let Some(n) = expected {
        let have: std::collections::HashSet<usize> = rows.iter().map(|r| r.index).collect();
        let missing: Vec<usize> = (0..n).filter(|i| !have.contains(i)).take(10).collect();
        if !missing.is_empty() {
            return Err(format!(
                "{} of {n} starts missing (first: {missing:?}): is a shard absent?",
                n - have.len()
            ));
        }
        if let Some(r) = rows.iter().find(|r| r.index >= n) {
            return Err(format!(
                "start {} is beyond the sweep's {n} starts",
                r.index
            ));
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(Shard::parse("1/4"), Ok(Shard { k: 1, n: 4 }));
        assert!(Shard::parse("4/4").is_err());
        assert!(Shard::parse("x/4").is_err());
        assert!(Shard::parse("3").is_err());
    }
}
