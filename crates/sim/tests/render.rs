//! The frame renderer: deterministic, anti-aliased, spheres where they are, the fast ground path
//! equal to the general one, and the ground truth of a frame pair against a closed form.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{true_affine, RenderMode, Renderer, Sphere, Texture, View};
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

fn atlas(seed: u64, spheres: Vec<Sphere>) -> Renderer {
    Renderer::new(
        CameraParams::default(),
        Texture::procedural(seed),
        spheres,
        0.0,
        seed,
    )
    .with_mode(RenderMode::Atlas)
}

fn exact(seed: u64, spheres: Vec<Sphere>) -> Renderer {
    Renderer::new(
        CameraParams::default(),
        Texture::procedural(seed),
        spheres,
        0.0,
        seed,
    )
}

fn to_f64(img: &ofsim::render::GrayImage) -> Vec<f64> {
    img.data.iter().map(|&v| f64::from(v)).collect()
}

/// Pearson correlation of two equally long samples.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// The atlas draws the same ground as the exact path, a little softer: from 20 m down to the
/// skids, level and tilted, the frames agree to a few gray levels on average and correlate
/// above 0.97 (the same texture at the same place, not merely the same brightness).
#[test]
fn the_atlas_draws_what_the_exact_path_draws() {
    for (h, rpy) in [
        (20.0, (0.0, 0.0, 0.0)),
        (20.0, (0.1, -0.15, 0.7)),
        (5.0, (-0.05, 0.1, 2.0)),
        (1.0, (0.2, 0.0, -1.0)),
        (0.25, (0.0, 0.05, 0.3)),
    ] {
        let q = UnitQuaternion::from_euler_angles(rpy.0, rpy.1, rpy.2);
        let pos = V3::new(2.5, -1.5, -h);
        let a = to_f64(&atlas(4, vec![]).render(&q, &pos));
        let e = to_f64(&exact(4, vec![]).render(&q, &pos));
        let (diff, corr) = (mean_abs_diff(&a, &e), correlation(&a, &e));
        assert!(
            diff < 4.0 && corr > 0.97,
            "{h} m {rpy:?}: {diff:.2} gray levels, r = {corr:.4}"
        );
    }
}

/// At 150 m the atlas too averages a pixel's ground (the box-filtered reference of
/// `frames_taken_at_altitude_do_not_alias`), and does not point sample it.
#[test]
fn the_atlas_does_not_alias_at_altitude() {
    let cam = CameraParams::default();
    let pos = V3::new(0.0, 0.0, -150.0);
    let a = to_f64(&atlas(2, vec![]).render(&level(), &pos));
    let e = to_f64(&exact(2, vec![]).render(&level(), &pos));
    // (The exact path itself is about 9 gray levels from a box filter over the pixel.)
    assert!(mean_abs_diff(&a, &e) < 6.0, "{}", mean_abs_diff(&a, &e));
    let s = cam.section_px as usize;
    // A point-sampled frame varies far more from pixel to pixel than an averaged one.
    let roughness = |img: &[f64]| {
        (0..s * s - 1)
            .filter(|k| (k + 1) % s != 0)
            .map(|k| (img[k + 1] - img[k]).abs())
            .sum::<f64>()
            / (s * s) as f64
    };
    assert!(
        roughness(&a) <= 1.5 * roughness(&e),
        "{} {}",
        roughness(&a),
        roughness(&e)
    );
}

/// The atlas keeps tiles between frames; a frame is still a function of its pose alone.
#[test]
fn an_atlas_frame_does_not_depend_on_the_frames_before() {
    let q = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3);
    let pos = V3::new(1.0, 2.0, -7.0);
    let fresh = atlas(5, vec![]).render(&q, &pos);
    let mut r = atlas(5, vec![]);
    for h in [30.0, 12.0, 3.0, 0.5] {
        r.render(&level(), &V3::new(-4.0, 9.0, -h));
    }
    // The frame keys differ (the renderer has drawn four frames): compare without noise,
    // which both renderers here have none of.
    assert_eq!(r.render(&q, &pos), fresh);
    assert!(r.atlas().tiles_rendered > 0);
}

/// A full cache drops the tiles used least recently: the frame being drawn keeps its own (no
/// burst of tiles rendered again), the cache stays bounded, and a frame is still a function of
/// its pose alone.
#[test]
fn a_full_atlas_keeps_the_tiles_used_last() {
    let whole = View::whole(900, 900);
    let mut r = atlas(3, vec![]);
    // Whole images over ground 200 m apart: each needs tiles of its own, until the cache
    // (2048 tiles) overflows.
    let pose = |k: u32| V3::new(200.0 * f64::from(k), -50.0, -12.0);
    let mut k = 0;
    while r.atlas().tiles_rendered <= 2048 {
        r.render_view(&level(), &pose(k), &whole).unwrap();
        k += 1;
    }
    let last = pose(k - 1);
    assert!(r.atlas().cached() <= 2048, "{}", r.atlas().cached());
    let before = r.atlas().tiles_rendered;
    let again = r.render_view(&level(), &last, &whole).unwrap();
    assert_eq!(
        r.atlas().tiles_rendered,
        before,
        "the last frame's tiles were dropped"
    );
    // Without noise (these renderers have none) the frame keys do not matter.
    let fresh = atlas(3, vec![])
        .render_view(&level(), &last, &whole)
        .unwrap();
    assert_eq!(again, fresh);
}

/// A binned view is the camera's pixels averaged 2 x 2: against the full-resolution view of the
/// same window, binned by hand, within 6 gray levels on average.
#[test]
fn a_binned_view_is_the_full_view_binned() {
    let q = UnitQuaternion::from_euler_angles(0.1, 0.05, -0.6);
    let pos = V3::new(0.0, 3.0, -9.0);
    for mut r in [atlas(7, vec![]), exact(7, vec![])] {
        let full = View {
            u0: -300.0,
            v0: 100.0,
            step: 1.0,
            width: 160,
            height: 120,
        };
        let binned = View {
            step: 2.0,
            width: 80,
            height: 60,
            ..full
        };
        let f = r.render_view(&q, &pos, &full).unwrap();
        let b = r.render_view(&q, &pos, &binned).unwrap();
        let mut by_hand = vec![];
        for row in 0..60 {
            for col in 0..80 {
                let at =
                    |dr: usize, dc: usize| f64::from(f.data[(2 * row + dr) * 160 + 2 * col + dc]);
                by_hand.push(0.25 * (at(0, 0) + at(0, 1) + at(1, 0) + at(1, 1)));
            }
        }
        let d = mean_abs_diff(&to_f64(&b), &by_hand);
        assert!(d < 6.0, "{:?}: {d:.2} gray levels", r.mode());
        assert!(correlation(&to_f64(&b), &by_hand) > 0.97);
    }
}

#[test]
fn a_view_that_cannot_be_drawn_is_refused() {
    let mut r = atlas(1, vec![]);
    let good = View::centred(64);
    for bad in [
        View { width: 0, ..good },
        View { step: 0.0, ..good },
        View {
            step: f64::NAN,
            ..good
        },
        View {
            u0: f64::INFINITY,
            ..good
        },
        View {
            height: 100_000,
            ..good
        },
    ] {
        let e = r
            .render_view(&level(), &V3::new(0.0, 0.0, -5.0), &bad)
            .unwrap_err();
        assert!(e.to_string().contains("cannot render a view"), "{e}");
    }
    assert!(r
        .render_view(&level(), &V3::new(0.0, 0.0, -5.0), &good)
        .is_ok());
}

/// The atlas draws spheres exactly where the exact path does: the pixels a sphere changes
/// (the frame with it against the frame without) are the same to 0.5 % of the frame (the exact
/// path point-samples the ground of the pixels on the rim: a ring of changed pixels).
#[test]
fn the_atlas_draws_spheres_where_the_exact_path_does() {
    let sphere = Sphere {
        center_ned_m: V3::new(0.5, -0.3, -10.0),
        radius_m: 1.0,
    };
    let q = UnitQuaternion::from_euler_angles(0.05, 0.02, 0.4);
    let pos = V3::new(0.0, 0.0, -20.0);
    let mask = |with: ofsim::render::GrayImage, without: ofsim::render::GrayImage| -> Vec<bool> {
        with.data
            .iter()
            .zip(&without.data)
            .map(|(a, b)| a != b)
            .collect()
    };
    let ma = mask(
        atlas(1, vec![sphere]).render(&q, &pos),
        atlas(1, vec![]).render(&q, &pos),
    );
    let me = mask(
        exact(1, vec![sphere]).render(&q, &pos),
        exact(1, vec![]).render(&q, &pos),
    );
    let agree = ma.iter().zip(&me).filter(|(x, y)| x == y).count();
    let inside = me.iter().filter(|x| **x).count();
    assert!(inside > 2000, "{inside} sphere pixels");
    assert!(
        agree as f64 > 0.995 * ma.len() as f64,
        "{agree} of {}",
        ma.len()
    );
}

/// A camera the library was handed unchecked (`Renderer::new` takes any `CameraParams`;
/// `CameraParams::check` is the scenario's): a section of 0 px renders an empty frame in both
/// paths (the exact path panicked, chunking its rows by 0), a NaN focal length or pose a frame
/// of the right size.
#[test]
fn an_unchecked_camera_or_pose_renders_without_a_panic() {
    let cams = [
        CameraParams {
            section_px: 0,
            ..CameraParams::default()
        },
        CameraParams {
            f_px: f64::NAN,
            ..CameraParams::default()
        },
    ];
    let poses = [
        V3::new(0.0, 0.0, -10.0),
        V3::new(f64::NAN, 0.0, f64::INFINITY),
    ];
    for mode in [RenderMode::Atlas, RenderMode::Exact] {
        for cam in cams {
            for pos in poses {
                let mut r =
                    Renderer::new(cam, Texture::procedural(1), vec![], 2.0, 1).with_mode(mode);
                let img = r.render(&level(), &pos);
                let side = cam.section_px;
                assert_eq!((img.width, img.height), (side, side), "{mode:?}");
                assert_eq!(img.data.len(), (side * side) as usize, "{mode:?}");
            }
        }
    }
}

/// An exposure step: the scene's brightness times the gain before the 8-bit quantisation, on
/// both paths and through a lens; a gain of 1 renders what the renderer rendered before, bit
/// for bit; what the gain pushes past 255 clips; a gain that is not a finite positive number
/// is refused and changes nothing.
#[test]
fn an_exposure_gain_scales_the_brightness_before_the_quantisation() {
    let q = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3);
    let pos = V3::new(1.0, -2.0, -12.0);
    let lens_scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/scenarios/vision_lens.toml");
    let lens_cam = ofsim::scenario::Scenario::load(&lens_scenario, &[])
        .unwrap()
        .camera;
    let lensed = |seed| Renderer::new(lens_cam, Texture::procedural(seed), vec![], 0.0, seed);
    let makers: [(&str, &dyn Fn(u64) -> Renderer); 3] = [
        ("atlas", &|s| atlas(s, vec![])),
        ("exact", &|s| exact(s, vec![])),
        ("lens", &lensed),
    ];
    for (name, make) in makers {
        let plain = make(3).render(&q, &pos);
        let mut one = make(3);
        one.set_exposure_gain(1.0).unwrap();
        assert_eq!(one.render(&q, &pos), plain, "{name}: a gain of 1");
        for gain in [0.7f32, 1.3] {
            let mut r = make(3);
            for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
                assert!(r.set_exposure_gain(bad).is_err(), "{name}: {bad}");
            }
            assert_eq!(r.exposure_gain(), 1.0);
            r.set_exposure_gain(gain).unwrap();
            let stepped = r.render(&q, &pos);
            // Each pixel is the gained brightness quantised once: within a gray level (and the
            // lens's resampling of the quantised pinhole frame) of the plain pixel times the gain.
            let tolerance = if name == "lens" { 2.0 } else { 1.0 };
            for (a, b) in plain.data.iter().zip(&stepped.data) {
                let want = (f64::from(*a) * f64::from(gain)).min(255.0);
                assert!(
                    (f64::from(*b) - want).abs() <= tolerance + f64::from(gain) * 0.5,
                    "{name} x{gain}: {a} -> {b}"
                );
            }
        }
    }
}
