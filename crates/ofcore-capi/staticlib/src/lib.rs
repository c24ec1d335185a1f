//! `libofcore.a`: the C ABI of `ofcore` ([`ofcore_capi`], whose `#[no_mangle]` functions this
//! archive exports) with the panic handler a `no_std` static library must bring.
//!
//! No panic is reachable from the API (the firmware library references no panic machinery:
//! tested); should one ever be, the handler spins, leaving the firmware's watchdog to reset.
#![no_std]
#![deny(missing_docs)]

pub use ofcore_capi::*;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
