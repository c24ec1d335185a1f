//! Sweeps of initial positions (the field-of-view domain, Fig. 8): parallel with rayon,
//! `--shard K/N` so that a cluster's job array can split a sweep, and a merge of the parts that
//! checks every start is there exactly once.

use crate::scenario::{Scenario, SweepSpec};
use crate::sim::{run, ExitStatus};
use ofio::output::{write_atomic, OutputError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Why a shard, a sweep file or a merge is refused.
#[derive(Debug)]
pub enum SweepError {
    /// A shard that is not `K/N` with `0 <= K < N`.
    BadShard(String),
    /// A part could not be read.
    Read(ofio::input::InputError),
    /// A part's row `line` is malformed.
    Row {
        /// The part.
        path: PathBuf,
        /// The line, from 1 (the header is line 1).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A start appears in two parts (or twice in one).
    Duplicate {
        /// The start's index.
        index: usize,
    },
    /// Starts are missing from the parts.
    Missing {
        /// How many.
        count: usize,
        /// Of how many.
        of: usize,
        /// The first ones.
        first: Vec<usize>,
    },
    /// A start's index is beyond the sweep.
    Beyond {
        /// The index.
        index: usize,
        /// The sweep's starts.
        of: usize,
    },
    /// No part holds a row.
    Empty,
    /// The output could not be written.
    Output(OutputError),
    /// The rows could not be encoded.
    Encode(String),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadShard(s) => write!(f, "shard `{s}`: expected K/N with 0 <= K < N, e.g. 0/4"),
            Self::Read(e) => e.fmt(f),
            Self::Row { path, line, reason } => {
                write!(f, "{}: line {line}: {reason}", path.display())
            }
            Self::Duplicate { index } => write!(f, "start {index} appears twice in the parts"),
            Self::Missing { count, of, first } => write!(
                f,
                "{count} of {of} starts missing (first: {first:?}): is a shard absent?"
            ),
            Self::Beyond { index, of } => {
                write!(f, "start {index} is beyond the sweep's {of} starts")
            }
            Self::Empty => f.write_str("the parts hold no start"),
            Self::Output(e) => e.fmt(f),
            Self::Encode(e) => write!(f, "cannot encode the rows: {e}"),
        }
    }
}

impl std::error::Error for SweepError {}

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
    pub fn parse(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::BadShard(s.to_owned());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(Self { k, n })
    }

    /// Whether index `i` belongs to this shard.
    pub fn holds(&self, i: usize) -> bool {
        i % self.n == self.k
    }
}

impl std::str::FromStr for Shard {
    type Err = SweepError;
    fn from_str(s: &str) -> Result<Self, SweepError> {
        Self::parse(s)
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
        self.exit == ExitStatus::Landed
    }
}

/// Fly the starts of `spec` that belong to `shard`, in parallel; `progress` is called after
/// each start.
pub fn run_sweep(
    base: &Scenario,
    spec: &SweepSpec,
    shard: Shard,
    progress: &(dyn Fn() + Sync),
) -> Vec<SweepRow> {
    let indices: Vec<usize> = (0..spec.len()).filter(|i| shard.holds(*i)).collect();
    indices
        .par_iter()
        .map(|&index| {
            let mut sc = base.clone();
            sc.initial.position_ned_m = spec.start(index);
            sc.initial.velocity_ned_m_s = [0.0; 3];
            let s = run(&sc, None);
            progress();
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
        .collect()
}

/// The rows as CSV.
pub fn rows_csv(rows: &[SweepRow]) -> Result<Vec<u8>, SweepError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)
            .map_err(|e| SweepError::Encode(e.to_string()))?;
    }
    w.into_inner()
        .map_err(|e| SweepError::Encode(e.to_string()))
}

/// Write rows as CSV, atomically.
pub fn write_rows(path: &Path, rows: &[SweepRow]) -> Result<(), SweepError> {
    write_atomic(path, &rows_csv(rows)?).map_err(SweepError::Output)
}

/// The largest sweep part read, bytes (1 GiB: ten million starts).
pub const MAX_PART_BYTES: u64 = 1 << 30;

/// Read rows written by [`write_rows`]; an error names the file and the line.
pub fn read_rows(path: &Path) -> Result<Vec<SweepRow>, SweepError> {
    let bytes = ofio::input::read_regular(path, MAX_PART_BYTES).map_err(SweepError::Read)?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let mut rows = Vec::new();
    for (i, rec) in r.deserialize().enumerate() {
        let row: SweepRow = rec.map_err(|e| SweepError::Row {
            path: path.to_owned(),
            line: i + 2,
            reason: e.to_string(),
        })?;
        rows.push(row);
    }
    Ok(rows)
}

/// Join shard files into one sweep, sorted by index; refuses duplicates and, when `expected` is
/// given, a missing start.
pub fn merge(parts: &[&Path], expected: Option<usize>) -> Result<Vec<SweepRow>, SweepError> {
    let mut rows = Vec::new();
    for p in parts {
        rows.extend(read_rows(p)?);
    }
    if rows.is_empty() {
        return Err(SweepError::Empty);
    }
    rows.sort_by_key(|r| r.index);
    for w in rows.windows(2) {
        if let [a, b] = w {
            if a.index == b.index {
                return Err(SweepError::Duplicate { index: a.index });
            }
        }
    }
    let Some(n) = expected else {
        return Ok(rows);
    };
    if let Some(r) = rows.iter().find(|r| r.index >= n) {
        return Err(SweepError::Beyond {
            index: r.index,
            of: n,
        });
    }
    // Sorted, without duplicates, all below n: complete exactly when there are n.
    if rows.len() < n {
        let have: std::collections::HashSet<usize> = rows.iter().map(|r| r.index).collect();
        return Err(SweepError::Missing {
            count: n - rows.len(),
            of: n,
            first: (0..n).filter(|i| !have.contains(i)).take(10).collect(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(Shard::parse("1/4").ok(), Some(Shard { k: 1, n: 4 }));
        assert!(Shard::parse("4/4").is_err());
        assert!(Shard::parse("x/4").is_err());
        assert!(Shard::parse("3").is_err());
    }
}
