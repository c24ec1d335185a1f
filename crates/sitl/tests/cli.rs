//! The `ofsitl` binary's flags: a value that cannot be meant is refused with exit 2, naming the
//! flag, before the simulation starts.

#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn a_speed_or_a_fault_time_that_cannot_be_meant_is_refused() {
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/scenarios/sitl_tracking.toml"
    );
    // A speed of 1e-300 overflowed the pacing's Duration (a panic); a NaN fault time never
    // came, so the fault was silently not injected.
    for (flag, bad) in [
        ("--speed", "1e-300"),
        ("--speed", "nan"),
        ("--frames-stop-at", "nan"),
        ("--imu-stop-at", "inf"),
        ("--link-drop-at", "-1"),
        ("--hold-at", "nan"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_ofsitl"))
            .args([scenario, &format!("{flag}={bad}")])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {bad}: {stderr}");
        assert!(stderr.contains(flag), "{flag} {bad}: {stderr}");
    }
    // A scenario override that cannot be meant names its key.
    for bad in ["sim.dt_s=-1", "seed", "no.such.key=1"] {
        let out = Command::new(env!("CARGO_BIN_EXE_ofsitl"))
            .args([scenario, "--set", bad])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--set {bad}: {stderr}");
        let key = bad.split(['=', '.']).next().unwrap();
        assert!(stderr.contains(key), "--set {bad}: {stderr}");
    }
}

/// `ofsitl` flying sitl_tracking with ofrt of `runtime` in lockstep, its log into `log`, its
/// summary into `summary`.
fn lockstep(
    runtime: &std::path::Path,
    log: &std::path::Path,
    summary: &std::path::Path,
) -> std::process::Output {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    Command::new(env!("CARGO_BIN_EXE_ofsitl"))
        .arg(format!("{root}/data/scenarios/sitl_tracking.toml"))
        .arg("--runtime")
        .arg(runtime)
        .arg("--runtime-out")
        .arg(log)
        .arg("--out")
        .arg(summary)
        .output()
        .unwrap()
}

#[test]
fn with_the_runtime_in_lockstep_it_lands_and_writes_the_runtimes_log_whole() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let tmp = tempfile::tempdir().unwrap();
    let (log, summary) = (tmp.path().join("rt"), tmp.path().join("summary.json"));
    let config = std::path::PathBuf::from(format!("{root}/data/runtime/sitl.toml"));
    let out = lockstep(&config, &log, &summary);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["summary"]["exit"], "landed", "{json}");
    let steps = json["runtime"]["steps"].as_u64().unwrap();
    let rows = std::fs::read_to_string(log.join("steps.csv")).unwrap();
    assert_eq!(rows.lines().count() as u64, steps + 1);
    assert!(log.join("frames.csv").is_file() && log.join("run.mcap").is_file());
    // A runtime configuration that does not load is refused, naming it; nothing is left.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "rate_hz = -1\n").unwrap();
    let (log2, summary2) = (tmp.path().join("rt2"), tmp.path().join("summary2.json"));
    let out = lockstep(&bad, &log2, &summary2);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.toml"), "{stderr}");
    assert!(!log2.exists() && !summary2.exists());
}
