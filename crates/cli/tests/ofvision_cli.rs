//! The `ofvision` command line: `fly` writes a vision flight's files, `campaign` flies seeded
//! runs with vision in the loop and replays one of them, and bad input gets a clear error and a
//! non-zero exit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn scenarios() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios")
}

fn ofvision(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ofvision"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn fly_writes_the_log_the_summary_and_a_figure() {
    let out = tempfile::tempdir().unwrap();
    let sc = scenarios().join("vision_tracking.toml");
    let (code, stdout, stderr) = ofvision(&[
        "fly",
        sc.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["exit"], "landed");
    assert!(stderr.contains("real time"), "{stderr}");
    for f in ["log.csv", "summary.json", "vision_in_the_loop.png"] {
        assert!(out.path().join(f).is_file(), "{f} missing");
    }
}

#[test]
fn a_campaign_with_vision_lands_its_runs_and_replays_one() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenarios().join("vision_tracking.toml");
    let json = dir.path().join("campaign.json");
    let (code, stdout, stderr) = ofvision(&[
        "campaign",
        sc.to_str().unwrap(),
        "--runs",
        "4",
        "--profiles",
        "nominal,frame_drop",
        "--quiet",
        "--out",
        json.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("| nominal |"), "{stdout}");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    // What made it: the version, the scenario as flown, the estimator and its parameters.
    let p = &doc["provenance"];
    assert!(p["version"].as_str().unwrap().contains("(git "), "{p}");
    assert_eq!(p["scenario"]["name"], "vision_tracking");
    assert_eq!(p["estimator"]["name"], "klt");
    assert_eq!(p["estimator"]["features"]["max_corners"], 60);
    for row in doc["profiles"].as_array().unwrap() {
        assert_eq!(row["runs"], 4);
        assert_eq!(
            row["succeeded"], 4,
            "{}: {}",
            row["profile"], row["failures"]
        );
    }
    // Run 2 of the frame-drop profile again, with its files.
    let replay = dir.path().join("replay");
    let (code, stdout, stderr) = ofvision(&[
        "campaign",
        sc.to_str().unwrap(),
        "--profiles",
        "frame_drop",
        "--replay",
        "2",
        "--out",
        replay.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["exit"], "landed");
    assert!(replay.join("log.csv").is_file());
}

#[test]
fn bad_input_is_a_clear_error() {
    let not_vision = scenarios().join("tracking.toml");
    let (code, _, stderr) = ofvision(&["campaign", not_vision.to_str().unwrap(), "--runs", "1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("not `vision`"), "{stderr}");
    let sc = scenarios().join("vision_tracking.toml");
    let (code, _, stderr) = ofvision(&[
        "campaign",
        sc.to_str().unwrap(),
        "--estimator",
        "sift",
        "--runs",
        "1",
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("sift"), "{stderr}");
    let (code, _, stderr) = ofvision(&["campaign", sc.to_str().unwrap(), "--profiles", "rain"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("rain"), "{stderr}");
    let (code, _, stderr) = ofvision(&[
        "fly",
        sc.to_str().unwrap(),
        "--out",
        "/tmp/never",
        "--set",
        "flow.pixel_noise",
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("KEY=VALUE"), "{stderr}");
}
