//! The controller, over a sequence of steps with arbitrary measurements, modes and time steps:
//! no panic, and every output finite (the controller promises it for any input).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ofcore::affine_flow::AffineDisplacement;
use ofcore::controller::{Controller, ControllerParams, FlowSample, FrameImu, Measurements, Mode};
use ofcore::obstacle_avoidance::{ObstacleMeasurement, ObstacleParams};
use ofcore::{Attitude, Mat2, Vec2};
use ofcore_fuzz::{finite, Bytes};

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let mut p = ControllerParams::<2>::paper();
    p.obstacles[0] = ObstacleParams {
        enabled: true,
        alpha: 0.1,
        k_o_m_s2: 21.0,
    };
    p.obstacles[1] = ObstacleParams {
        enabled: true,
        alpha: 0.5,
        k_o_m_s2: 80.0,
    };
    let Ok(mut c) = Controller::new(p) else {
        return;
    };
    for _ in 0..16 {
        if b.is_empty() {
            break;
        }
        let flags = b.u8();
        let mut m = Measurements::<2>::none();
        if flags & 1 != 0 {
            let q = [b.f32(), b.f32(), b.f32(), b.f32()];
            m.attitude = Attitude::from_wxyz(q)
                .or_else(|_| Attitude::from_euler_rad(q[0], q[1], q[2]))
                .ok();
        }
        if flags & 2 != 0 {
            m.omega_body_rad_s = Some(b.vec3());
        }
        m.flow = match b.u8() % 3 {
            0 => FlowSample::Missing,
            1 => FlowSample::Ned {
                w_ned_1_s: b.vec3(),
                quality: b.u8(),
            },
            _ => FlowSample::Affine {
                displacement: AffineDisplacement {
                    a: Mat2::new(b.f32(), b.f32(), b.f32(), b.f32()),
                    b_px: Vec2::new(b.f32(), b.f32()),
                },
                frame_dt_s: b.f32(),
                quality: b.u8(),
                frame_imu: if flags & 64 != 0 {
                    let q = [b.f32(), b.f32(), b.f32(), b.f32()];
                    Attitude::from_wxyz(q).ok().map(|attitude| FrameImu {
                        omega_body_rad_s: b.vec3(),
                        attitude,
                    })
                } else {
                    None
                },
            },
        };
        if flags & 4 != 0 {
            m.target_bearing_body = Some(b.vec3());
        }
        for (k, slot) in m.obstacles.iter_mut().enumerate() {
            if flags & (8 << k) != 0 {
                *slot = Some(ObstacleMeasurement {
                    bearing_body: b.vec3(),
                    w_ned_1_s: b.vec3(),
                });
            }
        }
        if flags & 32 != 0 {
            m.height_m = Some(b.f32());
        }
        if flags & 128 != 0 {
            // Ages: wild, or a plausible one the history covers.
            (m.flow_age_s, m.target_age_s) = (b.f32(), (b.u8() % 31) as f32 * 0.01);
        }
        let mode = [
            Mode::Tracking,
            Mode::TrackingWithAvoidance,
            Mode::ConstantFlow,
            Mode::Hover,
        ][(b.u8() % 4) as usize];
        let o = c.update(&m, mode, b.f32());
        let mut all = vec![o.thrust_n];
        all.extend(o.attitude_sp_rad.iter());
        all.extend(o.torque_body_nm.iter());
        all.extend(o.force_ned_n.iter());
        all.extend(o.force_limited_ned_n.iter());
        all.extend(o.w_ned_1_s.iter());
        assert!(finite(&all), "non-finite output {o:?} for {m:?}");
        assert!(o.thrust_n >= 0.0);
        assert!(
            !o.status.internal_fault,
            "the last-resort guard fired for {m:?}"
        );
        if flags & 64 != 0 {
            c.reset();
        }
    }
});
