//! Translational flow from the affine displacement of the central image section, eq (24)-(28).
//!
//! Eq (24) writes the displacement of a pixel between two frames `dt` apart as `p' = A p + b`,
//! pixels measured from the principal point, image x along body x, image y along body y.
//!
//! ## Derivation in our frames (departs from the printed (26)-(28))
//!
//! A fixed point at `P = (X, Y, Z)` in the camera (= body) frame moves as
//! `P_dot = -Omega x P - V` (`V` the body velocity). Its pixel `(u, v) = f (X/Z, Y/Z)` moves as
//! `u_dot = f X_dot / Z - u Z_dot / Z`, `v_dot = f Y_dot / Z - v Z_dot / Z`. The ground plane
//! has unit normal `n = eta_body = R^T e_z` and distance `d`, so `1/Z = (n_x u/f + n_y v/f + n_z)/d`.
//! Keeping the terms constant and linear in `(u, v)`:
//!
//! ```text
//! b_x = ( -f Omega_y - f n_z V_x / d ) dt          A_xx - 1 = ( n_z V_z - n_x V_x ) dt / d
//! b_y = ( +f Omega_x - f n_z V_y / d ) dt          A_yy - 1 = ( n_z V_z - n_y V_y ) dt / d
//! A_xy = ( +Omega_z - n_y V_x / d ) dt             A_yx = ( -Omega_z - n_x V_y / d ) dt
//! ```
//!
//! Level (`n = e_z`, `d = Z`) this is the paper's (26)-(27) with the **rotation terms of the
//! opposite sign**: with FRD body rates and image axes on the body axes, a positive pitch rate
//! moves the image towards -x (`b_x` carries `-f Omega_y dt`) and a positive yaw rate gives
//! `A_xy = +Omega_z dt`. The pure-rotation test below proves the sign: a rotating camera that
//! does not translate gives `w* = 0`.
//!
//! Inverting, with `w_body = -V / d`:
//!
//! ```text
//! w_x = ( b_x / (f dt) + Omega_y ) / n_z
//! w_y = ( b_y / (f dt) - Omega_x ) / n_z
//! w_z = ( (1 - A_11)/dt + n_x w_x ) / n_z          (paper's form, A_11 only)
//! w_z = ( (1 - A_11)/dt + n_x w_x + (1 - A_22)/dt + n_y w_y ) / (2 n_z)   (mean-diagonal form)
//! w*  = R w_body                                                           (28)
//! ```
//!
//! With [`AffineFlowParams::tilt_compensation`] off, `n = e_z` is assumed, which is the paper's
//! (28) (sign-corrected): exact when level, biased by the tilt otherwise. The mean-diagonal form
//! averages two independent estimates of the divergence: with equal, independent errors on `A_11`
//! and `A_22` it halves the variance of `w_z` (measured in `tests`).
//!
//! Quadratic terms of the exact flow (e.g. `-Omega_y u^2 / f`) are dropped, as in the paper: an
//! affine fit over a section of half-width `a` pixels sees them as a bias of relative size
//! `a^2 / (3 f^2)` on the rotation terms of `b`.

use crate::{all_finite, Attitude, Mat2, Vec2, Vec3};
use core::fmt;

/// The affine displacement `A|b` of eq (24) between two consecutive frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineDisplacement {
    /// `A`, dimensionless. `A[(0, 1)]` is `A_xy`: the x displacement per pixel of y.
    pub a: Mat2,
    /// `b`, pixels.
    pub b_px: Vec2,
}

impl AffineDisplacement {
    /// The identity displacement (no motion).
    pub fn identity() -> Self {
        Self {
            a: Mat2::identity(),
            b_px: Vec2::zeros(),
        }
    }

    /// The first-order model above: the displacement a camera at attitude `attitude`, flying at
    /// `v_ned_m_s` with rates `omega_body_rad_s` at distance `height_m` above flat ground, sees
    /// over `dt_s`. This is the forward model that [`flow_from_affine`] inverts; the simulator
    /// uses it for its noisy-flow sensor.
    pub fn first_order(
        attitude: &Attitude,
        v_ned_m_s: &Vec3,
        omega_body_rad_s: &Vec3,
        height_m: f32,
        f_px: f32,
        dt_s: f32,
    ) -> Self {
        let n = attitude.ground_normal_body();
        let vd = attitude.ned_to_body(v_ned_m_s) / height_m;
        let o = omega_body_rad_s;
        Self {
            a: Mat2::new(
                1.0 + (n.z * vd.z - n.x * vd.x) * dt_s,
                (o.z - n.y * vd.x) * dt_s,
                (-o.z - n.x * vd.y) * dt_s,
                1.0 + (n.z * vd.z - n.y * vd.y) * dt_s,
            ),
            b_px: Vec2::new(
                (-f_px * o.y - f_px * n.z * vd.x) * dt_s,
                (f_px * o.x - f_px * n.z * vd.y) * dt_s,
            ),
        }
    }
}

/// Which diagonal terms of `A` estimate the divergence `V_z / Z`. Its discriminant is its code
/// at the C ABI.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum DivergenceForm {
    /// `A_11` only, as printed in eq (28).
    A11 = 0,
    /// `(A_11 + A_22) / 2`: half the variance for independent errors. The default.
    MeanDiagonal = 1,
}

impl DivergenceForm {
    /// The form of a code (its discriminant), `None` for any other value.
    pub fn from_code(code: u8) -> Option<Self> {
        [Self::A11, Self::MeanDiagonal]
            .into_iter()
            .find(|d| *d as u8 == code)
    }
}

/// Parameters of the affine-to-flow conversion.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct AffineFlowParams {
    /// Focal length, pixels. Default 300 px: the simulator's camera (900 x 900 px, 56 deg
    /// half field of view), our choice; the paper does not give its camera's (GUIDE section 3).
    pub f_px: f32,
    /// Divergence estimate. Default [`DivergenceForm::MeanDiagonal`] (see module doc).
    pub divergence: DivergenceForm,
    /// Use the ground normal from the attitude (exact first order when tilted) instead of the
    /// paper's level assumption. Default on.
    pub tilt_compensation: bool,
    /// Smallest accepted `n_z = cos(tilt)`, dimensionless. Below it the ground is seen too
    /// obliquely for the section to be ground. Default 0.5 (60 deg tilt), our choice.
    pub min_cos_tilt: f32,
}

impl Default for AffineFlowParams {
    fn default() -> Self {
        Self {
            f_px: 300.0,
            divergence: DivergenceForm::MeanDiagonal,
            tilt_compensation: true,
            min_cos_tilt: 0.5,
        }
    }
}

impl AffineFlowParams {
    /// Whether every value is usable: a positive finite focal length, `min_cos_tilt` in `(0, 1]`.
    pub fn is_valid(&self) -> bool {
        self.f_px > 0.0
            && self.f_px.is_finite()
            && self.min_cos_tilt > 0.0
            && self.min_cos_tilt <= 1.0
    }
}

/// Errors of [`flow_from_affine`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AffineFlowError {
    /// `A`, `b`, the rates or the attitude hold a NaN or infinity.
    NonFinite,
    /// `dt` is not a positive finite number.
    BadTimeStep,
    /// The focal length is not a positive finite number.
    BadFocalLength,
    /// The camera is tilted beyond [`AffineFlowParams::min_cos_tilt`] or looks away from the ground.
    GroundNotInView,
}

impl fmt::Display for AffineFlowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "affine displacement, rates or attitude not finite",
            Self::BadTimeStep => "frame interval is not a positive finite number",
            Self::BadFocalLength => "focal length is not a positive finite number",
            Self::GroundNotInView => "camera tilted too far to see the ground in the section",
        })
    }
}

impl core::error::Error for AffineFlowError {}

/// Eq (28), sign-corrected (module doc): the translational flow `w* = -v/d` in NED, 1/s, from
/// the affine displacement over `dt_s` seconds, the body rates and the attitude.
pub fn flow_from_affine(
    disp: &AffineDisplacement,
    dt_s: f32,
    omega_body_rad_s: &Vec3,
    attitude: &Attitude,
    params: &AffineFlowParams,
) -> Result<Vec3, AffineFlowError> {
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(AffineFlowError::BadTimeStep);
    }
    if !(params.f_px > 0.0 && params.f_px.is_finite()) {
        return Err(AffineFlowError::BadFocalLength);
    }
    if !(all_finite(&disp.a) && all_finite(&disp.b_px) && all_finite(omega_body_rad_s)) {
        return Err(AffineFlowError::NonFinite);
    }
    let n = if params.tilt_compensation {
        attitude.ground_normal_body()
    } else {
        Vec3::z()
    };
    if !(attitude.ground_normal_body().z >= params.min_cos_tilt) {
        return Err(AffineFlowError::GroundNotInView);
    }
    let inv_f_dt = 1.0 / (params.f_px * dt_s);
    let w_x = (disp.b_px.x * inv_f_dt + omega_body_rad_s.y) / n.z;
    let w_y = (disp.b_px.y * inv_f_dt - omega_body_rad_s.x) / n.z;
    let div_x = (1.0 - disp.a.m11) / dt_s + n.x * w_x;
    let w_z = match params.divergence {
        DivergenceForm::A11 => div_x / n.z,
        DivergenceForm::MeanDiagonal => {
            let div_y = (1.0 - disp.a.m22) / dt_s + n.y * w_y;
            0.5 * (div_x + div_y) / n.z
        }
    };
    let w_ned = attitude.body_to_ned(&Vec3::new(w_x, w_y, w_z));
    if all_finite(&w_ned) {
        Ok(w_ned)
    } else {
        Err(AffineFlowError::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> AffineFlowParams {
        AffineFlowParams {
            f_px: 400.0,
            ..AffineFlowParams::default()
        }
    }

    #[test]
    fn pure_rotation_gives_zero_flow() {
        // GIVEN a camera rotating about all three axes without translating, level
        let att = Attitude::level();
        let omega = Vec3::new(0.3, -0.2, 0.5);
        let dt = 0.02;
        let disp = AffineDisplacement::first_order(&att, &Vec3::zeros(), &omega, 10.0, 400.0, dt);
        // THEN the image moves (the rotation is seen) ...
        assert!(disp.b_px.norm() > 1.0);
        // ... and eq (28) with our signs gives w* ~ 0
        let w = flow_from_affine(&disp, dt, &omega, &att, &p()).unwrap();
        assert!(w.norm() < 1e-5, "w = {w:?}");
        // The printed signs (b/(f dt) - (Omega_y, -Omega_x)) would not cancel the rotation:
        let printed_wx = disp.b_px.x / (400.0 * dt) - omega.y;
        assert!((printed_wx - (-2.0 * omega.y)).abs() < 1e-4);
    }

    #[test]
    fn pitch_rate_moves_the_image_towards_minus_x() {
        // Nose-up pitch rate: the scene below appears to move backwards (towards -x_b).
        let d = AffineDisplacement::first_order(
            &Attitude::level(),
            &Vec3::zeros(),
            &Vec3::new(0.0, 0.1, 0.0),
            10.0,
            400.0,
            0.1,
        );
        assert!((d.b_px.x - (-4.0)).abs() < 1e-5);
        // A yaw rate: A_xy = +Omega_z dt
        let d = AffineDisplacement::first_order(
            &Attitude::level(),
            &Vec3::zeros(),
            &Vec3::new(0.0, 0.0, 0.2),
            10.0,
            400.0,
            0.1,
        );
        assert!((d.a[(0, 1)] - 0.02).abs() < 1e-7 && (d.a[(1, 0)] + 0.02).abs() < 1e-7);
    }

    #[test]
    fn level_translation_by_hand() {
        // GIVEN level flight 10 m up at v = (2, -1, 0.5) m/s: w = -v/d = (-0.2, 0.1, -0.05)
        // b = -f V/Z dt = -400 * (0.2, -0.1) * 0.05 = (-4, 2) px, A = I + 0.05 * 0.05 I
        let disp = AffineDisplacement {
            a: Mat2::identity() * (1.0 + 0.05 * 0.05),
            b_px: Vec2::new(-4.0, 2.0),
        };
        for form in [DivergenceForm::A11, DivergenceForm::MeanDiagonal] {
            for tilt in [true, false] {
                let params = AffineFlowParams {
                    divergence: form,
                    tilt_compensation: tilt,
                    ..p()
                };
                let w = flow_from_affine(&disp, 0.05, &Vec3::zeros(), &Attitude::level(), &params)
                    .unwrap();
                assert!(
                    (w - Vec3::new(-0.2, 0.1, -0.05)).norm() < 1e-5,
                    "{form:?} {tilt}: {w:?}"
                );
            }
        }
    }

    #[test]
    fn tilted_and_rotating_flight_is_inverted_exactly() {
        // GIVEN a banked, pitched, yawed camera that translates and rotates
        let att = Attitude::from_euler_rad(0.2, -0.15, 1.0).unwrap();
        let v = Vec3::new(3.0, -2.0, 1.0);
        let omega = Vec3::new(0.1, 0.2, -0.3);
        let h = 12.0;
        let disp = AffineDisplacement::first_order(&att, &v, &omega, h, 400.0, 0.02);
        let w = flow_from_affine(&disp, 0.02, &omega, &att, &p()).unwrap();
        // THEN w* = -v/d within f32 rounding of the first-order model
        assert!(
            (w + v / h).norm() < 2e-4,
            "w = {w:?}, expected {:?}",
            -v / h
        );
        // and the paper's level assumption is off by the tilt
        let level = AffineFlowParams {
            tilt_compensation: false,
            ..p()
        };
        let w_level = flow_from_affine(&disp, 0.02, &omega, &att, &level).unwrap();
        assert!((w_level + v / h).norm() > 0.01);
    }

    #[test]
    fn bad_input_is_refused() {
        let att = Attitude::level();
        let z = Vec3::zeros();
        let id = AffineDisplacement::identity();
        assert_eq!(
            flow_from_affine(&id, 0.0, &z, &att, &p()),
            Err(AffineFlowError::BadTimeStep)
        );
        assert_eq!(
            flow_from_affine(&id, f32::NAN, &z, &att, &p()),
            Err(AffineFlowError::BadTimeStep)
        );
        let bad_f = AffineFlowParams { f_px: 0.0, ..p() };
        assert_eq!(
            flow_from_affine(&id, 0.1, &z, &att, &bad_f),
            Err(AffineFlowError::BadFocalLength)
        );
        let mut nan = id;
        nan.a[(0, 1)] = f32::NAN;
        assert_eq!(
            flow_from_affine(&nan, 0.1, &z, &att, &p()),
            Err(AffineFlowError::NonFinite)
        );
        let upside_down = Attitude::from_euler_rad(3.0, 0.0, 0.0).unwrap();
        assert_eq!(
            flow_from_affine(&id, 0.1, &z, &upside_down, &p()),
            Err(AffineFlowError::GroundNotInView)
        );
        let huge = AffineDisplacement {
            a: Mat2::identity(),
            b_px: Vec2::new(f32::MAX, 0.0),
        };
        assert_eq!(
            flow_from_affine(&huge, 1e-30, &z, &att, &p()),
            Err(AffineFlowError::NonFinite)
        );
    }
}
