//! `ofrt` says why its frames never came: a frame source that fails is in the summary and the
//! run exits 1; a source that delivers exits 0.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn config(dir: &std::path::Path, source: &str) -> PathBuf {
    let p = dir.join("rt.toml");
    std::fs::write(
        &p,
        format!(
            "[link]\nurl = \"udpout:127.0.0.1:14599\"\n[camera]\nsource = \"{source}\"\nf_px = 300.0\n"
        ),
    )
    .unwrap();
    p
}

fn run(source: &str) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ofrt"))
        .arg(config(dir.path(), source))
        .args(["--duration", "0.5"])
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn a_frame_source_that_fails_is_reported_and_the_run_exits_1() {
    let (code, summary) = run("folder:/nonexistent/ofuav-frames");
    assert_eq!(code, Some(1), "{summary}");
    assert!(
        summary.contains("frame source failed at") && summary.contains("/nonexistent/ofuav-frames"),
        "{summary}"
    );
    let (code, summary) = run("stream:256.1.1.1:5600");
    assert_eq!(code, Some(1), "{summary}");
    assert!(summary.contains("is no HOST:PORT"), "{summary}");
    let sequence = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/sequences/descent");
    let (code, summary) = run(&format!("folder:{}", sequence.display()));
    assert_eq!(code, Some(0), "{summary}");
    assert!(!summary.contains("failed"), "{summary}");
}

/// A recorded folder with truncated frames plays on past each, as a camera that loses a frame:
/// each is reported (the second one reached only because the folder went on after the first).
#[test]
fn a_frame_that_cannot_be_read_is_reported_and_the_folder_plays_on() {
    let dir = tempfile::tempdir().unwrap();
    let sequence = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/sequences/descent");
    std::fs::create_dir(dir.path().join("frames")).unwrap();
    for f in ["camera.toml", "frames.csv"] {
        std::fs::copy(sequence.join(f), dir.path().join(f)).unwrap();
    }
    for i in 0..30 {
        let f = format!("frames/{i:06}.png");
        let bytes = std::fs::read(sequence.join(&f)).unwrap();
        let keep = if i == 2 || i == 6 { 500 } else { bytes.len() };
        std::fs::write(dir.path().join(&f), &bytes[..keep]).unwrap();
    }
    // 0.5 s of a 25 Hz folder: frames 0 to about 12.
    let (code, summary) = run(&format!("folder:{}", dir.path().display()));
    assert_eq!(code, Some(1), "{summary}");
    assert!(
        summary.contains("000002.png") && summary.contains("000006.png"),
        "{summary}"
    );
}
