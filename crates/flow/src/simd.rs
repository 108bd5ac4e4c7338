//! Run-time choice between a portable build of the hot loops and builds compiled for wider
//! vector units (AVX2 + FMA, and AVX-512).
//!
//! The hot loops are plain Rust written so that LLVM auto-vectorizes them. The [`kernel!`]
//! macro compiles each one three times: for the crate's baseline target (SSE2 on x86-64),
//! inside a `#[target_feature(enable = "avx2,fma")]` wrapper, and inside an AVX-512
//! (F, VL, BW, DQ) wrapper; the widest the CPU supports is chosen at run time. Rust never
//! contracts `a * b + c` into a fused multiply-add on its own and LLVM does not reorder
//! floating-point reductions without fast-math flags, so every build gives **bit-identical**
//! results; only the vector width differs (the unit test `simd_paths_are_bit_identical` in
//! `farneback.rs` checks it).
//!
//! The environment variable `GAZESTAB_SIMD` (`portable`, `avx2` or `avx512`) caps the choice,
//! e.g. to compare the builds' speed in one benchmark run; a level the CPU lacks is never used.

use std::sync::atomic::{AtomicU8, Ordering};

const UNKNOWN: u8 = 0;
/// The baseline build.
pub(crate) const PORTABLE: u8 = 1;
/// AVX2 + FMA.
pub(crate) const AVX2: u8 = 2;
/// AVX-512 F/VL/BW/DQ (implies AVX2 + FMA).
pub(crate) const AVX512: u8 = 3;

static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);

/// The vector level in use: [`PORTABLE`], [`AVX2`] or [`AVX512`].
#[inline]
pub(crate) fn level() -> u8 {
    match STATE.load(Ordering::Relaxed) {
        UNKNOWN => {
            let l = detect().min(requested());
            STATE.store(l, Ordering::Relaxed);
            l
        }
        l => l,
    }
}

/// The vector level in use, by name (`portable`, `avx2`, `avx512`), for benchmark reports.
pub fn level_name() -> &'static str {
    match level() {
        AVX512 => "avx512",
        AVX2 => "avx2",
        _ => "portable",
    }
}

/// Whether the AVX2 + FMA (or wider) builds of the kernels may run on this CPU.
#[inline]
pub(crate) fn wide_enabled() -> bool {
    level() >= AVX2
}

/// The cap set by `GAZESTAB_SIMD` (no cap when unset or unrecognised).
fn requested() -> u8 {
    match std::env::var("GAZESTAB_SIMD").as_deref() {
        Ok("portable") => PORTABLE,
        Ok("avx2") => AVX2,
        _ => AVX512,
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> u8 {
    let avx512 = std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx512vl")
        && std::is_x86_feature_detected!("avx512bw")
        && std::is_x86_feature_detected!("avx512dq");
    let avx2 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
    match (avx2, avx512) {
        (true, true) => AVX512,
        (true, false) => AVX2,
        _ => PORTABLE,
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> u8 {
    PORTABLE
}

/// Forces a level (capped by what the CPU supports), or returns to run-time detection with
/// [`UNKNOWN`] (`0`). For tests that compare the builds.
#[cfg(test)]
pub(crate) fn force(l: u8) {
    let l = if l == UNKNOWN {
        UNKNOWN
    } else {
        l.min(detect())
    };
    STATE.store(l, Ordering::Relaxed);
}

/// Serialises the tests that force a level (the level is process-wide).
#[cfg(test)]
pub(crate) static FORCE_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Every level this CPU can run, for tests: the portable one first.
#[cfg(test)]
pub(crate) fn available() -> Vec<u8> {
    (PORTABLE..=detect()).collect()
}

/// Defines `fn $name(args)` whose body is compiled three times (portable, AVX2 + FMA,
/// AVX-512) and picked at run time; see the module documentation.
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
                #[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512bw,avx512dq")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn wider($($arg: $ty),*) {
                    body($($arg),*)
                }
                match $crate::simd::level() {
                    // SAFETY: `level()` has checked at run time that this CPU supports every
                    // feature the `target_feature` function enables.
                    $crate::simd::AVX512 => return unsafe { wider($($arg),*) },
                    // SAFETY: as above (AVX2 and FMA).
                    $crate::simd::AVX2 => return unsafe { wide($($arg),*) },
                    _ => {}
                }
            }
            body($($arg),*)
        }
    };
}

pub(crate) use kernel;
