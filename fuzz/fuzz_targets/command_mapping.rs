//! Eq (22) with limits on arbitrary forces, headings and limits: no panic; a command is finite,
//! its thrust within the limits, and its thrust vector parallel to `u` when nothing saturated.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ofcore::command_mapping::{map_command, thrust_vector_ned, CommandLimits, Inversion};
use ofcore_fuzz::{finite, Bytes};

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let u = b.vec3();
    let yaw = b.f32();
    let limits = CommandLimits {
        max_thrust_n: b.f32(),
        min_thrust_n: b.f32(),
        max_tilt_rad: b.f32(),
        inversion: if b.u8() % 2 == 0 {
            Inversion::Exact
        } else {
            Inversion::Paper
        },
    };
    let Ok(c) = map_command(&u, yaw, &limits) else {
        return;
    };
    assert!(
        finite(&[c.thrust_n, c.roll_rad, c.pitch_rad, c.yaw_rad]),
        "{c:?}"
    );
    assert!(finite(c.force_ned_n.as_slice()));
    assert!(
        c.thrust_n >= 0.0 && c.thrust_n <= limits.max_thrust_n * (1.0 + 1e-5),
        "{c:?} {limits:?}"
    );
    let n = u.norm();
    if !c.saturation.any()
        && limits.inversion == Inversion::Exact
        && n > 1e-3
        && n < 1e6
        && yaw.abs() < 100.0
    {
        let t = thrust_vector_ned(c.thrust_n, c.roll_rad, c.pitch_rad, c.yaw_rad);
        assert!(
            (t - u).norm() <= 1e-3 * n,
            "thrust {t:?} not parallel to u {u:?}"
        );
    }
});
