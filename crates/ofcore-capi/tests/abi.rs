//! The C ABI from Rust: every parameter field round-trips Rust -> C -> Rust; every bad-input
//! class (null, misaligned, uninitialised or copied storage, codes that name nothing, bad
//! parameters, bad time steps) gets its documented code and, where a command is due, a finite
//! one. Run with `--features host` (std's panic handler instead of the library's).
#![allow(
    clippy::unwrap_used,
    clippy::indexing_slicing,
    clippy::undocumented_unsafe_blocks
)]

use ofcore::affine_flow::DivergenceForm;
use ofcore::command_mapping::Inversion;
use ofcore::controller::{ControllerParams, IntegralGain};
use ofcore::obstacle_avoidance::ObstacleParams;
use ofcore::Vec3;
use ofcore_capi::*;
use proptest::prelude::*;

type P = ControllerParams<OF_MAX_OBSTACLES>;

/// Every field of the parameters from a stream of numbers and bytes.
fn params_from(f: &[f32], b: &[u8]) -> P {
    let mut f = f.iter().copied();
    let mut b = b.iter().copied();
    let mut x = || f.next().unwrap();
    let mut byte = || b.next().unwrap();
    let mut p = P::paper();
    p.mass_kg = x();
    p.gravity_m_s2 = x();
    p.k_p_m_s = x();
    p.k_i = if byte() % 2 == 0 {
        IntegralGain::Fixed { k_i_1_s: x() }
    } else {
        IntegralGain::FromLineOfSight {
            k_i_prime_1_s: x(),
            min_cos_line_of_sight: x(),
        }
    };
    for o in &mut p.obstacles {
        *o = ObstacleParams {
            enabled: byte() % 2 == 1,
            alpha: x(),
            k_o_m_s2: x(),
        };
    }
    let cf = &mut p.constant_flow;
    (cf.flow_ref_x_1_s, cf.k_i_1_s, cf.max_integral) = (x(), x(), x());
    (cf.height_ref_m, cf.k_h_1_s2, cf.k_v_1_s) = (x(), x(), x());
    let c = &mut p.command;
    (c.max_thrust_n, c.min_thrust_n, c.max_tilt_rad) = (x(), x(), x());
    c.inversion = if byte() % 2 == 0 {
        Inversion::Exact
    } else {
        Inversion::Paper
    };
    p.yaw_sp_rad = x();
    let g = &mut p.attitude_gains;
    g.k1_nm_rad = Vec3::new(x(), x(), x());
    g.k2_s = Vec3::new(x(), x(), x());
    g.max_angle_error_rad = x();
    let a = &mut p.affine;
    a.f_px = x();
    a.divergence = if byte() % 2 == 0 {
        DivergenceForm::A11
    } else {
        DivergenceForm::MeanDiagonal
    };
    a.tilt_compensation = byte() % 2 == 1;
    a.min_cos_tilt = x();
    p.flow_cutoff_hz = x();
    let h = &mut p.hold;
    (h.attitude_s, h.rates_s, h.flow_s, h.target_s, h.obstacle_s) = (x(), x(), x(), x(), x());
    let v = &mut p.validity;
    (v.max_flow_1_s, v.max_rate_rad_s, v.max_height_m, v.max_dt_s) = (x(), x(), x(), x());
    (v.max_flow_innovation_1_s, v.max_gate_reference_age_s) = (x(), x());
    (
        v.min_flow_quality,
        v.gate_reopen_after,
        v.max_identical_flow_samples,
    ) = (byte(), byte(), byte());
    let n = &mut p.no_flow;
    (
        n.climb_m_s2,
        n.climb_s,
        n.hold_below_m,
        n.from_target_below_m,
    ) = (x(), x(), x(), x());
    let t = &mut p.target_search;
    (t.climb_flow_1_s, t.climb_s) = (x(), x());
    let o = &mut p.flow_bias;
    (o.omega_rad_s, o.damping, o.max_bias_1_s) = (x(), x(), x());
    (
        o.min_cos_line_of_sight,
        o.max_innovation_rad,
        o.max_correction_dt_s,
    ) = (x(), x(), x());
    let d = &mut p.delay;
    (d.max_age_s, d.max_gain_age) = (x(), x());
    let k = &mut d.inverse_distance;
    (k.memory_s, k.prior_weight_m2_s2, k.max_1_m) = (x(), x(), x());
    p
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn every_field_round_trips_rust_c_rust(
        f in prop::collection::vec(any::<f32>(), 120),
        b in prop::collection::vec(any::<u8>(), 40),
    ) {
        let p = params_from(&f, &b);
        let c = OfParams::from(&p);
        let back = P::try_from(&c).unwrap();
        // Debug prints every f32 to round-trip (and -0.0 apart from 0.0).
        prop_assert_eq!(format!("{back:?}"), format!("{p:?}"));
        // And the check through C agrees with Rust's validation.
        let st = unsafe { of_params_check(&c) };
        prop_assert_eq!(st == OF_OK, p.validate().is_ok());
    }
}

fn paper() -> OfParams {
    let mut p = std::mem::MaybeUninit::<OfParams>::uninit();
    assert_eq!(unsafe { of_params_paper(p.as_mut_ptr()) }, OF_OK);
    unsafe { p.assume_init() }
}

fn none() -> OfMeasurements {
    let mut m = std::mem::MaybeUninit::<OfMeasurements>::uninit();
    assert_eq!(unsafe { of_measurements_none(m.as_mut_ptr()) }, OF_OK);
    unsafe { m.assume_init() }
}

fn init(ctrl: &mut OfController, p: &OfParams) -> OfStatus {
    unsafe { of_controller_init(ctrl, p) }
}

fn storage() -> Box<OfController> {
    Box::new(OfController {
        magic: 0,
        reserved: 0,
        self_addr: 0,
        storage: [0; OF_CONTROLLER_STORAGE_BYTES],
    })
}

fn finite(o: &OfOutput) -> bool {
    let v = |v: &OfVec3| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
    o.thrust_n.is_finite()
        && v(&o.attitude_sp_rad)
        && v(&o.torque_body_nm)
        && v(&o.force_ned_n)
        && v(&o.force_limited_ned_n)
        && v(&o.w_ned_1_s)
}

#[test]
fn bad_parameters_of_every_class_are_refused_at_init() {
    type Break = Box<dyn Fn(&mut OfParams)>;
    let cases: Vec<(&str, Break)> = vec![
        (
            "attitude clip -1",
            Box::new(|p| p.attitude_gains.max_angle_error_rad = -1.0),
        ),
        (
            "attitude clip NaN",
            Box::new(|p| p.attitude_gains.max_angle_error_rad = f32::NAN),
        ),
        ("gravity 1e37", Box::new(|p| p.gravity_m_s2 = 1e37)),
        ("mass 3e38", Box::new(|p| p.mass_kg = 3e38)),
        ("inversion code 7", Box::new(|p| p.command.inversion = 7)),
        ("divergence code 9", Box::new(|p| p.affine.divergence = 9)),
        ("k_I kind 5", Box::new(|p| p.k_i.kind = 5)),
        ("hold NaN", Box::new(|p| p.hold.flow_s = f32::NAN)),
        (
            "alpha 2",
            Box::new(|p| {
                p.obstacles[3].enabled = 1;
                p.obstacles[3].alpha = 2.0;
            }),
        ),
    ];
    for (what, break_it) in &cases {
        let mut p = paper();
        break_it(&mut p);
        let mut c = storage();
        assert_eq!(init(&mut c, &p), OF_ERR_BAD_PARAMS, "{what}");
        // Left uninitialised: every later call refuses it.
        let mut out = OfOutput::default();
        let st =
            unsafe { of_controller_update(&mut *c, &none(), OF_MODE_TRACKING, 0.01, &mut out) };
        assert_eq!(st, OF_ERR_NOT_INITIALISED, "{what}");
    }
}

#[test]
fn bad_inputs_get_their_code_and_a_finite_command() {
    let mut c = storage();
    assert_eq!(init(&mut c, &paper()), OF_OK);
    let mut out = OfOutput::default();
    let mut step = |m: &OfMeasurements, mode: u8, dt: f32, out: &mut OfOutput| unsafe {
        of_controller_update(&mut *c, m, mode, dt, out)
    };
    assert_eq!(step(&none(), OF_MODE_TRACKING, 0.01, &mut out), OF_OK);
    for dt in [0.0, -1.0, f32::NAN, f32::INFINITY, 2.0] {
        out.thrust_n = f32::NAN;
        assert_eq!(
            step(&none(), OF_MODE_TRACKING, dt, &mut out),
            OF_ERR_BAD_INPUT,
            "{dt}"
        );
        assert!(finite(&out) && out.bad_dt == 1, "{dt}");
    }
    for mode in [4u8, 7, 255] {
        out.thrust_n = f32::NAN;
        assert_eq!(step(&none(), mode, 0.01, &mut out), OF_ERR_BAD_INPUT);
        assert!(finite(&out) && out.fallback == OF_FALLBACK_NO_ATTITUDE);
    }
    let mut m = none();
    m.flow_kind = 3;
    assert_eq!(step(&m, OF_MODE_TRACKING, 0.01, &mut out), OF_ERR_BAD_INPUT);
    assert!(finite(&out));
    // Garbage numbers in every field: a finite command.
    let mut m = none();
    m.has_attitude = 9;
    m.q_body_to_ned_wxyz = [f32::NAN, 1e38, -1e38, 0.0];
    m.has_rates = 1;
    m.omega_body_rad_s = OfVec3 {
        x: f32::INFINITY,
        y: 0.0,
        z: 0.0,
    };
    m.flow_kind = OF_FLOW_KIND_AFFINE;
    m.affine_a = [f32::NAN; 4];
    m.frame_dt_s = -1.0;
    m.has_target = 1;
    m.target_bearing_body = OfVec3 {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    m.has_height = 1;
    m.height_m = f32::NEG_INFINITY;
    assert_eq!(
        step(&m, OF_MODE_TRACKING_WITH_AVOIDANCE, 0.01, &mut out),
        OF_OK
    );
    assert!(finite(&out) && out.rejected >= 3);
    // A null measurement: the hover command, and the null code.
    let st = unsafe {
        of_controller_update(&mut *c, std::ptr::null(), OF_MODE_TRACKING, 0.01, &mut out)
    };
    assert_eq!(st, OF_ERR_NULL_POINTER);
    assert!(finite(&out));
    let st = unsafe {
        of_controller_update(
            &mut *c,
            &none(),
            OF_MODE_TRACKING,
            0.01,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(st, OF_ERR_NULL_POINTER);
    // gamma of a slot out of range or unused.
    let mut g = 0.0f32;
    assert_eq!(
        unsafe { of_controller_gamma(&mut *c, 99, &mut g) },
        OF_ERR_BAD_INPUT
    );
    assert_eq!(
        unsafe { of_controller_gamma(&mut *c, 0, &mut g) },
        OF_ERR_BAD_INPUT
    );
}

#[test]
fn storage_that_is_null_misaligned_uninitialised_or_copied_is_refused() {
    let p = paper();
    let mut out = OfOutput::default();
    assert_eq!(
        unsafe { of_controller_init(std::ptr::null_mut(), &p) },
        OF_ERR_NULL_POINTER
    );
    let mut c = storage();
    assert_eq!(
        unsafe { of_controller_init(&mut *c, std::ptr::null()) },
        OF_ERR_NULL_POINTER
    );
    // Misaligned: a block 4 bytes into a bigger buffer.
    let mut raw = vec![0u8; 2 * std::mem::size_of::<OfController>()];
    let base = raw.as_mut_ptr();
    let misaligned = unsafe { base.add(16 - (base as usize % 16) + 4) }.cast::<OfController>();
    assert_eq!(
        unsafe { of_controller_init(misaligned, &p) },
        OF_ERR_MISALIGNED
    );
    assert_eq!(
        unsafe { of_controller_reset(misaligned) },
        OF_ERR_MISALIGNED
    );
    // Zeroed and garbage storage.
    let st = unsafe { of_controller_update(&mut *c, &none(), OF_MODE_TRACKING, 0.01, &mut out) };
    assert_eq!(st, OF_ERR_NOT_INITIALISED);
    let mut garbage = storage();
    garbage.magic = 0x4F46_4332;
    garbage
        .storage
        .iter_mut()
        .enumerate()
        .for_each(|(i, b)| *b = (i * 37) as u8);
    let st =
        unsafe { of_controller_update(&mut *garbage, &none(), OF_MODE_TRACKING, 0.01, &mut out) };
    assert_eq!(st, OF_ERR_NOT_INITIALISED);
    // Initialised, then copied elsewhere: the copy is refused, the original works.
    assert_eq!(init(&mut c, &p), OF_OK);
    let mut copy = storage();
    unsafe { std::ptr::copy_nonoverlapping(&*c, &mut *copy, 1) };
    let st = unsafe { of_controller_update(&mut *copy, &none(), OF_MODE_TRACKING, 0.01, &mut out) };
    assert_eq!(st, OF_ERR_NOT_INITIALISED);
    let st = unsafe { of_controller_update(&mut *c, &none(), OF_MODE_TRACKING, 0.01, &mut out) };
    assert_eq!(st, OF_OK);
    assert_eq!(of_abi_version(), OF_ABI_VERSION);
}

#[test]
fn the_free_functions_refuse_what_overflows() {
    let (mut kp, mut ki) = (0.0f32, 0.0f32);
    assert_eq!(
        unsafe { of_design_tracking_gains(0.5, 0.5, 1e30, &mut kp, &mut ki) },
        OF_ERR_BAD_INPUT
    );
    assert_eq!(
        unsafe {
            of_design_tracking_gains(0.5, 5.0, std::f32::consts::FRAC_1_SQRT_2, &mut kp, &mut ki)
        },
        OF_OK
    );
    assert!((kp - 2.5).abs() < 1e-5 && (ki - 0.25).abs() < 1e-6);
    let (a, b, q) = (
        [1.0f32, 0.0, 0.0, 1.0],
        [0.0f32; 2],
        [1.0f32, 0.0, 0.0, 0.0],
    );
    let mut w = OfVec3::default();
    let zero = OfVec3::default();
    assert_eq!(
        unsafe { of_flow_from_affine(&a, &b, 0.04, zero, &q, 300.0, &mut w) },
        OF_OK
    );
    for (dt, f) in [(0.0, 300.0), (0.04, f32::NAN), (0.04, 0.0)] {
        assert_eq!(
            unsafe { of_flow_from_affine(&a, &b, dt, zero, &q, f, &mut w) },
            OF_ERR_BAD_INPUT
        );
    }
    let bad_q = [0.0f32; 4];
    assert_eq!(
        unsafe { of_flow_from_affine(&a, &b, 0.04, zero, &bad_q, 300.0, &mut w) },
        OF_ERR_BAD_INPUT
    );
}

#[test]
fn late_samples_give_the_same_commands_through_c_as_through_rust() {
    use ofcore::controller::{Controller, FlowSample, Measurements, Mode};
    use ofcore::Attitude;
    // GIVEN the same controller in Rust and behind the C ABI
    let mut rust = Controller::<OF_MAX_OBSTACLES>::new(P::paper()).unwrap();
    let mut c = storage();
    assert_eq!(init(&mut c, &paper()), OF_OK);
    let mut refused = 0;
    for k in 0..400_u16 {
        let t = f32::from(k) * 0.01;
        // A descent whose flow and bearing arrive 0.1 s (+- 10 ms) after their frames, at 25 Hz
        let age = 0.1 + 0.01 * (t * 7.0).sin();
        let frame = k % 4 == 0;
        let w = Vec3::new(-0.2 * (t * 0.5).cos(), 0.1, -0.3 + 0.05 * (t * 2.0).sin());
        let att = Attitude::from_euler_rad(0.05 * t.sin(), -0.04 * t.cos(), 0.0).unwrap();
        // (as the C side reads it: from its quaternion's numbers)
        let att = Attitude::from_wxyz(att.wxyz()).unwrap();
        let mut m = Measurements::<OF_MAX_OBSTACLES>::none();
        m.attitude = Some(att);
        m.omega_body_rad_s = Some(Vec3::new(0.05 * t.cos(), 0.04 * t.sin(), 0.0));
        if frame {
            m.flow = FlowSample::Ned {
                w_ned_1_s: w,
                quality: 200,
            };
            m.target_bearing_body = Some(Vec3::new(-0.3, 0.2 + 0.01 * t, 1.0));
            (m.flow_age_s, m.target_age_s) = (age, age + 0.005);
        }
        let mut cm = none();
        cm.has_attitude = 1;
        cm.q_body_to_ned_wxyz = att.wxyz();
        cm.has_rates = 1;
        cm.omega_body_rad_s = m.omega_body_rad_s.unwrap().into();
        if frame {
            cm.flow_kind = OF_FLOW_KIND_NED;
            cm.w_ned_1_s = w.into();
            cm.flow_quality = 200;
            cm.has_target = 1;
            cm.target_bearing_body = m.target_bearing_body.unwrap().into();
            (cm.flow_age_s, cm.target_age_s) = (m.flow_age_s, m.target_age_s);
        }
        let r = rust.update(&m, Mode::Tracking, 0.01);
        let mut out = std::mem::MaybeUninit::<OfOutput>::uninit();
        let st =
            unsafe { of_controller_update(&mut *c, &cm, OF_MODE_TRACKING, 0.01, out.as_mut_ptr()) };
        assert_eq!(st, OF_OK);
        let out = unsafe { out.assume_init() };
        // THEN every step's command is the same, bit for bit
        assert_eq!(out, OfOutput::from(&r), "step {k}");
        refused += u32::from(out.late_refused);
    }
    // (the jittered ages come out of order now and then: those samples are refused by both)
    assert!(refused > 0 && refused < 50, "{refused}");
}
