//! `cargo xtask guard [--bless]`: the outputs a user sees, hashed, so that a redesign can show
//! it changed structure and not results.
//!
//! It flies, into a scratch folder, what the README's commands produce: `ofsim report` (every
//! run's `log.csv` and `summary.json`, and `fov_domain.csv`), a 200-run campaign of every fault
//! profile (its JSON), the two vision flights of `cargo xtask demo` (their `log.csv` and
//! `summary.json`), and `flow-bench --json` on `data/sequences` with its timing fields removed
//! (the only figures that vary from run to run). It prints one SHA-256 per file and compares
//! them with `xtask/guard.sha256`; `--bless` writes that file instead. A difference names each
//! file that changed: explain it, or fix what changed it.
//!
//! The hashes hold for one kind of machine: `flow_bench.json` also depends on the CPU kernels
//! OpenCV dispatches to (blessed on an AVX-512 machine, it differs on an AVX2 one with the same
//! code, every other file the same), and `campaign.json` hashed differently on a second AVX-512
//! machine with the same code (blessed at 6b05694, compared on 2026-12-25). Compare a change
//! with its parent on the same machine. Blessed again when the target flow became the default
//! (2026-12-25, every file but `flow_bench.json`, whose line was kept: docs/vision-in-the-loop.md,
//! "The target flow made the default", explains each difference).

use crate::{cargo, root, run};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The checked-in hashes.
fn guard_file() -> PathBuf {
    root().join("xtask/guard.sha256")
}

/// The package of each binary the guard runs.
const PACKAGES: &[(&str, &str)] = &[
    ("ofsim", "ofcli"),
    ("ofvision", "ofcli"),
    ("flow-bench", "ofbench"),
];

/// `cargo run --release -p PACKAGE --bin BIN -- ARGS`, as the README runs it.
fn tool(bin: &str, args: &[&str]) -> Result<(), String> {
    let package = PACKAGES
        .iter()
        .find(|(b, _)| *b == bin)
        .map_or(bin, |(_, p)| p);
    let mut c = cargo();
    c.args([
        "run",
        "--release",
        "--quiet",
        "-p",
        package,
        "--bin",
        bin,
        "--",
    ])
    .args(args);
    run(&format!("{bin} {}", args.join(" ")), &mut c)
}

/// Fly everything the guard hashes into `dir`.
fn produce(dir: &Path) -> Result<(), String> {
    let d = |p: &str| dir.join(p).to_string_lossy().into_owned();
    tool("ofsim", &["report", "--quiet", "--out", &d("report")])?;
    tool(
        "ofsim",
        &[
            "campaign",
            "data/scenarios/noisy_tracking.toml",
            "--profiles",
            "all",
            "--runs",
            "200",
            "--quiet",
            "--out",
            &d("campaign.json"),
        ],
    )?;
    for name in ["vision_tracking", "vision_avoidance"] {
        tool(
            "ofvision",
            &[
                "fly",
                &format!("data/scenarios/{name}.toml"),
                "--out",
                &d(name),
            ],
        )?;
    }
    tool(
        "flow-bench",
        &[
            "data/sequences/descent",
            "data/sequences/translation",
            "data/sequences/rotation",
            "--json",
            &d("flow_bench.json"),
        ],
    )
}

/// The files hashed (JSON without the provenance's version line, `vision.csv` without its
/// timing columns): every `log.csv`, `summary.json` and `.csv` under a run folder, the
/// campaign JSON and flow-bench's JSON (not the report's own summary, which holds timings).
fn hashed_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))?;
        for entry in entries {
            let p = entry.map_err(|e| e.to_string())?.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let rel = p.strip_prefix(dir).map_err(|e| e.to_string())?;
            let name = rel.to_string_lossy();
            let top_level_report = name == "report/summary.json";
            let kept = name.ends_with(".csv") || name.ends_with(".json");
            if kept && !top_level_report {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// A JSON file without its provenance's version line (`"version": "0.1.0 (git a95c118)",`):
/// the commit changes with every commit, the results must not. Every other byte is kept.
fn without_version(bytes: Vec<u8>) -> Vec<u8> {
    let Ok(text) = String::from_utf8(bytes.clone()) else {
        return bytes;
    };
    let is_version = |l: &str| l.trim_start().starts_with("\"version\": \"") && l.contains("(git ");
    let kept: Vec<&str> = text
        .split_inclusive('\n')
        .filter(|l| !is_version(l))
        .collect();
    kept.concat().into_bytes()
}

/// A CSV with the cells of its timing columns (`flow_ms`, `detect_ms`: wall-clock times, never
/// the same twice) emptied; every other cell as written.
fn without_timing_columns(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(bytes);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut timing: Vec<bool> = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| e.to_string())?;
        if i == 0 {
            timing = rec.iter().map(|h| h.ends_with("_ms")).collect();
            w.write_record(&rec).map_err(|e| e.to_string())?;
            continue;
        }
        let cells = rec
            .iter()
            .enumerate()
            .map(|(k, c)| if timing.get(k) == Some(&true) { "" } else { c });
        w.write_record(cells).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// flow-bench's JSON without its timings (its rows under `rows`).
fn without_timings(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    if let Some(rows) = v.get_mut("rows").and_then(|r| r.as_array_mut()) {
        for row in rows {
            if let Some(o) = row.as_object_mut() {
                o.retain(|k, _| !k.starts_with("ms_"));
            }
        }
    }
    serde_json::to_vec_pretty(&v).map_err(|e| e.to_string())
}

fn hashes(dir: &Path) -> Result<BTreeMap<String, String>, String> {
    let mut map = BTreeMap::new();
    for p in hashed_files(dir)? {
        let rel = p
            .strip_prefix(dir)
            .map_err(|e| e.to_string())?
            .to_string_lossy()
            .into_owned();
        let mut bytes = std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        if rel.ends_with(".json") {
            bytes = without_version(bytes);
        }
        if rel.ends_with("vision.csv") {
            bytes = without_timing_columns(&bytes)?;
        }
        if rel == "flow_bench.json" {
            bytes = without_timings(&bytes)?;
        }
        let digest = Sha256::digest(&bytes);
        let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
        map.insert(rel, hex);
    }
    Ok(map)
}

fn format_hashes(map: &BTreeMap<String, String>) -> String {
    map.iter().map(|(f, h)| format!("{h}  {f}\n")).collect()
}

fn parse_hashes(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .filter_map(|l| l.split_once("  "))
        .map(|(h, f)| (f.to_owned(), h.to_owned()))
        .collect()
}

/// Compare (or with `bless`, record) the hashes.
pub fn guard(bless: bool) -> Result<(), String> {
    let scratch = root().join("target/guard");
    if scratch.exists() {
        std::fs::remove_dir_all(&scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    }
    produce(&scratch)?;
    let now = hashes(&scratch)?;
    if bless {
        let path = guard_file();
        std::fs::write(&path, format_hashes(&now))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("xtask: wrote {} ({} files)", path.display(), now.len());
        return Ok(());
    }
    let path = guard_file();
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let before = parse_hashes(&text);
    let mut differences = Vec::new();
    for (file, hash) in &before {
        match now.get(file) {
            None => differences.push(format!("missing now: {file}")),
            Some(h) if h != hash => differences.push(format!("changed: {file}")),
            Some(_) => {}
        }
    }
    for file in now.keys().filter(|f| !before.contains_key(*f)) {
        differences.push(format!("new: {file}"));
    }
    if differences.is_empty() {
        eprintln!("xtask: guard: {} files bit-identical", before.len());
        Ok(())
    } else {
        Err(format!(
            "guard: {} of {} files differ from {} (outputs in {}):\n  {}",
            differences.len(),
            before.len(),
            path.display(),
            scratch.display(),
            differences.join("\n  ")
        ))
    }
}
