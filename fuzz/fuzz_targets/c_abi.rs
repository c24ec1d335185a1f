//! The C ABI on raw bytes: the fuzzer's bytes become `OfParams` and a sequence of
//! `OfMeasurements`, modes and time steps, bit for bit (every pattern of their integers and
//! floats, the padding too). Every call must return a documented code, and every command the
//! controller gives must be finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ofcore_capi::*;
use std::mem::{size_of, MaybeUninit};

/// A `T` from the next `size_of::<T>()` bytes (zeros past the end).
fn take<T: Copy>(data: &mut &[u8], base: T) -> T {
    let mut v = MaybeUninit::new(base);
    let n = size_of::<T>().min(data.len());
    // SAFETY: T is one of the C ABI's #[repr(C)] structs of integers and floats, for which every
    // bit pattern is a value; at most size_of::<T>() bytes are copied into it.
    unsafe { std::ptr::copy_nonoverlapping(data.as_ptr(), v.as_mut_ptr().cast::<u8>(), n) };
    *data = &data[n..];
    // SAFETY: initialised from `base`, then overwritten with valid bytes.
    unsafe { v.assume_init() }
}

fn finite(o: &OfOutput) -> bool {
    let v = |v: &OfVec3| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
    o.thrust_n.is_finite()
        && v(&o.attitude_sp_rad)
        && v(&o.torque_body_nm)
        && v(&o.force_ned_n)
        && v(&o.force_limited_ned_n)
        && v(&o.w_ned_1_s)
        && o.k_i_1_s.is_finite()
        && v(&o.flow_bias_ned_1_s)
}

fuzz_target!(|bytes: &[u8]| {
    let mut data = bytes;
    let mut paper = MaybeUninit::<OfParams>::uninit();
    // SAFETY: a valid pointer to writable storage for an OfParams.
    assert_eq!(unsafe { of_params_paper(paper.as_mut_ptr()) }, OF_OK);
    // SAFETY: written by of_params_paper.
    let paper = unsafe { paper.assume_init() };
    let params: OfParams = take(&mut data, paper);
    let mut ctrl = Box::new(OfController {
        magic: 0,
        reserved: 0,
        self_addr: 0,
        storage: [0; OF_CONTROLLER_STORAGE_BYTES],
    });
    // SAFETY: valid pointers.
    let init = unsafe { of_controller_init(&mut *ctrl, &params) };
    assert!(init == OF_OK || init == OF_ERR_BAD_PARAMS, "init {init}");
    // SAFETY: a valid pointer.
    assert_eq!(unsafe { of_params_check(&params) }, init);
    let mut none = MaybeUninit::<OfMeasurements>::uninit();
    // SAFETY: a valid pointer to writable storage.
    assert_eq!(unsafe { of_measurements_none(none.as_mut_ptr()) }, OF_OK);
    // SAFETY: written by of_measurements_none.
    let none = unsafe { none.assume_init() };
    for _ in 0..8 {
        if data.is_empty() {
            break;
        }
        let meas: OfMeasurements = take(&mut data, none);
        let (mode, dt): (u8, f32) = (take(&mut data, 0u8), take(&mut data, 0.01f32));
        let mut out = OfOutput::default();
        // SAFETY: valid pointers.
        let st = unsafe { of_controller_update(&mut *ctrl, &meas, mode, dt, &mut out) };
        if init != OF_OK {
            assert_eq!(st, OF_ERR_NOT_INITIALISED);
            continue;
        }
        assert!(st == OF_OK || st == OF_ERR_BAD_INPUT, "update {st}");
        assert!(finite(&out), "{out:?}");
    }
});
