//! The per-pixel normal equations of Farnebäck's displacement estimate (OpenCV's
//! `FarnebackUpdateMatrices`).
//!
//! With the expansions of both frames, `A = (A₁(x) + A₂(x + d))/2` and
//! `Δb = −(b₂(x + d) − b₁(x))/2 + A d` (Farnebäck 2003, eqs. 6–7, with the current displacement
//! d sampled bilinearly in the second frame), every pixel contributes `AᵀA` and `AᵀΔb` — three
//! distinct entries of the symmetric 2×2 matrix G and the two of h, stored row-planar as
//! `[G₁₁, G₁₂, G₂₂, h₁, h₂]`. A displaced sample is used only when its bilinear cell lies inside
//! the frame (otherwise A₁ alone and Δb = A d); the 5 pixels nearest each edge are attenuated
//! by OpenCV's weights.
//!
//! This is the hottest loop of the algorithm (a data-dependent bilinear gather of 5 channels
//! per pixel) and the one loop LLVM cannot vectorize by itself, so it has an explicit AVX2
//! version ([`avx2`]) next to the portable one; both evaluate the same operations in the same
//! order (no fused multiply-add) and give bit-identical results (tested below).

use super::poly_exp::CHANNELS;

/// Values per pixel of the matrix field.
pub(crate) const M_CHANNELS: usize = 5;

/// Spare values the second expansion needs after its last pixel (for the AVX2 loads).
pub(crate) const R1_TAIL: usize = 8;

/// The inputs of one row's update.
#[derive(Clone, Copy)]
pub(crate) struct RowInputs<'a> {
    /// Row index.
    pub y: usize,
    /// Level width.
    pub w: usize,
    /// Level height.
    pub h: usize,
    /// The row's flow, `2 w` interleaved values.
    pub flow: &'a [f32],
    /// The first expansion's row (row-planar, `5 w`).
    pub r0: &'a [f32],
    /// The whole second expansion (interleaved, 5 values per pixel), followed by
    /// [`R1_TAIL`] spare values for the vector loads.
    pub r1: &'a [f32],
    /// Border weight per column.
    pub border_x: &'a [f32],
    /// Border weight of this row.
    pub border_y: f32,
}

/// Matrix entries of one row into `m` (row-planar, `5 w` values).
pub(crate) fn update_row(inp: &RowInputs<'_>, m: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if super::simd::level() >= super::simd::AVX512 && avx2::fits(inp) {
        // SAFETY: `level()` has checked that the CPU supports AVX-512 F/VL/BW/DQ (and AVX2);
        // `fits` has checked the buffer sizes that `avx512::update_row` relies on.
        let done = unsafe { avx512::update_row(inp, m) };
        update_scalar(inp, done, m);
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if super::simd::wide_enabled() && avx2::fits(inp) {
        // SAFETY: `wide_enabled()` has checked that the CPU supports AVX2; `fits` has checked
        // the buffer sizes that `avx2::update_row` relies on (see its documentation).
        let done = unsafe { avx2::update_row(inp, m) };
        update_scalar(inp, done, m);
        return;
    }
    update_scalar(inp, 0, m);
}

/// The portable update of pixels `x0..w` of the row.
fn update_scalar(inp: &RowInputs<'_>, x0: usize, m: &mut [f32]) {
    let (w, h) = (inp.w, inp.h);
    let step = CHANNELS * w;
    let (xmax, ymax) = ((w - 1) as f32, (h - 1) as f32);
    let yf = inp.y as f32;
    let p = |c: usize, x: usize| inp.r0[c * w + x];
    for x in x0..w {
        let (dx, dy) = (inp.flow[2 * x], inp.flow[2 * x + 1]);
        let fx = x as f32 + dx;
        let fy = yf + dy;
        let (x1, y1) = (fx.floor(), fy.floor());
        let (mut r2, mut r3, r4, r5, r6);
        // Written as `0 <= x1 < w−1` in floating point so that NaN falls outside.
        if x1 >= 0.0 && x1 < xmax && y1 >= 0.0 && y1 < ymax {
            let (ax, ay) = (fx - x1, fy - y1);
            let a00 = (1.0 - ax) * (1.0 - ay);
            let a01 = ax * (1.0 - ay);
            let a10 = (1.0 - ax) * ay;
            let a11 = ax * ay;
            let base = y1 as usize * step + x1 as usize * CHANNELS;
            let s = |c: usize| {
                let q = &inp.r1[base + c..];
                a00 * q[0] + a01 * q[CHANNELS] + a10 * q[step] + a11 * q[step + CHANNELS]
            };
            r2 = s(0);
            r3 = s(1);
            r4 = (p(2, x) + s(2)) * 0.5;
            r5 = (p(3, x) + s(3)) * 0.5;
            r6 = (p(4, x) + s(4)) * 0.25;
        } else {
            r2 = 0.0;
            r3 = 0.0;
            r4 = p(2, x);
            r5 = p(3, x);
            r6 = p(4, x) * 0.5;
        }
        r2 = (p(0, x) - r2) * 0.5;
        r3 = (p(1, x) - r3) * 0.5;
        r2 += r4 * dy + r6 * dx;
        r3 += r6 * dy + r5 * dx;
        let scale = inp.border_x[x] * inp.border_y;
        let (r2, r3, r4, r5, r6) = (r2 * scale, r3 * scale, r4 * scale, r5 * scale, r6 * scale);
        m[x] = r4 * r4 + r6 * r6;
        m[w + x] = (r4 + r5) * r6;
        m[2 * w + x] = r5 * r5 + r6 * r6;
        m[3 * w + x] = r4 * r2 + r6 * r3;
        m[4 * w + x] = r6 * r2 + r5 * r3;
    }
}

/// The AVX2 update, 8 pixels at a time with hardware gathers.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use super::{RowInputs, CHANNELS, M_CHANNELS, R1_TAIL};
    use std::arch::x86_64::*;

    /// Whether the buffers have the sizes [`update_row`] requires and every offset fits in an
    /// `i32`.
    pub fn fits(inp: &RowInputs<'_>) -> bool {
        let (w, h) = (inp.w, inp.h);
        w >= 2
            && h >= 2
            && inp.y < h
            && inp.flow.len() >= 2 * w
            && inp.r0.len() >= CHANNELS * w
            && inp.border_x.len() >= w
            && inp.r1.len() >= CHANNELS * w * h + R1_TAIL
            && CHANNELS * w * h < i32::MAX as usize
    }

    /// Updates pixels `0..8⌊w/8⌋` of the row into `m` (row-planar, `5 w` values) and returns
    /// how many were done; the caller finishes the row with the portable code.
    ///
    /// # Safety
    /// The CPU must support AVX2 and [`fits`] must hold for `inp`; `m` must hold `5 w` values
    /// (checked). Every pixel offset read from `r1` is either 0 (masked lanes) or that of a
    /// bilinear cell whose four corners lie inside the frame (`0 ≤ x₁ < w − 1`,
    /// `0 ≤ y₁ < h − 1`); its 8-lane loads end at most [`R1_TAIL`] − 5 values past the last
    /// pixel, inside `r1` by `fits`. All other accesses are loads and stores within the checked
    /// lengths.
    #[target_feature(enable = "avx2")]
    pub unsafe fn update_row(inp: &RowInputs<'_>, m: &mut [f32]) -> usize {
        let (w, h) = (inp.w, inp.h);
        assert!(m.len() >= M_CHANNELS * w);
        let n8 = w / 8 * 8;
        let step = (CHANNELS * w) as i32;
        let r1 = inp.r1.as_ptr();
        let r0 = inp.r0.as_ptr();
        let flow = inp.flow.as_ptr();
        let out = m.as_mut_ptr();
        let xmax = _mm256_set1_ps((w - 1) as f32);
        let ymax = _mm256_set1_ps((h - 1) as f32);
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let half = _mm256_set1_ps(0.5);
        let quarter = _mm256_set1_ps(0.25);
        let yv = _mm256_set1_ps(inp.y as f32);
        let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
        let by = _mm256_set1_ps(inp.border_y);
        let stepv = _mm256_set1_epi32(step);
        let five = _mm256_set1_epi32(CHANNELS as i32);
        // De-interleaves (u, v) pairs: even lanes then odd lanes of each 128-bit half.
        let perm = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
        let mut x = 0;
        while x < n8 {
            let f0 = _mm256_permutevar8x32_ps(_mm256_loadu_ps(flow.add(2 * x)), perm);
            let f1 = _mm256_permutevar8x32_ps(_mm256_loadu_ps(flow.add(2 * x + 8)), perm);
            let dx = _mm256_permute2f128_ps::<0x20>(f0, f1);
            let dy = _mm256_permute2f128_ps::<0x31>(f0, f1);
            let fx = _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(x as f32), lane), dx);
            let fy = _mm256_add_ps(yv, dy);
            let x1 = _mm256_floor_ps(fx);
            let y1 = _mm256_floor_ps(fy);
            let inside = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(x1, zero),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(x1, xmax),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(y1, zero),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(y1, ymax),
                ),
            );
            let ax = _mm256_sub_ps(fx, x1);
            let ay = _mm256_sub_ps(fy, y1);
            let bx = _mm256_sub_ps(one, ax);
            let byy = _mm256_sub_ps(one, ay);
            let a00 = _mm256_mul_ps(bx, byy);
            let a01 = _mm256_mul_ps(ax, byy);
            let a10 = _mm256_mul_ps(bx, ay);
            let a11 = _mm256_mul_ps(ax, ay);
            // Masked lanes read offset 0 (always valid).
            let imask = _mm256_castps_si256(inside);
            let xi = _mm256_and_si256(_mm256_cvttps_epi32(x1), imask);
            let yi = _mm256_and_si256(_mm256_cvttps_epi32(y1), imask);
            let idx = _mm256_add_epi32(_mm256_mullo_epi32(yi, stepv), _mm256_mullo_epi32(xi, five));
            let mut offs = [0i32; 8];
            let mut wts = [[0f32; 8]; 4];
            _mm256_storeu_si256(offs.as_mut_ptr().cast(), idx);
            for (dst, a) in wts.iter_mut().zip([a00, a01, a10, a11]) {
                _mm256_storeu_ps(dst.as_mut_ptr(), a);
            }
            // Per pixel: the 5 channels of the 4 corners as 8-lane loads (lanes 5–7 unused),
            // blended with the pixel's weights in OpenCV's order.
            let mut v = [_mm256_setzero_ps(); 8];
            for (i, vi) in v.iter_mut().enumerate() {
                let p = r1.add(offs[i] as usize);
                let q = p.add(step as usize);
                let t = _mm256_add_ps(
                    _mm256_mul_ps(_mm256_broadcast_ss(&wts[0][i]), _mm256_loadu_ps(p)),
                    _mm256_mul_ps(
                        _mm256_broadcast_ss(&wts[1][i]),
                        _mm256_loadu_ps(p.add(CHANNELS)),
                    ),
                );
                let t = _mm256_add_ps(
                    t,
                    _mm256_mul_ps(_mm256_broadcast_ss(&wts[2][i]), _mm256_loadu_ps(q)),
                );
                *vi = _mm256_add_ps(
                    t,
                    _mm256_mul_ps(
                        _mm256_broadcast_ss(&wts[3][i]),
                        _mm256_loadu_ps(q.add(CHANNELS)),
                    ),
                );
            }
            // Transpose: channel c of pixels 0..8.
            let s = transpose5(&v);
            let sample = |c: usize| s[c];
            let p = |c: usize| _mm256_loadu_ps(r0.add(c * w + x));
            let (p0, p1, p2, p3, p4) = (p(0), p(1), p(2), p(3), p(4));
            let s0 = _mm256_and_ps(sample(0), inside);
            let s1 = _mm256_and_ps(sample(1), inside);
            let r4 = _mm256_blendv_ps(
                p2,
                _mm256_mul_ps(_mm256_add_ps(p2, sample(2)), half),
                inside,
            );
            let r5 = _mm256_blendv_ps(
                p3,
                _mm256_mul_ps(_mm256_add_ps(p3, sample(3)), half),
                inside,
            );
            let r6 = _mm256_blendv_ps(
                _mm256_mul_ps(p4, half),
                _mm256_mul_ps(_mm256_add_ps(p4, sample(4)), quarter),
                inside,
            );
            let r2 = _mm256_mul_ps(_mm256_sub_ps(p0, s0), half);
            let r3 = _mm256_mul_ps(_mm256_sub_ps(p1, s1), half);
            let r2 = _mm256_add_ps(
                r2,
                _mm256_add_ps(_mm256_mul_ps(r4, dy), _mm256_mul_ps(r6, dx)),
            );
            let r3 = _mm256_add_ps(
                r3,
                _mm256_add_ps(_mm256_mul_ps(r6, dy), _mm256_mul_ps(r5, dx)),
            );
            let scale = _mm256_mul_ps(_mm256_loadu_ps(inp.border_x.as_ptr().add(x)), by);
            let (r2, r3) = (_mm256_mul_ps(r2, scale), _mm256_mul_ps(r3, scale));
            let (r4, r5, r6) = (
                _mm256_mul_ps(r4, scale),
                _mm256_mul_ps(r5, scale),
                _mm256_mul_ps(r6, scale),
            );
            let store = |c: usize, v: __m256| _mm256_storeu_ps(out.add(c * w + x), v);
            store(
                0,
                _mm256_add_ps(_mm256_mul_ps(r4, r4), _mm256_mul_ps(r6, r6)),
            );
            store(1, _mm256_mul_ps(_mm256_add_ps(r4, r5), r6));
            store(
                2,
                _mm256_add_ps(_mm256_mul_ps(r5, r5), _mm256_mul_ps(r6, r6)),
            );
            store(
                3,
                _mm256_add_ps(_mm256_mul_ps(r4, r2), _mm256_mul_ps(r6, r3)),
            );
            store(
                4,
                _mm256_add_ps(_mm256_mul_ps(r6, r2), _mm256_mul_ps(r5, r3)),
            );
            x += 8;
        }
        n8
    }

    /// Channels 0..5 of eight pixel vectors (lane j = channel j), as five vectors of 8 pixels.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn transpose5(v: &[__m256; 8]) -> [__m256; 5] {
        let t0 = _mm256_unpacklo_ps(v[0], v[1]);
        let t1 = _mm256_unpackhi_ps(v[0], v[1]);
        let t2 = _mm256_unpacklo_ps(v[2], v[3]);
        let t3 = _mm256_unpackhi_ps(v[2], v[3]);
        let t4 = _mm256_unpacklo_ps(v[4], v[5]);
        let t5 = _mm256_unpackhi_ps(v[4], v[5]);
        let t6 = _mm256_unpacklo_ps(v[6], v[7]);
        let t7 = _mm256_unpackhi_ps(v[6], v[7]);
        let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
        let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
        [
            _mm256_permute2f128_ps::<0x20>(u0, u4),
            _mm256_permute2f128_ps::<0x20>(u1, u5),
            _mm256_permute2f128_ps::<0x20>(u2, u6),
            _mm256_permute2f128_ps::<0x20>(u3, u7),
            _mm256_permute2f128_ps::<0x31>(u0, u4),
        ]
    }
}

/// The AVX-512 update, 16 pixels at a time with masked hardware gathers (one per channel and
/// corner), the arithmetic in the order of [`update_scalar`].
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use super::{RowInputs, CHANNELS, M_CHANNELS};
    use std::arch::x86_64::*;

    /// Updates pixels `0..16⌊w/16⌋` of the row into `m` (row-planar, `5 w` values) and
    /// returns how many were done; the caller finishes the row with the portable code.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F/VL/BW/DQ and [`super::avx2::fits`] must hold for `inp`;
    /// `m` must hold `5 w` values (checked). Gathers are masked to the lanes whose bilinear
    /// cell lies inside the frame (`0 ≤ x₁ < w − 1`, `0 ≤ y₁ < h − 1`), so every value read
    /// from `r1` is one of the four corners' five channels, inside `r1`. All other accesses
    /// are loads and stores within the checked lengths.
    #[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512bw,avx512dq")]
    pub unsafe fn update_row(inp: &RowInputs<'_>, m: &mut [f32]) -> usize {
        let (w, h) = (inp.w, inp.h);
        assert!(m.len() >= M_CHANNELS * w);
        let n16 = w / 16 * 16;
        let step = (CHANNELS * w) as i32;
        let r1 = inp.r1.as_ptr();
        let r0 = inp.r0.as_ptr();
        let flow = inp.flow.as_ptr();
        let out = m.as_mut_ptr();
        let xmax = _mm512_set1_ps((w - 1) as f32);
        let ymax = _mm512_set1_ps((h - 1) as f32);
        let zero = _mm512_setzero_ps();
        let one = _mm512_set1_ps(1.0);
        let half = _mm512_set1_ps(0.5);
        let quarter = _mm512_set1_ps(0.25);
        let yv = _mm512_set1_ps(inp.y as f32);
        let lane = _mm512_setr_ps(
            0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
        );
        let by = _mm512_set1_ps(inp.border_y);
        let stepv = _mm512_set1_epi32(step);
        let five = _mm512_set1_epi32(CHANNELS as i32);
        // (u, v) pairs of 16 pixels → u of all, v of all.
        let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
        let odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
        let mut x = 0;
        while x < n16 {
            let fa = _mm512_loadu_ps(flow.add(2 * x));
            let fb = _mm512_loadu_ps(flow.add(2 * x + 16));
            let dx = _mm512_permutex2var_ps(fa, even, fb);
            let dy = _mm512_permutex2var_ps(fa, odd, fb);
            let fx = _mm512_add_ps(_mm512_add_ps(_mm512_set1_ps(x as f32), lane), dx);
            let fy = _mm512_add_ps(yv, dy);
            let x1 = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(fx);
            let y1 = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(fy);
            let inside = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(x1, zero)
                & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x1, xmax)
                & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(y1, zero)
                & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(y1, ymax);
            let ax = _mm512_sub_ps(fx, x1);
            let ay = _mm512_sub_ps(fy, y1);
            let bx = _mm512_sub_ps(one, ax);
            let byy = _mm512_sub_ps(one, ay);
            let a00 = _mm512_mul_ps(bx, byy);
            let a01 = _mm512_mul_ps(ax, byy);
            let a10 = _mm512_mul_ps(bx, ay);
            let a11 = _mm512_mul_ps(ax, ay);
            let xi = _mm512_maskz_cvttps_epi32(inside, x1);
            let yi = _mm512_maskz_cvttps_epi32(inside, y1);
            let idx = _mm512_add_epi32(_mm512_mullo_epi32(yi, stepv), _mm512_mullo_epi32(xi, five));
            // Channel c, bilinearly sampled, in the scalar code's order of operations;
            // lanes outside the frame read nothing and are zero.
            let sample = |c: usize| {
                let g = |off: usize| {
                    _mm512_mask_i32gather_ps::<4>(zero, inside, idx, r1.add(off + c).cast())
                };
                let t = _mm512_add_ps(_mm512_mul_ps(a00, g(0)), _mm512_mul_ps(a01, g(CHANNELS)));
                let t = _mm512_add_ps(t, _mm512_mul_ps(a10, g(step as usize)));
                _mm512_add_ps(t, _mm512_mul_ps(a11, g(step as usize + CHANNELS)))
            };
            let p = |c: usize| _mm512_loadu_ps(r0.add(c * w + x));
            let (p0, p1, p2, p3, p4) = (p(0), p(1), p(2), p(3), p(4));
            // Zeroed outside (the weights may be NaN or infinite there).
            let s0 = _mm512_maskz_mov_ps(inside, sample(0));
            let s1 = _mm512_maskz_mov_ps(inside, sample(1));
            let r4 = _mm512_mask_mul_ps(p2, inside, _mm512_add_ps(p2, sample(2)), half);
            let r5 = _mm512_mask_mul_ps(p3, inside, _mm512_add_ps(p3, sample(3)), half);
            let r6 = _mm512_mask_mul_ps(
                _mm512_mul_ps(p4, half),
                inside,
                _mm512_add_ps(p4, sample(4)),
                quarter,
            );
            let r2 = _mm512_mul_ps(_mm512_sub_ps(p0, s0), half);
            let r3 = _mm512_mul_ps(_mm512_sub_ps(p1, s1), half);
            let r2 = _mm512_add_ps(
                r2,
                _mm512_add_ps(_mm512_mul_ps(r4, dy), _mm512_mul_ps(r6, dx)),
            );
            let r3 = _mm512_add_ps(
                r3,
                _mm512_add_ps(_mm512_mul_ps(r6, dy), _mm512_mul_ps(r5, dx)),
            );
            let scale = _mm512_mul_ps(_mm512_loadu_ps(inp.border_x.as_ptr().add(x)), by);
            let (r2, r3) = (_mm512_mul_ps(r2, scale), _mm512_mul_ps(r3, scale));
            let (r4, r5, r6) = (
                _mm512_mul_ps(r4, scale),
                _mm512_mul_ps(r5, scale),
                _mm512_mul_ps(r6, scale),
            );
            let store = |c: usize, v: __m512| _mm512_storeu_ps(out.add(c * w + x), v);
            store(
                0,
                _mm512_add_ps(_mm512_mul_ps(r4, r4), _mm512_mul_ps(r6, r6)),
            );
            store(1, _mm512_mul_ps(_mm512_add_ps(r4, r5), r6));
            store(
                2,
                _mm512_add_ps(_mm512_mul_ps(r5, r5), _mm512_mul_ps(r6, r6)),
            );
            store(
                3,
                _mm512_add_ps(_mm512_mul_ps(r4, r2), _mm512_mul_ps(r6, r3)),
            );
            store(
                4,
                _mm512_add_ps(_mm512_mul_ps(r6, r2), _mm512_mul_ps(r5, r3)),
            );
            x += 16;
        }
        n16
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random sequence in [−1, 1).
    fn noise(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        }
    }

    /// The AVX-512, AVX2 and portable updates agree bit for bit, including displaced samples outside the
    /// frame, NaN flow and a row width that is not a multiple of 8.
    #[test]
    fn avx2_matches_portable_bit_for_bit() {
        let (w, h) = (53usize, 33usize);
        let mut rnd = noise(7);
        let r1: Vec<f32> = (0..CHANNELS * w * h + R1_TAIL)
            .map(|_| rnd() * 50.0)
            .collect();
        let r0: Vec<f32> = (0..CHANNELS * w).map(|_| rnd() * 50.0).collect();
        let border_x: Vec<f32> = (0..w)
            .map(|x| super::super::pyramid::border_weight(x, w))
            .collect();
        for y in [0usize, 1, 16, 31, 32] {
            let mut flow: Vec<f32> = (0..2 * w).map(|_| rnd() * 6.0).collect();
            flow[4] = f32::NAN;
            flow[11] = 1e9;
            flow[20] = -40.0;
            flow[35] = f32::INFINITY;
            flow[40] = -1e-30;
            let inp = RowInputs {
                y,
                w,
                h,
                flow: &flow,
                r0: &r0,
                r1: &r1,
                border_x: &border_x,
                border_y: super::super::pyramid::border_weight(y, h),
            };
            let mut portable = vec![0f32; M_CHANNELS * w];
            update_scalar(&inp, 0, &mut portable);
            let _guard = super::super::simd::FORCE_LOCK
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            for level in super::super::simd::available() {
                super::super::simd::force(level);
                let mut fast = vec![0f32; M_CHANNELS * w];
                update_row(&inp, &mut fast);
                for (i, (a, b)) in portable.iter().zip(&fast).enumerate() {
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "level {level} row {y} value {i}: {a} vs {b}"
                    );
                }
            }
            super::super::simd::force(0);
        }
    }
}
