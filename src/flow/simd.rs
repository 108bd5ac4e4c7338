//! Run-time choice between a portable build of the hot loops and one compiled for AVX2 + FMA.
//!
//! The hot loops are plain Rust written so that LLVM auto-vectorizes them. The [`kernel!`]
//! macro compiles each one twice: once for the crate's baseline target (SSE2 on x86-64) and
//! once inside a `#[target_feature(enable = "avx2,fma")]` wrapper, chosen at run time. Rust
//! never contracts `a * b + c` into a fused multiply-add on its own and LLVM does not reorder
//! floating-point reductions without fast-math flags, so both builds give **bit-identical**
//! results; only the vector width differs (the unit test `simd_paths_are_bit_identical` in
//! `farneback.rs` checks it).

use std::sync::atomic::{AtomicU8, Ordering};

const UNKNOWN: u8 = 0;
const WIDE: u8 = 1;
const PORTABLE: u8 = 2;

static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);

/// Whether the AVX2 + FMA builds of the kernels may run on this CPU.
#[inline]
pub(crate) fn wide_enabled() -> bool {
    match STATE.load(Ordering::Relaxed) {
        WIDE => true,
        PORTABLE => false,
        _ => {
            let ok = detect();
            STATE.store(if ok { WIDE } else { PORTABLE }, Ordering::Relaxed);
            ok
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> bool {
    false
}

/// Forces the portable kernels (`true`) or returns to run-time detection (`false`).
/// For tests that compare the two builds.
#[cfg(test)]
pub(crate) fn force_portable(on: bool) {
    STATE.store(if on { PORTABLE } else { UNKNOWN }, Ordering::Relaxed);
}

/// Defines `fn $name(args)` whose body is compiled twice (portable and AVX2 + FMA) and picked
/// at run time; see the module documentation.
macro_rules! kernel {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn wide($($arg: $ty),*) {
                    body($($arg),*)
                }
                if $crate::flow::simd::wide_enabled() {
                    // SAFETY: `wide_enabled()` has checked at run time that this CPU supports
                    // AVX2 and FMA, the only requirement of the `target_feature` function.
                    return unsafe { wide($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

pub(crate) use kernel;
