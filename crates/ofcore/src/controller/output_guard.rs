//! The last stage: eq (22) and eq (23) on the law's force, and the guard that no output is
//! ever non-finite.

use super::law::hover_force_ned;
use super::params::ControllerParams;
use super::status::{Fallback, Output, Status};
use crate::attitude_loop::attitude_torque_body;
use crate::command_mapping::{map_command, Saturation};
use crate::{Attitude, Vec3};

/// Map `u` through eq (22) and the attitude loop (23).
pub(crate) fn finish<const N: usize>(
    p: &ControllerParams<N>,
    u: Vec3,
    attitude: Option<Attitude>,
    omega: Vec3,
    w: Vec3,
    status: Status,
) -> Output {
    let cmd = map_command(&u, p.yaw_sp_rad, &p.command);
    let (thrust_n, sp, limited, saturation) = match cmd {
        Ok(c) => (
            c.thrust_n,
            Vec3::new(c.roll_rad, c.pitch_rad, c.yaw_rad),
            c.force_ned_n,
            c.saturation,
        ),
        // Unreachable with validated limits and a finite u; a level, zero-thrust command.
        Err(_) => (0.0, Vec3::zeros(), Vec3::zeros(), Saturation::default()),
    };
    let g = &p.attitude_gains;
    let torque = match attitude {
        Some(att) => {
            let (r, pi, y) = att.euler_rad();
            attitude_torque_body(g, &sp, &Vec3::new(r, pi, y), &omega)
        }
        // No attitude: damp the rates only.
        None => -g.k1_nm_rad.component_mul(&g.k2_s.component_mul(&omega)),
    };
    Output {
        thrust_n,
        attitude_sp_rad: sp,
        torque_body_nm: torque,
        force_ned_n: u,
        force_limited_ned_n: limited,
        saturation,
        w_ned_1_s: w,
        status,
    }
}

/// [`finish`], and if any of its numbers is not finite (never seen: validated parameters bound
/// every product), the level-hover command without torque, flagged `internal_fault`; should
/// even that not be finite, an all-zero command.
pub(crate) fn guarded<const N: usize>(
    p: &ControllerParams<N>,
    u: Vec3,
    attitude: Option<Attitude>,
    omega: Vec3,
    w: Vec3,
    status: Status,
) -> Output {
    let out = finish(p, u, attitude, omega, w, status);
    if out.is_finite() {
        return out;
    }
    let mut status = status;
    status.internal_fault = true;
    status.fallback = Fallback::NoAttitude;
    let hover = finish(
        p,
        hover_force_ned(p),
        None,
        Vec3::zeros(),
        Vec3::zeros(),
        status,
    );
    if hover.is_finite() {
        hover
    } else {
        Output {
            thrust_n: 0.0,
            attitude_sp_rad: Vec3::zeros(),
            torque_body_nm: Vec3::zeros(),
            force_ned_n: Vec3::zeros(),
            force_limited_ned_n: Vec3::zeros(),
            saturation: Saturation::default(),
            w_ned_1_s: Vec3::zeros(),
            status,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_force_becomes_level_hover_flagged() {
        let p = ControllerParams::<1>::paper();
        let bad = Vec3::new(f32::NAN, 0.0, -900.0);
        let out = guarded(
            &p,
            bad,
            Some(Attitude::level()),
            Vec3::zeros(),
            Vec3::zeros(),
            Status::default(),
        );
        assert!(out.is_finite() && out.status.internal_fault);
        assert_eq!(out.status.fallback, Fallback::NoAttitude);
        assert!((out.thrust_n - p.mass_kg * p.gravity_m_s2).abs() < 1e-3);
        // Hover itself not finite (parameters that skipped validation): all zeros.
        let mut q = p;
        q.mass_kg = f32::INFINITY;
        let out = guarded(
            &q,
            bad,
            None,
            Vec3::zeros(),
            Vec3::zeros(),
            Status::default(),
        );
        assert!(out.is_finite() && out.thrust_n == 0.0 && out.status.internal_fault);
    }
}
