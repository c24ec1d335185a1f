//! Eq (3)-(7) on arbitrary point sets, normals, rates and attitudes: no panic; a result is
//! finite or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ofcore::spherical_flow::{
    point_set_moments, project, translational_flow, translational_flow_from_tracks,
};
use ofcore::{Mat3, Vec3};
use ofcore_fuzz::{finite, Bytes};

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let n = (b.u8() % 48) as usize;
    let prev: Vec<Vec3> = (0..n).map(|_| b.vec3()).collect();
    let curr: Vec<Vec3> = (0..n).map(|_| b.vec3()).collect();
    let eta = b.vec3();
    let omega = b.vec3();
    let q_dot = b.vec3();
    let r = Mat3::from_fn(|_, _| b.f32());
    let dt = b.f32();
    for p in &prev {
        if let Ok(u) = project(p) {
            assert!(finite(u.as_slice()));
        }
    }
    if let Ok(m) = point_set_moments(&prev, &eta) {
        assert!(m.used >= 3);
        if let Ok(w) = translational_flow(&m.q_body, &q_dot, &m.q_matrix_body, &omega, &r) {
            assert!(finite(w.as_slice()), "w {w:?}");
        }
    }
    if let Ok(w) = translational_flow_from_tracks(&prev, &curr, dt, &eta, &omega, &r) {
        assert!(finite(w.as_slice()), "w {w:?}");
    }
});
