//! The frame renderer: deterministic, anti-aliased, spheres where they are, the fast ground path
//! equal to the general one, and the ground truth of a frame pair against a closed form.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{true_affine, Renderer, Sphere, Texture};
use ofsim::vehicle::V3;

fn level() -> UnitQuaternion<f64> {
    UnitQuaternion::identity()
}

fn mean_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64
}

#[test]
fn the_same_seed_renders_the_same_frame() {
    let cam = CameraParams::default();
    let q = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3);
    let pos = V3::new(1.0, -2.0, -12.0);
    let frame =
        |seed| Renderer::new(cam, Texture::procedural(seed), vec![], 2.0, seed).render(&q, &pos);
    assert_eq!(frame(4), frame(4));
    assert_ne!(frame(4), frame(5));
}

/// At 150 m a pixel covers 0.5 m of ground, ten texels of the base layer and far more of the
/// detail layers. The rendered pixel must be the texture averaged over the pixel (a 16 x 16
/// supersampled reference), not a point sample of it (which aliases).
#[test]
fn frames_taken_at_altitude_do_not_alias() {
    let cam = CameraParams::default();
    let tex = Texture::procedural(2);
    let h = 150.0;
    let img =
        Renderer::new(cam, tex.clone(), vec![], 0.0, 2).render(&level(), &V3::new(0.0, 0.0, -h));
    let s = cam.section_px as usize;
    let half = s as f64 / 2.0;
    let m_per_px = h / cam.f_px;
    let (mut rendered, mut reference, mut point) = (vec![], vec![], vec![]);
    // Every 7th pixel of the section (the reference costs 256 samples a pixel).
    for row in (0..s).step_by(7) {
        for col in (0..s).step_by(7) {
            let (x0, y0) = (
                (col as f64 - half) * m_per_px,
                (row as f64 - half) * m_per_px,
            );
            let mut acc = 0.0;
            for i in 0..16 {
                for j in 0..16 {
                    let (x, y) = (
                        x0 + (i as f64 + 0.5) / 16.0 * m_per_px,
                        y0 + (j as f64 + 0.5) / 16.0 * m_per_px,
                    );
                    acc += f64::from(tex.sample(x, y, m_per_px / 16.0));
                }
            }
            reference.push(acc / 256.0 * 255.0);
            rendered.push(f64::from(img.data[row * s + col]));
            let (xc, yc) = (x0 + 0.5 * m_per_px, y0 + 0.5 * m_per_px);
            point.push(f64::from(tex.sample(xc, yc, 0.0)) * 255.0);
        }
    }
    let err_rendered = mean_abs_diff(&rendered, &reference);
    let err_point = mean_abs_diff(&point, &reference);
    // Trilinear filtering over the pixel's longer diagonal blurs a little more than the box over
    // the pixel: the two agree to about 9 gray levels on average, point sampling to about 25.
    assert!(
        err_rendered < 12.0,
        "rendered vs box-filtered: {err_rendered:.2} gray levels"
    );
    assert!(
        err_point > 2.0 * err_rendered,
        "point sampling ({err_point:.2}) should alias far more than the renderer ({err_rendered:.2})"
    );
}

#[test]
fn a_frame_is_the_same_whatever_the_number_of_threads() {
    let cam = CameraParams::default();
    let q = UnitQuaternion::from_euler_angles(0.02, 0.1, -0.4);
    let pos = V3::new(-3.0, 2.0, -6.0);
    let render = || Renderer::new(cam, Texture::procedural(6), vec![], 2.0, 6).render(&q, &pos);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    assert_eq!(one.install(render), three.install(render));
}

#[test]
fn a_sphere_below_shows_in_the_centre_and_the_ground_around_it() {
    let cam = CameraParams::default();
    let sphere = Sphere {
        center_ned_m: V3::new(0.0, 0.0, -10.0),
        radius_m: 1.0,
    };
    // The sphere at 10 m below a camera at 20 m spans 2 * 300 / 10 = 60 px of the 200 px section.
    let img = Renderer::new(cam, Texture::procedural(1), vec![sphere], 0.0, 1)
        .render(&level(), &V3::new(0.0, 0.0, -20.0));
    let s = cam.section_px as usize;
    let shade = |row: usize, col: usize| img.data[row * s + col];
    // Checker shades 0.25 and 0.75 of 255.
    for (row, col) in [(100, 100), (85, 110), (110, 90)] {
        assert!(
            matches!(shade(row, col), 64 | 191),
            "({row}, {col}): {}",
            shade(row, col)
        );
    }
    // Outside the disc (more than 30 px from the centre) the ground is textured.
    let ground: Vec<u8> = (0..s).map(|c| shade(5, c)).collect();
    let distinct = ground
        .iter()
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    assert!(distinct > 10, "{distinct} gray levels on a ground row");
}

/// With no sphere the renderer intersects the ground directly; with one out of view it traces
/// every ray against it. The two frames agree to the last gray level.
#[test]
fn the_ground_only_path_equals_the_general_one() {
    let cam = CameraParams::default();
    let q = UnitQuaternion::from_euler_angles(-0.1, 0.08, 1.0);
    let pos = V3::new(3.0, 4.0, -8.0);
    let behind = Sphere {
        center_ned_m: V3::new(3.0, 4.0, -30.0),
        radius_m: 1.0,
    };
    let a = Renderer::new(cam, Texture::procedural(3), vec![], 0.0, 3).render(&q, &pos);
    let b = Renderer::new(cam, Texture::procedural(3), vec![behind], 0.0, 3).render(&q, &pos);
    let worst = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap();
    assert!(worst <= 1, "frames differ by {worst} gray levels");
}

/// Level flight at height `h`, moving `dx` north and `dy` east: the ground moves by `-f dx / h`
/// and `-f dy / h` pixels and does not deform (A = I).
#[test]
fn true_affine_of_a_level_translation_is_a_shift() {
    let cam = CameraParams::default();
    let (h, dx, dy) = (12.0, 0.3, -0.2);
    let (a, b) = true_affine(
        &cam,
        &level(),
        &V3::new(0.0, 0.0, -h),
        &level(),
        &V3::new(dx, dy, -h),
    );
    let tol = 1e-9;
    assert!(
        (a[0][0] - 1.0).abs() < tol && (a[1][1] - 1.0).abs() < tol,
        "{a:?}"
    );
    assert!(a[0][1].abs() < tol && a[1][0].abs() < tol, "{a:?}");
    assert!((b[0] + cam.f_px * dx / h).abs() < 1e-9, "{b:?}");
    assert!((b[1] + cam.f_px * dy / h).abs() < 1e-9, "{b:?}");
    // Descending from h to h - dh scales the image by h / (h - dh).
    let (a, b) = true_affine(
        &cam,
        &level(),
        &V3::new(0.0, 0.0, -h),
        &level(),
        &V3::new(0.0, 0.0, -h + 1.0),
    );
    let k = h / (h - 1.0);
    assert!(
        (a[0][0] - k).abs() < tol && (a[1][1] - k).abs() < tol,
        "{a:?}"
    );
    assert!(b[0].abs() < 1e-9 && b[1].abs() < 1e-9, "{b:?}");
}
