//! Link check: a bare-metal binary with no global allocator that calls into
//! every core crate. If `std` or `alloc` creeps into any of them (through a
//! dependency or a feature), this binary stops linking.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::metrics::Ope;

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    loop {}
}

/// Entry point; a real firmware would be started by its reset handler.
#[no_mangle]
pub extern "C" fn _start() -> ! {
    let b = Box3::new([8.75, -1.8, -0.6], 0.48, 1.2, 1.89, 0.2);
    let p = Point::new(8.7, -1.8, -0.5, 0.3);
    let local = b.to_local(&p);
    let mut ope = Ope::new();
    ope.add(local.x, local.y);
    let s = ope.success();
    // Keep the result observable so nothing is optimised away.
    unsafe { core::ptr::write_volatile(0x2000_0000 as *mut f32, s) };
    loop {}
}
