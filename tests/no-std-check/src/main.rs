//! Link check: a bare-metal binary with no global allocator that calls into
//! every core crate. If `std` or `alloc` creeps into any of them (through a
//! dependency or a feature), this binary stops linking.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::metrics::Ope;

/// A 2→2 linear layer and softmax on an arena buffer, and a weights-container open: pulls the
/// pvtrack-nn kernels and postcard into the link.
fn nn_check(x: f32) -> f32 {
    static WEIGHT: [f32; 4] = [0.5, -1.0, 2.0, 0.25];
    static BIAS: [f32; 2] = [0.1, -0.1];
    let mut arena = pvtrack_nn::Arena::<8>::new();
    let mut bump = arena.bump();
    let Ok(mut input) = bump.tensor(pvtrack_nn::Shape::of([1, 2])) else {
        return -1.0;
    };
    input.data_mut().copy_from_slice(&[x, 1.0]);
    let Ok(mut out) = bump.tensor(pvtrack_nn::Shape::of([1, 2])) else {
        return -1.0;
    };
    let layer = pvtrack_nn::Tensor::new(&WEIGHT, pvtrack_nn::Shape::of([2, 2])).and_then(|w| {
        pvtrack_nn::Linear::new(
            w,
            pvtrack_nn::Tensor::new(&BIAS, pvtrack_nn::Shape::of([2]))?,
        )
    });
    let Ok(layer) = layer else { return -1.0 };
    if layer.forward(input.view(), &mut out).is_err() {
        return -1.0;
    }
    pvtrack_nn::softmax_rows(out.data_mut(), 2);
    let opened = pvtrack_nn::Weights::<u32>::open(&[]).is_ok() as u8 as f32;
    out.data()[0] + opened
}

/// A target state framed for the robot link into a static buffer, decoded
/// back by the stream decoder, and cut into CAN segments and reassembled:
/// pulls the link's postcard, COBS and CRC code into the link check.
fn link_check(b: &Box3) -> f32 {
    use pvtrack_link::{
        can, encode_frame, encode_wire, FrameDecoder, Message, Reassembler, TargetState,
        TrackState, MAX_FRAME_LEN, WIRE_CAPACITY,
    };
    static mut WIRE: [u8; WIRE_CAPACITY + 2] = [0; WIRE_CAPACITY + 2];
    let msg = Message::Target(TargetState {
        seq: 1,
        time_us: 100_000,
        bbox: pvtrack_tracker::reporter::wire_box(b),
        velocity: [1.0, 0.0, 0.0],
        confidence: 0.9,
        state: TrackState::Tracking,
    });
    // SAFETY: the only reference to WIRE, taken once on this single thread
    // (no interrupt handler touches it).
    let wire = unsafe { &mut *core::ptr::addr_of_mut!(WIRE) };
    let Ok(len) = encode_wire(&msg, wire) else {
        return -1.0;
    };
    let mut decoder = FrameDecoder::new();
    let mut accepted = 0.0;
    for &byte in &wire[..len] {
        if let Some(Ok(_)) = decoder.push(byte) {
            accepted += 1.0;
        }
    }
    let mut raw = [0u8; MAX_FRAME_LEN];
    let Ok(raw_len) = encode_frame(&msg, &mut raw) else {
        return -1.0;
    };
    let mut reassembler = Reassembler::new(50);
    let _ = can::segment(&raw[..raw_len], can::CLASSIC_SEGMENT, false, |seg| {
        if let Some(Ok(_)) = reassembler.push(seg, 0) {
            accepted += 1.0;
        }
        Ok::<(), ()>(())
    });
    accepted
}

/// The person nearest the bearing in a few returns, the latch's buffers in a static: pulls the
/// "who to follow" step (`pvtrack_tracker::latch`) into the link check.
fn latch_check(p: &Point) -> f32 {
    use pvtrack_tracker::latch::{Aim, Latch};
    static mut LATCH: Latch = Latch::new();
    // SAFETY: the only reference to LATCH, taken once on this single thread.
    let latch = unsafe { &mut *core::ptr::addr_of_mut!(LATCH) };
    let scan = [*p, Point::new(p.x, p.y + 0.1, p.z + 0.5, 0.2)];
    match latch.find(&scan, &Aim::AHEAD) {
        Ok(b) => b.h,
        Err(_) => -1.0,
    }
}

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
    let s = ope.success() + nn_check(local.x) + link_check(&b) + latch_check(&p);
    // Keep the result observable so nothing is optimised away.
    unsafe { core::ptr::write_volatile(0x2000_0000 as *mut f32, s) };
    loop {}
}
