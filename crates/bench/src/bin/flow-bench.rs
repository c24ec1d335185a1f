//! `flow-bench`: run affine-flow estimators on recorded-frame folders (PNG sequences or videos,
//! `data/README.md`) and print the paper's Table I for each (mean and standard deviation of the
//! error of each term of `A|b`), the error of `w*` from eq (28) against the recorded poses, the
//! time per frame (median, mean and 99th percentile, on one core unless `--threads` says
//! otherwise), the failures and the pairs estimated on the last pair's tracks (`klt`), as
//! markdown and JSON. Each sequence's frames are given in order, as a stream. Errors appear
//! only where the recording has truth ("n/a" and `null` with `n = 0` otherwise); `w*` only
//! where it has rates and attitude. `--pairs` and `--pairs-json` write every pair's result
//! (A|b, quality, counts, residual, ms, failure reason, `w*`); `--consistency` (implied when a
//! folder has no truth) prints the estimators against each other and each fit against its own
//! tracks. A folder that cannot be read is reported and the others are benched; a frame that
//! cannot be read (missing, undecodable, of the wrong size) is reported, the pairs beside it
//! are not estimated and the rest of its folder is benched; the exit status is then 2.
//!
//! ```text
//! flow-bench data/sequences/descent data/sequences/translation data/sequences/rotation
//! flow-bench --estimators lk,ecc --json bench.json --pairs pairs.csv my_flight/
//! flow-bench --estimators klt --param max_corners=120 --param lk_window_px=15 my_flight/
//! ```

use clap::Parser;
use ofbench::consistency::consistency;
use ofbench::table::{markdown, Collect};
use ofvision::estimators::Tuning;
use ofvision::recorded::Sequence;
use ofvision::{EstimatorKind, EstimatorParameters};
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flow-bench",
    version,
    about = "Affine-flow estimators on recorded frames: the paper's Table I, w* errors, speed"
)]
struct Cli {
    /// Recorded-frame folders.
    #[arg(required = true)]
    sequences: Vec<PathBuf>,
    /// Estimators, comma-separated (default: every one).
    #[arg(long, value_delimiter = ',')]
    estimators: Vec<EstimatorKind>,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write every pair's result as CSV here.
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Write every pair's result as JSON here.
    #[arg(long)]
    pairs_json: Option<PathBuf>,
    /// Print the estimators against each other and each fit against its own tracks (implied
    /// when a folder has no truth).
    #[arg(long)]
    consistency: bool,
    /// Write the consistency tables as JSON here (implies `--consistency`).
    #[arg(long)]
    consistency_json: Option<PathBuf>,
    /// Repeat each sequence this many times (steadier timings).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Start each pair from the gyro prior (the recording's rates and the last pair's
    /// translation), as vision in the loop does; the default estimates each pair from nothing.
    #[arg(long)]
    gyro_prior: bool,
    /// Threads for OpenCV's parallel loops (0: all cores). The default measures one core.
    #[arg(long, default_value_t = 1)]
    threads: u32,
    /// An estimator parameter over the defaults, NAME=VALUE, repeatable: `max_corners=120`,
    /// `lk_window_px=15`, `ecc_epsilon=1e-6`, `redetect_below=20` (klt). Each estimator takes
    /// those that name its parameters; the JSON's provenance records every estimator's.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
}

fn main() -> ExitCode {
    match run() {
        Ok(0) => ExitCode::SUCCESS,
        Ok(bad) => {
            eprintln!(
                "flow-bench: {bad} folder(s) refused or read in part (above); the rest is benched"
            );
            ExitCode::from(2)
        }
        Err(Failure::Refused(e)) => {
            eprintln!("flow-bench: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Output(e)) => {
            eprintln!("flow-bench: {e}");
            ExitCode::from(3)
        }
    }
}

/// Why flow-bench stopped: refused input (exit 2) or an output it could not write (exit 3),
/// as every command of the workspace tells them apart.
enum Failure {
    Refused(String),
    Output(String),
}

impl From<String> for Failure {
    fn from(e: String) -> Self {
        Self::Refused(e)
    }
}

/// The most repeats of a sequence.
const MAX_REPEAT: usize = 1000;

/// Bench every folder; a folder that cannot be read is reported and skipped. Returns how many
/// were skipped.
fn run() -> Result<usize, Failure> {
    let cli = Cli::parse();
    let tuning = checked(&cli)?;
    ofvision::set_opencv_threads(cli.threads).map_err(|e| e.to_string())?;
    let mut bad = BTreeSet::new();
    let good = openable(&cli.sequences, &mut bad);
    let bench = bench_all(&cli, &tuning, &good, &mut bad)?;
    report(&cli, &good, bench)?;
    Ok(bad.len())
}

/// The arguments checked before anything is benched: the repeat count, every output's target,
/// the parameters.
fn checked(cli: &Cli) -> Result<Tuning, Failure> {
    if !(1..=MAX_REPEAT).contains(&cli.repeat) {
        return Err(format!("--repeat must be 1 to {MAX_REPEAT}").into());
    }
    for p in [
        &cli.json,
        &cli.pairs,
        &cli.pairs_json,
        &cli.consistency_json,
    ]
    .into_iter()
    .flatten()
    {
        ofio::output::check_file_target(p)
            .map_err(|e| Failure::Output(format!("{}: {e}", p.display())))?;
    }
    Ok(cli
        .params
        .iter()
        .try_fold(Tuning::new(), |t, a| t.with(a))
        .map_err(|e| format!("--param {e}"))?)
}

/// The estimators named (every one by default), each once: an estimator named twice is benched
/// once (its rows were printed twice).
fn distinct(named: &[EstimatorKind]) -> Vec<EstimatorKind> {
    let mut kinds = Vec::new();
    let named = if named.is_empty() {
        &EstimatorKind::ALL[..]
    } else {
        named
    };
    for k in named {
        if !kinds.contains(k) {
            kinds.push(*k);
        }
    }
    kinds
}

/// The folders that open; one that does not is reported once, put in `bad` and left out.
fn openable<'a>(sequences: &'a [PathBuf], bad: &mut BTreeSet<PathBuf>) -> Vec<&'a PathBuf> {
    sequences
        .iter()
        .filter(|p| match Sequence::open(p) {
            Ok(_) => true,
            Err(e) => {
                eprintln!("flow-bench: {e}");
                bad.insert((*p).clone());
                false
            }
        })
        .collect()
}

/// What the estimators measured on the folders.
#[derive(Default)]
struct Bench {
    rows: Vec<ofbench::table::Row>,
    pairs: Vec<ofbench::pairs::Pair>,
    /// Some folder has no truth.
    without_truth: bool,
    estimators: Vec<EstimatorParameters>,
}

/// Every estimator on every folder of `good` (each built, its parameters checked, before any
/// is benched); a folder an estimator cannot read in part or at all goes into `bad`.
fn bench_all(
    cli: &Cli,
    tuning: &Tuning,
    good: &[&PathBuf],
    bad: &mut BTreeSet<PathBuf>,
) -> Result<Bench, Failure> {
    let kinds = distinct(&cli.estimators);
    let built = kinds
        .iter()
        .map(|k| {
            k.build_tuned(tuning)
                .map_err(|e| format!("{}: {e}", k.name()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut bench = Bench::default();
    for (kind, mut est) in kinds.iter().zip(built) {
        bench.estimators.push(est.parameters());
        let mut all = Collect::default();
        for path in good.iter().copied() {
            let mut c = Collect::default();
            let benched = (0..cli.repeat).try_for_each(|_| {
                let mut seq = Sequence::open(path)?;
                est.set_lens(seq.section_lens());
                c.run(est.as_mut(), &mut seq, cli.gyro_prior)
            });
            if let Err(e) = benched {
                eprintln!("flow-bench: {}: {e}", kind.name());
                bad.insert(path.clone());
                continue;
            }
            if note_unreadable(kind.name(), path, &c) {
                bad.insert(path.clone());
            }
            let label = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            bench.rows.push(c.finish(est.name(), &label));
            bench.without_truth |= !c.has_truth();
            bench.pairs.extend_from_slice(c.pairs());
            all.extend(&c);
        }
        if good.len() > 1 {
            bench.rows.push(all.finish(est.name(), "all"));
        }
    }
    Ok(bench)
}

/// The table printed, the outputs asked for written, and the consistency tables when asked
/// for or when a folder has no truth.
fn report(cli: &Cli, good: &[&PathBuf], bench: Bench) -> Result<(), Failure> {
    println!("{}", markdown(&bench.rows));
    let provenance = Provenance {
        version: ofio::version::version(),
        sequences: good.iter().map(|p| p.display().to_string()).collect(),
        estimators: bench.estimators,
        gyro_prior: cli.gyro_prior,
        repeat: cli.repeat,
        threads: cli.threads,
    };
    write(cli.json.as_ref(), || doc(&provenance, "rows", &bench.rows))?;
    write(cli.pairs.as_ref(), || ofbench::pairs::to_csv(&bench.pairs))?;
    write(cli.pairs_json.as_ref(), || {
        doc(&provenance, "pairs", &bench.pairs)
    })?;
    if cli.consistency || cli.consistency_json.is_some() || bench.without_truth {
        let c = consistency(&bench.pairs);
        println!("{}", ofbench::consistency::markdown(&c));
        write(cli.consistency_json.as_ref(), || {
            doc(&provenance, "consistency", &c)
        })?;
    }
    Ok(())
}

/// The most unreadable frames named, per estimator and folder.
const NAMED_UNREADABLE: usize = 5;

/// Say which frames of `path` could not be read and that their pairs were not estimated;
/// whether there were any.
fn note_unreadable(estimator: &str, path: &std::path::Path, c: &Collect) -> bool {
    let frames = c.unreadable_frames();
    for why in frames.values().take(NAMED_UNREADABLE) {
        eprintln!("flow-bench: {estimator}: {why}");
    }
    if !frames.is_empty() {
        eprintln!(
            "flow-bench: {estimator}: {}: {} frame(s) could not be read{}; the {} pair(s) beside \
             them were not estimated, the others are benched",
            path.display(),
            frames.len(),
            if frames.len() > NAMED_UNREADABLE {
                " (the first named above)"
            } else {
                " (above)"
            },
            c.finish(estimator, "").unreadable,
        );
    }
    !frames.is_empty()
}

/// What made flow-bench's JSON.
#[derive(Serialize)]
struct Provenance {
    /// `0.1.0 (git a95c118)`.
    version: String,
    /// The folders benched.
    sequences: Vec<String>,
    /// Each estimator and its parameters.
    estimators: Vec<EstimatorParameters>,
    /// `--gyro-prior`.
    gyro_prior: bool,
    /// `--repeat`.
    repeat: usize,
    /// `--threads`.
    threads: u32,
}

/// `{"provenance": ..., key: body}` as pretty JSON, in that order.
fn doc<T: Serialize>(provenance: &Provenance, key: &str, body: &T) -> Result<Vec<u8>, String> {
    struct Doc<'a, T> {
        provenance: &'a Provenance,
        key: &'a str,
        body: &'a T,
    }
    impl<T: Serialize> Serialize for Doc<'_, T> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut m = s.serialize_map(Some(2))?;
            m.serialize_entry("provenance", self.provenance)?;
            m.serialize_entry(self.key, self.body)?;
            m.end()
        }
    }
    let d = Doc {
        provenance,
        key,
        body,
    };
    serde_json::to_vec_pretty(&d).map_err(|e| e.to_string())
}

/// Write what `bytes` makes to `path` (whole or not at all), when a path is given.
fn write(
    path: Option<&PathBuf>,
    bytes: impl FnOnce() -> Result<Vec<u8>, String>,
) -> Result<(), Failure> {
    let Some(p) = path else { return Ok(()) };
    ofio::output::write_atomic(p, &bytes().map_err(Failure::Output)?)
        .map_err(|e| Failure::Output(format!("{}: {e}", p.display())))
}
