//! The recorded-frame format with JPEG frames (`frames/000000.jpg`, as cameras save them) in
//! place of PNGs: told by the first frame's name, read as gray, and estimated as the PNGs are
//! within what JPEG's loss moves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use ofvision::recorded::Sequence;
use opencv::core::{Mat, Vector};
use std::path::{Path, PathBuf};

fn translation() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/sequences/translation")
}

/// A copy of `translation` whose frames are JPEGs of `quality` (OpenCV's encoder), named `ext`.
fn as_jpeg(dir: &Path, ext: &str, quality: i32) -> Sequence {
    let src = translation();
    let png = Sequence::open(&src).unwrap();
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    for i in 0..png.rows.len() {
        let img = ofio::GrayImage::load_png(&png.frame_path(i)).unwrap();
        let m =
            Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &img.data).unwrap();
        let path = dir.join("frames").join(format!("{i:06}.{ext}"));
        let params = Vector::from_slice(&[opencv::imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
        assert!(opencv::imgcodecs::imwrite(path.to_str().unwrap(), &m, &params).unwrap());
    }
    for f in ["camera.toml", "frames.csv"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    Sequence::open(dir).unwrap()
}

#[test]
fn jpeg_frames_are_read_and_estimated_as_their_pngs_within_the_loss() {
    for ext in ["jpg", "jpeg"] {
        let dir = tempfile::tempdir().unwrap();
        let mut jpeg = as_jpeg(dir.path(), ext, 95);
        assert_eq!(jpeg.frame_ext, ext);
        assert!(jpeg.frame_path(3).ends_with(format!("frames/000003.{ext}")));
        let mut png = Sequence::open(&translation()).unwrap();
        assert_eq!(png.frame_ext, "png");
        let (mut est_j, mut est_p) = (
            ofvision::EstimatorKind::default().build().unwrap(),
            ofvision::EstimatorKind::default().build().unwrap(),
        );
        let (mut prev_j, mut prev_p) = (jpeg.section(0).unwrap(), png.section(0).unwrap());
        let mut worst_b_px = 0.0f64;
        for i in 1..png.rows.len() {
            let (j, p) = (jpeg.section(i).unwrap(), png.section(i).unwrap());
            let mad = j
                .data
                .iter()
                .zip(&p.data)
                .map(|(a, b)| f64::from(a.abs_diff(*b)))
                .sum::<f64>()
                / j.data.len() as f64;
            assert!(
                mad < 2.0,
                "frame {i}: {mad} gray levels off the PNG on average"
            );
            let (ej, ep) = (
                est_j.estimate(&prev_j, &j).unwrap(),
                est_p.estimate(&prev_p, &p).unwrap(),
            );
            let db = (ej.b_px[0] - ep.b_px[0]).hypot(ej.b_px[1] - ep.b_px[1]);
            worst_b_px = worst_b_px.max(db);
            (prev_j, prev_p) = (j, p);
        }
        eprintln!("{ext}: b at most {worst_b_px:.4} px off the PNG's");
        assert!(worst_b_px < 0.05, "{ext}: b {worst_b_px} px off the PNG's");
    }
}
