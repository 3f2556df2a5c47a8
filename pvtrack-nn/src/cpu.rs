//! Run-time CPU features: the x86-64 AVX paths of the kernels. Every path multiplies then
//! adds in the same order (never a fused multiply-add), so each gives the same bits as the
//! baseline code and as the Cortex-M7.

/// Whether this x86-64 CPU and OS run AVX (CPUID's AVX and OSXSAVE bits, and XCR0 saving the
/// SSE and AVX state), asked once and remembered.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx() -> bool {
    static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);
    // SAFETY: CPUID exists on every x86-64 CPU; XGETBV is only run when CPUID says the OS
    // enabled it (OSXSAVE).
    remembered(&STATE, || unsafe {
        use core::arch::x86_64::{__cpuid, _xgetbv};
        let ecx = __cpuid(1).ecx;
        let (avx, osxsave) = (ecx & (1 << 28) != 0, ecx & (1 << 27) != 0);
        avx && osxsave && _xgetbv(0) & 0b110 == 0b110
    })
}

/// Whether this x86-64 CPU and OS run AVX-512 F and DQ (CPUID leaf 7's bits, and XCR0 saving
/// the opmask and all 512-bit register state as well), asked once and remembered.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx512() -> bool {
    static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);
    // SAFETY: as in `has_avx`, which is checked first (it checks OSXSAVE); leaf 7 exists when
    // the highest leaf (CPUID 0's EAX) reaches it.
    remembered(&STATE, || unsafe {
        use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
        if !has_avx() || __cpuid(0).eax < 7 {
            return false;
        }
        let ebx = __cpuid_count(7, 0).ebx;
        let (f, dq) = (ebx & (1 << 16) != 0, ebx & (1 << 17) != 0);
        f && dq && _xgetbv(0) & 0b1110_0110 == 0b1110_0110
    })
}

#[cfg(target_arch = "x86_64")]
use core::sync::atomic::{AtomicU8, Ordering};
#[cfg(target_arch = "x86_64")]
const UNKNOWN: u8 = 0;

/// `probe()`, asked the first time only: its answer is kept in `state`.
#[cfg(target_arch = "x86_64")]
fn remembered(state: &AtomicU8, probe: impl FnOnce() -> bool) -> bool {
    const NO: u8 = 1;
    const YES: u8 = 2;
    match state.load(Ordering::Relaxed) {
        NO => false,
        YES => true,
        _ => {
            let yes = probe();
            state.store(if yes { YES } else { NO }, Ordering::Relaxed);
            yes
        }
    }
}

/// `fn $name(args) -> R` that calls `$kernel(args)`, an `#[inline(always)]` function, from a
/// function compiled with AVX where the CPU has it, so that its loops are vectorised eight
/// wide instead of four; with `, avx512` after the kernel, from one compiled with AVX-512
/// where the CPU has that, sixteen wide.
///
/// A named kernel, not a closure: a closure handed to a `#[target_feature]` function is not
/// always inlined into it, and then runs without AVX; the 3×3 convolution's was not (its AVX
/// wrapper was a lone jump to it), found by disassembling the bench.
macro_rules! with_avx {
    (fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $kernel:path) => {
        $crate::cpu::with_avx!(@ $name($($arg: $ty),*) $(-> $ret)? = $kernel, {});
    };
    (fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $kernel:path, avx512) => {
        $crate::cpu::with_avx!(@ $name($($arg: $ty),*) $(-> $ret)? = $kernel, {
            /// # Safety
            /// The CPU must support AVX-512 F and DQ.
            #[target_feature(enable = "avx,avx2,avx512f,avx512dq")]
            unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                $kernel($($arg),*)
            }
            if $crate::cpu::has_avx512() {
                // SAFETY: the CPU supports AVX-512 (just checked).
                return unsafe { avx512($($arg),*) };
            }
        });
    };
    (@ $name:ident($($arg:ident: $ty:ty),*) $(-> $ret:ty)? = $kernel:path, { $($wide:tt)* }) => {
        fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                $($wide)*
                /// # Safety
                /// The CPU must support AVX.
                #[target_feature(enable = "avx")]
                unsafe fn avx($($arg: $ty),*) $(-> $ret)? {
                    $kernel($($arg),*)
                }
                if $crate::cpu::has_avx() {
                    // SAFETY: the CPU supports AVX (just checked).
                    return unsafe { avx($($arg),*) };
                }
            }
            $kernel($($arg),*)
        }
    };
}
pub(crate) use with_avx;
