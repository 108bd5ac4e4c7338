//! Lane-wise arithmetic of the packets: selects and bit tricks the compiler vectorizes.

use crate::texture::floor_i32;

/// `Some((a, b))` if every lane of `x` is `a = x[0]` or `b` (`b` = the
/// last lane different from `a`, or `a` itself), `None` if there are more
/// than two values.
#[inline(always)]
pub(super) fn two_values<const L: usize>(x: &[u32; L]) -> Option<(u32, u32)> {
    let a = x[0];
    let mut b = a;
    for l in 0..L {
        b = if x[l] != a { x[l] } else { b };
    }
    let mut third = 0u32;
    for l in 0..L {
        third |= u32::from((x[l] != a) & (x[l] != b));
    }
    (third == 0).then_some((a, b))
}

/// Brightness (0–1) to an 8-bit level, rounded, saturating, NaN → 0.
#[inline(always)]
pub(super) fn to_u8(v: f32) -> u8 {
    let x = v * 255.0 + 0.5;
    let x = if x > 0.0 { x } else { 0.0 }; // also maps NaN to 0
    let x = if x < 255.0 { x } else { 255.0 };
    floor_i32(x).0 as u8
}

/// Fast, continuous approximation of log2 (error < 0.01): exponent plus a
/// quadratic in the mantissa. Used only for the texture level of detail.
#[inline(always)]
pub(super) fn fast_log2(x: f32) -> f32 {
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xFF) as i32 - 127;
    let m = f32::from_bits((bits & 0x007F_FFFF) | 0x3F80_0000) - 1.0;
    e as f32 + m * (1.346_607 - 0.346_607 * m)
}

/// `min` that compiles to a single SIMD instruction (returns `b` if either is NaN).
#[inline(always)]
pub(super) fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` that compiles to a single SIMD instruction (returns `b` if either is NaN).
#[inline(always)]
pub(super) fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}
