//! Eq (28) and the flow filter on arbitrary displacements, frame intervals, rates, attitudes
//! and parameters: no panic; a result is finite or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ofcore::affine_flow::{flow_from_affine, AffineDisplacement, AffineFlowParams, DivergenceForm};
use ofcore::low_pass::LowPass3;
use ofcore::{Attitude, Mat2, Vec2};
use ofcore_fuzz::{finite, Bytes};

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let disp = AffineDisplacement {
        a: Mat2::new(b.f32(), b.f32(), b.f32(), b.f32()),
        b_px: Vec2::new(b.f32(), b.f32()),
    };
    let dt = b.f32();
    let omega = b.vec3();
    let q = [b.f32(), b.f32(), b.f32(), b.f32()];
    let Ok(att) = Attitude::from_wxyz(q).or_else(|_| Attitude::from_euler_rad(q[0], q[1], q[2]))
    else {
        return;
    };
    let params = AffineFlowParams {
        f_px: b.f32(),
        divergence: if b.u8() % 2 == 0 {
            DivergenceForm::A11
        } else {
            DivergenceForm::MeanDiagonal
        },
        tilt_compensation: b.u8() % 2 == 0,
        min_cos_tilt: b.f32(),
    };
    let mut filter = LowPass3::new(b.f32());
    if let Ok(w) = flow_from_affine(&disp, dt, &omega, &att, &params) {
        assert!(finite(w.as_slice()), "w {w:?}");
        for _ in 0..4 {
            if let Some(y) = filter.update(&w, b.f32()) {
                assert!(finite(y.as_slice()), "filtered {y:?}");
            }
        }
    }
});
