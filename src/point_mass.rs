//! A point-mass vehicle flown by the [`ofcore`] controller: the translational dynamics (2),
//! `xi_dot = v`, `m v_dot = u + m g e_z`, integrated exactly over fixed steps (the force is
//! held over each step, so the motion within it is uniformly accelerated), with ideal
//! measurements (true flow `-v/d`, true bearings) and no attitude dynamics (the force `u` is
//! applied directly, after the limits of eq (22)).

use ofcore::controller::{Controller, FlowSample, Measurements, Mode, Output};
use ofcore::obstacle_avoidance::ObstacleMeasurement;
use ofcore::{Attitude, Vec3};

/// Height of the centre of mass above the ground when the skids touch, m (paper, Sec. IV).
pub const SKID_HEIGHT_M: f32 = 0.2;

/// One logged sample of a point-mass flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t_s: f32,
    /// Position, NED, m.
    pub xi_ned_m: Vec3,
    /// Velocity, NED, m/s.
    pub v_ned_m_s: Vec3,
    /// The controller's output.
    pub out: Output,
}

/// How a point-mass flight ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The skids touched the ground.
    Landed {
        /// Speed at touchdown, m/s.
        impact_speed_m_s: f32,
        /// Horizontal distance from the target, m.
        landing_error_m: f32,
        /// Time of flight, s.
        t_s: f32,
    },
    /// The time ran out.
    Timeout,
}

/// A point-mass flight's set-up.
#[derive(Debug, Clone, Copy)]
pub struct PointMassFlight<'a, const N: usize> {
    /// Initial position, NED, m.
    pub xi0_ned_m: Vec3,
    /// Initial velocity, NED, m/s.
    pub v0_ned_m_s: Vec3,
    /// Target, NED, m (on the ground).
    pub target_ned_m: Vec3,
    /// Obstacle points, NED, m, slot by slot.
    pub obstacles_ned_m: &'a [Option<Vec3>; N],
    /// Control mode.
    pub mode: Mode,
    /// Step, s.
    pub dt_s: f32,
    /// Time limit, s.
    pub t_max_s: f32,
}

impl<'a, const N: usize> PointMassFlight<'a, N> {
    /// The paper's start (`xi(0) = [20; 20; -20]`, `v(0) = 0`), the target at the origin, 2 ms
    /// steps, 120 s at most.
    pub fn paper(obstacles_ned_m: &'a [Option<Vec3>; N], mode: Mode) -> Self {
        Self {
            xi0_ned_m: Vec3::new(20.0, 20.0, -20.0),
            v0_ned_m_s: Vec3::zeros(),
            target_ned_m: Vec3::zeros(),
            obstacles_ned_m,
            mode,
            dt_s: 0.002,
            t_max_s: 120.0,
        }
    }
}

/// Ideal measurements of a level vehicle at `xi`, `v`.
pub fn ideal_measurements<const N: usize>(
    xi: &Vec3,
    v: &Vec3,
    target: &Vec3,
    obstacles: &[Option<Vec3>; N],
) -> Measurements<N> {
    let d = -xi.z;
    let mut m = Measurements::none();
    m.attitude = Some(Attitude::level());
    m.omega_body_rad_s = Some(Vec3::zeros());
    m.flow = FlowSample::Ned {
        w_ned_1_s: -v / d,
        quality: 255,
    };
    m.target_bearing_body = Some(target - xi);
    m.height_m = Some(d);
    for (slot, o) in m.obstacles.iter_mut().zip(obstacles.iter()) {
        *slot = o.map(|o| {
            let p = o - xi;
            ObstacleMeasurement {
                bearing_body: p,
                w_ned_1_s: -v / p.norm(),
            }
        });
    }
    m
}

/// Fly until touchdown or timeout; `log` sees every step. The controller runs once per step
/// (zero-order hold on the force across the RK4 step).
pub fn fly<const N: usize>(
    ctrl: &mut Controller<N>,
    flight: &PointMassFlight<'_, N>,
    mut log: impl FnMut(&Sample),
) -> Outcome {
    let g = ctrl.params().gravity_m_s2;
    let m = ctrl.params().mass_kg;
    let dt = flight.dt_s;
    let mut xi = flight.xi0_ned_m;
    let mut v = flight.v0_ned_m_s;
    let mut t = 0.0_f32;
    let steps = (flight.t_max_s / dt) as usize;
    for _ in 0..steps {
        let meas = ideal_measurements(&xi, &v, &flight.target_ned_m, flight.obstacles_ned_m);
        let out = ctrl.update(&meas, flight.mode, dt);
        log(&Sample {
            t_s: t,
            xi_ned_m: xi,
            v_ned_m_s: v,
            out,
        });
        let a = out.force_limited_ned_n / m + Vec3::new(0.0, 0.0, g);
        // Constant acceleration over the step: the exact solution.
        let xi_next = xi + v * dt + a * (0.5 * dt * dt);
        let v_next = v + a * dt;
        t += dt;
        if -xi_next.z <= SKID_HEIGHT_M {
            // Interpolate the touchdown inside the step.
            let frac = ((-xi.z - SKID_HEIGHT_M) / (xi_next.z - xi.z)).clamp(0.0, 1.0);
            let v_touch = v + a * (dt * frac);
            let xi_touch = xi + v * (dt * frac) + a * (0.5 * (dt * frac) * (dt * frac));
            let err = xi_touch - flight.target_ned_m;
            return Outcome::Landed {
                impact_speed_m_s: v_touch.norm(),
                landing_error_m: (err.x * err.x + err.y * err.y).sqrt(),
                t_s: t - dt + dt * frac,
            };
        }
        xi = xi_next;
        v = v_next;
    }
    Outcome::Timeout
}
