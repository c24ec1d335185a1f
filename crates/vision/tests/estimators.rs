//! Each estimator on synthetic pairs with exact affine truth (a textured image warped in Rust by
//! a known `A|b`), and on bad frames: a clear error or quality 0, never a panic.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use ofsim::render::Texture;
use ofvision::EstimatorKind;

/// A new estimator by name (the names users type).
fn by_name(name: &str) -> Result<Box<dyn AffineEstimator>, String> {
    let kind: EstimatorKind = name
        .parse()
        .map_err(|e: ofvision::estimators::UnknownEstimator| e.to_string())?;
    kind.build().map_err(|e| e.to_string())
}
use ofvision::estimators::{Ecc, EccParams, FeatureParams, HarrisRigid, LkEcc, PyrLk};
use ofvision::{AffineEstimator, EstimateError, GrayImage};

const S: u32 = 200;

/// A case: name, A, b, and whether a similarity (4 dof) can represent it.
type Case = (&'static str, [[f64; 2]; 2], [f64; 2], bool);

/// A section of the procedural ground texture, `S x S`, displaced by `p' = A p + b` (centred
/// coordinates): `curr(p') = prev(p)`.
fn pair(a: [[f64; 2]; 2], b: [f64; 2]) -> (GrayImage, GrayImage) {
    (warped(rot(0.0, 1.0), [0.0, 0.0]), warped(a, b))
}

/// The section of the procedural ground texture displaced by `p' = A p + b`.
fn warped(a: [[f64; 2]; 2], b: [f64; 2]) -> GrayImage {
    let tex = Texture::procedural(3);
    let scale = 0.02; // m per px: features of a few px to tens of px
    let sample = |u: f64, v: f64| {
        (tex.sample(u * scale + 7.0, v * scale + 3.0, scale) * 255.0)
            .round()
            .clamp(0.0, 255.0) as u8
    };
    let c = (f64::from(S) - 1.0) / 2.0;
    let mut curr = GrayImage::new(S, S);
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let inv = [
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ];
    for row in 0..S {
        for col in 0..S {
            let (u, v) = (f64::from(col) - c, f64::from(row) - c);
            let (du, dv) = (u - b[0], v - b[1]);
            let (su, sv) = (
                inv[0][0] * du + inv[0][1] * dv,
                inv[1][0] * du + inv[1][1] * dv,
            );
            curr.data[(row * S + col) as usize] = sample(su, sv);
        }
    }
    curr
}

fn rot(deg: f64, s: f64) -> [[f64; 2]; 2] {
    let (sn, cs) = deg.to_radians().sin_cos();
    [[s * cs, -s * sn], [s * sn, s * cs]]
}

/// The largest error of the `A` terms and of the `b` terms (px) of `e` against `A|b`.
fn errors(e: &ofvision::Estimate, a: &[[f64; 2]; 2], b: &[f64; 2]) -> (f64, f64) {
    let da = (0..4)
        .map(|n| (e.a[n / 2][n % 2] - a[n / 2][n % 2]).abs())
        .fold(0.0, f64::max);
    let db = (e.b_px[0] - b[0]).abs().max((e.b_px[1] - b[1]).abs());
    (da, db)
}

#[test]
fn estimators_recover_exact_affine_truth() {
    let cases: [Case; 5] = [
        ("shift", rot(0.0, 1.0), [2.3, -1.7], true),
        ("rotation", rot(2.0, 1.0), [0.0, 0.0], true),
        ("scale", rot(0.0, 1.02), [0.0, 0.0], true),
        ("rotation+scale+shift", rot(-1.5, 0.985), [-3.1, 1.2], true),
        (
            "full affine",
            [[1.012, 0.008], [-0.004, 0.991]],
            [1.4, 2.2],
            false,
        ),
    ];
    for name in EstimatorKind::ALL.map(|k| k.name()) {
        let mut est = by_name(name).unwrap();
        for (case, a, b, similarity) in &cases {
            if name == "harris-rigid" && !similarity {
                continue; // a 4-dof fit cannot represent shear or anisotropic scale
            }
            let (prev, curr) = pair(*a, *b);
            let e = est
                .estimate(&prev, &curr)
                .unwrap_or_else(|err| panic!("{name} {case}: {err}"));
            let (da, db) = errors(&e, a, b);
            let (tol_a, tol_b) = if name == "harris-rigid" {
                (5e-3, 0.5)
            } else {
                (2e-3, 0.1)
            };
            assert!(
                da < tol_a && db < tol_b,
                "{name} {case}: |dA| {da:.5}, |db| {db:.4} px (q {})",
                e.quality
            );
            assert!(e.quality > 0, "{name} {case}: quality 0 on a good pair");
        }
    }
}

#[test]
fn bad_frames_give_a_clear_error_or_quality_zero() {
    let flat = |v: u8, w: u32, h: u32| GrayImage {
        width: w,
        height: h,
        data: vec![v; (w * h) as usize],
    };
    let (good, _) = pair(rot(0.0, 1.0), [0.0, 0.0]);
    for name in EstimatorKind::ALL.map(|k| k.name()) {
        let mut est = by_name(name).unwrap();
        for (what, a, b) in [
            ("textureless", flat(128, S, S), flat(128, S, S)),
            ("black", flat(0, S, S), flat(0, S, S)),
            ("saturated", flat(255, S, S), flat(255, S, S)),
            ("textured then black", good.clone(), flat(0, S, S)),
        ] {
            match est.estimate(&a, &b) {
                Err(_) => {}
                Ok(e) => assert_eq!(
                    e.quality, 0,
                    "{name} {what}: a confident estimate on a bad frame"
                ),
            }
        }
        let small = flat(100, S / 2, S);
        assert!(
            matches!(
                est.estimate(&good, &small),
                Err(EstimateError::SizeMismatch { .. })
            ),
            "{name}"
        );
        let tiny = flat(100, 16, 16);
        assert!(
            matches!(est.estimate(&tiny, &tiny), Err(EstimateError::BadFrame(_))),
            "{name}"
        );
        let broken = GrayImage {
            width: S,
            height: S,
            data: vec![0; 10],
        };
        assert!(
            matches!(
                est.estimate(&broken, &broken),
                Err(EstimateError::BadFrame(_))
            ),
            "{name}"
        );
    }
    assert!(by_name("sift").is_err());
}

/// `lk` keeps the pyramid of the last `curr` for the next call: on a stream of frames it gives
/// exactly what a fresh estimator gives on each pair, and a `prev` that is not the last `curr`
/// is not mistaken for it.
#[test]
fn lk_pyramid_cache_changes_no_estimate() {
    let (a, b) = pair(rot(0.5, 1.0), [1.2, -0.4]);
    let (_, c) = pair(rot(1.0, 1.01), [2.0, -1.1]);
    let mut streamed = by_name("lk").unwrap();
    let first = streamed.estimate(&a, &b).unwrap();
    let second = streamed.estimate(&b, &c).unwrap();
    assert_eq!(first, by_name("lk").unwrap().estimate(&a, &b).unwrap());
    assert_eq!(second, by_name("lk").unwrap().estimate(&b, &c).unwrap());
    // Out of order: prev = a again, not the cached c.
    let again = streamed.estimate(&a, &b).unwrap();
    assert_eq!(again, first);
    // New parameters: the cached pyramid of b (9 px window) is not reused for an 11 px window.
    let mut wide = ofvision::estimators::PyrLk::default();
    wide.params.lk_window_px = 11;
    let fresh = wide.estimate(&b, &c).unwrap();
    let mut streamed = ofvision::estimators::PyrLk::default();
    streamed.estimate(&a, &b).unwrap();
    streamed.params.lk_window_px = 11;
    assert_eq!(streamed.estimate(&b, &c).unwrap(), fresh);
}

/// `A|b` of frame `k` of a stream turning 0.8 deg, growing 1 % and moving (1.5, -0.7) px a frame.
fn stream_pose(k: i32) -> ([[f64; 2]; 2], [f64; 2]) {
    let a = rot(0.8 * f64::from(k), 1.01f64.powi(k));
    (a, [1.5 * f64::from(k), -0.7 * f64::from(k)])
}

/// Frames `0..n` of [`stream_pose`].
fn stream_frames(n: i32) -> Vec<GrayImage> {
    (0..n)
        .map(|k| {
            let (a, b) = stream_pose(k);
            warped(a, b)
        })
        .collect()
}

/// The displacement from frame `k` to frame `k + 1` of [`stream_pose`]:
/// `A = A1 A0^-1`, `b = b1 - A b0`.
fn stream_step(k: i32) -> ([[f64; 2]; 2], [f64; 2]) {
    let ((a0, b0), (a1, b1)) = (stream_pose(k), stream_pose(k + 1));
    let det = a0[0][0] * a0[1][1] - a0[0][1] * a0[1][0];
    let inv = [
        [a0[1][1] / det, -a0[0][1] / det],
        [-a0[1][0] / det, a0[0][0] / det],
    ];
    let a: [[f64; 2]; 2] = core::array::from_fn(|i| {
        core::array::from_fn(|j| a1[i][0] * inv[0][j] + a1[i][1] * inv[1][j])
    });
    let b = core::array::from_fn(|i| b1[i] - a[i][0] * b0[0] - a[i][1] * b0[1]);
    (a, b)
}

/// `klt` on a stream: after the first pair it tracks the last pair's inliers instead of
/// detecting corners (its feature count is the last inlier count), and stays within the exact-
/// truth tolerances of `lk`; with a reuse threshold no pair can meet, it is `lk`, estimate for
/// estimate; and a pair out of order detects afresh.
#[test]
fn klt_reuses_tracks_on_a_stream_and_stays_accurate() {
    let frames = stream_frames(10);
    let mut klt = by_name("klt").unwrap();
    let mut reused = 0;
    let mut last_inliers = None;
    for k in 0..frames.len() - 1 {
        let e = klt.estimate(&frames[k], &frames[k + 1]).unwrap();
        let (a, b) = stream_step(k as i32);
        let (da, db) = errors(&e, &a, &b);
        assert!(
            da < 2e-3 && db < 0.1,
            "pair {k}: |dA| {da:.5}, |db| {db:.4} px"
        );
        let enough = last_inliers.is_some_and(|n| n >= ofvision::estimators::KLT_REDETECT_BELOW);
        assert_eq!(e.reused_tracks, enough, "pair {k}");
        if e.reused_tracks {
            // The tracks that passed the forward-backward check, of the last inliers.
            assert!(Some(e.features) <= last_inliers, "pair {k}");
            reused += 1;
        }
        last_inliers = Some(e.inliers);
    }
    assert!(reused >= 5, "tracks reused on {reused} of 9 pairs");

    let mut never = ofvision::estimators::PyrLk::klt(Default::default());
    never.redetect_below = 1000;
    let mut lk = by_name("lk").unwrap();
    for k in 0..4 {
        assert_eq!(
            never.estimate(&frames[k], &frames[k + 1]).unwrap(),
            lk.estimate(&frames[k], &frames[k + 1]).unwrap()
        );
    }
    // Out of order: frames[0] is not the last curr, so corners are detected in it afresh.
    let fresh = by_name("klt")
        .unwrap()
        .estimate(&frames[0], &frames[1])
        .unwrap();
    assert_eq!(klt.estimate(&frames[0], &frames[1]).unwrap(), fresh);
}

/// A bad frame in a stream (the camera blacked out for a frame): `klt` refuses the two pairs
/// it is in with a clear error, then recovers on the next good pair, detecting corners afresh
/// (the tracks of the last good pair are not carried across the gap), as accurate as before.
#[test]
fn klt_recovers_after_a_bad_frame_in_the_stream() {
    let frames = stream_frames(6);
    let black = GrayImage::new(S, S);
    let mut klt = by_name("klt").unwrap();
    klt.estimate(&frames[0], &frames[1]).unwrap();
    let second = klt.estimate(&frames[1], &frames[2]).unwrap();
    assert!(second.reused_tracks);
    assert!(klt.estimate(&frames[2], &black).is_err());
    assert!(klt.estimate(&black, &frames[3]).is_err());
    let after = klt.estimate(&frames[3], &frames[4]).unwrap();
    assert!(!after.reused_tracks, "tracks carried across the bad frame");
    let (a, b) = stream_step(3);
    let (da, db) = errors(&after, &a, &b);
    assert!(da < 2e-3 && db < 0.1, "|dA| {da:.5}, |db| {db:.4} px");
    // And the stream goes on reusing tracks from there.
    let next = klt.estimate(&frames[4], &frames[5]).unwrap();
    assert!(next.reused_tracks);
}

/// Each estimator, built over the feature parameters `p` (ECC's own as given).
fn with_params(p: FeatureParams, e: EccParams) -> Vec<Box<dyn AffineEstimator>> {
    let mut harris = HarrisRigid::new().unwrap();
    harris.params = p;
    vec![
        Box::new(harris),
        Box::new(PyrLk::new(p)),
        Box::new(PyrLk::klt(p)),
        Box::new(Ecc {
            params: e,
            check: p,
            lens: None,
        }),
        Box::new(LkEcc {
            lk: PyrLk::new(p),
            params: e,
        }),
    ]
}

/// Parameters out of their ranges are refused by name before OpenCV sees them. Before the
/// checks an infinite `min_distance_px` crashed the process in `goodFeaturesToTrack`, an
/// infinite ECC pre-filter exhausted the memory, `lk_max_iterations = 0` gave the identity at
/// quality 255 for this 6 px shift, and a NaN `max_residual_px` accepted every fit.
#[test]
fn parameters_out_of_range_are_refused_by_name() {
    let (prev, curr) = pair(rot(0.0, 1.0), [6.0, -4.0]);
    type Set = fn(&mut FeatureParams);
    let bad: [(&str, Set); 16] = [
        ("min_distance_px", |p| p.min_distance_px = f64::INFINITY),
        ("lk_max_iterations", |p| p.lk_max_iterations = 0),
        ("max_residual_px", |p| p.max_residual_px = f64::NAN),
        ("max_corner_sigma_px", |p| p.max_corner_sigma_px = f64::NAN),
        ("quality_level", |p| p.quality_level = 0.0),
        ("lk_window_px", |p| p.lk_window_px = 2),
        ("lk_levels", |p| p.lk_levels = 1_000_000_000),
        ("max_corners", |p| p.max_corners = 5),
        ("min_inliers", |p| p.min_inliers = 2),
        ("max_fb_error_px", |p| p.max_fb_error_px = f32::NAN),
        ("ransac_threshold_px", |p| p.ransac_threshold_px = f64::NAN),
        ("min_inlier_ratio", |p| p.min_inlier_ratio = 1.5),
        ("lk_levels_with_prior", |p| p.lk_levels_with_prior = 5),
        ("lk_epsilon_px", |p| p.lk_epsilon_px = f64::NAN),
        ("rematch_gap_gray", |p| p.rematch_gap_gray = f64::NAN),
        ("rematch_gap_gray", |p| p.rematch_gap_gray = -1.0),
    ];
    for (name, set) in bad {
        let mut p = FeatureParams::default();
        set(&mut p);
        for mut est in with_params(p, EccParams::default()) {
            match est.estimate(&prev, &curr) {
                Err(EstimateError::BadParameter(b)) => assert_eq!(b.name, name, "{}", est.name()),
                other => panic!("{} with bad {name}: {other:?}", est.name()),
            }
        }
    }
    type SetEcc = fn(&mut EccParams);
    let bad_ecc: [(&str, SetEcc); 5] = [
        ("ecc_gauss_filter_px", |e| e.gauss_filter_px = i32::MAX),
        ("ecc_gauss_filter_px", |e| e.gauss_filter_px = 4),
        ("ecc_max_iterations", |e| e.max_iterations = 0),
        ("ecc_epsilon", |e| e.epsilon = f64::NAN),
        ("ecc_min_std_gray", |e| e.min_std_gray = -1.0),
    ];
    for (name, set) in bad_ecc {
        let mut e = EccParams::default();
        set(&mut e);
        for mut est in with_params(FeatureParams::default(), e).into_iter().skip(3) {
            match est.estimate(&prev, &curr) {
                Err(EstimateError::BadParameter(b)) => assert_eq!(b.name, name, "{}", est.name()),
                other => panic!("{} with bad {name}: {other:?}", est.name()),
            }
        }
    }
}

/// The ranges' edges estimate: no limits (infinite thresholds), one iteration, no pyramid.
#[test]
fn parameters_at_the_edges_of_their_ranges_estimate() {
    let (prev, curr) = pair(rot(0.0, 1.0), [1.5, -1.0]);
    let p = FeatureParams {
        max_residual_px: f64::INFINITY,
        max_corner_sigma_px: f64::INFINITY,
        max_fb_error_px: f32::INFINITY,
        lk_levels: 0,
        lk_levels_with_prior: 0,
        min_distance_px: 0.0,
        lk_epsilon_px: 0.0,
        ..FeatureParams::default()
    };
    for mut est in with_params(p, EccParams::default()).into_iter().skip(1) {
        let e = est.estimate(&prev, &curr).unwrap();
        let (_, eb) = errors(&e, &rot(0.0, 1.0), &[1.5, -1.0]);
        assert!(eb < 0.1, "{}: b off by {eb}", est.name());
    }
}

/// A section of ground that turns into a bright, faint expanse ("sky", a roof, a field in sun)
/// past a line, moved by `b` (px): `curr(p + b) = prev(p)`.
fn skyline(b: [f64; 2]) -> GrayImage {
    let tex = Texture::procedural(3);
    let scale = 0.02;
    let c = (f64::from(S) - 1.0) / 2.0;
    let mut img = GrayImage::new(S, S);
    for (k, px) in img.data.iter_mut().enumerate() {
        let (u, v) = (
            (k % S as usize) as f64 - c - b[0],
            (k / S as usize) as f64 - c - b[1],
        );
        let t = f64::from(tex.sample(u * scale + 7.0, v * scale + 3.0, scale));
        // A smooth edge 8 px wide at v = -30: a step would not move by a fraction of a pixel.
        let w = ((-30.0 - v) / 8.0 + 0.5).clamp(0.0, 1.0);
        let w = w * w * (3.0 - 2.0 * w);
        let value = t + w * (0.8 + 0.1 * t - t);
        *px = (value * 255.0).round().clamp(0.0, 255.0) as u8;
    }
    img
}

/// When the motion brings other ground into view, each frame's own normalisation gives the same
/// ground other gray levels, which biases Lucas-Kanade; `rematch_gap_gray` carries the second
/// frame onto the first's gray levels and tracks again.
#[test]
fn a_change_of_the_views_content_is_tracked_at_matched_gray_levels() {
    let identity = rot(0.0, 1.0);
    let mut worst = [0.0f64; 2];
    for (k, b) in [[2.0, 24.3], [-1.5, 20.6], [0.7, -22.2], [3.1, -18.4]]
        .iter()
        .enumerate()
    {
        let (prev, curr) = (skyline([0.0, 0.0]), skyline(*b));
        for (i, gap) in [f64::INFINITY, 2.0].into_iter().enumerate() {
            let p = FeatureParams {
                rematch_gap_gray: gap,
                ..FeatureParams::default()
            };
            let e = PyrLk::klt(p)
                .estimate(&prev, &curr)
                .unwrap_or_else(|e| panic!("{k}: {e}"));
            let (_, db) = errors(&e, &identity, b);
            worst[i] = worst[i].max(db);
        }
    }
    // Measured: 0.084 px with the frames' own normalisations, 0.019 matched.
    let [own, matched] = worst;
    assert!(matched < 0.03, "{worst:?}");
    assert!(own > 2.0 * matched, "{worst:?}");
}
