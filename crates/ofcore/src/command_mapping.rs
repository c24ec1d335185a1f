//! The command mapping of eq (22): from the force `u` (NED, N) to the thrust `T` and the
//! attitude setpoint `(phi_c, theta_c, psi_c)`.
//!
//! With `F = -T R e_3` (rotor force up along `-e_z^b`) and `R = Rz(psi) Ry(theta) Rx(phi)`, the
//! thrust direction is `-R e_3 = (-sin(theta) cos(phi), sin(phi), -cos(theta) cos(phi))` for
//! `psi = 0`. Setting it parallel to `u` (with `u_z < 0`) gives the **exact** inversion
//!
//! ```text
//! T = |u|,  theta_c = atan2(-u_x, -u_z),  phi_c = atan2(u_y, sqrt(u_x^2 + u_z^2)),  psi_c = 0
//! ```
//!
//! The paper's (22) `phi_c = atan(u_y/|u_z|)`, `theta_c = -atan(u_x/|u_z|)` is its small-angle
//! form: its pitch is exact, its roll is off by a factor `cos(theta)` inside the `atan`.
//! [`Inversion::Exact`] (the default) makes the commanded attitude's thrust exactly parallel to
//! `u`; [`Inversion::Paper`] reproduces the printed law. A yaw setpoint other than 0 is supported:
//! `u` is first rotated into the heading frame.
//!
//! Limits, in order: a force that does not point up (`u_z >= 0`, asking to be pulled down) is
//! replaced by a level attitude at the minimum thrust; the horizontal part is scaled down so that
//! the tilt stays below `max_tilt_rad` (the vertical part has priority); the magnitude is clamped
//! to `[min_thrust_n, max_thrust_n]` along the same direction.

use crate::{all_finite, Vec3};
use core::fmt;

/// Which inversion of (22) to use. Its discriminant is its code at the C ABI.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Inversion {
    /// Thrust of the commanded attitude exactly parallel to `u`.
    Exact = 0,
    /// The printed small-angle law.
    Paper = 1,
}

impl Inversion {
    /// The inversion of a code (its discriminant), `None` for any other value.
    pub fn from_code(code: u8) -> Option<Self> {
        [Self::Exact, Self::Paper]
            .into_iter()
            .find(|i| *i as u8 == code)
    }
}

/// Limits of the command mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct CommandLimits {
    /// Largest thrust, N. RMAX default 1500 N: about 1.6 g at 94 kg, our estimate from the
    /// payload figures (GUIDE section 4); an assumption.
    pub max_thrust_n: f32,
    /// Smallest thrust, N. Default 0.
    pub min_thrust_n: f32,
    /// Largest tilt of the thrust from vertical, rad. Default 0.5 rad (29 deg), our choice for a
    /// full-size helicopter.
    pub max_tilt_rad: f32,
    /// Which inversion. Default [`Inversion::Exact`].
    pub inversion: Inversion,
}

impl Default for CommandLimits {
    fn default() -> Self {
        Self {
            max_thrust_n: 1500.0,
            min_thrust_n: 0.0,
            max_tilt_rad: 0.5,
            inversion: Inversion::Exact,
        }
    }
}

impl CommandLimits {
    /// Check the limits: `0 <= min < max`, the largest thrust between 1 mN and
    /// [`MAX_THRUST_LIMIT_N`], the tilt limit between 1 mrad and pi/2.
    pub fn validate(&self) -> Result<(), CommandError> {
        let ok = self.min_thrust_n >= 0.0
            && self.max_thrust_n > self.min_thrust_n
            && self.max_thrust_n >= 1e-3
            && self.max_thrust_n <= MAX_THRUST_LIMIT_N
            && self.max_tilt_rad >= 1e-3
            && self.max_tilt_rad < core::f32::consts::FRAC_PI_2;
        if ok {
            Ok(())
        } else {
            Err(CommandError::BadLimits)
        }
    }
}

/// The largest `max_thrust_n` accepted, N (1e9: far beyond any vehicle; it keeps every norm of
/// the mapping finite in `f32`).
pub const MAX_THRUST_LIMIT_N: f32 = 1e9;

/// Forces are scaled down (direction kept) to this largest component before the mapping, N, so
/// that no norm overflows; it is far above [`MAX_THRUST_LIMIT_N`], so the thrust clamp still acts.
const MAX_FORCE_COMPONENT_N: f32 = 1e15;

/// `|v|` without overflow or underflow: tiny or huge vectors are rescaled by a power of two
/// (exact in binary floating point) before the squares.
#[inline]
fn robust_norm(v: &Vec3) -> f32 {
    const UP: f32 = 1.267_650_6e30; // 2^100
    const DOWN: f32 = 7.888_609e-31; // 2^-100
    let m = v.amax();
    if m == 0.0 || !m.is_finite() {
        m
    } else if m < 1e-18 {
        (v * UP).norm() * DOWN
    } else if m > 1e18 {
        (v * DOWN).norm() * UP
    } else {
        v.norm()
    }
}

/// What limited a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Saturation {
    /// The force did not point up: a level attitude at minimum thrust was commanded.
    pub not_upward: bool,
    /// The tilt limit scaled the horizontal part down.
    pub tilt: bool,
    /// The thrust was clamped to its maximum.
    pub thrust_max: bool,
    /// The thrust was raised to its minimum.
    pub thrust_min: bool,
}

impl Saturation {
    /// True when any limit acted.
    pub fn any(&self) -> bool {
        self.not_upward || self.tilt || self.thrust_max || self.thrust_min
    }
}

/// The thrust and attitude setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeCommand {
    /// `T`, N.
    pub thrust_n: f32,
    /// `phi_c`, rad.
    pub roll_rad: f32,
    /// `theta_c`, rad.
    pub pitch_rad: f32,
    /// `psi_c`, rad.
    pub yaw_rad: f32,
    /// The force actually realised, NED, N (after limits).
    pub force_ned_n: Vec3,
    /// Which limits acted.
    pub saturation: Saturation,
}

/// Errors of the command mapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandError {
    /// `u` or the yaw setpoint is NaN or infinite.
    NonFinite,
    /// The limits are inconsistent.
    BadLimits,
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "force or yaw setpoint is not finite",
            Self::BadLimits => "command limits are inconsistent",
        })
    }
}

impl core::error::Error for CommandError {}

/// Eq (22) with limits: thrust and attitude setpoint for the force `u_ned_n` at heading `yaw_rad`.
#[inline]
pub fn map_command(
    u_ned_n: &Vec3,
    yaw_rad: f32,
    limits: &CommandLimits,
) -> Result<AttitudeCommand, CommandError> {
    if !(all_finite(u_ned_n) && yaw_rad.is_finite()) {
        return Err(CommandError::NonFinite);
    }
    limits.validate()?;
    let mut sat = Saturation::default();
    // Into the heading frame: rotate by -psi about z.
    let (s, c) = (libm::sinf(yaw_rad), libm::cosf(yaw_rad));
    let mut big_u = *u_ned_n;
    let big = big_u.amax();
    if big > MAX_FORCE_COMPONENT_N {
        big_u *= MAX_FORCE_COMPONENT_N / big;
    }
    let mut u = Vec3::new(
        c * big_u.x + s * big_u.y,
        -s * big_u.x + c * big_u.y,
        big_u.z,
    );
    let up = -u.z;
    if !(up > 0.0) {
        sat.not_upward = true;
        u = Vec3::new(0.0, 0.0, -limits.min_thrust_n);
    } else {
        let horiz = robust_norm(&Vec3::new(u.x, u.y, 0.0));
        let max_h = up * libm::tanf(limits.max_tilt_rad);
        if horiz > max_h {
            sat.tilt = true;
            let k = max_h / horiz;
            u.x *= k;
            u.y *= k;
        }
        let t = robust_norm(&u);
        if t > limits.max_thrust_n {
            sat.thrust_max = true;
            u *= limits.max_thrust_n / t;
        } else if t < limits.min_thrust_n {
            sat.thrust_min = true;
            u *= limits.min_thrust_n / t;
        }
    }
    let thrust_n = robust_norm(&u);
    let (roll_rad, pitch_rad) = if sat.not_upward {
        (0.0, 0.0)
    } else {
        match limits.inversion {
            Inversion::Exact => (
                libm::atan2f(u.y, robust_norm(&Vec3::new(u.x, 0.0, u.z))),
                libm::atan2f(-u.x, -u.z),
            ),
            Inversion::Paper => (libm::atanf(u.y / u.z.abs()), -libm::atanf(u.x / u.z.abs())),
        }
    };
    let force_ned_n = Vec3::new(c * u.x - s * u.y, s * u.x + c * u.y, u.z);
    // The contract: a finite command or an error (never seen with validated limits).
    if !(thrust_n.is_finite()
        && roll_rad.is_finite()
        && pitch_rad.is_finite()
        && all_finite(&force_ned_n))
    {
        return Err(CommandError::NonFinite);
    }
    Ok(AttitudeCommand {
        thrust_n,
        roll_rad,
        pitch_rad,
        yaw_rad,
        force_ned_n,
        saturation: sat,
    })
}

/// The thrust vector (NED, N) an attitude `(roll, pitch, yaw)` with thrust `T` produces:
/// `-T R e_3`. Used to check the mapping.
pub fn thrust_vector_ned(thrust_n: f32, roll_rad: f32, pitch_rad: f32, yaw_rad: f32) -> Vec3 {
    let r = nalgebra::Rotation3::from_euler_angles(roll_rad, pitch_rad, yaw_rad);
    -(r * Vec3::z()) * thrust_n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free() -> CommandLimits {
        CommandLimits {
            max_thrust_n: 1e6,
            max_tilt_rad: 1.5,
            ..CommandLimits::default()
        }
    }

    #[test]
    fn hover_is_level() {
        let c = map_command(&Vec3::new(0.0, 0.0, -922.0), 0.0, &free()).unwrap();
        assert_eq!((c.roll_rad, c.pitch_rad, c.yaw_rad), (0.0, 0.0, 0.0));
        assert!((c.thrust_n - 922.0).abs() < 1e-3);
    }

    #[test]
    fn forward_force_pitches_nose_down_and_east_force_rolls_right() {
        // u pointing north and up: pitch down (negative theta)
        let c = map_command(&Vec3::new(100.0, 0.0, -100.0), 0.0, &free()).unwrap();
        assert!((c.pitch_rad + core::f32::consts::FRAC_PI_4).abs() < 1e-6);
        assert!(c.roll_rad.abs() < 1e-7);
        // u pointing east and up: roll right (positive phi)
        let c = map_command(&Vec3::new(0.0, 100.0, -100.0), 0.0, &free()).unwrap();
        assert!((c.roll_rad - core::f32::consts::FRAC_PI_4).abs() < 1e-6);
    }

    #[test]
    fn exact_inversion_is_parallel_and_paper_is_not_for_combined_tilt() {
        let u = Vec3::new(300.0, 300.0, -600.0);
        for yaw in [0.0, 0.7, -2.0] {
            let c = map_command(&u, yaw, &free()).unwrap();
            let t = thrust_vector_ned(c.thrust_n, c.roll_rad, c.pitch_rad, c.yaw_rad);
            assert!(
                (t - u).norm() < 1e-3 * u.norm(),
                "yaw {yaw}: {t:?} vs {u:?}"
            );
        }
        let paper = CommandLimits {
            inversion: Inversion::Paper,
            ..free()
        };
        let c = map_command(&u, 0.0, &paper).unwrap();
        assert!((c.roll_rad - libm::atanf(0.5)).abs() < 1e-6);
        assert!((c.pitch_rad + libm::atanf(0.5)).abs() < 1e-6);
        let t = thrust_vector_ned(c.thrust_n, c.roll_rad, c.pitch_rad, c.yaw_rad);
        let angle = libm::acosf((t.dot(&u) / (t.norm() * u.norm())).min(1.0));
        assert!(angle > 0.02, "small-angle law is off by {angle} rad");
    }

    #[test]
    fn limits_act_in_order() {
        let lim = CommandLimits::default();
        // Tilt: horizontal scaled to tan(0.5) of the vertical
        let c = map_command(&Vec3::new(1000.0, 0.0, -500.0), 0.0, &lim).unwrap();
        assert!(c.saturation.tilt);
        assert!((c.pitch_rad + 0.5).abs() < 1e-5);
        assert!((c.force_ned_n.z + 500.0).abs() < 1e-3);
        // Thrust max
        let c = map_command(&Vec3::new(0.0, 0.0, -5000.0), 0.0, &lim).unwrap();
        assert!(c.saturation.thrust_max && (c.thrust_n - 1500.0).abs() < 1e-3);
        // Downward force: level at min thrust
        let c = map_command(&Vec3::new(10.0, 0.0, 5.0), 0.0, &lim).unwrap();
        assert!(c.saturation.not_upward && c.thrust_n == 0.0 && c.roll_rad == 0.0);
        // Bad input
        assert_eq!(
            map_command(&Vec3::new(f32::NAN, 0.0, -1.0), 0.0, &lim),
            Err(CommandError::NonFinite)
        );
        // A force too small to square in f32 still maps (to the minimum thrust)
        let tiny = CommandLimits {
            min_thrust_n: 1.0,
            ..lim
        };
        let c = map_command(&Vec3::new(-1.4e-29, -1.4e-29, -1.4e-29), 0.0, &tiny).unwrap();
        assert!(
            (c.thrust_n - 1.0).abs() < 1e-5
                && c.saturation.thrust_min
                && c.force_ned_n.iter().all(|x| x.is_finite())
        );
        // Huge but finite forces keep their direction and hit the thrust limit
        let wide = CommandLimits {
            max_tilt_rad: 1.0,
            ..lim
        };
        let c = map_command(&Vec3::new(3e38, 0.0, -3e38), 0.0, &wide).unwrap();
        assert!(c.thrust_n.is_finite() && c.saturation.thrust_max);
        assert!((c.pitch_rad + core::f32::consts::FRAC_PI_4).abs() < 1e-5);
        let absurd = CommandLimits {
            max_thrust_n: 3e38,
            min_thrust_n: 2e38,
            ..lim
        };
        assert_eq!(
            map_command(&Vec3::new(0.0, 0.0, -1.0), 0.0, &absurd),
            Err(CommandError::BadLimits)
        );
        let bad = CommandLimits {
            max_tilt_rad: 2.0,
            ..lim
        };
        assert_eq!(
            map_command(&Vec3::new(0.0, 0.0, -1.0), 0.0, &bad),
            Err(CommandError::BadLimits)
        );
    }
}
