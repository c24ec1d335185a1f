//! The camera model against OpenCV's own (`projectPoints`, `undistortPointsIter`, their
//! fisheye versions), and the estimators on distorted frames against the pinhole's exact
//! motion: frames warped by a known affine map, then distorted by OpenCV's `remap` through the
//! lens, the estimate (with the lens) compared with the map.

use ofio::{Distortion, Lens};
use ofvision::lens::SectionLens;
use ofvision::{EstimatorKind, GrayImage};
use opencv::core::{self, Mat, Point2d, Point3d, Scalar, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use rand::{Rng, SeedableRng};

fn k_matrix(l: &Lens) -> Mat {
    Mat::from_slice_2d(&[
        [l.fx_px, 0.0, l.cx_px],
        [0.0, l.fy_px, l.cy_px],
        [0.0, 0.0, 1.0],
    ])
    .unwrap()
}

fn radtan() -> Lens {
    Lens {
        fx_px: 520.0,
        fy_px: 515.0,
        cx_px: 321.3,
        cy_px: 242.7,
        distortion: Distortion::Radtan {
            k1: -0.28,
            k2: 0.074,
            p1: 1e-3,
            p2: -4e-4,
            k3: 0.01,
        },
    }
}

fn fisheye() -> Lens {
    Lens {
        distortion: Distortion::Fisheye {
            k1: -0.013,
            k2: 0.02,
            k3: -0.01,
            k4: 0.002,
        },
        ..radtan()
    }
}

/// Normalised points over a 640 x 480 image of the lenses above.
fn normalised_points() -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    for i in -6..=6 {
        for j in -4..=4 {
            pts.push((f64::from(i) * 0.09, f64::from(j) * 0.09));
        }
    }
    pts
}

#[test]
fn projection_matches_opencv_project_points() {
    for lens in [radtan(), fisheye()] {
        let obj: Vector<Point3d> = normalised_points()
            .iter()
            .map(|&(x, y)| Point3d::new(x, y, 1.0))
            .collect();
        let coefficients = lens.distortion.coefficients();
        let d = Mat::from_slice(&coefficients).unwrap();
        let mut img = Vector::<Point2d>::new();
        let zero = Mat::from_slice(&[0.0f64, 0.0, 0.0]).unwrap();
        match lens.distortion {
            Distortion::Fisheye { .. } => calib3d::fisheye_project_points_vec_def(
                &obj,
                &mut img,
                &zero,
                &zero,
                &k_matrix(&lens),
                &d,
            )
            .unwrap(),
            _ => calib3d::project_points_def(&obj, &zero, &zero, &k_matrix(&lens), &d, &mut img)
                .unwrap(),
        }
        for (p, q) in normalised_points().iter().zip(img.iter()) {
            let (u, v) = lens.pixel(p.0, p.1);
            assert!(
                (u - q.x).abs() < 1e-9 && (v - q.y).abs() < 1e-9,
                "{:?}: ({u}, {v}) against OpenCV's ({}, {})",
                lens.distortion,
                q.x,
                q.y
            );
        }
    }
}

#[test]
fn undistortion_matches_opencv_undistort_points() {
    for lens in [radtan(), fisheye()] {
        lens.validate(640, 480).unwrap();
        let mut px = Vector::<Point2d>::new();
        for i in 0..=16 {
            for j in 0..=12 {
                px.push(Point2d::new(
                    f64::from(i) * 639.0 / 16.0,
                    f64::from(j) * 479.0 / 12.0,
                ));
            }
        }
        let coefficients = lens.distortion.coefficients();
        let d = Mat::from_slice(&coefficients).unwrap();
        let crit = TermCriteria::new(
            core::TermCriteria_COUNT + core::TermCriteria_EPS,
            200,
            1e-14,
        )
        .unwrap();
        let mut out = Vector::<Point2d>::new();
        let none = core::no_array();
        match lens.distortion {
            Distortion::Fisheye { .. } => calib3d::fisheye_undistort_points(
                &px,
                &mut out,
                &k_matrix(&lens),
                &d,
                &none,
                &none,
                crit,
            )
            .unwrap(),
            _ => calib3d::undistort_points_iter(
                &px,
                &mut out,
                &k_matrix(&lens),
                &d,
                &none,
                &none,
                crit,
            )
            .unwrap(),
        }
        let mut worst = 0.0f64;
        for (p, q) in px.iter().zip(out.iter()) {
            let (x, y) = lens.normalised(p.x, p.y).unwrap();
            // In pixels at the focal length.
            worst = worst.max(lens.fx_px * (x - q.x).hypot(y - q.y));
        }
        // OpenCV's iterations stop on their own criterion; 1e-6 px is agreement.
        assert!(worst < 1e-6, "{:?}: {worst:.2e} px", lens.distortion);
    }
}

/// A smooth random texture, `side x side`.
fn texture(side: i32, seed: u64) -> Mat {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let data: Vec<u8> = (0..side * side).map(|_| rng.random()).collect();
    let raw = Mat::new_rows_cols_with_data(side, side, &data)
        .unwrap()
        .try_clone()
        .unwrap();
    let mut out = Mat::default();
    imgproc::gaussian_blur(
        &raw,
        &mut out,
        Size::new(0, 0),
        2.0,
        2.0,
        core::BORDER_REFLECT,
    )
    .unwrap();
    let mut norm = Mat::default();
    core::normalize(
        &out,
        &mut norm,
        0.0,
        255.0,
        core::NORM_MINMAX,
        -1,
        &core::no_array(),
    )
    .unwrap();
    norm
}

/// `pinhole` (a pinhole image of focal `f`, its principal point at its centre) seen through
/// `lens` on a `w x h` sensor.
fn distort(pinhole: &Mat, lens: &Lens, f: f64, (w, h): (i32, i32)) -> GrayImage {
    let c = (f64::from(pinhole.cols()) - 1.0) / 2.0;
    let mut mx = Mat::new_rows_cols_with_default(h, w, core::CV_32F, Scalar::all(0.0)).unwrap();
    let mut my = mx.clone();
    for r in 0..h {
        for col in 0..w {
            let (x, y) = lens.normalised(f64::from(col), f64::from(r)).unwrap();
            *mx.at_2d_mut::<f32>(r, col).unwrap() = (f * x + c) as f32;
            *my.at_2d_mut::<f32>(r, col).unwrap() = (f * y + c) as f32;
        }
    }
    let mut out = Mat::default();
    imgproc::remap(
        pinhole,
        &mut out,
        &mx,
        &my,
        imgproc::INTER_CUBIC,
        core::BORDER_REFLECT,
        Scalar::all(0.0),
    )
    .unwrap();
    GrayImage::from_raw(w as u32, h as u32, out.data_bytes().unwrap().to_vec()).unwrap()
}

fn section(img: &GrayImage, x0: u32, y0: u32, s: u32) -> GrayImage {
    let mut out = GrayImage::new(s, s);
    for r in 0..s {
        let from = ((y0 + r) * img.width + x0) as usize;
        out.data[(r * s) as usize..((r + 1) * s) as usize]
            .copy_from_slice(&img.data[from..from + s as usize]);
    }
    out
}

/// Each estimator, on a barrel-distorted sensor (k1 = -0.3 at 300 px: 7 % at the section's
/// corners), given the lens, measures the pinhole's motion; without it, it is biased.
#[test]
fn estimates_through_a_distorted_lens_are_the_pinholes() {
    let (f, side, sensor, s) = (300.0, 420, (250, 250), 200u32);
    let lens = Lens {
        distortion: Distortion::Radtan {
            k1: -0.3,
            k2: 0.0,
            p1: 5e-4,
            p2: 0.0,
            k3: 0.0,
        },
        ..Lens::pinhole(f, 250, 250)
    };
    lens.validate(250, 250).unwrap();
    let sl = SectionLens {
        lens,
        origin_px: (25.0, 25.0),
        section_px: (s, s),
        f_ideal_px: f,
    };
    // A translation with a little zoom and rotation: the motion a descent brings.
    let (a, b_c) = ([[1.012, -0.004], [0.004, 1.012]], [6.3, -3.7]);
    let c = (f64::from(side) - 1.0) / 2.0;
    let t = [
        b_c[0] + c - a[0][0] * c - a[0][1] * c,
        b_c[1] + c - a[1][0] * c - a[1][1] * c,
    ];
    let m = Mat::from_slice_2d(&[[a[0][0], a[0][1], t[0]], [a[1][0], a[1][1], t[1]]]).unwrap();
    let p1 = texture(side, 7);
    let mut p2 = Mat::default();
    imgproc::warp_affine(
        &p1,
        &mut p2,
        &m,
        Size::new(side, side),
        imgproc::INTER_CUBIC,
        core::BORDER_REFLECT,
        Scalar::all(0.0),
    )
    .unwrap();
    let (d1, d2) = (
        distort(&p1, &lens, f, sensor),
        distort(&p2, &lens, f, sensor),
    );
    let (s1, s2) = (section(&d1, 25, 25, s), section(&d2, 25, 25, s));
    let mut results = Vec::new();
    for kind in EstimatorKind::ALL {
        let mut e = kind.build().unwrap();
        let plain = e.estimate(&s1, &s2).unwrap();
        e.set_lens(Some(sl));
        assert_eq!(e.parameters().lens, Some(sl));
        let got = kind
            .build()
            .map(|mut e| {
                e.set_lens(Some(sl));
                e.estimate(&s1, &s2).unwrap()
            })
            .unwrap();
        let err_b = (got.b_px[0] - b_c[0]).hypot(got.b_px[1] - b_c[1]);
        let err_plain = (plain.b_px[0] - b_c[0]).hypot(plain.b_px[1] - b_c[1]);
        let err_a = (0..4)
            .map(|i| (got.a[i / 2][i % 2] - a[i / 2][i % 2]).abs())
            .fold(0.0, f64::max);
        let err_a_plain = (0..4)
            .map(|i| (plain.a[i / 2][i % 2] - a[i / 2][i % 2]).abs())
            .fold(0.0, f64::max);
        println!(
            "{kind}: with the lens |db| {err_b:.4} px, |dA| {err_a:.2e}; without {err_plain:.4} px, {err_a_plain:.2e}"
        );
        results.push((kind, err_b, err_a, err_plain, err_a_plain));
    }
    for (kind, err_b, err_a, err_plain, err_a_plain) in results {
        // The paper's chain matches Harris corners, good to a few tenths of a pixel.
        let (tol_b, tol_a) = match kind {
            EstimatorKind::HarrisRigid => (0.3, 3e-3),
            // The goal: within 0.02 px of the pinhole's motion.
            _ => (0.02, 1e-3),
        };
        assert!(
            err_b < tol_b && err_a < tol_a,
            "{kind}: {err_b} px, {err_a}"
        );
        assert!(
            err_plain > 2.0 * err_b || err_a_plain > 2.0 * err_a,
            "{kind}"
        );
    }
}

/// A lens whose numbers cannot map a point is refused by name on every estimate (through a
/// NaN or a zero focal length every track was dropped and the error said "0 of 0 tracks
/// survived the forward-backward check"); one that maps none of the tracks (a distortion that
/// folds over everywhere) says that.
#[test]
fn a_lens_that_cannot_map_is_refused_by_name() {
    let p1 = texture(420, 7);
    let pinhole = Lens::pinhole(300.0, 250, 250);
    let d1 = distort(&p1, &pinhole, 300.0, (250, 250));
    let s1 = section(&d1, 25, 25, 200);
    let sl = |lens: Lens, f_ideal_px: f64| SectionLens {
        lens,
        origin_px: (25.0, 25.0),
        section_px: (200, 200),
        f_ideal_px,
    };
    let folded = Lens {
        distortion: Distortion::Radtan {
            k1: 1e30,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        },
        ..pinhole
    };
    let cases = [
        (
            sl(
                Lens {
                    fx_px: f64::NAN,
                    ..pinhole
                },
                300.0,
            ),
            "`lens.fx_px`",
        ),
        (sl(pinhole, 0.0), "`lens.f_ideal_px`"),
        (
            sl(
                Lens {
                    cx_px: f64::INFINITY,
                    ..pinhole
                },
                300.0,
            ),
            "`lens.principal_point_and_origin`",
        ),
        (
            sl(folded, 300.0),
            "tracks lie where the lens can be undistorted",
        ),
    ];
    for (lens, says) in cases {
        for kind in [
            EstimatorKind::HarrisRigid,
            EstimatorKind::Lk,
            EstimatorKind::Klt,
            EstimatorKind::LkEcc,
        ] {
            let mut e = kind.build().unwrap();
            e.set_lens(Some(lens));
            let err = e.estimate(&s1, &s1).unwrap_err().to_string();
            assert!(err.contains(says), "{kind}: {err}");
        }
    }
}
