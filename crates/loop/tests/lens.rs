//! A real lens in the loop: the renderer draws through the camera's distortion, the estimators
//! undistort their tracks through the same lens, and their estimates are the ideal pinhole's
//! motion that the ground truth (and eq (28)) is in.
#![allow(clippy::unwrap_used, clippy::panic)]

use nalgebra::UnitQuaternion;
use ofio::{Distortion, Lens};
use ofsim::camera::CameraParams;
use ofsim::render::{true_affine, RenderMode, Renderer, Texture};
use ofsim::scenario::Scenario;
use ofsim::sim::ExitStatus;
use ofsim::vehicle::V3;
use ofvision::EstimatorKind;
use std::path::PathBuf;

/// A barrel lens strong enough to matter on the section: k1 = -0.3 at 300 px moves the
/// section's corners by 7 %.
fn barrel_camera() -> CameraParams {
    let pinhole = CameraParams {
        width_px: 250,
        height_px: 250,
        ..CameraParams::default()
    };
    CameraParams {
        lens: Some(Lens {
            distortion: Distortion::Radtan {
                k1: -0.3,
                k2: 0.0,
                p1: 5e-4,
                p2: -3e-4,
                k3: 0.0,
            },
            ..Lens::pinhole(pinhole.f_px, 250, 250)
        }),
        ..pinhole
    }
}

/// The rms error of `b` (px) and the largest of `A` over a descent with drift and rotation,
/// with and without the lens given to `kind`.
fn errors(kind: EstimatorKind, camera: &CameraParams) -> ((f64, f64), (f64, f64)) {
    let mut r =
        Renderer::new(*camera, Texture::procedural(3), vec![], 1.0, 3).with_mode(RenderMode::Atlas);
    let pose = |k: f64| {
        (
            UnitQuaternion::from_euler_angles(0.02 * k.sin(), -0.01 * k, 0.3 + 0.01 * k),
            V3::new(0.12 * k, -0.08 * k, -12.0 + 0.06 * k),
        )
    };
    let mut with = kind.build().unwrap();
    with.set_lens(ofloop::in_loop::section_lens(camera));
    let mut without = kind.build().unwrap();
    let (mut sq, mut sq_plain, mut da, mut da_plain, mut n) = (0.0, 0.0, 0.0f64, 0.0f64, 0.0);
    let (q0, p0) = pose(0.0);
    let mut prev = (r.render(&q0, &p0), q0, p0);
    for k in 1..=12 {
        let (q, p) = pose(f64::from(k));
        let img = r.render(&q, &p);
        let (a, b) = true_affine(camera, &prev.1, &prev.2, &q, &p);
        let e = with.estimate(&prev.0, &img).unwrap();
        let e0 = without.estimate(&prev.0, &img).unwrap();
        sq += (e.b_px[0] - b[0]).powi(2) + (e.b_px[1] - b[1]).powi(2);
        sq_plain += (e0.b_px[0] - b[0]).powi(2) + (e0.b_px[1] - b[1]).powi(2);
        for i in 0..4 {
            da = da.max((e.a[i / 2][i % 2] - a[i / 2][i % 2]).abs());
            da_plain = da_plain.max((e0.a[i / 2][i % 2] - a[i / 2][i % 2]).abs());
        }
        n += 1.0;
        prev = (img, q, p);
    }
    (((sq / n).sqrt(), da), ((sq_plain / n).sqrt(), da_plain))
}

/// Through the lens, the estimates are as good as a pinhole camera's on the same flight (the
/// renderer's and the estimator's own error), and five times better than ignoring the lens.
#[test]
fn frames_through_a_lens_measure_the_pinholes_motion() {
    let camera = barrel_camera();
    camera.validate().unwrap();
    let pinhole = CameraParams {
        lens: None,
        ..camera
    };
    for kind in [EstimatorKind::Klt, EstimatorKind::Ecc] {
        let ((b, a), (b_plain, a_plain)) = errors(kind, &camera);
        let ((b_pin, a_pin), _) = errors(kind, &pinhole);
        println!(
            "{kind}: with the lens b {b:.4} px, A {a:.1e}; without b {b_plain:.4} px, A \
             {a_plain:.1e}; a pinhole camera b {b_pin:.4} px, A {a_pin:.1e}"
        );
        assert!(
            b < 1.5 * b_pin + 0.01 && a < 1.5 * a_pin + 2e-4,
            "{kind}: {b} px, {a}"
        );
        assert!(b_plain > 4.0 * b, "{kind}: {b_plain} against {b}");
    }
}

#[test]
fn a_pinhole_lens_renders_as_no_lens() {
    let plain = CameraParams::default();
    let with = CameraParams {
        lens: Some(Lens::pinhole(plain.f_px, plain.width_px, plain.height_px)),
        ..plain
    };
    assert!(!with.distorts() && barrel_camera().distorts());
    let q = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3);
    let pos = V3::new(1.0, -2.0, -12.0);
    let frame =
        |c: CameraParams| Renderer::new(c, Texture::procedural(4), vec![], 2.0, 4).render(&q, &pos);
    assert_eq!(frame(plain), frame(with));
    assert!(ofloop::in_loop::section_lens(&with).is_none());
}

/// The tracking scenario with every input from the frames, through a wide barrel lens
/// (`data/scenarios/vision_lens.toml`): it lands as the pinhole's does, the target's bearing
/// measured nearly as well.
#[test]
fn the_loop_lands_through_a_distorting_lens() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios");
    let sc = Scenario::load(&dir.join("vision_lens.toml"), &[]).unwrap();
    assert!(sc.camera.distorts());
    let pinhole = Scenario::load(&dir.join("vision_all_tracking.toml"), &[]).unwrap();
    assert_eq!(
        Scenario {
            camera: pinhole.camera,
            name: sc.name.clone(),
            description: sc.description.clone(),
            ..sc.clone()
        },
        Scenario {
            name: sc.name.clone(),
            description: sc.description.clone(),
            ..pinhole.clone()
        }
    );
    let (s, est) = ofloop::fly(&sc, None, None, None).unwrap();
    let (p, _) = ofloop::fly(&pinhole, None, None, None).unwrap();
    for r in [&s, &p] {
        assert_eq!(r.exit, ExitStatus::Landed, "{}", r.exit_reason);
        assert!(r.impact_speed_m_s.unwrap() < 0.5);
        assert!(r.landing_error_m.unwrap() < 0.5);
    }
    assert!(
        (s.flight_time_s - p.flight_time_s).abs() < 1.0,
        "{} s against {} s",
        s.flight_time_s,
        p.flight_time_s
    );
    // The pad fills the section near the ground: the pinhole's loop refuses about 12 % too.
    assert!(
        est.failures * 100 < est.frames * 15,
        "{} of {}",
        est.failures,
        est.frames
    );
    assert!(est.estimator.parameters().lens.is_some());
    let v = s.vision.unwrap();
    assert!(v.target_error_median_rad.unwrap() < 5e-4, "{v:?}");
    assert!(v.target_error_p99_rad.unwrap() < 3e-3, "{v:?}");
}

/// A recording made through the lens carries it in `camera.toml` (relative to the recorded
/// section); read back, it gives the estimators their lens, and the estimates meet the
/// recorded truth. The same lens given as a ROS calibration file instead reads the same.
#[test]
fn recordings_carry_their_lens() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios");
    let mut sc = Scenario::load(&dir.join("tracking.toml"), &[]).unwrap();
    sc.camera = barrel_camera();
    let out = tempfile::tempdir().unwrap();
    let rec = ofloop::record::Recording {
        start_s: 2.0,
        frames: 12,
        pixel_noise: 1.0,
    };
    ofloop::record::record(&sc, &rec, out.path()).unwrap();
    let mut seq = ofvision::recorded::Sequence::open(out.path()).unwrap();
    let sl = seq.section_lens().unwrap();
    assert_eq!(sl.origin_px, (0.0, 0.0));
    assert_eq!(sl.lens.cx_px, 99.5);
    let mut with = EstimatorKind::Klt.build().unwrap();
    with.set_lens(Some(sl));
    let mut without = EstimatorKind::Klt.build().unwrap();
    let (mut sq, mut sq_plain) = (0.0, 0.0);
    let mut prev = seq.section(0).unwrap();
    for i in 1..seq.rows.len() {
        let img = seq.section(i).unwrap();
        let (_, b) = seq.rows[i].truth().unwrap();
        let (e, e0) = (
            with.estimate(&prev, &img).unwrap(),
            without.estimate(&prev, &img).unwrap(),
        );
        sq += (e.b_px[0] - b[0]).powi(2) + (e.b_px[1] - b[1]).powi(2);
        sq_plain += (e0.b_px[0] - b[0]).powi(2) + (e0.b_px[1] - b[1]).powi(2);
        prev = img;
    }
    assert!(sq * 9.0 < sq_plain, "{sq} against {sq_plain}");
    // The same camera from a ROS calibration file.
    let l = sl.lens;
    let ofio::Distortion::Radtan { k1, k2, p1, p2, k3 } = l.distortion else {
        panic!("{:?}", l.distortion)
    };
    let yaml = format!(
        "image_width: 200\nimage_height: 200\ncamera_name: sim\ncamera_matrix:\n  rows: 3\n  cols: 3\n  \
         data: [{}, 0, {}, 0, {}, {}, 0, 0, 1]\ndistortion_model: plumb_bob\n\
         distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{k1}, {k2}, {p1}, {p2}, {k3}]\n",
        l.fx_px, l.cx_px, l.fy_px, l.cy_px
    );
    std::fs::write(out.path().join("cam.yaml"), yaml).unwrap();
    let toml = std::fs::read_to_string(out.path().join("camera.toml")).unwrap();
    let cut = toml.find("[lens]").unwrap();
    let with_file = format!("calibration = \"cam.yaml\"\n{}", &toml[..cut]);
    std::fs::write(out.path().join("camera.toml"), &with_file).unwrap();
    let from_file = ofvision::recorded::Sequence::open(out.path()).unwrap();
    assert_eq!(from_file.lens, Some(l));
    // Both, or a lens with a principal point of camera.toml's own, are refused.
    let both = format!("cx_px = 99.5\n{with_file}");
    std::fs::write(out.path().join("camera.toml"), both).unwrap();
    let e = ofvision::recorded::Sequence::open(out.path()).unwrap_err();
    assert!(e.to_string().contains("cx_px"), "{e}");
}
