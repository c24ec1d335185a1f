//! PX4 ULog import and replay on the real logs of `data/ulog` (the check against pyulog, an
//! independent reader, is `cargo xtask python`, run by the test command).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use ofloop::ulog::{self, FrameTimes, Imported, Replay, UlogError};
use ofsim::scenario::Scenario;
use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use rand_xoshiro::SplitMix64;
use std::path::PathBuf;

fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(p)
}

fn sample() -> Imported {
    ulog::read(&data("ulog/sample.ulg")).unwrap()
}

#[test]
fn the_sample_log_reads_every_sample_in_order() {
    let log = sample();
    // pyulog's counts for the same log (tests/python/ulog_vs_pyulog.py checks every value).
    assert_eq!(
        (log.gyro.len(), log.attitude.len(), log.position.len()),
        (17070, 6461, 678)
    );
    assert_eq!(log.skipped, 0);
    assert!(log.gyro.windows(2).all(|w| w[0].0 < w[1].0));
    let small = ulog::read(&data("ulog/sample_log_small.ulg")).unwrap();
    assert_eq!((small.gyro.len(), small.attitude.len()), (1298, 1298));
}

#[test]
fn a_log_cut_inside_a_message_reads_up_to_its_last_whole_message() {
    let full = ulog::read(&data("ulog/sample_log_small.ulg")).unwrap();
    assert_eq!(full.truncated_at_us, None);
    let bytes = std::fs::read(data("ulog/sample_log_small.ulg")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for keep in [bytes.len() / 3, bytes.len() * 2 / 3, bytes.len() - 1] {
        let cut = dir.path().join("cut.ulg");
        std::fs::write(&cut, &bytes[..keep]).unwrap();
        let log = ulog::read(&cut).unwrap();
        // A prefix of the whole log's samples, none decoded from the cut message.
        let n = log.gyro.len();
        assert!(n > 0 && n <= full.gyro.len(), "{keep}: {n}");
        assert_eq!(log.gyro[..], full.gyro[..n], "{keep}");
        assert_eq!(log.attitude[..], full.attitude[..log.attitude.len()]);
        assert_eq!(log.position[..], full.position[..log.position.len()]);
        let last = log.gyro[n - 1].0.max(log.attitude.last().unwrap().0);
        assert!(log.truncated_at_us.is_some_and(|t| t >= last), "{keep}");
    }
    // Cut before any IMU sample: refused, saying so.
    let cut = dir.path().join("early.ulg");
    std::fs::write(&cut, &bytes[..40_000]).unwrap();
    let e = ulog::read(&cut).unwrap_err();
    assert!(e.to_string().contains("cut short"), "{e}");
}

#[test]
fn frames_average_the_gyro_over_their_interval_and_slerp_the_attitude() {
    let log = sample();
    let times = ulog::frame_times(
        &log,
        &FrameTimes::Rate {
            rate_hz: 25.0,
            start_s: 1.0,
            frames: Some(50),
        },
    )
    .unwrap();
    assert_eq!(times.len(), 50);
    assert!(times.windows(2).all(|w| w[1] - w[0] == 40_000));
    let rows = ulog::frame_rows(&log, &times);
    for (k, r) in rows.iter().enumerate().skip(1) {
        let (t0, t1) = (times[k - 1], times[k]);
        let inside: Vec<_> = log.gyro.iter().filter(|s| s.0 > t0 && s.0 <= t1).collect();
        let mean = inside.iter().map(|s| f64::from(s.1[0])).sum::<f64>() / inside.len() as f64;
        assert!((r.p_rad_s.unwrap() - mean).abs() < 1e-12, "frame {k}");
        let q = r.attitude_wxyz().unwrap();
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((n - 1.0).abs() < 1e-12, "frame {k}: |q| = {n}");
        assert_eq!(r.t_s, t1 as f64 * 1e-6);
    }
}

/// A log whose quaternion flips sign between two samples (q and -q: the same rotation) is
/// interpolated the short way, never through a zero quaternion.
#[test]
fn a_sign_flip_of_the_quaternion_is_the_same_rotation() {
    let mut log = sample();
    let (t0, q0) = log.attitude[100];
    let t1 = log.attitude[101].0;
    log.attitude[101].1 = q0.map(|v| -v);
    let q = ulog::attitude_at(&log.attitude, (t0 + t1) / 2).unwrap();
    let q0 = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        f64::from(q0[0]),
        f64::from(q0[1]),
        f64::from(q0[2]),
        f64::from(q0[3]),
    ));
    assert!(q.angle_to(&q0) < 1e-9, "{q:?}");
}

#[test]
fn a_dropout_gives_no_rates_and_no_attitude_across_it() {
    let mut log = sample();
    // Remove 1 s of gyro and attitude in the middle of the window.
    let t_cut = log.attitude[3000].0;
    log.gyro.retain(|s| s.0 < t_cut || s.0 > t_cut + 1_000_000);
    log.attitude
        .retain(|s| s.0 < t_cut || s.0 > t_cut + 1_000_000);
    let times = vec![
        t_cut - 40_000,
        t_cut + 500_000,
        t_cut + 540_000,
        t_cut + 1_200_000,
    ];
    let rows = ulog::frame_rows(&log, &times);
    assert!(rows[0].rates().is_some() && rows[0].attitude_wxyz().is_some());
    assert!(rows[2].rates().is_none(), "no gyro sample in the interval");
    assert!(rows[1].attitude_wxyz().is_none(), "a 1 s gap is a dropout");
    assert!(rows[2].attitude_wxyz().is_none());
    assert!(rows[3].attitude_wxyz().is_some() && rows[3].rates().is_some());
}

#[test]
fn bad_logs_and_settings_are_refused_with_their_reason() {
    let dir = tempfile::tempdir().unwrap();
    let not_ulog = dir.path().join("x.ulg");
    std::fs::write(&not_ulog, b"this is not a log at all").unwrap();
    assert!(matches!(ulog::read(&not_ulog), Err(UlogError::Parse(_))));
    assert!(matches!(ulog::read(dir.path()), Err(UlogError::Read(_))));
    let log = sample();
    for rate_hz in [0.0, f64::NAN, 1e9] {
        let t = FrameTimes::Rate {
            rate_hz,
            start_s: 0.0,
            frames: None,
        };
        assert!(matches!(
            ulog::frame_times(&log, &t),
            Err(UlogError::Invalid(_))
        ));
    }
    let late = FrameTimes::Rate {
        rate_hz: 25.0,
        start_s: 1e6,
        frames: None,
    };
    let e = ulog::frame_times(&log, &late).unwrap_err();
    assert!(
        e.to_string()
            .contains("inside the log's IMU and attitude span"),
        "{e}"
    );
    let back = FrameTimes::Given(vec![log.gyro[10].0, log.gyro[5].0]);
    assert!(ulog::frame_times(&log, &back).is_err());
}

/// The replay renders a real flight's motion with its real gyro: flow-bench's estimators read
/// it, and the default estimator's b is within a twentieth of a pixel of the truth.
#[test]
fn a_replay_is_a_recorded_folder_the_estimators_bench_on() {
    let sc = Scenario::load(&data("scenarios/seq_descent.toml"), &[]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let rep = Replay {
        start_s: 20.0,
        frames: Some(40),
        min_height_m: 2.0,
        pixel_noise: 2.0,
    };
    let n = ulog::replay(&sc, &sample(), &rep, dir.path()).unwrap();
    assert_eq!(n, 40);
    let mut seq = ofvision::recorded::Sequence::open(dir.path()).unwrap();
    assert!(seq
        .rows
        .iter()
        .all(|r| r.rates().is_some() && r.height_m.unwrap() >= 2.0));
    let mut est = ofvision::EstimatorKind::default().build().unwrap();
    let mut prev = seq.section(0).unwrap();
    for i in 1..seq.rows.len() {
        let curr = seq.section(i).unwrap();
        let e = est.estimate(&prev, &curr).unwrap();
        let (_, b) = seq.rows[i].truth().unwrap();
        let err = (e.b_px[0] - b[0]).hypot(e.b_px[1] - b[1]);
        assert!(err < 0.05, "pair {i}: b off by {err} px");
        prev = curr;
    }
}

/// A gyro sample beyond 1e3 rad/s (a glitch) is left out and counted like a non-finite one,
/// so that the CSV the import writes reads back; the other samples are read as before.
#[test]
fn samples_beyond_their_range_are_left_out_and_counted() {
    let path = data("ulog/sample_log_small.ulg");
    let full = ulog::read(&path).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    // The three f32 of one gyro sample, found in the file and its first set to 1e5 rad/s.
    let k = full.gyro.len() / 2;
    let pattern: Vec<u8> = full.gyro[k]
        .1
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let at = bytes
        .windows(pattern.len())
        .position(|w| w == pattern.as_slice())
        .expect("the sample's bytes are in the log");
    bytes[at..at + 4].copy_from_slice(&1e5f32.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let glitch = dir.path().join("glitch.ulg");
    std::fs::write(&glitch, &bytes).unwrap();
    let log = ulog::read(&glitch).unwrap();
    assert_eq!(log.skipped, full.skipped + 1);
    assert_eq!(log.gyro.len(), full.gyro.len() - 1);
    assert!(!log.gyro.iter().any(|s| s.0 == full.gyro[k].0));
    assert!(log.gyro.iter().all(|s| s.1.iter().all(|v| v.abs() <= 1e3)));
    let times = FrameTimes::Rate {
        rate_hz: 25.0,
        start_s: 0.0,
        frames: None,
    };
    let rows = ulog::frame_rows(&log, &ulog::frame_times(&log, &times).unwrap());
    assert!(ulog::to_csv(&rows).is_ok());
}

/// What a writer would write and the reader refuse is refused when written, naming the frame:
/// `to_csv` for the import, `SequenceWriter::push` (the recorder's and the replay's writer)
/// before it writes the frame's image.
#[test]
fn a_row_the_reader_would_refuse_is_not_written() {
    let log = sample();
    let times = FrameTimes::Rate {
        rate_hz: 25.0,
        start_s: 0.0,
        frames: Some(3),
    };
    let mut rows = ulog::frame_rows(&log, &ulog::frame_times(&log, &times).unwrap());
    assert!(ulog::to_csv(&rows).is_ok());
    rows[1].p_rad_s = Some(1e4);
    let e = ulog::to_csv(&rows).unwrap_err();
    assert!(
        e.starts_with("frame 1: a body rate is beyond 1e3 rad/s"),
        "{e}"
    );
    rows[1].p_rad_s = rows[0].p_rad_s;
    rows[2].t_s = rows[1].t_s;
    let e = ulog::check_rows(&rows).unwrap_err();
    assert!(e.starts_with("frame 2: time does not increase"), "{e}");

    use ofvision::recorded::{Camera, SequenceWriter};
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera {
        f_px: 200.0,
        width_px: 8,
        height_px: 8,
        cx_px: None,
        cy_px: None,
        section_px: 8,
        video: None,
        lens: None,
        calibration: None,
    };
    std::fs::create_dir(dir.path().join("frames")).unwrap();
    let mut w = SequenceWriter::create(dir.path(), &camera).unwrap();
    let img = ofsim::render::GrayImage::new(8, 8);
    w.push(&img, rows[0]).unwrap();
    let mut bad = rows[1];
    bad.x_ned_m = Some(1e8);
    let e = w.push(&img, bad).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "frames.csv: row 3: a position is beyond 1e7 m (x_ned_m, y_ned_m, z_ned_m are m)"
        ),
        "{e}"
    );
    assert!(dir.path().join("frames/000000.png").is_file());
    assert!(!dir.path().join("frames/000001.png").exists());
}

/// Bytes changed anywhere in a real log (bits flipped in storage, a chunk written twice): the
/// read refuses it with a reason, or returns samples that are finite and in time order, and its
/// frames' rows are finite; never a panic.
#[test]
fn a_corrupt_log_is_refused_or_read_into_finite_ordered_samples() {
    let bytes = std::fs::read(data("ulog/sample_log_small.ulg")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corrupt.ulg");
    // The test's own draws, the same every run.
    let mut rng = SplitMix64::seed_from_u64(7);
    let mut next = move || rng.next_u64() as usize;
    let (mut read, mut refused) = (0, 0);
    for k in 0..24 {
        let mut b = bytes.clone();
        if k % 2 == 0 {
            for _ in 0..1 + next() % 20 {
                let i = next() % b.len();
                b[i] = next() as u8;
            }
        } else {
            let i = next() % b.len();
            let chunk = b[i..(i + next() % 4096).min(b.len())].to_vec();
            b.splice(i..i, chunk);
        }
        std::fs::write(&path, &b).unwrap();
        let log = match ulog::read(&path) {
            Err(e) => {
                refused += 1;
                assert!(e.to_string().contains("corrupt.ulg"), "#{k}: {e}");
                continue;
            }
            Ok(log) => log,
        };
        read += 1;
        let ordered = |t: &[u64]| t.windows(2).all(|w| w[0] < w[1]);
        assert!(
            ordered(&log.gyro.iter().map(|s| s.0).collect::<Vec<_>>()),
            "#{k}"
        );
        assert!(
            ordered(&log.attitude.iter().map(|s| s.0).collect::<Vec<_>>()),
            "#{k}"
        );
        assert!(
            log.gyro.iter().all(|s| s.1.iter().all(|v| v.is_finite())),
            "#{k}"
        );
        assert!(
            log.attitude
                .iter()
                .all(|s| s.1.iter().all(|v| v.is_finite())),
            "#{k}"
        );
        assert!(
            log.position
                .iter()
                .all(|s| s.1[..3].iter().all(|v| v.is_finite())),
            "#{k}"
        );
        let rate = FrameTimes::Rate {
            rate_hz: 25.0,
            start_s: 0.0,
            frames: None,
        };
        let Ok(times) = ulog::frame_times(&log, &rate) else {
            continue;
        };
        for r in ulog::frame_rows(&log, &times) {
            assert!(r.t_s.is_finite(), "#{k}");
            let rates = [r.p_rad_s, r.q_rad_s, r.r_rad_s];
            assert!(rates.iter().flatten().all(|v| v.is_finite()), "#{k}");
            if let Some(q) = r.attitude_wxyz() {
                let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                assert!((n - 1.0).abs() < 1e-9, "#{k}: |q| = {n}");
            }
        }
    }
    // Both sides are reached.
    assert!(read > 0 && refused > 0, "read {read}, refused {refused}");
}
