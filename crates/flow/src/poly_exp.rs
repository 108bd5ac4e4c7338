//! Farnebäck's polynomial expansion: each pixel's neighbourhood is fitted, by weighted least
//! squares with a Gaussian applicability, with `f(x, y) ≈ r₁ + r₂x + r₃y + r₄x² + r₅y² + r₆xy`
//! (Farnebäck 2003, §2; OpenCV's `FarnebackPolyExp`).
//!
//! The fit is separable: a column pass gives, per pixel, the Gaussian-weighted sums of f, y·f
//! and y²·f over the 2n + 1 rows (rows clamped at the edges), then a row pass combines them
//! into the six moments, which the inverse of the 6×6 Gram matrix turns into coefficients.
//! Five values per pixel are stored (r₁ is never needed), in OpenCV's order:
//! `[r₃ (y), r₂ (x), r₅ (y²), r₄ (x²), r₆ (xy)]`, row-planar: each image row holds five
//! consecutive channel rows (row y, channel c, column x at `(5y + c)·w + x`), for the
//! vectorized per-row passes and the contiguous loads of the matrix update.

#[cfg(test)]
use super::bands::par_rows;
use super::bands::Scratch;
use super::error::invalid;
use super::simd::kernel;
#[cfg(test)]
use super::team::Team;
use super::FlowError;
use std::ops::Range;

/// Values stored per pixel by the expansion.
pub(crate) const CHANNELS: usize = 5;

/// The applicability (Gaussian weights) and the needed entries of the inverse Gram matrix.
#[derive(Clone, Debug)]
pub(crate) struct PolyBasis {
    /// Half-width n (taps −n ..= n).
    pub n: usize,
    /// `g[k]`, k = 0..=n (normalised over −n..=n).
    pub g: Vec<f32>,
    /// `k·g[k]`.
    pub xg: Vec<f32>,
    /// `k²·g[k]`.
    pub xxg: Vec<f32>,
    /// Inverse Gram matrix entries (1,1), (0,3), (3,3), (5,5) (OpenCV's indices).
    pub ig: [f32; 4],
}

impl PolyBasis {
    /// The basis of OpenCV's `FarnebackPrepareGaussian(n, sigma)`; a σ below f32's epsilon
    /// means 0.3·n, as in OpenCV.
    pub fn new(n: usize, sigma: f64) -> Result<Self, FlowError> {
        let sigma = if sigma < f32::EPSILON as f64 {
            n as f64 * 0.3
        } else {
            sigma
        };
        let ni = n as i64;
        let raw: Vec<f32> = (-ni..=ni)
            .map(|x| (-((x * x) as f64) / (2.0 * sigma * sigma)).exp() as f32)
            .collect();
        let s = 1.0 / raw.iter().map(|&v| v as f64).sum::<f64>();
        let gf: Vec<f32> = raw.iter().map(|&v| (v as f64 * s) as f32).collect();
        let at = |x: i64| gf[(x + ni) as usize];
        // Gram matrix entries, products in f32 as OpenCV computes them.
        let (mut a, mut b, mut c, mut d) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for y in -ni..=ni {
            for x in -ni..=ni {
                let gg = at(y) * at(x);
                let (xf, yf) = (x as f32, y as f32);
                a += gg as f64;
                b += (gg * xf * xf) as f64;
                c += (gg * xf * xf * xf * xf) as f64;
                d += (gg * xf * xf * yf * yf) as f64;
            }
        }
        // G restricted to (1, x², y²) is [[a, b, b], [b, c, d], [b, d, c]]; its inverse gives
        // ig03 and ig33. The x, y and xy entries are diagonal.
        let det3 = a * (c * c - d * d) - b * (b * c - b * d) + b * (b * d - c * b);
        if !(b > 0.0 && d > 0.0 && det3.abs() > 1e-12 * (a * c * c).abs().max(1e-300)) {
            return Err(invalid(
                "poly_sigma",
                sigma,
                "too small for poly_n: the polynomial fit is singular",
            ));
        }
        let ig03 = -(b * c - b * d) / det3;
        let ig33 = (a * c - b * b) / det3;
        let ig = [(1.0 / b) as f32, ig03 as f32, ig33 as f32, (1.0 / d) as f32];
        let half = |f: &dyn Fn(i64) -> f32| (0..=ni).map(f).collect::<Vec<f32>>();
        Ok(PolyBasis {
            n,
            g: half(&|k| at(k)),
            xg: half(&|k| k as f32 * at(k)),
            xxg: half(&|k| (k * k) as f32 * at(k)),
            ig,
        })
    }

    /// f32 scratch values a band needs for an image `width` wide.
    pub fn scratch_len(&self, width: usize) -> usize {
        3 * (width + 2 * self.n) + 6 * width
    }
}

kernel! {
    /// Expansion of the pixels `cols` of row `y` of `src` (`w × h`) into the row-planar row
    /// `dst` (`5 w` values; the other columns are left as they are). Each pixel's value does not
    /// depend on `cols`.
    pub(crate) fn expand_row(src: &[f32], w: usize, h: usize, y: usize, cols: Range<usize>, basis: &PolyBasis, scratch: &mut [f32], dst: &mut [f32]) {
        let n = basis.n;
        let (xa, xe) = (cols.start, cols.end.min(w));
        if xa >= xe {
            return;
        }
        // The column sums the row pass reads: columns xa − n .. xe + n (clipped; replicated
        // beyond the frame's edges).
        let (ca, cb) = (xa.saturating_sub(n), (xe + n).min(w));
        let wp = w + 2 * n;
        let (v0, rest) = scratch.split_at_mut(wp);
        let (v1, rest) = rest.split_at_mut(wp);
        let (v2, rest) = rest.split_at_mut(wp);
        let (b1, rest) = rest.split_at_mut(w);
        let (b2, rest) = rest.split_at_mut(w);
        let (b3, rest) = rest.split_at_mut(w);
        let (b4, rest) = rest.split_at_mut(w);
        let (b5, rest) = rest.split_at_mut(w);
        let b6 = &mut rest[..w];
        let row = |yy: i64| {
            let yy = yy.clamp(0, h as i64 - 1) as usize;
            &src[yy * w..(yy + 1) * w]
        };
        let span = n + ca..n + cb;
        // Column pass: Σ g f, Σ k g f, Σ k² g f over rows y−n ..= y+n.
        let fast = match n {
            5 => col_pass::<5>(&row, y, ca, basis, &mut v0[span.clone()], &mut v1[span.clone()], &mut v2[span.clone()]),
            7 => col_pass::<7>(&row, y, ca, basis, &mut v0[span.clone()], &mut v1[span.clone()], &mut v2[span.clone()]),
            _ => false,
        };
        if !fast {
            let (c0, c1, c2) = (&mut v0[span.clone()], &mut v1[span.clone()], &mut v2[span.clone()]);
            let g0 = basis.g[0];
            for (((a, b), c), &s) in c0.iter_mut().zip(c1.iter_mut()).zip(c2.iter_mut()).zip(&row(y as i64)[ca..cb]) {
                *a = s * g0;
                *b = 0.0;
                *c = 0.0;
            }
            for k in 1..=n {
                let (gk, xgk, xxgk) = (basis.g[k], basis.xg[k], basis.xxg[k]);
                let lo = &row(y as i64 - k as i64)[ca..cb];
                let hi = &row(y as i64 + k as i64)[ca..cb];
                for ((((a, b), c), &l), &u) in c0
                    .iter_mut()
                    .zip(c1.iter_mut())
                    .zip(c2.iter_mut())
                    .zip(lo)
                    .zip(hi)
                {
                    let p = l + u;
                    *a += gk * p;
                    *b += xgk * (u - l);
                    *c += xxgk * p;
                }
            }
        }
        for v in [&mut *v0, &mut *v1, &mut *v2] {
            if ca == 0 {
                let left = v[n];
                v[..n].fill(left);
            }
            if cb == w {
                let right = v[n + w - 1];
                v[n + w..].fill(right);
            }
        }
        // Row pass: the six moments and the five coefficients, in blocks of 16 pixels with the
        // sums in registers for n = 5 and 7 ([`row_pass`], written straight to `dst`), pixel by
        // pixel otherwise and for the last pixels (the same operations in the same order per
        // pixel).
        let g0 = basis.g[0];
        let done = match n {
            5 => row_pass::<5>(v0, v1, v2, w, xa..xe, basis, dst),
            7 => row_pass::<7>(v0, v1, v2, w, xa..xe, basis, dst),
            _ => xa,
        };
        // Other half-widths (and the last pixels): pixel by pixel.
        for x in done..xe {
            b1[x] = v0[n + x] * g0;
            b3[x] = v1[n + x] * g0;
            b5[x] = v2[n + x] * g0;
            b2[x] = 0.0;
            b4[x] = 0.0;
            b6[x] = 0.0;
            for k in 1..=n {
                let (gk, xgk, xxgk) = (basis.g[k], basis.xg[k], basis.xxg[k]);
                let t = v0[n + x + k] + v0[n + x - k];
                b1[x] += t * gk;
                b4[x] += t * xxgk;
                b2[x] += (v0[n + x + k] - v0[n + x - k]) * xgk;
                b3[x] += (v1[n + x + k] + v1[n + x - k]) * gk;
                b6[x] += (v1[n + x + k] - v1[n + x - k]) * xgk;
                b5[x] += (v2[n + x + k] + v2[n + x - k]) * gk;
            }
        }
        let [ig11, ig03, ig33, ig55] = basis.ig;
        let (d0, rest) = dst[..CHANNELS * w].split_at_mut(w);
        let (d1, rest) = rest.split_at_mut(w);
        let (d2, rest) = rest.split_at_mut(w);
        let (d3, d4) = rest.split_at_mut(w);
        for x in done..xe {
            d0[x] = b3[x] * ig11;
            d1[x] = b2[x] * ig11;
            d2[x] = b1[x] * ig03 + b5[x] * ig33;
            d3[x] = b1[x] * ig03 + b4[x] * ig33;
            d4[x] = b6[x] * ig55;
        }
    }
}

/// Pixels per block of the specialised passes: 16 lanes fill one AVX-512 register (two AVX2
/// ones); the sums of a block stay in registers.
const BLOCK: usize = 16;

/// Taps 1 ..= N of `g`, `xg`, `xxg` as fixed-size arrays, when `basis.n == N`.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn taps<const N: usize>(basis: &PolyBasis) -> Option<([f32; N], [f32; N], [f32; N])> {
    let arr = |v: &[f32]| -> Option<[f32; N]> { v.get(1..=N)?.try_into().ok() };
    if basis.n != N {
        return None;
    }
    Some((arr(&basis.g)?, arr(&basis.xg)?, arr(&basis.xxg)?))
}

/// The column pass for a compile-time half-width `N` (every offset constant, no bounds checks
/// in the loop), in blocks of [`BLOCK`] pixels with the three sums in registers; the same
/// operations in the same order per pixel as the generic loop. Returns `false` (nothing done)
/// when `basis.n != N`.
#[inline(always)]
fn col_pass<'a, const N: usize>(
    row: &dyn Fn(i64) -> &'a [f32],
    y: usize,
    x0: usize,
    basis: &PolyBasis,
    c0: &mut [f32],
    c1: &mut [f32],
    c2: &mut [f32],
) -> bool {
    let Some((g, xg, xxg)) = taps::<N>(basis) else {
        return false;
    };
    let w = c0.len();
    let g0 = basis.g[0];
    let cols = x0..x0 + w;
    let mid = &row(y as i64)[cols.clone()];
    let lo: [&[f32]; N] = std::array::from_fn(|k| &row(y as i64 - k as i64 - 1)[cols.clone()]);
    let hi: [&[f32]; N] = std::array::from_fn(|k| &row(y as i64 + k as i64 + 1)[cols.clone()]);
    let (c1, c2) = (&mut c1[..w], &mut c2[..w]);
    let wb = w / BLOCK * BLOCK;
    let mut xb = 0;
    while xb < wb {
        let r = xb..xb + BLOCK;
        let m: &[f32; BLOCK] = mid[r.clone()].try_into().expect("block");
        let mut a = [0f32; BLOCK];
        let mut b = [0f32; BLOCK];
        let mut c = [0f32; BLOCK];
        for j in 0..BLOCK {
            a[j] = m[j] * g0;
        }
        for k in 0..N {
            let l: &[f32; BLOCK] = lo[k][r.clone()].try_into().expect("block");
            let u: &[f32; BLOCK] = hi[k][r.clone()].try_into().expect("block");
            for j in 0..BLOCK {
                let p = l[j] + u[j];
                a[j] += g[k] * p;
                b[j] += xg[k] * (u[j] - l[j]);
                c[j] += xxg[k] * p;
            }
        }
        c0[r.clone()].copy_from_slice(&a);
        c1[r.clone()].copy_from_slice(&b);
        c2[r].copy_from_slice(&c);
        xb += BLOCK;
    }
    for x in wb..w {
        let mut a = mid[x] * g0;
        let (mut b, mut c) = (0.0f32, 0.0f32);
        for k in 0..N {
            let (l, u) = (lo[k][x], hi[k][x]);
            let p = l + u;
            a += g[k] * p;
            b += xg[k] * (u - l);
            c += xxg[k] * p;
        }
        c0[x] = a;
        c1[x] = b;
        c2[x] = c;
    }
    true
}

/// The row pass for a compile-time half-width `N`: the six moments of the pixels of `cols` in
/// whole blocks of [`BLOCK`] from the padded column sums `v0, v1, v2` (`w + 2N` values, column
/// x at `N + x`), turned into the five coefficients in registers and written to the
/// row-planar row `dst`, with the operations of the generic loop in the same order per pixel.
/// Returns the first pixel not done (`cols.start` when `basis.n != N`).
#[inline(always)]
fn row_pass<const N: usize>(
    v0: &[f32],
    v1: &[f32],
    v2: &[f32],
    w: usize,
    cols: Range<usize>,
    basis: &PolyBasis,
    dst: &mut [f32],
) -> usize {
    let Some((g, xg, xxg)) = taps::<N>(basis) else {
        return cols.start;
    };
    let g0 = basis.g[0];
    let [ig11, ig03, ig33, ig55] = basis.ig;
    let (d0, rest) = dst[..CHANNELS * w].split_at_mut(w);
    let (d1, rest) = rest.split_at_mut(w);
    let (d2, rest) = rest.split_at_mut(w);
    let (d3, d4) = rest.split_at_mut(w);
    let wb = cols.start + cols.len() / BLOCK * BLOCK;
    let mut xb = cols.start;
    while xb < wb {
        // The block and N columns either side, as fixed-size windows: constant offsets.
        let span = xb..xb + BLOCK + 2 * N;
        let (w0, w1, w2) = (&v0[span.clone()], &v1[span.clone()], &v2[span]);
        let mut s1 = [0f32; BLOCK];
        let mut s2 = [0f32; BLOCK];
        let mut s3 = [0f32; BLOCK];
        let mut s4 = [0f32; BLOCK];
        let mut s5 = [0f32; BLOCK];
        let mut s6 = [0f32; BLOCK];
        {
            let c0: &[f32; BLOCK] = w0[N..N + BLOCK].try_into().expect("block");
            let c1: &[f32; BLOCK] = w1[N..N + BLOCK].try_into().expect("block");
            let c2: &[f32; BLOCK] = w2[N..N + BLOCK].try_into().expect("block");
            for j in 0..BLOCK {
                s1[j] = c0[j] * g0;
                s3[j] = c1[j] * g0;
                s5[j] = c2[j] * g0;
            }
        }
        for k in 0..N {
            let (gk, xgk, xxgk) = (g[k], xg[k], xxg[k]);
            let t = N - k - 1;
            let u = N + k + 1;
            let l0: &[f32; BLOCK] = w0[t..t + BLOCK].try_into().expect("block");
            let u0: &[f32; BLOCK] = w0[u..u + BLOCK].try_into().expect("block");
            let l1: &[f32; BLOCK] = w1[t..t + BLOCK].try_into().expect("block");
            let u1: &[f32; BLOCK] = w1[u..u + BLOCK].try_into().expect("block");
            let l2: &[f32; BLOCK] = w2[t..t + BLOCK].try_into().expect("block");
            let u2: &[f32; BLOCK] = w2[u..u + BLOCK].try_into().expect("block");
            for j in 0..BLOCK {
                let t = u0[j] + l0[j];
                s1[j] += t * gk;
                s4[j] += t * xxgk;
                s2[j] += (u0[j] - l0[j]) * xgk;
                s3[j] += (u1[j] + l1[j]) * gk;
                s6[j] += (u1[j] - l1[j]) * xgk;
                s5[j] += (u2[j] + l2[j]) * gk;
            }
        }
        let r = xb..xb + BLOCK;
        let o0: &mut [f32; BLOCK] = (&mut d0[r.clone()]).try_into().expect("block");
        let o1: &mut [f32; BLOCK] = (&mut d1[r.clone()]).try_into().expect("block");
        let o2: &mut [f32; BLOCK] = (&mut d2[r.clone()]).try_into().expect("block");
        let o3: &mut [f32; BLOCK] = (&mut d3[r.clone()]).try_into().expect("block");
        let o4: &mut [f32; BLOCK] = (&mut d4[r]).try_into().expect("block");
        for j in 0..BLOCK {
            o0[j] = s3[j] * ig11;
            o1[j] = s2[j] * ig11;
            o2[j] = s1[j] * ig03 + s5[j] * ig33;
            o3[j] = s1[j] * ig03 + s4[j] * ig33;
            o4[j] = s6[j] * ig55;
        }
        xb += BLOCK;
    }
    wb
}

/// Expands the `w × h` image `src` into `dst` (`5 w h` values, row-planar), row-parallel.
#[cfg(test)]
pub(crate) fn expand(
    team: &Team<'_>,
    src: &[f32],
    w: usize,
    h: usize,
    basis: &PolyBasis,
    dst: &mut [f32],
    scratch: &mut [Scratch],
) {
    par_rows(team, dst, CHANNELS * w, h, scratch, 8, |rows, out, s| {
        expand_band(src, w, h, basis, rows, 0..w, out, s)
    });
}

/// Rows `rows` (columns `cols`) of the expansion of `src` (`w × h`) into `out` (whole
/// row-planar rows; one band of [`expand`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn expand_band(
    src: &[f32],
    w: usize,
    h: usize,
    basis: &PolyBasis,
    rows: Range<usize>,
    cols: Range<usize>,
    out: &mut [f32],
    s: &mut Scratch,
) {
    let len = CHANNELS * w;
    for (i, y) in rows.enumerate() {
        expand_row(
            src,
            w,
            h,
            y,
            cols.clone(),
            basis,
            &mut s.f,
            &mut out[i * len..(i + 1) * len],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::team::with_team;

    /// The expansion of an exact quadratic recovers its coefficients away from the borders.
    #[test]
    fn recovers_a_quadratic() {
        let (w, h) = (40usize, 36usize);
        let (r2, r3, r4, r5, r6) = (0.7f64, -1.3, 0.05, -0.02, 0.03);
        let (cx, cy) = (20.0, 18.0);
        let mut img = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f64 - cx, y as f64 - cy);
                img[y * w + x] =
                    (100.0 + r2 * u + r3 * v + r4 * u * u + r5 * v * v + r6 * u * v) as f32;
            }
        }
        let basis = PolyBasis::new(5, 1.2).unwrap();
        let mut pool: Vec<Scratch> = (0..3)
            .map(|_| Scratch::new(basis.scratch_len(w), 0, 0))
            .collect();
        let want = [r3, r2, r5, r4, r6];
        let mut planar = vec![0f32; CHANNELS * w * h];
        with_team(pool.len(), |t| {
            expand(t, &img, w, h, &basis, &mut planar, &mut pool)
        });
        for c in 0..CHANNELS {
            let a = planar[(CHANNELS * 18 + c) * w + 20];
            assert!((a as f64 - want[c]).abs() < 1e-3, "channel {c}: {a}");
        }
    }

    /// The expansion written plainly per pixel, with the operations of the kernels in the
    /// same order: the specialised (n = 5, 7) and generic passes must match it bit for bit.
    fn naive(src: &[f32], w: usize, h: usize, b: &PolyBasis) -> Vec<f32> {
        let n = b.n as i64;
        let at = |x: i64, y: i64| {
            src[y.clamp(0, h as i64 - 1) as usize * w + x.clamp(0, w as i64 - 1) as usize]
        };
        let col = |x: i64, y: i64| {
            let (mut a, mut p1, mut p2) = (at(x, y) * b.g[0], 0f32, 0f32);
            for k in 1..=n {
                let (l, u) = (at(x, y - k), at(x, y + k));
                let p = l + u;
                a += b.g[k as usize] * p;
                p1 += b.xg[k as usize] * (u - l);
                p2 += b.xxg[k as usize] * p;
            }
            [a, p1, p2]
        };
        let mut out = vec![0f32; CHANNELS * w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let c = col(x, y);
                let (mut s1, mut s3, mut s5) = (c[0] * b.g[0], c[1] * b.g[0], c[2] * b.g[0]);
                let (mut s2, mut s4, mut s6) = (0f32, 0f32, 0f32);
                for k in 1..=n {
                    let (l, u) = (col(x - k, y), col(x + k, y));
                    let (gk, xgk, xxgk) = (b.g[k as usize], b.xg[k as usize], b.xxg[k as usize]);
                    let t = u[0] + l[0];
                    s1 += t * gk;
                    s4 += t * xxgk;
                    s2 += (u[0] - l[0]) * xgk;
                    s3 += (u[1] + l[1]) * gk;
                    s6 += (u[1] - l[1]) * xgk;
                    s5 += (u[2] + l[2]) * gk;
                }
                let [ig11, ig03, ig33, ig55] = b.ig;
                let at = |c: usize| (CHANNELS * y as usize + c) * w + x as usize;
                out[at(0)] = s3 * ig11;
                out[at(1)] = s2 * ig11;
                out[at(2)] = s1 * ig03 + s5 * ig33;
                out[at(3)] = s1 * ig03 + s4 * ig33;
                out[at(4)] = s6 * ig55;
            }
        }
        out
    }

    #[test]
    fn every_pass_matches_the_plain_expansion_bit_for_bit() {
        let (w, h) = (53usize, 29usize);
        let mut s = 5u64;
        let img: Vec<f32> = (0..w * h)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 56) as f32
            })
            .collect();
        let _guard = super::super::simd::FORCE_LOCK
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        for (n, sigma) in [(2usize, 0.6), (5, 1.2), (6, 1.3), (7, 1.5)] {
            let basis = PolyBasis::new(n, sigma).unwrap();
            let want = naive(&img, w, h, &basis);
            let mut pool: Vec<Scratch> = (0..2)
                .map(|_| Scratch::new(basis.scratch_len(w), 0, 0))
                .collect();
            for level in super::super::simd::available() {
                super::super::simd::force(level);
                let mut got = vec![0f32; CHANNELS * w * h];
                with_team(pool.len(), |t| {
                    expand(t, &img, w, h, &basis, &mut got, &mut pool)
                });
                for (i, (a, b)) in got.iter().zip(&want).enumerate() {
                    assert_eq!(a.to_bits(), b.to_bits(), "n {n} level {level} value {i}");
                }
            }
            super::super::simd::force(0);
        }
    }

    #[test]
    fn degenerate_basis_is_an_error() {
        assert!(PolyBasis::new(5, 1e-3).is_err());
        assert!(PolyBasis::new(1, 0.0).is_ok());
    }
}
