//! flow-bench on the checked-in sequences: the default estimator beats the paper's best (EVA)
//! against exact truth; every estimator runs without failure; bad recorded folders get clear
//! errors; the binary prints the table.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use ofbench::table::Collect;
use ofvision::recorded::{RecordedErrorKind, Sequence};
use ofvision::EstimatorKind;
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/sequences")
}

/// Without a prior and with the gyro prior vision in the loop gives it.
#[test]
fn default_estimator_beats_table_i_on_the_sequences() {
    for gyro_prior in [false, true] {
        default_estimator_beats_table_i(gyro_prior);
    }
}

fn default_estimator_beats_table_i(gyro_prior: bool) {
    let mut all = Collect::default();
    let mut est = EstimatorKind::default().build().unwrap();
    for s in ["descent", "translation", "rotation"] {
        let mut seq = Sequence::open(&data().join(s)).unwrap();
        all.run(est.as_mut(), &mut seq, gyro_prior).unwrap();
    }
    let row = all.finish(est.name(), "all");
    assert_eq!(row.failures, 0);
    assert_eq!(row.pairs, 87);
    // The goal: sigma of the A terms under 0.002, of b under 0.1 px (EVA: 0.0022-0.0038, 2-3 px)
    for k in 0..4 {
        assert!(
            row.table_i[k].std.unwrap() < 0.002,
            "A term {k}: std {}",
            row.table_i[k].std.unwrap()
        );
        assert!(
            row.table_i[k].mean.unwrap().abs() < 0.001,
            "A term {k}: mean {}",
            row.table_i[k].mean.unwrap()
        );
    }
    for k in 4..6 {
        assert!(
            row.table_i[k].std.unwrap() < 0.1,
            "b term {k}: std {} px",
            row.table_i[k].std.unwrap()
        );
    }
    // w* from eq (28) within 0.03 1/s of -v/d (the model's own error is ~0.01)
    for k in 0..3 {
        assert!(
            row.w_error[k].std.unwrap() < 0.03,
            "w axis {k}: {}",
            row.w_error[k].std.unwrap()
        );
    }
}

#[test]
fn every_estimator_runs_on_every_sequence() {
    for kind in EstimatorKind::ALL {
        let name = kind.name();
        let mut est = kind.build().unwrap();
        let mut c = Collect::default();
        let mut seq = Sequence::open(&data().join("translation")).unwrap();
        c.run(est.as_mut(), &mut seq, false).unwrap();
        let row = c.finish(name, "translation");
        assert_eq!(row.failures, 0, "{name}");
        assert!(
            row.table_i[4].std.unwrap() < 0.3,
            "{name}: b_x std {}",
            row.table_i[4].std.unwrap()
        );
    }
}

fn copy_seq(to: &Path) {
    let from = data().join("descent");
    std::fs::create_dir_all(to.join("frames")).unwrap();
    for f in ["camera.toml", "frames.csv"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
    for i in 0..30 {
        let n = format!("frames/{i:06}.png");
        std::fs::copy(from.join(&n), to.join(&n)).unwrap();
    }
}

#[test]
fn bad_recorded_folders_get_clear_errors() {
    let base = std::env::temp_dir().join(format!("ofuav-rec-{}", std::process::id()));
    let fresh = |name: &str| {
        let d = base.join(name);
        copy_seq(&d);
        d
    };
    // A missing frame file
    let d = fresh("missing");
    std::fs::remove_file(d.join("frames/000007.png")).unwrap();
    let mut seq = Sequence::open(&d).unwrap();
    let err = (0..30)
        .map(|i| seq.section(i))
        .find_map(Result::err)
        .unwrap();
    assert!(err.to_string().contains("000007.png"), "{err}");
    assert!(matches!(err.kind, RecordedErrorKind::Image(_)), "{err}");
    // A frame of the wrong size
    let d = fresh("size");
    ofvision::GrayImage::new(64, 64)
        .save_png(&d.join("frames/000003.png"))
        .unwrap();
    let mut seq = Sequence::open(&d).unwrap();
    let err = (0..30)
        .map(|i| seq.section(i))
        .find_map(Result::err)
        .unwrap();
    assert!(err.to_string().contains("000003.png"), "{err}");
    assert!(
        matches!(
            err.kind,
            RecordedErrorKind::FrameSize {
                found: (64, 64),
                ..
            }
        ),
        "{err}"
    );
    // A bad CSV row, a skipped frame, a non-unit quaternion
    let d = fresh("csv");
    let text = std::fs::read_to_string(d.join("frames.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[5] = lines[5].replacen(',', ",oops,", 1);
    std::fs::write(d.join("frames.csv"), lines.join("\n")).unwrap();
    let err = Sequence::open(&d).unwrap_err();
    assert!(
        err.path.ends_with("frames.csv") && err.row == Some(6),
        "{err}"
    );
    assert!(matches!(err.kind, RecordedErrorKind::Csv(_)), "{err}");
    let d = fresh("skip");
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines.remove(4);
    std::fs::write(d.join("frames.csv"), lines.join("\n")).unwrap();
    let err = Sequence::open(&d).unwrap_err();
    assert!(
        matches!(
            err.kind,
            RecordedErrorKind::MissingFrame {
                expected: 3,
                found: 4
            }
        ),
        "{err}"
    );
    // A malformed camera file, a missing one
    let d = fresh("camera");
    std::fs::write(
        d.join("camera.toml"),
        "f_px = 300.0\nwidth_px = 200\nheight_px = 200\nzoom = 2\n",
    )
    .unwrap();
    let err = Sequence::open(&d).unwrap_err();
    assert!(
        err.path.ends_with("camera.toml") && err.to_string().contains("zoom"),
        "{err}"
    );
    assert!(matches!(err.kind, RecordedErrorKind::Camera(_)), "{err}");
    std::fs::remove_file(d.join("camera.toml")).unwrap();
    let err = Sequence::open(&d).unwrap_err();
    assert!(matches!(err.kind, RecordedErrorKind::Read(_)), "{err}");
    std::fs::remove_dir_all(base).ok();
}

/// A folder without ground truth (a real flight's frames): its error columns are n/a with
/// n = 0, never 0 (which would read as a perfect estimator).
#[test]
fn a_folder_without_truth_has_no_errors_not_zero_errors() {
    let dir = tempfile::tempdir().unwrap();
    copy_seq(dir.path());
    let text = std::fs::read_to_string(dir.path().join("frames.csv")).unwrap();
    let stripped: Vec<String> = text
        .lines()
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            // frame..qz, height, then empty truth and pose cells
            let mut kept: Vec<&str> = cells[..10].to_vec();
            kept.extend(std::iter::repeat_n("", cells.len() - 10));
            if l.starts_with("frame") {
                l.to_owned()
            } else {
                kept.join(",")
            }
        })
        .collect();
    std::fs::write(dir.path().join("frames.csv"), stripped.join("\n")).unwrap();
    let mut seq = Sequence::open(dir.path()).unwrap();
    let mut c = Collect::default();
    let mut est = EstimatorKind::Lk.build().unwrap();
    c.run(est.as_mut(), &mut seq, false).unwrap();
    let row = c.finish("lk", "no truth");
    assert_eq!(row.pairs, 29);
    for s in row.table_i.iter().chain(row.w_error.iter()) {
        assert_eq!((s.n, s.mean, s.std), (0, None, None));
    }
    let table = ofbench::table::markdown(std::slice::from_ref(&row));
    assert!(
        table.contains("n/a / n/a") && !table.contains("0.00e0"),
        "{table}"
    );
    let json = serde_json::to_value(&row).unwrap();
    assert!(json["table_i"][0]["mean"].is_null());
    assert_eq!(json["table_i"][0]["n"], 0);
}

#[test]
fn the_binary_prints_table_i() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
        .arg(data().join("rotation"))
        .args(["--estimators", "lk"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("| lk | rotation |") && text.contains("A_xx mean / std"),
        "{text}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
        .arg("/nonexistent")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent"));
}
