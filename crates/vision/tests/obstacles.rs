//! The obstacle detector on rendered flights: a sphere on a collision course is found from
//! about 10 m, its bearing and its approach rate (through ofcore's `obstacle_from_region`) near
//! the truth; ground alone, while the camera turns, gives nothing.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{RenderMode, Renderer, Sphere, Texture, View};
use ofsim::vehicle::V3;
use ofvision::obstacles::{ObstacleDetector, ObstacleError, ObstacleParams};

const DT: f64 = 0.04;

fn view() -> View {
    View {
        u0: -450.0,
        v0: -450.0,
        step: 3.0,
        width: 300,
        height: 300,
    }
}

/// A detection: bearing error (rad), approach rate and its truth (1/s).
type Seen = (f64, f64, f64);

/// A frame: the distance to the sphere's centre (m) and the detections.
type Frame = (f64, Vec<Seen>);

/// Per frame: the distance to the sphere's centre and the detections.
fn fly(sphere: Option<Sphere>, wobble: bool) -> Vec<Frame> {
    let cam = CameraParams::default();
    let spheres = sphere.into_iter().collect();
    let mut r =
        Renderer::new(cam, Texture::procedural(2), spheres, 2.0, 2).with_mode(RenderMode::Atlas);
    let mut det = ObstacleDetector::new(ObstacleParams::default());
    let start = V3::new(20.0, 20.0, -20.0);
    let vel = (-start).normalize() * 2.5;
    let centre = sphere.map_or(V3::new(8.0, 8.0, -8.0), |s| s.center_ned_m);
    let mut out = Vec::new();
    for k in 0..190 {
        let t = f64::from(k) * DT;
        let pos = start + vel * t;
        let (roll, pitch) = if wobble {
            (0.08 * (1.3 * t).sin(), 0.06 * (0.9 * t).cos())
        } else {
            (0.0, 0.0)
        };
        let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.2);
        let img = r.render_view(&q, &pos, &view()).unwrap();
        let found = det.update(&img, &view(), None).unwrap();
        let to = centre - pos;
        let d = to.norm();
        let truth_rate = -vel.dot(&to) / (d * d);
        let att = ofcore::Attitude::from_euler_rad(roll as f32, pitch as f32, 0.2).unwrap();
        let dets = found
            .iter()
            .filter_map(|o| {
                let m = ofcore::obstacle_flow::obstacle_from_region(
                    &o.region,
                    DT as f32,
                    &ofcore::Vec3::zeros(),
                    &att,
                    cam.f_px as f32,
                )
                .ok()?;
                let dir = q * m.bearing_body.cast::<f64>();
                let err = dir.normalize().dot(&to.normalize()).clamp(-1.0, 1.0).acos();
                let rate = f64::from(m.w_ned_1_s.dot(&(att.body_to_ned(&m.bearing_body))));
                Some((err, rate, truth_rate))
            })
            .collect();
        out.push((d, dets));
    }
    out
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

#[test]
fn a_sphere_on_a_collision_course_is_found_with_its_bearing_and_rate() {
    let sphere = Sphere {
        center_ned_m: V3::new(8.0, 8.0, -8.0),
        radius_m: 1.5,
    };
    let frames = fly(Some(sphere), false);
    let first = frames.iter().find(|(_, d)| !d.is_empty()).map(|(d, _)| *d);
    assert!(first.is_some_and(|d| d >= 8.0), "first seen at {first:?} m");
    // From 9 m to 4 m: found in most frames, its bearing within a few degrees, its rate
    // (d_dot / Z: the near cap's depth, so somewhat above d_dot / d) within 40 %.
    let near: Vec<&Frame> = frames
        .iter()
        .filter(|(d, _)| (4.0..9.0).contains(d))
        .collect();
    let seen = near.iter().filter(|(_, d)| !d.is_empty()).count();
    assert!(
        seen * 10 >= near.len() * 8,
        "seen in {seen} of {} frames",
        near.len()
    );
    let errs: Vec<f64> = near
        .iter()
        .flat_map(|(_, d)| d.iter().map(|x| x.0))
        .collect();
    assert!(median(errs).to_degrees() < 3.0);
    let ratio: Vec<f64> = near
        .iter()
        .flat_map(|(_, d)| d.iter().map(|x| x.1 / x.2))
        .collect();
    let r = median(ratio);
    assert!(
        (0.9..1.4).contains(&r),
        "rate over the truth: median {r:.2}"
    );
}

#[test]
fn ground_alone_gives_no_obstacle_while_the_camera_turns() {
    let frames = fly(None, true);
    let false_ones: usize = frames.iter().map(|(_, d)| d.len()).sum();
    assert_eq!(false_ones, 0);
}

/// Parameters out of their ranges are refused by name before OpenCV sees them (an infinite
/// corner distance crashed `goodFeaturesToTrack`), and the detector is left as it was.
#[test]
fn parameters_out_of_range_are_refused_by_name() {
    let mut r = Renderer::new(
        CameraParams::default(),
        Texture::procedural(2),
        vec![],
        2.0,
        2,
    )
    .with_mode(RenderMode::Atlas);
    let q = UnitQuaternion::identity();
    let img = r
        .render_view(&q, &V3::new(0.0, 0.0, -10.0), &view())
        .unwrap();
    type Set = fn(&mut ObstacleParams);
    let bad: [(&str, Set); 7] = [
        ("min_distance_px", |p| p.min_distance_px = f64::INFINITY),
        ("max_tracks", |p| p.max_tracks = 0),
        ("baseline_frames", |p| p.baseline_frames = 0),
        ("residual_px", |p| p.residual_px = f64::NAN),
        ("lk_window_px", |p| p.lk_window_px = 1),
        ("lk_levels", |p| p.lk_levels = -1),
        ("max_fb_error_px", |p| p.max_fb_error_px = -1.0),
    ];
    for (name, set) in bad {
        let mut p = ObstacleParams::default();
        set(&mut p);
        let mut det = ObstacleDetector::new(p);
        match det.update(&img, &view(), None) {
            Err(ObstacleError::BadParameter(b)) => assert_eq!(b.name, name),
            other => panic!("bad {name}: {other:?}"),
        }
    }
    let mut det = ObstacleDetector::new(ObstacleParams::default());
    assert!(det.update(&img, &view(), None).unwrap().is_empty());
}
