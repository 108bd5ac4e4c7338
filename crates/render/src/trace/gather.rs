//! Texel-quad loads of a packet: lane by lane, or with AVX2 / AVX-512 masked gathers.

/// Texel-quad loads of a packet: `data[idx[l]]` for every lane, 0 where the
/// index is out of bounds. The loaded words are the same whatever the
/// implementation; only the instructions differ.
pub(super) trait Gather: Copy {
    fn gather<const L: usize>(self, data: &[u32], idx: &[u32; L]) -> [u32; L];
}

/// Lane-by-lane loads (any CPU).
#[derive(Clone, Copy)]
pub(super) struct ScalarGather;

impl Gather for ScalarGather {
    #[inline(always)]
    fn gather<const L: usize>(self, data: &[u32], idx: &[u32; L]) -> [u32; L] {
        let mut out = [0u32; L];
        for l in 0..L {
            out[l] = data.get(idx[l] as usize).copied().unwrap_or(0);
        }
        out
    }
}

/// AVX2 masked gathers, 8 lanes per instruction. A value of this type is a
/// proof that the CPU supports AVX2: it is only created inside functions
/// compiled with `#[target_feature(enable = "avx2")]` (or a superset), which
/// are only called after run-time detection.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Avx2Gather(pub(super) ());

#[cfg(target_arch = "x86_64")]
impl Gather for Avx2Gather {
    #[inline(always)]
    fn gather<const L: usize>(self, data: &[u32], idx: &[u32; L]) -> [u32; L] {
        if !L.is_multiple_of(8) || data.len() > i32::MAX as usize {
            return ScalarGather.gather(data, idx);
        }
        let mut out = [0u32; L];
        for c in (0..L).step_by(8) {
            // SAFETY: `self` proves AVX2 support (see the type). The 8-lane
            // loads and stores stay inside the 8-element chunks of `idx` and
            // `out`;
            // the gather reads `data[i[l]]` only for the lanes whose mask is
            // set, i.e. `i[l] < data.len()` (unsigned; `data.len() ≤ i32::MAX`
            // so the gather's signed 32-bit index is the same value).
            unsafe { gather8_avx2(data, &idx[c..c + 8], &mut out[c..c + 8]) };
        }
        out
    }
}

/// AVX-512 masked gathers, 16 lanes per instruction (8-lane packets use
/// [`Avx2Gather`]). Like `Avx2Gather`, a value proves AVX-512 F support: it is
/// only created inside functions compiled with AVX-512 enabled.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Avx512Gather(pub(super) ());

#[cfg(target_arch = "x86_64")]
impl Gather for Avx512Gather {
    #[inline(always)]
    fn gather<const L: usize>(self, data: &[u32], idx: &[u32; L]) -> [u32; L] {
        if !L.is_multiple_of(16) || data.len() > i32::MAX as usize {
            return Avx2Gather(()).gather(data, idx);
        }
        let mut out = [0u32; L];
        for c in (0..L).step_by(16) {
            // SAFETY: `self` proves AVX-512 F support (and so AVX2); as in
            // `Avx2Gather`, only in-bounds lanes are read.
            unsafe { gather16_avx512(data, &idx[c..c + 16], &mut out[c..c + 16]) };
        }
        out
    }
}

/// `o[l] = data[i[l]]` if `i[l] < data.len()`, else 0, for 16 lanes.
///
/// # Safety
/// The CPU must support AVX-512 F; `i` and `o` must have 16 elements and
/// `data.len() ≤ i32::MAX`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn gather16_avx512(data: &[u32], i: &[u32], o: &mut [u32]) {
    use std::arch::x86_64::*;
    debug_assert!(i.len() == 16 && o.len() == 16 && data.len() <= i32::MAX as usize);
    let vi = _mm512_loadu_si512(i.as_ptr().cast());
    let mask = _mm512_cmplt_epu32_mask(vi, _mm512_set1_epi32(data.len() as i32));
    let v =
        _mm512_mask_i32gather_epi32::<4>(_mm512_setzero_si512(), mask, vi, data.as_ptr().cast());
    _mm512_storeu_si512(o.as_mut_ptr().cast(), v);
}

/// `o[l] = data[i[l]]` if `i[l] < data.len()`, else 0, for 8 lanes.
///
/// # Safety
/// The CPU must support AVX2; `i` and `o` must have 8 elements and
/// `data.len() ≤ i32::MAX`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn gather8_avx2(data: &[u32], i: &[u32], o: &mut [u32]) {
    use std::arch::x86_64::*;
    debug_assert!(i.len() == 8 && o.len() == 8 && data.len() <= i32::MAX as usize);
    let vi = _mm256_loadu_si256(i.as_ptr().cast());
    // Unsigned `i < len` as a signed compare of both sides shifted by 2^31.
    let bias = _mm256_set1_epi32(i32::MIN);
    let len = _mm256_set1_epi32(data.len() as i32);
    let mask = _mm256_cmpgt_epi32(_mm256_xor_si256(len, bias), _mm256_xor_si256(vi, bias));
    let v =
        _mm256_mask_i32gather_epi32::<4>(_mm256_setzero_si256(), data.as_ptr().cast(), vi, mask);
    _mm256_storeu_si256(o.as_mut_ptr().cast(), v);
}
