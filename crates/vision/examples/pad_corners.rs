//! How well the pad's centre is found where the tracker frames it, at random yaw: ofvision's
//! `PadDetector` (contour refinement, then `cornerSubPix` over half a module) against OpenCV
//! 4.6's own refinements on the same views (its fixed 5 px subpixel window, and contour alone),
//! the 4 m marker's centre against the truth, camera pixels.
//!
//! `cargo run --release -p ofvision --example pad_corners -- [MIN_M MAX_M [SEARCH_STEP]]`
//!
//! 200 seeded poses between `MIN_M` and `MAX_M` (default 10 and 35) of height, up to 15 % of
//! the height off the pad, roll and pitch within 0.05 rad, any yaw; the view is the tracker's
//! about the 4 m marker (`ofvision::target::tracked_window`: the marker's extent with its quiet
//! zone twice over plus 32 px, at most 128 view px across), or with `SEARCH_STEP` the whole
//! 900 x 900 px image binned by it, as the search after a miss sees it. 2 gray levels of noise.

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{LandingPad, PadKind, RenderMode, Renderer, Texture, View};
use ofsim::vehicle::V3;
use ofvision::target::{PadDetector, PadSpec};
use opencv::core::{Mat, Point2f, Vector};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The 4 m marker's id.
const OUTER_ID: i32 = 16;

type Pose = (V3, UnitQuaternion<f64>);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    ofvision::set_opencv_threads(1)?;
    let arg = |i: usize, default: f64| -> Result<f64, Box<dyn std::error::Error>> {
        Ok(std::env::args().nth(i).map_or(Ok(default), |a| a.parse())?)
    };
    let (min_m, max_m, search) = (arg(1, 10.0)?, arg(2, 35.0)?, arg(3, 0.0)?);
    let cam = CameraParams::default();
    let det = PadDetector::new(PadSpec::nested_aruco())?;
    let mut rng = ChaCha8Rng::seed_from_u64(12345);
    let names = [
        "ofvision PadDetector",
        "OpenCV subpix, 5 px",
        "OpenCV contour",
    ];
    let mut errors: [Vec<f64>; 3] = Default::default();
    let mut missed = [0; 3];
    for k in 0..200 {
        let pose = random_pose(&mut rng, min_m, max_m);
        let t = truth(&cam, &pose);
        let view = view_of(&cam, &pose, t, search, &mut rng);
        let img = Renderer::new(cam, Texture::procedural(3), vec![], 2.0, k)
            .with_mode(RenderMode::Atlas)
            .with_pad(LandingPad::new(PadKind::NestedAruco, V3::zeros()))
            .render_view(&pose.1, &pose.0, &view)?;
        let found = [
            det.detect(&img, &view).ok().map(|d| d.pixel),
            opencv_centre(&img, &view, opencv::aruco::CORNER_REFINE_SUBPIX)?,
            opencv_centre(&img, &view, opencv::aruco::CORNER_REFINE_CONTOUR)?,
        ];
        for (i, c) in found.iter().enumerate() {
            match c {
                Some(c) => errors[i].push((c.0 - t.0).hypot(c.1 - t.1)),
                None => missed[i] += 1,
            }
        }
    }
    println!(
        "| refinement | found | median px | p90 px | p99 px | max px |\n|---|---|---|---|---|---|"
    );
    for ((name, e), miss) in names.iter().zip(errors.iter_mut()).zip(missed) {
        e.sort_by(f64::total_cmp);
        let q = |p: f64| e.get(((e.len().max(1) - 1) as f64 * p) as usize).copied();
        let f = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.3}"));
        println!(
            "| {name} | {}/200 | {} | {} | {} | {} |",
            200 - miss,
            f(q(0.5)),
            f(q(0.9)),
            f(q(0.99)),
            f(q(1.0))
        );
    }
    Ok(())
}

fn random_pose(rng: &mut ChaCha8Rng, min_m: f64, max_m: f64) -> Pose {
    let h = rng.random_range(min_m..=max_m);
    let off = 0.15 * h;
    let pos = V3::new(
        rng.random_range(-off..=off),
        rng.random_range(-off..=off),
        -h,
    );
    let q = UnitQuaternion::from_euler_angles(
        rng.random_range(-0.05..=0.05),
        rng.random_range(-0.05..=0.05),
        rng.random_range(-std::f64::consts::PI..=std::f64::consts::PI),
    );
    (pos, q)
}

/// The pad's centre, camera pixels from the principal point.
fn truth(cam: &CameraParams, (pos, q): &Pose) -> (f64, f64) {
    let p = q.inverse_transform_vector(&(-pos));
    (cam.f_px * p.x / p.z, cam.f_px * p.y / p.z)
}

/// The tracker's view of the 4 m marker about `t` (a few pixels off, as a prediction is), or
/// the whole image binned by `search`.
fn view_of(
    cam: &CameraParams,
    pose: &Pose,
    t: (f64, f64),
    search: f64,
    rng: &mut ChaCha8Rng,
) -> View {
    let (w, h) = (f64::from(cam.width_px), f64::from(cam.height_px));
    if search > 0.0 {
        return View {
            u0: -w / 2.0,
            v0: -h / 2.0,
            step: search,
            width: (w / search) as u32,
            height: (h / search) as u32,
        };
    }
    let side = 4.0 * cam.f_px / -pose.0.z;
    let (step, n) = ofvision::target::tracked_window(side, w.max(h));
    let half = f64::from(n) * step / 2.0;
    View {
        u0: t.0 + rng.random_range(-3.0..=3.0) - half,
        v0: t.1 + rng.random_range(-3.0..=3.0) - half,
        step,
        width: n,
        height: n,
    }
}

/// The 4 m marker's centre by OpenCV's `detectMarkers` with its own corner refinement `method`
/// (default parameters otherwise), camera pixels.
fn opencv_centre(
    img: &ofvision::GrayImage,
    view: &View,
    method: i32,
) -> Result<Option<(f64, f64)>, opencv::Error> {
    let dict = opencv::aruco::get_predefined_dictionary(
        opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50,
    )?;
    let mut params = opencv::aruco::DetectorParameters::create()?;
    params.set_corner_refinement_method(method);
    let m = Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &img.data)?;
    let (mut corners, mut ids) = (Vector::<Vector<Point2f>>::new(), Vector::<i32>::new());
    opencv::aruco::detect_markers(
        &m,
        &dict,
        &mut corners,
        &mut ids,
        &params,
        &mut opencv::core::no_array(),
    )?;
    let Some((_, c)) = ids
        .iter()
        .zip(corners.iter())
        .find(|(id, _)| *id == OUTER_ID)
    else {
        return Ok(None);
    };
    let p: Vec<(f64, f64)> = c
        .iter()
        .map(|q| view.to_camera(f64::from(q.x), f64::from(q.y)))
        .collect();
    let corners = <[(f64, f64); 4]>::try_from(p)
        .map_err(|_| opencv::Error::new(opencv::core::StsError, "a marker without four corners"))?;
    Ok(ofvision::target::diagonals_crossing(corners))
}
