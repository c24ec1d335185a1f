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
    // A wrong type names the key and its line.
    std::fs::write(
        d.join("camera.toml"),
        "f_px = 300.0\nwidth_px = true\nheight_px = 200\n",
    )
    .unwrap();
    let err = Sequence::open(&d).unwrap_err().to_string();
    assert!(err.contains("line 2: `width_px`: invalid type"), "{err}");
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

/// `--param` tunes the estimators that have the parameter (the JSON's provenance records it)
/// and refuses an unknown name, a value out of range or a fraction for a count, naming it,
/// before any folder is benched.
#[test]
fn the_binary_tunes_parameters_and_refuses_bad_ones_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("bench.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
        .arg(data().join("translation"))
        .args(["--estimators", "klt,lk-ecc", "--param", "max_corners=90"])
        .args(["--param", "ecc_max_iterations=7", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let est = &doc["provenance"]["estimators"];
    assert_eq!(est[0]["name"], "klt");
    assert_eq!(est[0]["features"]["max_corners"], 90);
    assert_eq!(est[0]["ecc"], serde_json::Value::Null);
    assert_eq!(est[1]["features"]["max_corners"], 90);
    assert_eq!(est[1]["ecc"]["max_iterations"], 7);
    for (arg, says) in [
        ("max_corner=90", "unknown estimator parameter `max_corner`"),
        (
            "min_distance_px=inf",
            "parameter `min_distance_px` = inf: must be 0 to 1024 px",
        ),
        (
            "lk_window_px=9.5",
            "parameter `lk_window_px` = 9.5: must be a whole number",
        ),
        (
            "ecc_gauss_filter_px=4",
            "ecc: parameter `ecc_gauss_filter_px` = 4",
        ),
        ("max_corners", "expected NAME=VALUE"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
            .arg(data().join("translation"))
            .args(["--param", arg])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{arg}: {err}");
        assert!(err.contains(says), "{arg}: {err}");
        assert!(out.stdout.is_empty(), "{arg}: benched anyway");
    }
}

/// Keep only the columns `keep` of a sequence's frames.csv.
fn keep_columns(dir: &Path, keep: &[&str]) {
    let text = std::fs::read_to_string(dir.join("frames.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let idx: Vec<usize> = keep
        .iter()
        .map(|k| header.iter().position(|h| h == k).unwrap())
        .collect();
    let mut out = vec![keep.join(",")];
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        out.push(idx.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(","));
    }
    std::fs::write(dir.join("frames.csv"), out.join("\n")).unwrap();
}

/// Frames alone (`frame, t_s`): every pair estimated and kept, no `w*`, no error; the
/// consistency tables compare the estimators on the same pairs.
#[test]
fn frames_alone_are_benched_pair_by_pair_and_against_each_other() {
    let dir = tempfile::tempdir().unwrap();
    copy_seq(dir.path());
    keep_columns(dir.path(), &["frame", "t_s"]);
    let mut pairs = Vec::new();
    for kind in [EstimatorKind::Lk, EstimatorKind::Klt] {
        let mut seq = Sequence::open(dir.path()).unwrap();
        assert!(seq
            .rows
            .iter()
            .all(|r| r.rates().is_none() && r.truth().is_none()));
        let mut c = Collect::default();
        let mut est = kind.build().unwrap();
        c.run(est.as_mut(), &mut seq, true).unwrap();
        assert!(!c.has_truth());
        assert_eq!(c.pairs().len(), 29);
        assert!(c
            .pairs()
            .iter()
            .all(|p| p.w_x_1_s.is_none() && p.a_b().is_some()));
        pairs.extend_from_slice(c.pairs());
    }
    let c = ofbench::consistency::consistency(&pairs);
    assert_eq!(c.agreement.len(), 1);
    let a = &c.agreement[0];
    assert_eq!(a.b_difference_px.n, 29);
    // Two good trackers on the descent agree to a few hundredths of a pixel.
    assert!(a.b_difference_px.mean.unwrap() < 0.1, "{a:?}");
    assert_eq!(c.own_tracks.len(), 2);
    assert!(c
        .own_tracks
        .iter()
        .all(|o| o.residual_px.mean.unwrap() < 0.5));
}

/// With the IMU but no truth, each pair carries `w*` of eq (28).
#[test]
fn pairs_carry_w_star_when_the_imu_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    copy_seq(dir.path());
    keep_columns(
        dir.path(),
        &[
            "frame", "t_s", "p_rad_s", "q_rad_s", "r_rad_s", "qw", "qx", "qy", "qz",
        ],
    );
    let mut seq = Sequence::open(dir.path()).unwrap();
    let mut c = Collect::default();
    let mut est = EstimatorKind::Klt.build().unwrap();
    c.run(est.as_mut(), &mut seq, false).unwrap();
    let row = c.finish("klt", "imu only");
    assert_eq!(row.w_error[2].n, 0);
    // The descent sinks (v_z > 0, NED): w* = -v/d has w_z < 0 on every pair.
    let wz: Vec<f64> = c.pairs().iter().filter_map(|p| p.w_z_1_s).collect();
    assert_eq!(wz.len(), 29);
    assert!(wz.iter().all(|w| w.is_finite() && *w < 0.0), "{wz:?}");
}

/// The binary: a bad folder is reported while the good one is benched, the exit is 2, the
/// per-pair CSV has a row per estimator and pair, and a malformed cell names its column.
#[test]
fn the_binary_writes_pairs_and_goes_on_past_a_bad_folder() {
    let dir = tempfile::tempdir().unwrap();
    let (good, bad) = (dir.path().join("good"), dir.path().join("bad"));
    copy_seq(&good);
    copy_seq(&bad);
    let text = std::fs::read_to_string(bad.join("frames.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut cells: Vec<String> = lines[3].split(',').map(str::to_owned).collect();
    cells[2] = "fast".into();
    lines[3] = cells.join(",");
    std::fs::write(bad.join("frames.csv"), lines.join("\n")).unwrap();
    let csv_out = dir.path().join("pairs.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
        .args([&good, &bad])
        .args(["--estimators", "lk,klt", "--pairs"])
        .arg(&csv_out)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("frames.csv: row 4: column `p_rad_s`: not a number"),
        "{err}"
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("| lk | good |"), "{text}");
    let pairs = std::fs::read_to_string(&csv_out).unwrap();
    assert_eq!(pairs.lines().count(), 1 + 2 * 29);
    assert!(
        pairs.starts_with("estimator,sequence,frame,t_s,ms,a11"),
        "{pairs}"
    );
}

/// An output that cannot be written exits 3 (refused input is 2), naming it, before or after
/// the bench; an estimator named twice is benched once.
#[test]
fn an_output_that_cannot_be_written_exits_3_and_an_estimator_named_twice_is_benched_once() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    copy_seq(&seq);
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    for target in [file.join("out.json"), std::path::PathBuf::from("/dev/null")] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
            .arg(&seq)
            .args(["--estimators", "klt,klt", "--json"])
            .arg(&target)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{}: {err}", target.display());
        assert!(err.contains(&*target.to_string_lossy()), "{err}");
        let table = String::from_utf8_lossy(&out.stdout);
        assert!(table.matches("| klt | seq |").count() <= 1, "{table}");
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
        .arg(&seq)
        .args(["--estimators", "klt,lk,klt"])
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(table.matches("| klt | seq |").count(), 1, "{table}");
    assert_eq!(table.matches("| lk | seq |").count(), 1, "{table}");
}

/// A recording with damaged frames (a truncated PNG, one of the wrong size, the first one
/// empty): the pairs beside each are not estimated and say why, every other pair is benched as
/// in the whole folder, and the exit status says the input was read in part.
#[test]
fn unreadable_frames_leave_their_pairs_out_and_the_rest_is_benched() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, damaged) = (dir.path().join("whole"), dir.path().join("damaged"));
    copy_seq(&whole);
    copy_seq(&damaged);
    let frame = |i: usize| damaged.join(format!("frames/{i:06}.png"));
    let png = std::fs::read(frame(7)).unwrap();
    std::fs::write(frame(7), &png[..png.len() / 2]).unwrap();
    ofvision::GrayImage::new(64, 64)
        .save_png(&frame(12))
        .unwrap();
    std::fs::write(frame(0), b"").unwrap();
    let bench = |d: &Path, json: &Path, csv: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_flow-bench"))
            .arg(d)
            .args(["--estimators", "lk", "--json"])
            .arg(json)
            .arg("--pairs")
            .arg(csv)
            .output()
            .unwrap()
    };
    let out = |name: &str| dir.path().join(name);
    let full = bench(&whole, &out("w.json"), &out("w.csv"));
    assert_eq!(full.status.code(), Some(0));
    let part = bench(&damaged, &out("d.json"), &out("d.csv"));
    assert_eq!(part.status.code(), Some(2));
    let err = String::from_utf8_lossy(&part.stderr);
    for f in ["000000.png", "000007.png", "000012.png"] {
        assert!(err.contains(f), "{err}");
    }
    assert!(err.contains("3 frame(s) could not be read"), "{err}");
    assert!(err.contains("the 5 pair(s) beside them"), "{err}");
    let stdout = String::from_utf8_lossy(&part.stdout);
    assert!(stdout.contains("(+5 unreadable)"), "{stdout}");
    let rows = |name: &str| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out(name)).unwrap()).unwrap();
        v["rows"][0].clone()
    };
    let (w, d) = (rows("w.json"), rows("d.json"));
    assert_eq!(
        (w["pairs"].as_u64(), w["unreadable"].as_u64()),
        (Some(29), Some(0))
    );
    assert_eq!(
        (d["pairs"].as_u64(), d["unreadable"].as_u64()),
        (Some(24), Some(5))
    );
    // Every pair's row: the five not estimated say which frame, the others are the whole
    // folder's own (lk estimates each pair afresh).
    let lines = |name: &str| -> Vec<String> {
        let t = std::fs::read_to_string(out(name)).unwrap();
        t.lines().map(str::to_owned).collect()
    };
    let (w, d) = (lines("w.csv"), lines("d.csv"));
    assert_eq!((w.len(), d.len()), (30, 30));
    let unread: Vec<usize> = (1..30)
        .filter(|&k| d[k].contains("could not be read"))
        .collect();
    assert_eq!(unread, [1, 7, 8, 12, 13]);
    assert!(d[8].contains("frame 7 could not be read") && d[13].contains("frame 12"));
    let estimate = |l: &str| l.split(',').skip(5).take(6).collect::<Vec<_>>().join(",");
    for k in (1..30).filter(|k| !unread.contains(k)) {
        assert_eq!(estimate(&w[k]), estimate(&d[k]), "pair {k}");
    }
}

/// Set `column` of row `row` (1 = the first frame) of the folder's `frames.csv` to `value`.
fn set_cell(dir: &Path, row: usize, column: &str, value: &str) {
    let text = std::fs::read_to_string(dir.join("frames.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let col = lines[0].split(',').position(|c| c == column).unwrap();
    let mut cells: Vec<String> = lines[row].split(',').map(str::to_owned).collect();
    cells[col] = value.to_owned();
    lines[row] = cells.join(",");
    std::fs::write(dir.join("frames.csv"), lines.join("\n")).unwrap();
}

/// The w* error statistics of the default estimator on the folder.
fn w_errors(dir: &Path) -> Vec<ofbench::table::Stat> {
    let mut seq = Sequence::open(dir).unwrap();
    let mut c = Collect::default();
    let mut est = EstimatorKind::default().build().unwrap();
    c.run(est.as_mut(), &mut seq, false).unwrap();
    let row = c.finish("klt", "w");
    row.w_error
        .iter()
        .chain(row.w_error_model.iter())
        .copied()
        .collect()
}

/// Values out of their physical range are refused naming the row and the range (a true `b` of
/// 1e300 px was accepted and made the table's std `inf`); a pair at the ground has no true
/// flow rather than an infinite one.
#[test]
fn values_beyond_their_range_are_refused_and_a_pair_at_the_ground_has_no_true_flow() {
    for (column, value, says) in [
        ("bx_px", "1e300", "1e6 px"),
        ("a12", "-2e3", "true A"),
        ("q_rad_s", "1e4", "1e3 rad/s"),
        ("z_ned_m", "-1e300", "1e7 m"),
        // ofrt's folder source waited a Duration of it, and panicked.
        ("t_s", "1e300", "1e10 s"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        copy_seq(dir.path());
        set_cell(dir.path(), 15, column, value);
        let err = Sequence::open(dir.path()).unwrap_err();
        assert!(
            err.row == Some(16) && err.to_string().contains(says),
            "{column} = {value}: {err}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    copy_seq(dir.path());
    let before = w_errors(dir.path());
    // Frames 14 and 15 at the ground: the pair between them has a mean height of 0.
    set_cell(dir.path(), 15, "z_ned_m", "0");
    set_cell(dir.path(), 16, "z_ned_m", "0");
    for (b, a) in before.iter().zip(w_errors(dir.path())) {
        assert_eq!(a.n + 1, b.n, "{a:?} against {b:?}");
        assert!(a.mean.is_some_and(f64::is_finite) && a.std.is_some_and(f64::is_finite));
    }
}
