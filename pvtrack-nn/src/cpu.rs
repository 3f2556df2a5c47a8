//! Run-time CPU features: the x86-64 AVX paths of the kernels. Every path multiplies then
//! adds in the same order (never a fused multiply-add), so each gives the same bits as the
//! baseline code and as the Cortex-M7.

/// Whether this x86-64 CPU and OS run AVX (CPUID's AVX and OSXSAVE bits, and XCR0 saving the
/// SSE and AVX state), asked once and remembered.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx() -> bool {
    use core::sync::atomic::{AtomicU8, Ordering};
    const UNKNOWN: u8 = 0;
    const NO: u8 = 1;
    const YES: u8 = 2;
    static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);
    match STATE.load(Ordering::Relaxed) {
        NO => false,
        YES => true,
        _ => {
            // SAFETY: CPUID exists on every x86-64 CPU; XGETBV is only run when CPUID says the
            // OS enabled it (OSXSAVE).
            let yes = unsafe {
                use core::arch::x86_64::{__cpuid, _xgetbv};
                let ecx = __cpuid(1).ecx;
                let (avx, osxsave) = (ecx & (1 << 28) != 0, ecx & (1 << 27) != 0);
                avx && osxsave && _xgetbv(0) & 0b110 == 0b110
            };
            STATE.store(if yes { YES } else { NO }, Ordering::Relaxed);
            yes
        }
    }
}

/// Runs `f` in a function compiled with AVX, so that the `#[inline(always)]` loops `f` calls
/// are vectorised eight wide instead of four; answers `None` (without running `f`) where the
/// CPU has no AVX.
#[inline(always)]
pub(crate) fn with_avx<R>(f: impl FnOnce() -> R) -> Option<R> {
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        /// # Safety
        /// The CPU must support AVX.
        #[target_feature(enable = "avx")]
        unsafe fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU supports AVX (just checked).
        return Some(unsafe { run(f) });
    }
    let _ = f;
    None
}
