//! ofcore's command as MAVLink's SET_ATTITUDE_TARGET: the attitude setpoint `(phi, theta,
//! psi)` (ZYX) as a quaternion, and the thrust in N as MAVLink's normalised thrust.
//!
//! The thrust mapping is linear through the hover point, `t = t_hover T / T_hover`, clamped to
//! `[0, 1]`: `T_hover` is the thrust that holds the vehicle (its weight), `t_hover` the
//! normalised thrust that does (PX4's `MPC_THR_HOVER`, ArduPilot's `MOT_THST_HOVER`). PX4 maps
//! the normalised thrust to the rotors through its thrust curve (`THR_MDL_FAC`); with the curve
//! linear (factor 0) the mapping above is exact, otherwise exact at hover and first-order
//! around it. A setpoint is finite whatever the command: a non-finite number in it is replaced
//! by the level hover setpoint (and counted by the caller).

use crate::config::Thrust;
use nalgebra::UnitQuaternion;
use ofcore::Vec3;

/// What goes out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Attitude, body to NED, `[w, x, y, z]`.
    pub q_wxyz: [f32; 4],
    /// Normalised thrust, 0 to 1.
    pub thrust: f32,
}

/// The normalised thrust of `thrust_n`.
pub fn normalized(thrust_n: f64, t: &Thrust) -> f64 {
    (t.hover_normalized * thrust_n / t.hover_thrust_n).clamp(0.0, 1.0)
}

/// The setpoint of an attitude `(phi, theta, psi)` (rad) and a thrust (N).
pub fn setpoint(attitude_sp_rad: &Vec3, thrust_n: f64, t: &Thrust) -> (Setpoint, bool) {
    let finite = attitude_sp_rad.iter().all(|x| x.is_finite()) && thrust_n.is_finite();
    if !finite {
        return (hover(0.0, t), false);
    }
    let q = UnitQuaternion::from_euler_angles(
        f64::from(attitude_sp_rad.x),
        f64::from(attitude_sp_rad.y),
        f64::from(attitude_sp_rad.z),
    );
    let s = Setpoint {
        q_wxyz: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        thrust: normalized(thrust_n, t) as f32,
    };
    (s, true)
}

/// The level hover setpoint at yaw `psi_rad`.
pub fn hover(psi_rad: f32, t: &Thrust) -> Setpoint {
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, f64::from(psi_rad));
    Setpoint {
        q_wxyz: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        thrust: t.hover_normalized as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_thrust_maps_to_hover_and_garbage_to_the_hover_setpoint() {
        let t = Thrust::default();
        assert!((normalized(t.hover_thrust_n, &t) - 0.5).abs() < 1e-12);
        assert_eq!(normalized(1e9, &t), 1.0);
        assert_eq!(normalized(-5.0, &t), 0.0);
        let (s, ok) = setpoint(&Vec3::new(0.1, -0.2, 0.3), t.hover_thrust_n * 1.2, &t);
        assert!(ok && (s.thrust - 0.6).abs() < 1e-6);
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            f64::from(s.q_wxyz[0]),
            f64::from(s.q_wxyz[1]),
            f64::from(s.q_wxyz[2]),
            f64::from(s.q_wxyz[3]),
        ));
        let (r, p, y) = q.euler_angles();
        assert!((r - 0.1).abs() < 1e-6 && (p + 0.2).abs() < 1e-6 && (y - 0.3).abs() < 1e-6);
        let (s, ok) = setpoint(&Vec3::new(f32::NAN, 0.0, 0.0), f64::INFINITY, &t);
        assert!(!ok && s == hover(0.0, &t));
    }
}
