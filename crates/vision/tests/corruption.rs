//! The corruption suite (`ofvision::corrupt`) on the procedural ground: what each estimator
//! handles, and that its quality warns when it does not.
//!
//! * Every estimator: no estimate more than 1 px off (at a corner of the section) carries a
//!   quality above 50; unrelated frames are never accepted with a quality above 50. Past the
//!   suite's levels (`levels_beyond`) the same, most pairs refused. On repetitive ground, the
//!   same: refused without a prior, measured from one.
//! * `lk` and `klt` (the default): motion up to 40 px a frame tracked with no pair refused and
//!   the standard deviation of `b` at most 0.02 px; a 20 % brightness step biases `b` by at
//!   most 0.05 px.
//! * The refusals say what failed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use ofsim::render::Texture;
use ofvision::corrupt::{
    levels_beyond, prior_off, score, score_with, suite, suite_at, summarise, Case, Class, Outcome,
    Repetitive, Source,
};
use ofvision::EstimatorKind;
use std::sync::OnceLock;

/// The procedural ground, 5 cm a pixel, around `(x0, y0)` m.
struct Ground(Texture, f64, f64);

impl Source for Ground {
    fn at(&self, x: f64, y: f64) -> f64 {
        let s = 0.05;
        f64::from(self.0.sample(x * s + self.1, y * s + self.2, s)) * 255.0
    }
}

fn cases() -> &'static [Case] {
    static CASES: OnceLock<Vec<Case>> = OnceLock::new();
    CASES.get_or_init(|| {
        let source = Ground(Texture::procedural(5), 7.0, 3.0);
        let other = Ground(Texture::procedural(6), 300.0, -200.0);
        suite(&source, &other, 200, 10, 1).unwrap()
    })
}

fn outcomes(kind: EstimatorKind) -> Vec<Outcome> {
    score(cases(), &mut || kind.build()).unwrap()
}

#[test]
fn no_estimate_more_than_a_pixel_off_carries_a_quality_above_50() {
    for kind in EstimatorKind::ALL {
        for o in outcomes(kind) {
            if let (Ok(q), Some(err)) = (&o.verdict, o.error_px) {
                assert!(
                    err <= 1.0 || *q <= 50,
                    "{kind}: {} {}: {err:.2} px off at quality {q}",
                    o.class.name(),
                    o.level
                );
            }
        }
    }
}

/// Past the suite's levels (shifts to 150 px, rotations to 180 deg, 90 % occluded, ...):
/// what an estimator gets wrong it refuses or flags, as within them.
#[test]
fn past_the_suite_no_estimate_more_than_a_pixel_off_carries_a_quality_above_50() {
    let source = Ground(Texture::procedural(5), 7.0, 3.0);
    let far = Ground(Texture::procedural(5), 27.0, -12.0);
    let cases = suite_at(&source, &far, 200, 4, 2, levels_beyond).unwrap();
    for kind in EstimatorKind::ALL {
        let mut refused = 0;
        for o in score(&cases, &mut || kind.build()).unwrap() {
            match (&o.verdict, o.error_px) {
                (Ok(q), Some(err)) => assert!(
                    err <= 1.0 || *q <= 50,
                    "{kind}: {} {}: {err:.2} px off at quality {q}",
                    o.class.name(),
                    o.level
                ),
                _ => refused += 1,
            }
        }
        // Most of these pairs are past what any estimator can do.
        assert!(refused * 2 > cases.len(), "{kind}: {refused} refused");
    }
}

/// On repetitive ground a shift past half the period aliases: without a prior every estimator
/// refuses (the motion is ambiguous within the 50 px it could be); from a prior 3 px off the
/// motion (a gyro prior) `lk` and `klt` measure the shifts, to 50 px, right.
#[test]
fn repetitive_ground_is_refused_without_a_prior_and_measured_from_one() {
    // Repeats itself 22.6 px away.
    let source = Repetitive {
        period_px: 32.0,
        share: 0.02,
        ground: Ground(Texture::procedural(5), 7.0, 3.0),
    };
    let far = Ground(Texture::procedural(5), 27.0, -12.0);
    let cases = suite(&source, &far, 200, 3, 3).unwrap();
    let off = |c: &Case| prior_off(c, 2.1, -2.1);
    let no_confident_error = |kind: EstimatorKind, outcomes: &[Outcome]| {
        for o in outcomes {
            if let (Ok(q), Some(err)) = (&o.verdict, o.error_px) {
                assert!(err <= 1.0 || *q <= 50, "{kind}: {o:?}");
            }
        }
    };
    for kind in EstimatorKind::ALL {
        let alone = score(&cases, &mut || kind.build()).unwrap();
        no_confident_error(kind, &alone);
        let accepted = alone.iter().filter(|o| o.verdict.is_ok()).count();
        assert!(accepted * 20 <= cases.len(), "{kind}: {accepted} accepted");
        // The trackers' and the dense fit's refusals name the repeat (harris-rigid's own
        // matching already fails: its matches are ambiguous).
        let named = alone.iter().any(|o| {
            o.verdict
                .as_ref()
                .is_err_and(|e| e.contains("repeats itself"))
        });
        assert!(named || kind == EstimatorKind::HarrisRigid, "{kind}");
    }
    for kind in [EstimatorKind::Lk, EstimatorKind::Klt] {
        let primed = score_with(&cases, &mut || kind.build(), &off).unwrap();
        // The shifts, which alias without the prior (blurred and turned pairs of this smooth
        // pattern are measured up to 1.8 px off at a corner, with qualities to 66: its A).
        let shifts: Vec<Outcome> = primed
            .into_iter()
            .filter(|o| o.class == Class::Shift)
            .collect();
        no_confident_error(kind, &shifts);
        let measured = shifts.iter().filter(|o| o.verdict.is_ok()).count();
        assert!(
            measured * 10 >= shifts.len() * 9,
            "{kind}: {measured} of {}",
            shifts.len()
        );
    }
}

#[test]
fn lk_and_klt_track_40_px_to_two_hundredths_and_ignore_an_exposure_step() {
    for kind in [EstimatorKind::Lk, EstimatorKind::Klt] {
        let rows = summarise(&outcomes(kind));
        for r in &rows {
            match r.class {
                Class::Shift if r.level <= 40.0 => {
                    assert_eq!(r.refused, 0, "{kind}: shift {} px: {r:?}", r.level);
                    let std = r.b_std_px.unwrap();
                    assert!(std <= 0.02, "{kind}: shift {} px: std b {std:.4}", r.level);
                }
                Class::Brightness => {
                    assert_eq!(r.refused, 0, "{kind}: gain {}: {r:?}", r.level);
                    let bias = r.b_bias_px.unwrap();
                    assert!(
                        bias.abs() <= 0.05,
                        "{kind}: gain {}: bias {bias:.4}",
                        r.level
                    );
                }
                _ => {}
            }
        }
    }
}

/// The promise above is the estimator's, not one draw's: on six other grounds (procedural
/// textures of other seeds) and draws of the pairs, `klt` tracks every shift up to 40 px with
/// the standard deviation of `b` at most 0.02 px, and an exposure step biases `b` by at most
/// 0.05 px. (Without `rematch_gap_gray`, the default before, its std at 30-40 px was
/// 0.018-0.038 px on these draws: each frame's own normalisation gave the ground the two
/// frames share other gray levels.)
#[test]
fn on_other_ground_and_draws_klt_tracks_40_px_to_two_hundredths() {
    fn shifts_and_steps(class: Class) -> &'static [f64] {
        match class {
            Class::Shift => &[0.5, 5.0, 10.0, 20.0, 30.0, 40.0],
            Class::Brightness => &[0.8, 1.2],
            _ => &[],
        }
    }
    for (seed, ground) in [(2u64, 11u64), (3, 21), (4, 31), (5, 41), (6, 51), (7, 61)] {
        let source = Ground(Texture::procedural(ground), 7.0, 3.0);
        let other = Ground(Texture::procedural(ground + 1), 300.0, -200.0);
        let cases = suite_at(&source, &other, 200, 24, seed, shifts_and_steps).unwrap();
        let rows = summarise(&score(&cases, &mut || EstimatorKind::Klt.build()).unwrap());
        let rows: Vec<_> = rows.iter().filter(|r| r.pairs > 0).collect();
        assert_eq!(
            rows.len(),
            8,
            "ground {ground}, draw {seed}: every level measured"
        );
        for r in rows {
            let at = format!(
                "ground {ground}, draw {seed}: {} {}",
                r.class.name(),
                r.level
            );
            assert_eq!(r.refused, 0, "{at}: {r:?}");
            let (std, bias) = (r.b_std_px.unwrap(), r.b_bias_px.unwrap());
            match r.class {
                Class::Shift => assert!(std <= 0.02, "{at}: std b {std:.4}"),
                _ => assert!(bias.abs() <= 0.05, "{at}: bias b {bias:.4}"),
            }
        }
    }
}

#[test]
fn refusals_say_what_failed() {
    let unrelated: Vec<Outcome> = outcomes(EstimatorKind::Lk)
        .into_iter()
        .filter(|o| o.class == Class::Unrelated)
        .collect();
    assert!(!unrelated.is_empty());
    for o in unrelated {
        let why = o.verdict.expect_err("unrelated frames accepted");
        assert!(
            why.contains("forward-backward")
                || why.contains("fit one affine motion")
                || why.contains("corners"),
            "{why}"
        );
        assert!(!why.contains("textureless"), "{why}");
    }
}

/// Outdoor corruptions beyond the suite's classes (`ofvision::outdoor`: motion blur, a tone
/// curve, clipped exposure, JPEG, vignetting, dead pixels, low light, a cloud's shadow, several
/// at once), without a prior and from one 3 px off: no estimate more than 1 px off carries a
/// quality above 50, and `klt` measures every pair of all but the two longer motion blurs within
/// 1 px.
#[test]
fn outdoor_corruptions_are_measured_or_flagged() {
    use ofvision::outdoor::{outdoor, Outdoor};
    use rand::SeedableRng;
    let source = Ground(Texture::procedural(5), 7.0, 3.0);
    let far = Ground(Texture::procedural(6), 300.0, -200.0);
    let shifts = |class: Class| -> &'static [f64] {
        match class {
            Class::Shift => &[3.0, 20.0],
            _ => &[],
        }
    };
    let base = suite_at(&source, &far, 200, 3, 3, shifts).unwrap();
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    for corruption in Outdoor::ALL {
        let cases: Vec<Case> = base
            .iter()
            .map(|c| outdoor(c, corruption, &mut r).unwrap())
            .collect();
        let long_blur = matches!(corruption, Outdoor::MotionBlur(l) if l > 4);
        for kind in EstimatorKind::ALL {
            for off in [None, Some(3.0)] {
                let prior = |c: &Case| off.and_then(|d| prior_off(c, d, 0.0));
                for o in score_with(&cases, &mut || kind.build(), &prior).unwrap() {
                    let name = corruption.name();
                    match (&o.verdict, o.error_px) {
                        (Ok(q), err) => {
                            let err = err.unwrap_or(f64::INFINITY);
                            assert!(err <= 1.0 || *q <= 50, "{kind} {name}: {err:.2} px at {q}");
                            let measured = kind != EstimatorKind::Klt || long_blur || err <= 1.0;
                            assert!(measured, "klt {name}: {err:.2} px");
                        }
                        (Err(e), _) => assert!(
                            kind != EstimatorKind::Klt || long_blur,
                            "klt refused {name}: {e}"
                        ),
                    }
                }
            }
        }
    }
}

/// Streaks radiating from a point beyond the section (a flower in macro, furrows converging
/// on a horizon), with a little round texture along them: every window is an edge of nearly
/// one orientation.
struct Streaks;

impl Source for Streaks {
    fn at(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x + 420.0, y + 300.0);
        let theta = dy.atan2(dx);
        let r = (dx * dx + dy * dy).sqrt();
        128.0 + 70.0 * (30.0 * theta).sin() * (0.95 + 0.05 * (r / 9.0).sin())
    }
}

/// On streaks of one orientation the tracks slide along them the same way under a scale or a
/// turn, which the fit's residual does not see: the quality counts the aperture and the check
/// that undoes the deformation, so that no estimate more than 1 px off carries a quality above
/// 50 there either.
#[test]
fn on_streaks_no_estimate_more_than_a_pixel_off_carries_a_quality_above_50() {
    let other = Ground(Texture::procedural(6), 300.0, -200.0);
    let cases: Vec<Case> = suite(&Streaks, &other, 200, 6, 3)
        .unwrap()
        .into_iter()
        .filter(|c| matches!(c.class, Class::Scale | Class::Rotation | Class::Shift))
        .collect();
    let mut worst_quality = 0u8;
    for kind in [EstimatorKind::Lk, EstimatorKind::Klt] {
        for o in score(&cases, &mut || kind.build()).unwrap() {
            if let (Ok(q), Some(err)) = (&o.verdict, o.error_px) {
                if err > 1.0 {
                    worst_quality = worst_quality.max(*q);
                }
                assert!(
                    err <= 1.0 || *q <= 50,
                    "{kind}: {} {}: {err:.2} px off at quality {q}",
                    o.class.name(),
                    o.level
                );
            }
        }
    }
    // Without the aperture and the check: 1.06 px off at quality 61 (lk, a 0.5 px shift).
    eprintln!("the highest quality over 1 px off: {worst_quality}");
}

/// A section side or a count the suite cannot draw is refused before anything is drawn (a side
/// of 100 000 px is 10 GB a section; under 32 px no estimator reads it).
#[test]
fn a_side_or_count_out_of_range_is_refused_by_name() {
    use ofvision::corrupt::CorruptError;
    let source = Ground(Texture::procedural(5), 7.0, 3.0);
    for (side, per_level, name) in [
        (0, 1, "side"),
        (31, 1, "side"),
        (100_000, 1, "side"),
        (200, 0, "per_level"),
        (200, 1_000_000, "per_level"),
    ] {
        match suite(&source, &source, side, per_level, 1) {
            Err(CorruptError::BadParameter(p)) => assert_eq!(p.name, name),
            Err(e) => panic!("{side} {per_level}: {e}"),
            Ok(c) => panic!("{side} {per_level}: {} pairs drawn", c.len()),
        }
    }
}

/// A level whose map has no inverse (a scale of 0, a shift of infinity) has no section: it is
/// refused by name, not drawn as the unmoved section under a truth it does not show.
#[test]
fn a_level_without_a_section_is_refused_by_name() {
    use ofvision::corrupt::CorruptError;
    fn zero_scale(class: Class) -> &'static [f64] {
        if class == Class::Scale {
            &[0.0]
        } else {
            &[]
        }
    }
    fn infinite_shift(class: Class) -> &'static [f64] {
        if class == Class::Shift {
            &[f64::INFINITY]
        } else {
            &[]
        }
    }
    let source = Ground(Texture::procedural(5), 7.0, 3.0);
    for levels in [zero_scale as fn(Class) -> &'static [f64], infinite_shift] {
        match suite_at(&source, &source, 64, 1, 1, levels) {
            Err(CorruptError::BadParameter(p)) => assert_eq!(p.name, "level"),
            Err(e) => panic!("{e}"),
            Ok(c) => panic!("{} pairs drawn", c.len()),
        }
    }
}
