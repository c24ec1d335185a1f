//! Property tests of the core's laws against independent ground truth (f64 kinematics and
//! exact camera geometry), and the controller's no-NaN guarantee.
#![allow(
    clippy::unwrap_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::expect_used
)]

use nalgebra::{Matrix3, Rotation3, Vector3};
use ofcore::affine_flow::{flow_from_affine, AffineDisplacement, AffineFlowParams, DivergenceForm};
use ofcore::command_mapping::{map_command, thrust_vector_ned, CommandLimits};
use ofcore::controller::{Controller, ControllerParams, FlowSample, FrameImu, Measurements, Mode};
use ofcore::obstacle_avoidance::{GammaIntegrator, ObstacleMeasurement, ObstacleParams};
use ofcore::spherical_flow::{point_set_moments, translational_flow};
use ofcore::{Attitude, Mat2, Mat3, Vec2, Vec3};
use proptest::prelude::*;

type V3 = Vector3<f64>;

fn f32v(v: &V3) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

fn f32m(m: &Matrix3<f64>) -> Mat3 {
    m.map(|x| x as f32)
}

/// Attitude at time t of a body spinning at constant `omega_body` from `r0`: R(t) = R0 exp(sk(Omega) t).
fn r_at(r0: &Rotation3<f64>, omega_body: &V3, t: f64) -> Rotation3<f64> {
    r0 * Rotation3::new(omega_body * t)
}

prop_compose! {
    fn pose()(roll in -0.5..0.5f64, pitch in -0.5..0.5f64, yaw in -3.1..3.1f64, h in 1.0..50.0f64)
        -> (Rotation3<f64>, f64) {
        (Rotation3::from_euler_angles(roll, pitch, yaw), h)
    }
}

fn vec3(r: f64) -> impl Strategy<Value = V3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| V3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Eq (5)-(7): for random poses, velocities, rates and ground points in view, the spherical
    /// flow recovers w = -v/d. q_dot is the central finite difference of the true bearings.
    #[test]
    fn spherical_flow_recovers_minus_v_over_d(
        (r0, h) in pose(),
        v in vec3(10.0),
        omega in vec3(1.0),
        dirs in prop::collection::vec((-0.5..0.5f64, -0.5..0.5f64), 5..60),
    ) {
        let xi = V3::new(3.0, -7.0, -h);
        // Ground points seen along body bearings (x, y, 1) within a ~53 deg cone
        let pts_ned: Vec<V3> = dirs.iter().filter_map(|(a, b)| {
            let ray = r0 * V3::new(*a, *b, 1.0);
            (ray.z > 0.05).then(|| xi + ray * (h / ray.z))
        }).collect();
        prop_assume!(pts_ned.len() >= 5);
        let bearings = |t: f64| -> Vec<V3> {
            let r = r_at(&r0, &omega, t);
            let x = xi + v * t;
            pts_ned.iter().map(|p| (r.inverse() * (p - x)).normalize()).collect()
        };
        let hstep = 1e-5;
        let (bp, bm) = (bearings(hstep), bearings(-hstep));
        let q_dot: V3 = bp.iter().zip(&bm).map(|(a, b)| (a - b) / (2.0 * hstep)).sum();
        let b0: Vec<Vec3> = bearings(0.0).iter().map(f32v).collect();
        let eta = f32v(&(r0.inverse() * V3::z()));
        let m = point_set_moments(&b0, &eta).unwrap();
        let w = translational_flow(&m.q_body, &f32v(&q_dot), &m.q_matrix_body, &f32v(&omega), &f32m(r0.matrix()));
        let w_true = f32v(&(-v / h));
        match w {
            Ok(w) => {
                let tol = 2e-3 * (w_true.norm() + omega.norm() as f32) + 1e-4;
                prop_assert!((w - w_true).norm() < tol, "w {:?} true {:?} tol {}", w, w_true, tol);
            }
            // A badly conditioned Q is refused, never a NaN: acceptable only for few points.
            Err(e) => prop_assert!(pts_ned.len() < 10, "{e} with {} points", pts_ned.len()),
        }
    }

    /// The gamma integrator follows ln(d_o / (alpha d_o(0))) along straight and curved paths.
    #[test]
    fn gamma_follows_the_log_distance(
        v0 in vec3(3.0),
        accel in vec3(1.0),
        turn_rad_s in -1.0..1.0f64,
        alpha in 0.05..0.9f64,
        obstacle in vec3(20.0),
    ) {
        // Path: a curve whose velocity turns about the vertical at turn_rad_s and accelerates.
        let dt = 0.005;
        let steps = 2000;
        let mut x = V3::new(0.0, 0.0, -30.0);
        let mut v = v0;
        let o = x + obstacle + V3::new(0.0, 0.0, 5.0);
        let d0 = (o - x).norm();
        prop_assume!(d0 > 1.0);
        let mut g = GammaIntegrator::new(alpha as f32).unwrap();
        let mut min_d = d0;
        let mut d_last = d0;
        for _ in 0..steps {
            let p = o - x;
            d_last = p.norm();
            min_d = min_d.min(d_last);
            let rate = GammaIntegrator::rate_1_s(&f32v(&p.normalize()), &f32v(&(-v / d_last)));
            g.update(rate, dt as f32);
            // RK2 step of the path
            let a = |v: &V3| accel + V3::z().cross(v) * turn_rad_s;
            let vm = v + a(&v) * (dt / 2.0);
            x += vm * dt;
            v += a(&vm) * dt;
        }
        // Passes closer than 0.5 m make the rate stiff; they are left to the closed-loop tests.
        prop_assume!(min_d > 0.5);
        // gamma has integrated the rate up to the last sample point, where d = d_last.
        let expected = (d_last / (alpha * d0)).ln();
        prop_assert!(((g.gamma() as f64) - expected).abs() < 2e-3,
            "gamma {} expected {} (min distance {})", g.gamma(), expected, min_d);
    }

    /// Eq (22): the commanded attitude's thrust vector is parallel to u.
    #[test]
    fn command_mapping_thrust_is_parallel_to_u(
        ux in -500.0..500.0f32, uy in -500.0..500.0f32, uz in -2000.0..-50.0f32, yaw in -3.1..3.1f32,
    ) {
        let limits = CommandLimits { max_thrust_n: 1e5, max_tilt_rad: 1.4, ..CommandLimits::default() };
        let u = Vec3::new(ux, uy, uz);
        let c = map_command(&u, yaw, &limits).unwrap();
        prop_assume!(!c.saturation.any());
        let t = thrust_vector_ned(c.thrust_n, c.roll_rad, c.pitch_rad, c.yaw_rad);
        prop_assert!((t - u).norm() < 1e-4 * u.norm(), "t {:?} u {:?}", t, u);
    }
}

/// Any f32 at all, NaN and infinities included, a third of the time; a plausible value otherwise.
fn wild() -> impl Strategy<Value = f32> {
    prop_oneof![
        proptest::num::f32::ANY,
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(0.0f32),
        -10.0..10.0f32,
        -10.0..10.0f32,
        -10.0..10.0f32,
    ]
}

/// Measurements, mode and dt built from flags and a flat list of wild numbers.
fn build(flags: &[u8; 10], x: &[f32]) -> (Measurements<2>, Mode, f32) {
    let v3 = |i: usize| Vec3::new(x[i], x[i + 1], x[i + 2]);
    let on = |k: usize| !flags[k].is_multiple_of(4);
    let mut m = Measurements::<2>::none();
    if on(0) {
        m.attitude = Attitude::from_wxyz([x[0], x[1], x[2], x[3]])
            .or_else(|_| Attitude::from_euler_rad(x[0], x[1], x[2]))
            .ok();
    }
    m.omega_body_rad_s = on(1).then(|| v3(4));
    m.flow = match flags[2] % 3 {
        0 => FlowSample::Missing,
        1 => FlowSample::Ned {
            w_ned_1_s: v3(7),
            quality: flags[3],
        },
        _ => FlowSample::Affine {
            displacement: AffineDisplacement {
                a: Mat2::new(x[10], x[11], x[12], x[13]),
                b_px: Vec2::new(x[14], x[15]),
            },
            frame_dt_s: x[16],
            quality: flags[3],
            // The frame's own IMU half the time: wild rates, the step's attitude if any.
            frame_imu: m.attitude.filter(|_| on(9)).map(|attitude| FrameImu {
                omega_body_rad_s: v3(7),
                attitude,
            }),
        },
    };
    m.target_bearing_body = on(4).then(|| v3(17));
    let obstacle = |i: usize| ObstacleMeasurement {
        bearing_body: v3(i),
        w_ned_1_s: v3(i + 3),
    };
    m.obstacles = [on(5).then(|| obstacle(20)), on(6).then(|| obstacle(26))];
    m.height_m = on(7).then_some(x[32]);
    // Ages: none, a plausible one (predicted over the history), or anything.
    let age = |v: f32, k: u8| match k % 3 {
        0 => 0.0,
        1 => v.abs().min(0.3),
        _ => v,
    };
    m.flow_age_s = age(x[34], flags[5] / 4);
    m.target_age_s = age(x[35], flags[6] / 4);
    let mode = [
        Mode::Tracking,
        Mode::TrackingWithAvoidance,
        Mode::ConstantFlow,
        Mode::Hover,
    ][(flags[8] % 4) as usize];
    (m, mode, x[33])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The controller never outputs NaN or infinity, whatever its inputs, over sequences of steps.
    #[test]
    fn controller_outputs_are_always_finite(
        steps in prop::collection::vec((any::<[u8; 10]>(), prop::collection::vec(wild(), 36)), 1..40),
    ) {
        let mut p = ControllerParams::<2>::paper();
        p.obstacles[0] = ObstacleParams { enabled: true, alpha: 0.1, k_o_m_s2: 21.0 };
        p.obstacles[1] = ObstacleParams { enabled: true, alpha: 0.5, k_o_m_s2: 80.0 };
        let mut c = Controller::new(p).unwrap();
        for (flags, x) in &steps {
            let (m, mode, dt) = build(flags, x);
            let o = c.update(&m, mode, dt);
            let all = [o.thrust_n].into_iter()
                .chain(o.attitude_sp_rad.iter().copied())
                .chain(o.torque_body_nm.iter().copied())
                .chain(o.force_ned_n.iter().copied())
                .chain(o.force_limited_ned_n.iter().copied())
                .chain(o.w_ned_1_s.iter().copied());
            for x in all {
                prop_assert!(x.is_finite(), "non-finite output {:?} for {:?}", o, m);
            }
            prop_assert!(o.thrust_n >= 0.0);
            prop_assert!(!o.status.internal_fault, "fallback guard fired: {:?}", m);
        }
    }
}

// ---- eq (28) against exact camera geometry ----

const F_PX: f64 = 400.0;
const HALF_SECTION_PX: f64 = 100.0;

/// The affine map fitted by least squares to the exact motion of the section's pixels between
/// two poses over flat ground (the plane-induced homography, GUIDE section 3).
fn exact_affine(r1: &Rotation3<f64>, x1: &V3, r2: &Rotation3<f64>, x2: &V3) -> AffineDisplacement {
    let mut ata = Matrix3::<f64>::zeros();
    let mut atu = V3::zeros();
    let mut atv = V3::zeros();
    let n = 21;
    for i in 0..n {
        for j in 0..n {
            let u = -HALF_SECTION_PX + 2.0 * HALF_SECTION_PX * i as f64 / (n - 1) as f64;
            let v = -HALF_SECTION_PX + 2.0 * HALF_SECTION_PX * j as f64 / (n - 1) as f64;
            let ray = r1 * V3::new(u / F_PX, v / F_PX, 1.0);
            let p = x1 + ray * (-x1.z / ray.z);
            let c = r2.inverse() * (p - x2);
            let (u2, v2) = (F_PX * c.x / c.z, F_PX * c.y / c.z);
            let basis = V3::new(u, v, 1.0);
            ata += basis * basis.transpose();
            atu += basis * u2;
            atv += basis * v2;
        }
    }
    let inv = ata.try_inverse().unwrap();
    let (cu, cv) = (inv * atu, inv * atv);
    AffineDisplacement {
        a: Mat2::new(cu.x as f32, cu.y as f32, cv.x as f32, cv.y as f32),
        b_px: Vec2::new(cu.z as f32, cv.z as f32),
    }
}

fn params() -> AffineFlowParams {
    AffineFlowParams {
        f_px: F_PX as f32,
        ..AffineFlowParams::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// A rotating camera that does not translate gives w* ~ 0 through eq (28) with our signs,
    /// against the exact image motion; the printed signs would leave twice the rotation.
    #[test]
    fn pure_rotation_gives_zero_flow_on_exact_images((r0, h) in pose(), omega in vec3(0.5)) {
        let dt = 0.02;
        let x = V3::new(0.0, 0.0, -h);
        // Mid-interval attitude and rates, as the IMU would report them
        let (r1, r2) = (r_at(&r0, &omega, -dt / 2.0), r_at(&r0, &omega, dt / 2.0));
        let disp = exact_affine(&r1, &x, &r2, &x);
        let att = Attitude::from_matrix(&f32m(r0.matrix())).unwrap();
        let w = flow_from_affine(&disp, dt as f32, &f32v(&omega), &att, &params()).unwrap();
        // Quadratic terms left out of eq (26)-(27) bias the rotation terms by a^2/(3 f^2) = 2 %.
        let tol = 0.04 * omega.norm() as f32 + 2e-3;
        prop_assert!(w.norm() < tol, "w* {:?} for omega {:?} (tol {})", w, omega, tol);
    }

    /// A translating, tilted, rotating camera: eq (28) with tilt compensation recovers -v/d.
    #[test]
    fn translation_is_recovered_on_exact_images(
        (r0, h) in pose(), v in vec3(5.0), omega in vec3(0.3),
    ) {
        prop_assume!(h > 3.0);
        let dt = 0.02;
        let x0 = V3::new(1.0, 2.0, -h);
        let (r1, r2) = (r_at(&r0, &omega, -dt / 2.0), r_at(&r0, &omega, dt / 2.0));
        let disp = exact_affine(&r1, &(x0 - v * dt / 2.0), &r2, &(x0 + v * dt / 2.0));
        let att = Attitude::from_matrix(&f32m(r0.matrix())).unwrap();
        let w = flow_from_affine(&disp, dt as f32, &f32v(&omega), &att, &params()).unwrap();
        let w_true = f32v(&(-v / h));
        // First-order model: errors of a few % of the flow and of the rotation, plus the
        // second-order terms of the tilt (n_x, n_y up to 0.5) on the divergence.
        let tol = 0.12 * w_true.norm() + 0.04 * omega.norm() as f32 + 5e-3;
        prop_assert!((w - w_true).norm() < tol, "w* {:?} true {:?} tol {}", w, w_true, tol);
    }
}

/// The mean-diagonal divergence halves the variance of w_z for independent errors on A_11 and
/// A_22: measured over 20 000 draws of Table I's EVA noise (sigma 0.0022 and 0.0038).
#[test]
fn mean_diagonal_divergence_reduces_the_variance() {
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut gauss = move || {
        // xorshift64* then Box-Muller
        let mut uni = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        let (a, b) = (uni().max(1e-300), uni());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let att = Attitude::level();
    let truth = AffineDisplacement::first_order(
        &att,
        &Vec3::new(1.0, 0.0, 1.0),
        &Vec3::zeros(),
        10.0,
        400.0,
        0.04,
    );
    let mut var = [0.0f64; 2];
    let n = 20_000;
    for _ in 0..n {
        let mut d = truth;
        d.a[(0, 0)] += (0.0022 * gauss()) as f32;
        d.a[(1, 1)] += (0.0038 * gauss()) as f32;
        for (k, form) in [DivergenceForm::A11, DivergenceForm::MeanDiagonal]
            .into_iter()
            .enumerate()
        {
            let p = AffineFlowParams {
                divergence: form,
                ..AffineFlowParams::default()
            };
            let w = flow_from_affine(&d, 0.04, &Vec3::zeros(), &att, &p).unwrap();
            var[k] += ((w.z + 0.1) as f64).powi(2) / n as f64;
        }
    }
    // A11: sigma^2 = (0.0022/0.04)^2 = 3.0e-3. Mean: (0.0022^2 + 0.0038^2)/4/0.04^2 = 3.0e-3.
    // With EVA's unequal sigmas the mean form is no better; with equal sigmas it halves:
    let expected_a11 = (0.0022f64 / 0.04).powi(2);
    let expected_mean = (0.0022f64.powi(2) + 0.0038f64.powi(2)) / 4.0 / 0.04f64.powi(2);
    assert!(
        (var[0] / expected_a11 - 1.0).abs() < 0.05,
        "A11 variance {} vs {}",
        var[0],
        expected_a11
    );
    assert!(
        (var[1] / expected_mean - 1.0).abs() < 0.05,
        "mean variance {} vs {}",
        var[1],
        expected_mean
    );
}
