//! The pad found in rendered frames: from the paper's 35 m start to the skids, its centre to a
//! fraction of a pixel of the truth; a frame without it, or with two, gives no target.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{LandingPad, PadKind, RenderMode, Renderer, Texture, View};
use ofsim::vehicle::V3;
use ofvision::target::{ImageFrame, PadDetector, PadMarker, PadSpec, PadTracker, TargetMiss};

fn renderer(pads: &[V3], noise: f64) -> Renderer {
    let cam = CameraParams::default();
    let pad = pads
        .first()
        .and_then(|c| LandingPad::new(PadKind::NestedAruco, *c));
    Renderer::new(cam, Texture::procedural(3), vec![], noise, 3)
        .with_mode(RenderMode::Atlas)
        .with_pad(pad)
}

/// The pad centre's camera pixel, seen from `pos` at attitude `q`.
fn truth(q: &UnitQuaternion<f64>, pos: &V3) -> (f64, f64) {
    let f = CameraParams::default().f_px;
    let p = q.inverse_transform_vector(&(-pos));
    (f * p.x / p.z, f * p.y / p.z)
}

/// A tracker of the whole 900 x 900 px image.
fn tracker(det: PadDetector) -> PadTracker {
    PadTracker::new(
        det,
        ImageFrame {
            width_px: 900,
            height_px: 900,
        },
    )
}

/// How far a detected pixel is from the true one, camera px.
fn error_px(pixel: (f64, f64), truth: (f64, f64)) -> f64 {
    (pixel.0 - truth.0).hypot(pixel.1 - truth.1)
}

fn full(step: f64) -> View {
    View {
        u0: -450.0,
        v0: -450.0,
        step,
        width: (900.0 / step) as u32,
        height: (900.0 / step) as u32,
    }
}

#[test]
fn the_pad_is_found_from_the_start_to_the_skids() {
    let det = PadDetector::new(PadSpec::nested_aruco()).unwrap();
    // (position, roll-pitch-yaw): the paper's start (35 m from the pad, 55 deg off the
    // vertical), the vision scenario's start, and down to the skids.
    for (pos, rpy) in [
        (V3::new(20.0, 20.0, -20.0), (0.0, 0.0, 0.0)),
        (V3::new(4.0, 4.0, -20.0), (0.05, -0.05, 0.3)),
        (V3::new(1.0, -0.5, -5.0), (0.0, 0.1, 1.0)),
        (V3::new(0.1, 0.2, -1.5), (0.05, 0.0, -0.5)),
        (V3::new(0.01, -0.02, -0.25), (0.0, 0.02, 0.2)),
    ] {
        let q = UnitQuaternion::from_euler_angles(rpy.0, rpy.1, rpy.2);
        let mut r = renderer(&[V3::zeros()], 2.0);
        let view = full(1.0);
        let img = r.render_view(&q, &pos, &view).unwrap();
        let d = det
            .detect(&img, &view)
            .unwrap_or_else(|e| panic!("{pos:?}: {e}"));
        let t = truth(&q, &pos);
        let err = error_px(d.pixel, t);
        assert!(
            err < 0.5,
            "{pos:?}: {:?} against {t:?}: {err:.2} px",
            d.pixel
        );
        assert!(d.confidence > 0.2, "{pos:?}: {d:?}");
    }
}

#[test]
fn ground_without_a_pad_gives_no_target_and_two_pads_are_ambiguous() {
    let det = PadDetector::new(PadSpec::nested_aruco()).unwrap();
    let q = UnitQuaternion::identity();
    let view = full(1.0);
    let img = renderer(&[], 2.0)
        .render_view(&q, &V3::new(0.0, 0.0, -10.0), &view)
        .unwrap();
    assert!(matches!(
        det.detect(&img, &view),
        Err(TargetMiss::NotFound { .. })
    ));
    // Two pads: one camera sees both outer markers (ids found twice).
    let r0 = renderer(&[V3::new(-3.5, 0.0, 0.0)], 0.0);
    let r1 = renderer(&[V3::new(3.5, 0.0, 0.0)], 0.0);
    let pos = V3::new(0.0, 0.0, -12.0);
    let (a, b) = (
        r0.clone().render_view(&q, &pos, &view).unwrap(),
        r1.clone().render_view(&q, &pos, &view).unwrap(),
    );
    // One frame with both pads: the image x of the north pad's half from the frame that has
    // it, the south pad's half from the other (the pads are 3.5 m from the centre line).
    let mut both = a.clone();
    for (i, o) in both.data.iter_mut().enumerate() {
        if i % 900 >= 450 {
            *o = b.data[i];
        }
    }
    let e = det.detect(&both, &view).unwrap_err();
    assert!(matches!(e, TargetMiss::Ambiguous(_)), "{e}");
    // A bad buffer is refused before OpenCV sees it.
    let mut bad = a;
    bad.data.pop();
    assert!(matches!(
        det.detect(&bad, &view),
        Err(TargetMiss::BadView(_))
    ));
}

/// A pad spec out of its ranges is refused by name: no marker, an id twice or outside
/// DICT_4X4_50, a side that is not positive (its pixels per metre would be infinite).
#[test]
fn a_pad_spec_out_of_range_is_refused_by_name() {
    let marker = |id, side_m| PadMarker { id, side_m };
    let specs = [
        (vec![], "markers"),
        (vec![marker(16, 4.0), marker(16, 0.5)], "markers.id"),
        (vec![marker(50, 4.0)], "markers.id"),
        (vec![marker(-1, 4.0)], "markers.id"),
        (vec![marker(16, 0.0)], "markers.side_m"),
        (vec![marker(16, f64::NAN)], "markers.side_m"),
        (vec![marker(16, f64::INFINITY)], "markers.side_m"),
    ];
    for (markers, name) in specs {
        match PadDetector::new(PadSpec { markers }) {
            Err(TargetMiss::BadParameter(b)) => assert_eq!(b.name, name),
            Err(e) => panic!("{name}: {e}"),
            Ok(_) => panic!("{name}: accepted"),
        }
    }
    PadSpec::nested_aruco().check().unwrap();
}

/// The tracker's views: the whole image until it finds the pad, then a window of at most
/// 128 px around it that keeps it through a descent.
#[test]
fn the_tracker_keeps_the_pad_in_small_views_down_to_the_skids() {
    let det = PadDetector::new(PadSpec::nested_aruco()).unwrap();
    let mut tr = tracker(det);
    let mut r = renderer(&[V3::zeros()], 2.0);
    let q = UnitQuaternion::from_euler_angles(0.03, -0.04, 0.4);
    let (mut found, mut worst) = (0, 0.0f64);
    let n = 300;
    for k in 0..n {
        // From 20 m to 0.25 m down the straight line to the pad (the paper's flight: the line of
        // sight is constant), swaying a little.
        let s = f64::from(k) / f64::from(n - 1);
        let h = 20.0 * (0.0125f64).powf(s);
        let sway = 0.05 * h * (0.3 * f64::from(k)).sin();
        let pos = V3::new(0.2 * h + sway, 0.15 * h - sway, -h);
        let view = tr.plan((0.0, 0.0));
        if tr.tracking() {
            assert!(view.width <= 128 && view.height <= 128, "{view:?}");
        }
        let img = r.render_view(&q, &pos, &view).unwrap();
        if let Ok(d) = tr.update(&img, &view) {
            found += 1;
            let t = truth(&q, &pos);
            worst = worst.max(error_px(d.pixel, t));
        }
    }
    assert!(found >= n - 3, "found in {found} of {n} frames");
    // Views binned up to about 3 x near the ground: a third of a view pixel is a camera pixel.
    assert!(worst < 1.5, "worst error {worst:.2} px");
}

/// A yawed approach: the tracker frames the 4 m marker about 40 view pixels across, where
/// OpenCV 4.6's fixed corner window (5 px each way) pulled the corners onto the inner cells at
/// any yaw but 0 (the centre 2-7 px off from 15 to 30 m). The window sized to the marker's
/// cells keeps every tracked frame within a fifth of a pixel.
#[test]
fn the_tracked_pad_is_found_to_a_fifth_of_a_pixel_at_any_yaw() {
    let mut errors = Vec::new();
    for h in [12.0, 18.0, 24.0, 30.0] {
        for yaw in [0.0, 0.4, 0.785, 1.9, -2.6] {
            let q = UnitQuaternion::from_euler_angles(0.01, -0.02, yaw);
            let pos = V3::new(0.3, -0.2, -h);
            let mut tr = tracker(PadDetector::new(PadSpec::nested_aruco()).unwrap());
            let mut r = renderer(&[V3::zeros()], 2.0);
            for _ in 0..5 {
                let view = tr.plan((0.0, 0.0));
                let tracked = tr.tracking();
                let img = r.render_view(&q, &pos, &view).unwrap();
                let found = tr.update(&img, &view);
                if tracked {
                    let d = found.unwrap_or_else(|e| panic!("{h} m, yaw {yaw}: {e}"));
                    errors.push(error_px(d.pixel, truth(&q, &pos)));
                }
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
    assert!(errors.len() >= 60, "{} tracked frames", errors.len());
    assert!(median < 0.08, "median {median:.3} px");
    assert!(worst < 0.2, "worst {worst:.3} px");
}

/// The pad under the outdoor corruptions of `ofvision::outdoor` (motion blur, tone curves,
/// clipped and dim exposure, JPEG, vignetting, dead pixels, low light, a cloud's shadow, several
/// at once), from 20 m to 0.4 m: found in every frame but the longest blur's, its centre within
/// 1 px of the truth.
#[test]
fn the_pad_is_found_through_outdoor_corruptions() {
    use ofvision::corrupt::{Case, Class};
    use ofvision::outdoor::{outdoor, Outdoor};
    use rand::SeedableRng;
    let det = PadDetector::new(PadSpec::nested_aruco()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let view = full(1.0);
    for (k, h) in [20.0, 2.0, 0.4].into_iter().enumerate() {
        let q = UnitQuaternion::from_euler_angles(0.04, -0.03, 0.5 * k as f64);
        let pos = V3::new(0.1 * h, -0.08 * h, -h);
        let img = renderer(&[V3::zeros()], 2.0)
            .render_view(&q, &pos, &view)
            .unwrap();
        let t = truth(&q, &pos);
        for kind in Outdoor::ALL {
            let case = Case {
                class: Class::Shift,
                level: 0.0,
                prev: img.clone(),
                curr: img.clone(),
                truth: None,
            };
            let seen = outdoor(&case, kind, &mut rng).unwrap().curr;
            let name = kind.name();
            match det.detect(&seen, &view) {
                Ok(d) => {
                    let err = error_px(d.pixel, t);
                    assert!(err < 1.0, "{h} m, {name}: {err:.2} px");
                }
                Err(e) => assert!(kind == Outdoor::MotionBlur(16), "{h} m, {name}: {e}"),
            }
        }
    }
}

/// The tracker from 20 m to the skids on views with 20 gray levels of sensor noise (a camera in
/// low light): smoothed before the search ([`ofvision::target::DENOISE_ABOVE_GRAY`]), the pad
/// is found in nearly every frame, within 3.5 px (199 of 200, 2.9 px); searched as they are,
/// it is missed more often and found farther off (192, 4.6 px).
#[test]
fn the_pad_is_tracked_through_heavy_sensor_noise() {
    let fly = |det: PadDetector| {
        let mut tr = tracker(det);
        let mut r = renderer(&[V3::zeros()], 20.0);
        let q = UnitQuaternion::from_euler_angles(-0.02, 0.03, -0.7);
        let (mut found, mut worst) = (0u32, 0.0f64);
        for k in 0..200 {
            let s = f64::from(k) / 199.0;
            let h = 20.0 * (0.0125f64).powf(s);
            let pos = V3::new(-0.1 * h, 0.2 * h, -h);
            let view = tr.plan((0.0, 0.0));
            let img = r.render_view(&q, &pos, &view).unwrap();
            if let Ok(d) = tr.update(&img, &view) {
                found += 1;
                let t = truth(&q, &pos);
                worst = worst.max(error_px(d.pixel, t));
            }
        }
        (found, worst)
    };
    let det = || PadDetector::new(PadSpec::nested_aruco()).unwrap();
    let (found, worst) = fly(det());
    let (raw_found, raw_worst) = fly(det().with_denoise_above(f64::INFINITY));
    eprintln!("smoothed: {found} of 200, worst {worst:.2} px; as they are: {raw_found}, {raw_worst:.2} px");
    assert!(found >= 197, "found in {found} of 200 frames");
    // Views binned up to about 3 x near the ground: a view pixel is up to 3 camera pixels.
    assert!(worst < 3.5, "worst error {worst:.2} px");
    assert!(raw_found < found, "as they are: {raw_found} of 200");
    assert!(raw_worst > worst, "as they are: worst {raw_worst:.2} px");
}

/// Views at the nominal noise (2 gray levels) are not smoothed: the detector with smoothing
/// off gives the same detection, to the bit.
#[test]
fn views_at_nominal_noise_are_searched_as_they_are() {
    let det = PadDetector::new(PadSpec::nested_aruco()).unwrap();
    let raw = PadDetector::new(PadSpec::nested_aruco())
        .unwrap()
        .with_denoise_above(f64::INFINITY);
    let view = full(1.0);
    for h in [20.0, 3.0, 0.5] {
        let q = UnitQuaternion::from_euler_angles(0.02, 0.01, 0.3);
        let pos = V3::new(0.1 * h, 0.05 * h, -h);
        let img = renderer(&[V3::zeros()], 2.0)
            .render_view(&q, &pos, &view)
            .unwrap();
        let s = ofvision::noise_level::noise_sigma_gray(&img).unwrap();
        assert!(s < ofvision::target::DENOISE_ABOVE_GRAY / 2.0, "{h} m: {s}");
        let (a, b) = (
            det.detect(&img, &view).unwrap(),
            raw.detect(&img, &view).unwrap(),
        );
        assert_eq!(a.pixel, b.pixel, "{h} m");
    }
}
