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
    assert!(stderr.contains("ms a frame rendered"), "{stderr}");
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

/// `calibration` prints an OpenCV calibration file (as `cv::FileStorage` writes it) as a
/// scenario's camera; a file that is no calibration is refused with its name and exit 2.
#[test]
fn calibration_prints_a_calibration_file_as_scenario_toml() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cam.yaml");
    std::fs::write(
        &p,
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   \
         rows: 3\n   cols: 3\n   dt: d\n   data: [ 520., 0., 320., 0., 521., 240., 0., 0., 1. ]\n\
         distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   \
         data: [ -0.28, 0.074, 0.001, -0.0002, 0. ]\n",
    )
    .unwrap();
    let (code, stdout, stderr) = ofvision(&["calibration", p.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let doc: toml::Table = toml::from_str(&stdout).unwrap();
    let lens = &doc["camera"]["lens"];
    assert_eq!(lens["fy_px"].as_float(), Some(521.0));
    assert_eq!(lens["distortion"]["model"].as_str(), Some("radtan"));
    assert_eq!(lens["distortion"]["k1"].as_float(), Some(-0.28));
    std::fs::write(&p, "image_width: 640\n").unwrap();
    let (code, _, stderr) = ofvision(&["calibration", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("cam.yaml") && stderr.contains("image_height"),
        "{stderr}"
    );
}
