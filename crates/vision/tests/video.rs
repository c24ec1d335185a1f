//! The recorded-frame format with a video file in place of `frames/` (`data/README.md`): the
//! frames of `data/sequences/translation` written to a lossless video read back as the same
//! sections, with the same estimates; a video that is not one is a clear error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ofvision::recorded::RecordedErrorKind;
use ofvision::recorded::Sequence;
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::videoio::VideoWriter;
use std::path::{Path, PathBuf};

fn translation() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/sequences/translation")
}

/// A copy of `translation` whose frames are `video` (written by OpenCV, FFV1: lossless).
fn as_video(dir: &Path, video: &str) -> Sequence {
    let src = translation();
    let mut png = Sequence::open(&src).unwrap();
    let cam = &png.camera;
    let size = Size::new(cam.width_px as i32, cam.height_px as i32);
    let fourcc = VideoWriter::fourcc('F', 'F', 'V', '1').unwrap();
    let mut w = VideoWriter::new(dir.join(video).to_str().unwrap(), fourcc, 25.0, size, true)
        .expect("OpenCV video writer");
    assert!(w.is_opened().unwrap(), "OpenCV cannot write FFV1 video");
    for i in 0..png.rows.len() {
        let img = ofsim::render::GrayImage::load_png(&png.frame_path(i)).unwrap();
        let gray =
            Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &img.data).unwrap();
        let mut bgr = Mat::default();
        opencv::imgproc::cvt_color_def(&gray, &mut bgr, opencv::imgproc::COLOR_GRAY2BGR).unwrap();
        w.write(&bgr).unwrap();
    }
    w.release().unwrap();
    let camera = std::fs::read_to_string(src.join("camera.toml")).unwrap();
    std::fs::write(
        dir.join("camera.toml"),
        format!("{camera}video = \"{video}\"\n"),
    )
    .unwrap();
    std::fs::copy(src.join("frames.csv"), dir.join("frames.csv")).unwrap();
    // The PNG sequence is still readable beside it.
    png.section(0).unwrap();
    Sequence::open(dir).unwrap()
}

#[test]
fn a_video_gives_the_frames_and_the_estimates_of_the_png_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let mut video = as_video(dir.path(), "flight.avi");
    let mut png = Sequence::open(&translation()).unwrap();
    let n = png.rows.len();
    let mut est_video = ofvision::EstimatorKind::default().build().unwrap();
    let mut est_png = ofvision::EstimatorKind::default().build().unwrap();
    let (mut prev_v, mut prev_p) = (video.section(0).unwrap(), png.section(0).unwrap());
    assert_eq!(prev_v, prev_p);
    for i in 1..n {
        let (v, p) = (video.section(i).unwrap(), png.section(i).unwrap());
        assert_eq!(v, p, "frame {i} differs");
        assert_eq!(
            est_video.estimate(&prev_v, &v).unwrap(),
            est_png.estimate(&prev_p, &p).unwrap()
        );
        (prev_v, prev_p) = (v, p);
    }
    // Past the last frame: a clear error, not a panic.
    let err = video.section(n).unwrap_err();
    assert!(
        matches!(&err.kind, RecordedErrorKind::Video(m) if m.contains("video ended")),
        "{err}"
    );
}

#[test]
fn a_file_that_is_not_a_video_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let src = translation();
    let camera = std::fs::read_to_string(src.join("camera.toml")).unwrap();
    std::fs::write(
        dir.path().join("camera.toml"),
        format!("{camera}video = \"flight.avi\"\n"),
    )
    .unwrap();
    std::fs::copy(src.join("frames.csv"), dir.path().join("frames.csv")).unwrap();
    // Missing.
    let err = Sequence::open(dir.path()).unwrap_err();
    assert!(err.path.ends_with("flight.avi"), "{err}");
    assert!(matches!(err.kind, RecordedErrorKind::Video(_)), "{err}");
    // Garbage.
    std::fs::write(dir.path().join("flight.avi"), b"RIFF not really a video").unwrap();
    let opened = Sequence::open(dir.path());
    match opened {
        Err(err) => assert!(err.path.ends_with("flight.avi"), "{err}"),
        Ok(mut seq) => {
            let err = seq.section(0).unwrap_err();
            assert!(matches!(err.kind, RecordedErrorKind::Video(_)), "{err}");
        }
    }
}
