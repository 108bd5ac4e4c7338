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
//! This is the hottest loop of the algorithm: a data-dependent bilinear gather of 5 channels
//! per pixel, which LLVM cannot vectorize by itself. Both expansions are row-planar (row y,
//! channel c, column x at `(5y + c)·w + x`), so the explicit AVX2 ([`avx2`]) and AVX-512
//! ([`avx512`]) versions take a block of 8 or 16 pixels whose displacements share one integer
//! part (the common case: the flow is smooth) with plain contiguous loads; AVX-512 picks the
//! corners of blocks whose cells lie within 32 columns of two or three rows from contiguous
//! loads by register permutes, and the other blocks use masked hardware gathers. Every version evaluates the same operations in
//! the same order (no fused multiply-add) as the portable code and gives bit-identical results
//! (tested below).

use super::poly_exp::CHANNELS;

/// Values per pixel of the matrix field.
pub(crate) const M_CHANNELS: usize = 5;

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
    /// The whole second expansion (row-planar, `5 w h`).
    pub r1: &'a [f32],
    /// Border weight per column.
    pub border_x: &'a [f32],
    /// Border weight of this row.
    pub border_y: f32,
    /// The columns to update, `[start, end)` with `end ≤ w` (the other values of `m` are left
    /// as they are).
    pub cols: (usize, usize),
    /// Only the cells of columns below this one are reported (the others' flow may be
    /// meaningless: columns updated only to fill a vector block).
    pub report_end: usize,
}

/// The bilinear cells of the second expansion that a row update sampled: `[min x₁, max x₁,
/// min y₁, max y₁]` over the pixels whose cell lies inside the frame (each cell reads columns
/// x₁, x₁ + 1 of rows y₁, y₁ + 1); `[∞, −∞, ∞, −∞]` when none did.
pub(crate) type Cells = [f32; 4];

/// No cell yet.
pub(crate) const NO_CELLS: Cells = [
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::INFINITY,
    f32::NEG_INFINITY,
];

/// Matrix entries of the columns `inp.cols` of one row into `m` (row-planar, `5 w` values);
/// returns the cells it sampled.
pub(crate) fn update_row(inp: &RowInputs<'_>, m: &mut [f32]) -> Cells {
    #[cfg(target_arch = "x86_64")]
    if fits(inp) && m.len() >= M_CHANNELS * inp.w {
        let level = super::simd::level();
        if level >= super::simd::AVX512 {
            // SAFETY: `level()` has checked that the CPU supports AVX-512 F/VL/BW/DQ; `fits`
            // and the length test above are the buffer sizes `avx512::update_row` relies on.
            let (done, cells) = unsafe { avx512::update_row(inp, m) };
            return merge(cells, update_scalar(inp, done, m));
        }
        if level >= super::simd::AVX2 {
            // SAFETY: as above, for AVX2 + FMA and `avx2::update_row`.
            let (done, cells) = unsafe { avx2::update_row(inp, m) };
            return merge(cells, update_scalar(inp, done, m));
        }
    }
    update_scalar(inp, inp.cols.0, m)
}

/// The cells of both.
fn merge(a: Cells, b: Cells) -> Cells {
    [
        a[0].min(b[0]),
        a[1].max(b[1]),
        a[2].min(b[2]),
        a[3].max(b[3]),
    ]
}

/// Whether the buffers have the sizes the vector updates require and every offset fits in an
/// `i32`.
#[cfg(target_arch = "x86_64")]
fn fits(inp: &RowInputs<'_>) -> bool {
    let (w, h) = (inp.w, inp.h);
    w >= 2
        && h >= 2
        && inp.y < h
        && inp.cols.0 <= inp.cols.1
        && inp.cols.1 <= w
        && inp.flow.len() >= 2 * w
        && inp.r0.len() >= CHANNELS * w
        && inp.border_x.len() >= w
        && inp.r1.len() >= CHANNELS * w * h
        && CHANNELS * w * h < i32::MAX as usize
}

/// The portable update of pixels `x0..inp.cols.1` of the row; returns the cells it sampled.
fn update_scalar(inp: &RowInputs<'_>, x0: usize, m: &mut [f32]) -> Cells {
    let mut cells = NO_CELLS;
    let (w, h) = (inp.w, inp.h);
    let step = CHANNELS * w;
    let (xmax, ymax) = ((w - 1) as f32, (h - 1) as f32);
    let yf = inp.y as f32;
    let p = |c: usize, x: usize| inp.r0[c * w + x];
    for x in x0..inp.cols.1.min(w) {
        let (dx, dy) = (inp.flow[2 * x], inp.flow[2 * x + 1]);
        let fx = x as f32 + dx;
        let fy = yf + dy;
        let (x1, y1) = (fx.floor(), fy.floor());
        let (mut r2, mut r3, r4, r5, r6);
        // Written as `0 <= x1 < w−1` in floating point so that NaN falls outside.
        if x1 >= 0.0 && x1 < xmax && y1 >= 0.0 && y1 < ymax {
            if x < inp.report_end {
                cells = merge(cells, [x1, x1, y1, y1]);
            }
            let (ax, ay) = (fx - x1, fy - y1);
            let a00 = (1.0 - ax) * (1.0 - ay);
            let a01 = ax * (1.0 - ay);
            let a10 = (1.0 - ax) * ay;
            let a11 = ax * ay;
            let base = y1 as usize * step + x1 as usize;
            let s = |c: usize| {
                let q = &inp.r1[base + c * w..];
                a00 * q[0] + a01 * q[1] + a10 * q[step] + a11 * q[step + 1]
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
    cells
}

/// Writes one vector version of the update (`$lanes` pixels per block); the two instances differ
/// only in the intrinsics named by the first arguments. Per block: de-interleave the flow, find
/// the bilinear cells, then sample the five channels either with contiguous loads (all lanes
/// inside and one integer displacement: the cell of lane j is that of lane 0 plus j) or with
/// masked gathers, and finish with the arithmetic of [`update_scalar`] in the same order.
macro_rules! vector_update {
    (
        $feature:literal, $lanes:literal, $v:ty, $vi:ty, $mask:ty,
        load: $load:ident, store: $store:ident, set1: $set1:ident, set1i: $set1i:ident,
        add: $add:ident, sub: $sub:ident, mul: $mul:ident, floor: $floor:expr,
        addi: $addi:ident, mulloi: $mulloi:ident, lanes_f: $lanes_f:expr, lanes_i: $lanes_i:expr,
        split_flow: $split:expr, inside: $inside:expr, all: $all:expr, uniform: $uniform:expr,
        first: $first:expr, cvt: $cvt:expr, gather: $gather:expr, select: $select:expr,
        zero_out: $zero_out:expr, plan: $plan:expr, window: $window:expr,
        min: $min:ident, max: $max:ident, reduce: $reduce:expr, below: $below:expr
    ) => {
        /// Updates the pixels of `inp.cols` in whole blocks of L lanes into `m` (row-planar,
        /// `5 w` values) and returns the first pixel not done (the caller finishes the columns
        /// with the portable code) and the cells sampled.
        ///
        /// # Safety
        /// The CPU must support the enabled features, `fits(inp)` must hold and `m` must hold
        /// `5 w` values. Contiguous loads are issued only when every lane's bilinear cell lies
        /// inside the frame (`0 ≤ x₁ < w − 1`, `0 ≤ y₁ < h − 1`) and the cells are consecutive,
        /// so each load stays within the rows `y₁, y₁ + 1` of one channel plane; the permute
        /// window (AVX-512) loads columns `cb ..= cb + 31 < w` of rows whose cells lie inside;
        /// gathers are masked to the lanes inside. All other accesses are loads and stores within the
        /// checked lengths.
        #[target_feature(enable = $feature)]
        pub unsafe fn update_row(inp: &RowInputs<'_>, m: &mut [f32]) -> (usize, super::Cells) {
            let (w, h) = (inp.w, inp.h);
            let (xa, xe) = inp.cols;
            let nb = xa + (xe - xa) / $lanes * $lanes;
            let step = CHANNELS * w;
            let r1 = inp.r1.as_ptr();
            let r0 = inp.r0.as_ptr();
            let flow = inp.flow.as_ptr();
            let out = m.as_mut_ptr();
            let xmax: $v = $set1((w - 1) as f32);
            let ymax: $v = $set1((h - 1) as f32);
            let one: $v = $set1(1.0);
            let half: $v = $set1(0.5);
            let quarter: $v = $set1(0.25);
            let yv: $v = $set1(inp.y as f32);
            let lane: $v = $lanes_f;
            let lane_i: $vi = $lanes_i;
            let by: $v = $set1(inp.border_y);
            let stepv: $vi = $set1i(step as i32);
            let (pinf, ninf): ($v, $v) = ($set1(f32::INFINITY), $set1(f32::NEG_INFINITY));
            let (mut lx, mut hx, mut ly, mut hy) = (pinf, ninf, pinf, ninf);
            let report_end: $v = $set1(inp.report_end as f32);
            let mut x = xa;
            while x < nb {
                let (dx, dy): ($v, $v) = $split(flow.add(2 * x));
                let xs = $add($set1(x as f32), lane);
                let fx = $add(xs, dx);
                let fy = $add(yv, dy);
                let x1: $v = $floor(fx);
                let y1: $v = $floor(fy);
                let inside: $mask = $inside(x1, y1, xmax, ymax);
                // The cells sampled (the lanes inside, of the columns reported).
                let seen: $mask = $below(inside, xs, report_end);
                lx = $min(lx, $select(seen, x1, pinf));
                hx = $max(hx, $select(seen, x1, ninf));
                ly = $min(ly, $select(seen, y1, pinf));
                hy = $max(hy, $select(seen, y1, ninf));
                let ax = $sub(fx, x1);
                let ay = $sub(fy, y1);
                let bx = $sub(one, ax);
                let byy = $sub(one, ay);
                let a00 = $mul(bx, byy);
                let a01 = $mul(ax, byy);
                let a10 = $mul(bx, ay);
                let a11 = $mul(ax, ay);
                let idx: $vi = $addi($mulloi($cvt(inside, y1), stepv), $cvt(inside, x1));
                let first: i32 = $first(idx);
                let contiguous = $all(inside) && $uniform(idx, first, lane_i);
                // Blocks whose cells lie in a narrow window: register permutes of contiguous
                // loads instead of gathers (AVX-512 only).
                let plan = if contiguous {
                    None
                } else {
                    $plan(inside, x1, y1, x, w, step)
                };
                // Channel c, bilinearly sampled, in the scalar code's order of operations.
                let sample = |c: usize| -> $v {
                    let (q00, q01, q10, q11): ($v, $v, $v, $v) = if let Some(plan) = &plan {
                        $window(plan, r1, c, w, step)
                    } else if contiguous {
                        let p = r1.add(first as usize + c * w);
                        (
                            $load(p),
                            $load(p.add(1)),
                            $load(p.add(step)),
                            $load(p.add(step + 1)),
                        )
                    } else {
                        let p = r1.add(c * w);
                        (
                            $gather(inside, idx, p),
                            $gather(inside, idx, p.add(1)),
                            $gather(inside, idx, p.add(step)),
                            $gather(inside, idx, p.add(step + 1)),
                        )
                    };
                    let t = $add($mul(a00, q00), $mul(a01, q01));
                    let t = $add(t, $mul(a10, q10));
                    $add(t, $mul(a11, q11))
                };
                let p = |c: usize| -> $v { $load(r0.add(c * w + x)) };
                let (p0, p1, p2, p3, p4) = (p(0), p(1), p(2), p(3), p(4));
                // Zeroed outside (the weights may be NaN or infinite there).
                let s0 = $zero_out(inside, sample(0));
                let s1 = $zero_out(inside, sample(1));
                let r4 = $select(inside, $mul($add(p2, sample(2)), half), p2);
                let r5 = $select(inside, $mul($add(p3, sample(3)), half), p3);
                let r6 = $select(inside, $mul($add(p4, sample(4)), quarter), $mul(p4, half));
                let r2 = $mul($sub(p0, s0), half);
                let r3 = $mul($sub(p1, s1), half);
                let r2 = $add(r2, $add($mul(r4, dy), $mul(r6, dx)));
                let r3 = $add(r3, $add($mul(r6, dy), $mul(r5, dx)));
                let scale = $mul($load(inp.border_x.as_ptr().add(x)), by);
                let (r2, r3) = ($mul(r2, scale), $mul(r3, scale));
                let (r4, r5, r6) = ($mul(r4, scale), $mul(r5, scale), $mul(r6, scale));
                $store(out.add(x), $add($mul(r4, r4), $mul(r6, r6)));
                $store(out.add(w + x), $mul($add(r4, r5), r6));
                $store(out.add(2 * w + x), $add($mul(r5, r5), $mul(r6, r6)));
                $store(out.add(3 * w + x), $add($mul(r4, r2), $mul(r6, r3)));
                $store(out.add(4 * w + x), $add($mul(r6, r2), $mul(r5, r3)));
                x += $lanes;
            }
            let r = |v: $v, f: fn(f32, f32) -> f32| -> f32 {
                let a: [f32; $lanes] = $reduce(v);
                a.iter().copied().fold(a[0], f)
            };
            (
                nb,
                [
                    r(lx, f32::min),
                    r(hx, f32::max),
                    r(ly, f32::min),
                    r(hy, f32::max),
                ],
            )
        }
    };
}

/// The AVX2 update, 8 pixels per block.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use super::{RowInputs, CHANNELS};
    use std::arch::x86_64::*;

    /// (u, v) of 8 pixels from 16 interleaved values.
    #[inline(always)]
    unsafe fn split(f: *const f32) -> (__m256, __m256) {
        let perm = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
        let f0 = _mm256_permutevar8x32_ps(_mm256_loadu_ps(f), perm);
        let f1 = _mm256_permutevar8x32_ps(_mm256_loadu_ps(f.add(8)), perm);
        (
            _mm256_permute2f128_ps::<0x20>(f0, f1),
            _mm256_permute2f128_ps::<0x31>(f0, f1),
        )
    }

    #[inline(always)]
    unsafe fn inside(x1: __m256, y1: __m256, xmax: __m256, ymax: __m256) -> __m256 {
        let zero = _mm256_setzero_ps();
        _mm256_and_ps(
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(x1, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(x1, xmax),
            ),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(y1, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(y1, ymax),
            ),
        )
    }

    /// The integer coordinate, 0 in the lanes outside.
    #[inline(always)]
    unsafe fn cvt(inside: __m256, v: __m256) -> __m256i {
        _mm256_and_si256(_mm256_cvttps_epi32(v), _mm256_castps_si256(inside))
    }

    #[inline(always)]
    unsafe fn uniform(idx: __m256i, first: i32, lane: __m256i) -> bool {
        let want = _mm256_add_epi32(_mm256_set1_epi32(first), lane);
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(idx, want))) == 0xFF
    }

    #[inline(always)]
    unsafe fn gather(inside: __m256, idx: __m256i, base: *const f32) -> __m256 {
        _mm256_mask_i32gather_ps::<4>(_mm256_setzero_ps(), base, idx, inside)
    }

    vector_update!(
        "avx2,fma", 8, __m256, __m256i, __m256,
        load: _mm256_loadu_ps, store: _mm256_storeu_ps, set1: _mm256_set1_ps,
        set1i: _mm256_set1_epi32, add: _mm256_add_ps, sub: _mm256_sub_ps, mul: _mm256_mul_ps,
        floor: |v| _mm256_floor_ps(v),
        addi: _mm256_add_epi32, mulloi: _mm256_mullo_epi32,
        lanes_f: _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0),
        lanes_i: _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
        split_flow: |f| split(f), inside: |a, b, c, d| inside(a, b, c, d),
        all: |m| _mm256_movemask_ps(m) == 0xFF, uniform: |i, f, l| uniform(i, f, l),
        first: |i| _mm256_extract_epi32::<0>(i), cvt: |m, v| cvt(m, v),
        gather: |m, i, p| gather(m, i, p),
        select: |m, a, b| _mm256_blendv_ps(b, a, m),
        zero_out: |m, v| _mm256_and_ps(v, m),
        plan: |_, _, _, _, _, _| None::<NoWindow>,
        window: |_: &NoWindow, _, _, _, _| unreachable_window(),
        min: _mm256_min_ps, max: _mm256_max_ps,
        reduce: |v| std::mem::transmute::<__m256, [f32; 8]>(v),
        below: |m, x, e| _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_LT_OQ>(x, e))
    );

    /// AVX2 has no two-source permute of 16 lanes: every block that is not contiguous gathers.
    pub(super) enum NoWindow {}

    #[inline(always)]
    fn unreachable_window() -> (__m256, __m256, __m256, __m256) {
        // SAFETY: plain register constructors; never reached (`NoWindow` has no values).
        unsafe {
            (
                _mm256_setzero_ps(),
                _mm256_setzero_ps(),
                _mm256_setzero_ps(),
                _mm256_setzero_ps(),
            )
        }
    }
}

/// The AVX-512 update, 16 pixels per block.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use super::{RowInputs, CHANNELS};
    use std::arch::x86_64::*;

    /// (u, v) of 16 pixels from 32 interleaved values.
    #[inline(always)]
    unsafe fn split(f: *const f32) -> (__m512, __m512) {
        let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
        let odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
        let (a, b) = (_mm512_loadu_ps(f), _mm512_loadu_ps(f.add(16)));
        (
            _mm512_permutex2var_ps(a, even, b),
            _mm512_permutex2var_ps(a, odd, b),
        )
    }

    #[inline(always)]
    unsafe fn inside(x1: __m512, y1: __m512, xmax: __m512, ymax: __m512) -> __mmask16 {
        let zero = _mm512_setzero_ps();
        _mm512_cmp_ps_mask::<_CMP_GE_OQ>(x1, zero)
            & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x1, xmax)
            & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(y1, zero)
            & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(y1, ymax)
    }

    #[inline(always)]
    unsafe fn uniform(idx: __m512i, first: i32, lane: __m512i) -> bool {
        let want = _mm512_add_epi32(_mm512_set1_epi32(first), lane);
        _mm512_cmpeq_epi32_mask(idx, want) == 0xFFFF
    }

    #[inline(always)]
    unsafe fn first(idx: __m512i) -> i32 {
        _mm_cvtsi128_si32(_mm512_castsi512_si128(idx))
    }

    vector_update!(
        "avx2,fma,avx512f,avx512vl,avx512bw,avx512dq", 16, __m512, __m512i, __mmask16,
        load: _mm512_loadu_ps, store: _mm512_storeu_ps, set1: _mm512_set1_ps,
        set1i: _mm512_set1_epi32, add: _mm512_add_ps, sub: _mm512_sub_ps, mul: _mm512_mul_ps,
        floor: |v| _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(v),
        addi: _mm512_add_epi32, mulloi: _mm512_mullo_epi32,
        lanes_f: _mm512_setr_ps(
            0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
        ),
        lanes_i: _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
        split_flow: |f| split(f), inside: |a, b, c, d| inside(a, b, c, d),
        all: |m| m == 0xFFFF, uniform: |i, f, l| uniform(i, f, l),
        first: |i| first(i), cvt: |m, v| _mm512_maskz_cvttps_epi32(m, v),
        gather: |m, i, p: *const f32| {
            _mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), m, i, p.cast())
        },
        select: |m, a, b| _mm512_mask_blend_ps(m, b, a),
        zero_out: |m, v| _mm512_maskz_mov_ps(m, v),
        plan: |m, x1, y1, x, w, step| plan(m, x1, y1, x, w, step),
        window: |p, r1, c, w, step| window(p, r1, c, w, step),
        min: _mm512_min_ps, max: _mm512_max_ps,
        reduce: |v| std::mem::transmute::<__m512, [f32; 16]>(v),
        below: |m, x, e| m & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, e)
    );

    /// A block whose 16 bilinear cells lie in columns `cb ..= cb + 31` of two or three
    /// consecutive rows: each row's 32 values are two contiguous loads, and every lane's
    /// corners are picked from them by a two-source permute (the same values a gather reads).
    pub(super) struct Window {
        /// Offset in the second expansion of (row ky, channel 0, column cb).
        base: usize,
        /// Lane j's left corner column minus cb (0 ..= 30), and that plus one.
        left: __m512i,
        right: __m512i,
        /// Lanes whose cell starts on row ky + 1 (the others on row ky).
        lower: __mmask16,
        /// Whether the block spans two cell rows (three expansion rows).
        three: bool,
    }

    /// The [`Window`] of a block whose lanes are all inside, when its cells' columns span at
    /// most 16 (relative to the lanes) and their rows at most two, and the 32 columns read lie
    /// in the row; `None` otherwise (the block gathers).
    #[inline(always)]
    unsafe fn plan(
        inside: __mmask16,
        x1: __m512,
        y1: __m512,
        x: usize,
        w: usize,
        step: usize,
    ) -> Option<Window> {
        if inside != 0xFFFF {
            return None;
        }
        let xi = _mm512_cvttps_epi32(x1);
        let yi = _mm512_cvttps_epi32(y1);
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        // Column of lane j's cell relative to column x + j.
        let off = _mm512_sub_epi32(xi, _mm512_add_epi32(_mm512_set1_epi32(x as i32), lane));
        let (kx, kx_max) = (_mm512_reduce_min_epi32(off), _mm512_reduce_max_epi32(off));
        let (ky, ky_max) = (_mm512_reduce_min_epi32(yi), _mm512_reduce_max_epi32(yi));
        let cb = x as i64 + kx as i64;
        if kx_max - kx > 15 || ky_max - ky > 1 || cb < 0 || cb + 32 > w as i64 {
            return None;
        }
        let left = _mm512_sub_epi32(xi, _mm512_set1_epi32(cb as i32));
        Some(Window {
            base: ky as usize * step + cb as usize,
            left,
            right: _mm512_add_epi32(left, _mm512_set1_epi32(1)),
            lower: _mm512_cmpgt_epi32_mask(yi, _mm512_set1_epi32(ky)),
            three: ky_max > ky,
        })
    }

    /// The four corners `(q00, q01, q10, q11)` of channel `c` for a [`Window`] block.
    #[inline(always)]
    unsafe fn window(
        p: &Window,
        r1: *const f32,
        c: usize,
        w: usize,
        step: usize,
    ) -> (__m512, __m512, __m512, __m512) {
        let pick = |k: usize| {
            let q = r1.add(p.base + k * step + c * w);
            let (a, b) = (_mm512_loadu_ps(q), _mm512_loadu_ps(q.add(16)));
            (
                _mm512_permutex2var_ps(a, p.left, b),
                _mm512_permutex2var_ps(a, p.right, b),
            )
        };
        let (t0, t0r) = pick(0);
        let (t1, t1r) = pick(1);
        if !p.three {
            return (t0, t0r, t1, t1r);
        }
        let (t2, t2r) = pick(2);
        let m = p.lower;
        (
            _mm512_mask_blend_ps(m, t0, t1),
            _mm512_mask_blend_ps(m, t0r, t1r),
            _mm512_mask_blend_ps(m, t1, t2),
            _mm512_mask_blend_ps(m, t1r, t2r),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::noise;

    /// The AVX-512, AVX2 and portable updates agree bit for bit, including displaced samples outside the
    /// frame, NaN flow and a row width that is not a multiple of 8.
    #[test]
    fn avx2_matches_portable_bit_for_bit() {
        let (w, h) = (53usize, 33usize);
        let mut rnd = noise(7);
        let r1: Vec<f32> = (0..CHANNELS * w * h).map(|_| rnd() * 50.0).collect();
        let r0: Vec<f32> = (0..CHANNELS * w).map(|_| rnd() * 50.0).collect();
        let border_x: Vec<f32> = (0..w)
            .map(|x| super::super::pyramid::border_weight(x, w))
            .collect();
        // Random flow (gathers), a smooth flow (contiguous loads; one block broken by a lane
        // with another integer displacement: the permute window), a smooth flow leaving the
        // frame at the edges, and flows whose cells spread over columns and rows.
        let smooth = |x: usize, off: f32| [1.3 + 0.01 * x as f32 + off, -0.6 + off];
        let flows: Vec<Vec<f32>> = vec![
            (0..2 * w).map(|_| rnd() * 6.0).collect(),
            (0..w).flat_map(|x| smooth(x, 0.0)).collect(),
            (0..w)
                .flat_map(|x| smooth(x, if x == 21 { 1.0 } else { 0.0 }))
                .collect(),
            (0..w).flat_map(|x| smooth(x, 2.7)).collect(),
            // Cells spread over a few columns and two rows within a block (the AVX-512
            // permute window, three expansion rows), and over one row only.
            (0..w)
                .flat_map(|x| {
                    let (i, j) = ((x * 7) % 5, (x * 3) % 4);
                    [1.3 + 0.9 * i as f32, -0.6 + 0.3 * j as f32]
                })
                .collect(),
            (0..w)
                .flat_map(|x| [-2.2 + 1.7 * ((x * 5) % 3) as f32, 0.4])
                .collect(),
        ];
        for (y, flow) in [0usize, 1, 16, 31, 32]
            .into_iter()
            .flat_map(|y| flows.iter().map(move |f| (y, f.clone())))
            .enumerate()
            .map(|(i, (y, mut f))| {
                if i % 4 == 0 {
                    f[4] = f32::NAN;
                    f[11] = 1e9;
                    f[20] = -40.0;
                    f[35] = f32::INFINITY;
                    f[40] = -1e-30;
                }
                (y, f)
            })
        {
            let inp = RowInputs {
                y,
                w,
                h,
                flow: &flow,
                r0: &r0,
                r1: &r1,
                border_x: &border_x,
                border_y: super::super::pyramid::border_weight(y, h),
                cols: (0, w),
                report_end: w - 3,
            };
            let mut portable = vec![0f32; M_CHANNELS * w];
            let cells = update_scalar(&inp, 0, &mut portable);
            // The cells reported are those of the pixels inside, left of report_end.
            let mut want = NO_CELLS;
            for x in 0..w - 3 {
                let fx = (x as f32 + flow[2 * x]).floor();
                let fy = (y as f32 + flow[2 * x + 1]).floor();
                if fx >= 0.0 && fx < (w - 1) as f32 && fy >= 0.0 && fy < (h - 1) as f32 {
                    want = merge(want, [fx, fx, fy, fy]);
                }
            }
            assert_eq!(cells, want, "row {y}");
            let _guard = super::super::simd::FORCE_LOCK
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            for level in super::super::simd::available() {
                super::super::simd::force(level);
                let mut fast = vec![0f32; M_CHANNELS * w];
                assert_eq!(update_row(&inp, &mut fast), cells, "level {level} row {y}");
                // Some columns only: the same values there, the others untouched.
                let mut part = vec![f32::NAN; M_CHANNELS * w];
                let some = RowInputs {
                    cols: (5, 44),
                    ..inp
                };
                update_row(&some, &mut part);
                for (i, (a, b)) in portable.iter().zip(&part).enumerate() {
                    if (5..44).contains(&(i % w)) {
                        assert_eq!(a.to_bits(), b.to_bits(), "level {level} row {y} value {i}");
                    } else {
                        assert!(b.is_nan(), "level {level} row {y} wrote value {i}");
                    }
                }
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
