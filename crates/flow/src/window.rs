//! The windowed solve: the matrix field is averaged over a window (box or Gaussian) and every
//! pixel's displacement is the solution of the 2×2 system `G d = h` (Farnebäck 2003, eq. 12;
//! OpenCV's `FarnebackUpdateFlow_Blur` and `_GaussianBlur`), with 10⁻³ added to det G.
//!
//! The box path keeps a running sum of the 2m + 1 rows in f64 (as OpenCV does) and slides a
//! running sum along each row; the Gaussian path applies the separable kernel (f32, as
//! OpenCV). Both replicate the edge rows and columns. The matrix rows are row-planar (each
//! row holds the five channel rows), so every pass runs over contiguous values. The rows come
//! from a caller-provided function (a ring buffer in [`super::solver`]).

use std::ops::Range;

use super::matrices::M_CHANNELS;
use super::simd::kernel;

const C: usize = M_CHANNELS;

/// The averaging window.
#[derive(Clone, Debug)]
pub(crate) enum WindowKernel {
    /// A (2m + 1)² box; `scale` = 1/winsize² (OpenCV's normalisation).
    Box { m: usize, scale: f64 },
    /// Separable Gaussian, half kernel `[k₀ … k_m]` (σ = 0.3 m).
    Gaussian { k: Vec<f32> },
}

impl WindowKernel {
    /// The window of OpenCV for `winsize` (m = winsize / 2).
    pub fn new(winsize: usize, gaussian: bool) -> Self {
        let m = winsize / 2;
        if !gaussian {
            return WindowKernel::Box {
                m,
                scale: 1.0 / (winsize * winsize) as f64,
            };
        }
        let sigma = m as f64 * 0.3;
        let mut k = vec![1.0f32; m + 1];
        let mut s = 1.0f64;
        for (i, v) in k.iter_mut().enumerate().skip(1) {
            let t = (-((i * i) as f64) / (2.0 * sigma * sigma)).exp() as f32;
            *v = t;
            s += t as f64 * 2.0;
        }
        let s = 1.0 / s;
        for v in k.iter_mut() {
            *v = (*v as f64 * s) as f32;
        }
        WindowKernel::Gaussian { k }
    }

    /// m: the window covers rows and columns −m ..= m.
    pub fn half(&self) -> usize {
        match self {
            WindowKernel::Box { m, .. } => *m,
            WindowKernel::Gaussian { k } => k.len() - 1,
        }
    }
}

kernel! {
    /// `acc[i] += new[i] − old[i]`: the difference in f32, the sum in f64, as OpenCV's
    /// `FarnebackUpdateFlow_Blur` (`vsum[x] += srow1[x] - srow0[x]` with float rows).
    fn slide_rows(acc: &mut [f64], new: &[f32], old: &[f32]) {
        for ((a, &n), &o) in acc.iter_mut().zip(new).zip(old) {
            *a += (n - o) as f64;
        }
    }
}

kernel! {
    /// `acc[i] += new[i]` in f64.
    fn add_row(acc: &mut [f64], new: &[f32]) {
        for (a, &n) in acc.iter_mut().zip(new) {
            *a += n as f64;
        }
    }
}

/// Solves `G d = h` for the columns `cols` of a row of window sums given as five planes
/// `g11 … h2` (`w` values each), in f64 as OpenCV: the body of [`solve_planes`] (f64 sums, box
/// path) and [`solve_planes_f32`] (f32 sums, Gaussian path).
#[inline(always)]
fn solve_row<T: Copy + Into<f64>>(s: &[T], w: usize, cols: Range<usize>, flow: &mut [f32]) {
    let (g11, rest) = s.split_at(w);
    let (g12, rest) = rest.split_at(w);
    let (g22, rest) = rest.split_at(w);
    let (h1, h2) = rest.split_at(w);
    let h2 = &h2[..w];
    let (g11, g12, g22) = (&g11[cols.clone()], &g12[cols.clone()], &g22[cols.clone()]);
    let (h1, h2) = (&h1[cols.clone()], &h2[cols.clone()]);
    for (x, f) in flow[2 * cols.start..2 * cols.end]
        .chunks_exact_mut(2)
        .enumerate()
    {
        (f[0], f[1]) = solve_px(
            g11[x].into(),
            g12[x].into(),
            g22[x].into(),
            h1[x].into(),
            h2[x].into(),
        );
    }
}

kernel! {
    /// [`solve_row`] for f32 window sums (the Gaussian path).
    fn solve_planes_f32(s: &[f32], w: usize, cols: Range<usize>, flow: &mut [f32]) {
        solve_row(s, w, cols, flow)
    }
}

/// Replicates the first and last of the `w` values at `seg[pad..pad + w]` into the left and
/// right pads (each only when its flag is set: the values there are computed).
fn replicate<T: Copy>(seg: &mut [T], pad: usize, w: usize, (left, right): (bool, bool)) {
    if left {
        let first = seg[pad];
        seg[..pad].fill(first);
    }
    if right {
        let last = seg[pad + w - 1];
        seg[pad + w..pad + w + pad].fill(last);
    }
}

/// The flow of one pixel from its window sums `[g11, g12, g22, h1, h2]` (the 2×2 solve with
/// 10⁻³ added to det G, in f64 as OpenCV).
#[inline(always)]
fn solve_px(g11: f64, g12: f64, g22: f64, h1: f64, h2: f64) -> (f32, f32) {
    let idet = 1.0 / (g11 * g22 - g12 * g12 + 1e-3);
    (
        ((g11 * h2 - g12 * h1) * idet) as f32,
        ((g22 * h1 - g12 * h2) * idet) as f32,
    )
}

/// Lanes of the horizontal running sums in [`box_rows`].
const LANES: usize = 4;

kernel! {
    /// Horizontal box sums of the padded segment `s` (pixel x at `pad + x`), scaled, into `out`
    /// (`w` values); `q` is scratch of `w + 2 pad − 3` values.
    ///
    /// The sums slide by four pixels at a time: `quad[i] = s[i] + … + s[i + 3]` (one
    /// vectorized pass), then lane j of the running sum steps from pixel x − 4 to x by adding
    /// `quad[pad + x + m − 3]` and dropping `quad[pad + x − m − 4]` ([`slide4`]), so four
    /// pixels advance together. All in f64: the sums of f32 matrix entries are exact to
    /// ~10⁻¹⁶ whatever the order, as OpenCV's f64 sums.
    fn box_rows(s: &[f64], w: usize, m: usize, pad: usize, scale: f64, q: &mut [f64], out: &mut [f64]) {
        let seg = w + 2 * pad;
        let ql = seg - 3;
        let q = &mut q[..ql];
        let out = &mut out[..w];
        let head = w.min(LANES);
        let n = w.saturating_sub(LANES) / LANES * LANES;
        {
            let (s0, s1, s2, s3) = (&s[..ql], &s[1..ql + 1], &s[2..ql + 2], &s[3..ql + 3]);
            for i in 0..ql {
                q[i] = (s0[i] + s1[i]) + (s2[i] + s3[i]);
            }
        }
        // The first four pixels' sums directly: the four lanes side by side (each in the
        // order of a left-to-right sum from −0, like `Iterator::sum`).
        let mut acc = [-0.0f64; LANES];
        for t in 0..2 * m + 1 {
            let v = &s[pad - m + t..pad - m + t + LANES];
            for j in 0..LANES {
                acc[j] += v[j];
            }
        }
        for x in 0..head {
            out[x] = acc[x] * scale;
        }
        if n > 0 {
            slide4(
                &mut acc,
                &q[pad + LANES + m - 3..][..n],
                &q[pad + LANES - m - 4..][..n],
                scale,
                &mut out[LANES..LANES + n],
            );
        }
        // The last w mod 4 pixels, lane by lane.
        for x in (LANES + n).max(head)..w {
            let j = x % LANES;
            acc[j] += q[pad + x + m - 3] - q[pad + x - m - 4];
            out[x] = acc[j] * scale;
        }
    }
}

/// `acc[j] += add[4k + j] − sub[4k + j]; out[4k + j] = acc[j] · scale` for every block k of
/// `out` (whose length is a multiple of 4; `add` and `sub` as long): four running sums that
/// advance together. LLVM keeps this recurrence scalar, so it has an AVX2 version with the same
/// operations in the same order (bit-identical).
fn slide4(acc: &mut [f64; LANES], add: &[f64], sub: &[f64], scale: f64, out: &mut [f64]) {
    let n = out.len();
    assert!(n.is_multiple_of(LANES) && add.len() == n && sub.len() == n);
    #[cfg(target_arch = "x86_64")]
    if super::simd::wide_enabled() {
        // SAFETY: `wide_enabled()` has checked that the CPU supports AVX2; the lengths that
        // `slide4_avx2` relies on were asserted just above.
        unsafe { slide4_avx2(acc, add, sub, scale, out) };
        return;
    }
    for ((o, a), b) in out
        .chunks_exact_mut(LANES)
        .zip(add.chunks_exact(LANES))
        .zip(sub.chunks_exact(LANES))
    {
        for j in 0..LANES {
            acc[j] += a[j] - b[j];
            o[j] = acc[j] * scale;
        }
    }
}

/// [`slide4`] with 4-lane f64 vectors.
///
/// # Safety
/// The CPU must support AVX2; `add`, `sub` and `out` must have the same length, a multiple of
/// 4 (every load and store is then one full block inside the slices).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn slide4_avx2(
    acc: &mut [f64; LANES],
    add: &[f64],
    sub: &[f64],
    scale: f64,
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    let n = out.len();
    let (pa, ps, po) = (add.as_ptr(), sub.as_ptr(), out.as_mut_ptr());
    let s = _mm256_set1_pd(scale);
    let mut a = _mm256_loadu_pd(acc.as_ptr());
    let mut k = 0;
    while k < n {
        let d = _mm256_sub_pd(_mm256_loadu_pd(pa.add(k)), _mm256_loadu_pd(ps.add(k)));
        a = _mm256_add_pd(a, d);
        _mm256_storeu_pd(po.add(k), _mm256_mul_pd(a, s));
        k += LANES;
    }
    _mm256_storeu_pd(acc.as_mut_ptr(), a);
}

kernel! {
    /// [`solve_row`] for f64 window sums (the box path).
    fn solve_planes(s: &[f64], w: usize, cols: Range<usize>, flow: &mut [f32]) {
        solve_row(s, w, cols, flow)
    }
}

/// The f64 scratch of a box window's running vertical sum (five padded segments and
/// [`LANES`] values of slack).
pub(crate) fn vsum_len(window: &WindowKernel, w: usize) -> usize {
    C * (w + 2 * (window.half() + 1)) + LANES
}

/// The f64 scratch `planes` of [`box_row`].
pub(crate) fn planes_len(window: &WindowKernel, w: usize) -> usize {
    C * w + w + 2 * (window.half() + 1)
}

/// Box window: the flow of the columns `cols` of row `y` (in the `2 w` values of `flow`). The
/// running vertical sum `vsum` (five padded segments, [`vsum_len`]) starts afresh at row y when
/// `start` (rows y−m ..= y+m, clamped), and otherwise moves from row y − 1 (adding row y + m,
/// dropping row y − m − 1), over the columns `cols` ± m (clipped) that the horizontal sums read;
/// `row(r)` gives the row-planar matrix row r for r in 0..h (only those columns are read);
/// `planes` is scratch of [`planes_len`] f64.
///
/// Channel by channel, the vertical update and the horizontal sums follow each other while the
/// channel's segment is in the L1 cache; then the 2×2 solve.
#[allow(clippy::too_many_arguments)]
pub(crate) fn box_row<'a>(
    vsum: &mut [f64],
    (w, h, m): (usize, usize, usize),
    y: usize,
    cols: Range<usize>,
    start: bool,
    row: &dyn Fn(usize) -> &'a [f32],
    scale: f64,
    planes: &mut [f64],
    flow: &mut [f32],
) {
    let (xa, xe) = (cols.start, cols.end.min(w));
    if xa >= xe {
        return;
    }
    let (ca, cb) = (xa.saturating_sub(m), (xe + m).min(w));
    let n = xe - xa;
    let pad = m + 1;
    let seg = w + 2 * pad;
    let clamp = |r: i64| r.clamp(0, h as i64 - 1) as usize;
    let (new, old) = (
        row(clamp(y as i64 + m as i64)),
        row(clamp(y as i64 - m as i64 - 1)),
    );
    let (out, q) = planes.split_at_mut(C * w);
    for (c, plane) in out.chunks_exact_mut(w).enumerate() {
        let sg = &mut vsum[c * seg..(c + 1) * seg];
        let acc = &mut sg[pad + ca..pad + cb];
        let chan = c * w + ca..c * w + cb;
        if start {
            acc.fill(0.0);
            for t in -(m as i64)..=(m as i64) {
                add_row(acc, &row(clamp(y as i64 + t))[chan.clone()]);
            }
        } else {
            slide_rows(acc, &new[chan.clone()], &old[chan]);
        }
        replicate(sg, pad, w, (ca == 0, cb == w));
        // The segment seen from column xa: its pixel i (column xa + i) at pad + i (the lanes of
        // the first four sums may read up to LANES values past it, into unused lanes).
        let s = &vsum[c * seg + xa..(c + 1) * seg + LANES];
        box_rows(s, n, m, pad, scale, q, &mut plane[xa..xe]);
    }
    solve_planes(out, w, xa..xe, flow);
}

/// The f32 scratch of [`gauss_solve`].
pub(crate) fn gauss_len(window: &WindowKernel, w: usize) -> usize {
    C * (w + 2 * (window.half() + 1)) + C * w
}

/// Gaussian window: the flow of the columns `cols` of row `y` (in the `2 w` values of `flow`)
/// from the matrix rows around it (columns `cols` ± m, clipped, are read); `tmp` holds
/// [`gauss_len`] values.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gauss_solve<'a>(
    k: &[f32],
    w: usize,
    h: usize,
    y: usize,
    cols: Range<usize>,
    row: &dyn Fn(usize) -> &'a [f32],
    tmp: &mut [f32],
    flow: &mut [f32],
) {
    let m = k.len() - 1;
    let (xa, xe) = (cols.start, cols.end.min(w));
    if xa >= xe {
        return;
    }
    let (ca, cb) = (xa.saturating_sub(m), (xe + m).min(w));
    let pad = m + 1;
    let seg = w + 2 * pad;
    let (vsum, hsum) = tmp.split_at_mut(C * seg);
    let clamp = |r: i64| r.clamp(0, h as i64 - 1) as usize;
    let centre = row(y);
    for c in 0..C {
        let sg = &mut vsum[c * seg..(c + 1) * seg];
        let dst = &mut sg[pad + ca..pad + cb];
        let chan = c * w + ca..c * w + cb;
        gauss_col_first(dst, k[0], &centre[chan.clone()]);
        for (t, &kt) in k.iter().enumerate().skip(1) {
            let hi = row(clamp(y as i64 + t as i64));
            let lo = row(clamp(y as i64 - t as i64));
            gauss_col_add(dst, kt, &hi[chan.clone()], &lo[chan.clone()]);
        }
        replicate(sg, pad, w, (ca == 0, cb == w));
        gauss_row(&sg[xa..], k, pad, &mut hsum[c * w + xa..c * w + xe]);
    }
    solve_planes_f32(&hsum[..C * w], w, xa..xe, flow);
}

kernel! {
    fn gauss_col_first(dst: &mut [f32], k0: f32, src: &[f32]) {
        for (d, &s) in dst.iter_mut().zip(src) {
            *d = s * k0;
        }
    }
}

kernel! {
    fn gauss_col_add(dst: &mut [f32], kt: f32, a: &[f32], b: &[f32]) {
        for ((d, &x), &y) in dst.iter_mut().zip(a).zip(b) {
            *d += (x + y) * kt;
        }
    }
}

kernel! {
    /// Horizontal Gaussian of the padded segment `v` (pixel x at `v[pad + x]`) into `dst`.
    fn gauss_row(v: &[f32], k: &[f32], pad: usize, dst: &mut [f32]) {
        let n = dst.len();
        for (d, &s) in dst.iter_mut().zip(&v[pad..pad + n]) {
            *d = s * k[0];
        }
        for (t, &kt) in k.iter().enumerate().skip(1) {
            let lo = &v[pad - t..pad - t + n];
            let hi = &v[pad + t..pad + t + n];
            for ((d, &a), &b) in dst.iter_mut().zip(lo).zip(hi) {
                *d += kt * (a + b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_window_matches_opencv_kernel() {
        let WindowKernel::Gaussian { k } = WindowKernel::new(15, true) else {
            panic!()
        };
        assert_eq!(k.len(), 8);
        let sum: f32 = k[0] + 2.0 * k[1..].iter().sum::<f32>();
        assert!((sum - 1.0).abs() < 1e-6);
    }

    /// Both windows, on a constant matrix field, solve the constant system.
    #[test]
    fn constant_system() {
        let (w, h) = (40usize, 33usize);
        let cell = [2.0f32, 0.5, 1.0, 1.0, -0.5];
        let row: Vec<f32> = cell
            .iter()
            .flat_map(|&v| std::iter::repeat_n(v, w))
            .collect();
        let get = |_r: usize| -> &[f32] { &row };
        let (g11, g12, g22, h1, h2) = (2.0f64, 0.5, 1.0, 1.0, -0.5);
        let det = g11 * g22 - g12 * g12 + 1e-3;
        let want = [(g11 * h2 - g12 * h1) / det, (g22 * h1 - g12 * h2) / det];
        let check = |flow: &[f32]| {
            for p in flow.chunks_exact(2) {
                assert!((p[0] as f64 - want[0]).abs() < 1e-5, "{p:?} {want:?}");
                assert!((p[1] as f64 - want[1]).abs() < 1e-5, "{p:?} {want:?}");
            }
        };
        let mut flow = vec![0f32; 2 * w];
        let win = WindowKernel::new(15, false);
        let WindowKernel::Box { m, scale } = win else {
            panic!()
        };
        let mut vsum = vec![0f64; vsum_len(&win, w)];
        let mut planes = vec![0f64; planes_len(&win, w)];
        box_row(
            &mut vsum,
            (w, h, m),
            0,
            0..w,
            true,
            &get,
            scale,
            &mut planes,
            &mut flow,
        );
        check(&flow);
        box_row(
            &mut vsum,
            (w, h, m),
            1,
            0..w,
            false,
            &get,
            scale,
            &mut planes,
            &mut flow,
        );
        check(&flow);
        let win = WindowKernel::new(15, true);
        let WindowKernel::Gaussian { k } = &win else {
            panic!()
        };
        let mut tmp = vec![0f32; gauss_len(&win, w)];
        gauss_solve(k, w, h, 3, 0..w, &get, &mut tmp, &mut flow);
        check(&flow);
    }

    /// The sliding horizontal sums (AVX2 and portable, bit for bit) equal the direct window
    /// sums, for widths that are and are not multiples of 4 and several window sizes.
    #[test]
    fn box_rows_match_direct_sums() {
        use super::super::simd;
        let mut seed = 11u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 40) as f64 / (1u64 << 24) as f64) * 2.0 - 1.0
        };
        for w in [32usize, 37, 45, 130] {
            for winsize in [3usize, 15, 21] {
                let win = WindowKernel::new(winsize, false);
                let WindowKernel::Box { m, scale } = win else {
                    panic!()
                };
                let pad = m + 1;
                let seg = w + 2 * pad;
                let mut v: Vec<f64> = (0..C * seg).map(|_| rnd() * 1e3).collect();
                for c in 0..C {
                    replicate(&mut v[c * seg..(c + 1) * seg], pad, w, (true, true));
                }
                let _guard = simd::FORCE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
                let builds: Vec<Vec<f64>> = simd::available()
                    .into_iter()
                    .map(|l| {
                        simd::force(l);
                        let mut out = vec![0f64; C * w];
                        let mut q = vec![0f64; seg];
                        for (c, plane) in out.chunks_exact_mut(w).enumerate() {
                            box_rows(&v[c * seg..(c + 1) * seg], w, m, pad, scale, &mut q, plane);
                        }
                        out
                    })
                    .collect();
                simd::force(0);
                let (portable, wide) = (&builds[0], &builds[builds.len() - 1]);
                for c in 0..C {
                    for x in 0..w {
                        for b in &builds[1..] {
                            assert_eq!(b[c * w + x].to_bits(), portable[c * w + x].to_bits());
                        }
                        let (a, b) = (wide[c * w + x], portable[c * w + x]);
                        assert_eq!(a.to_bits(), b.to_bits(), "w {w} m {m} c {c} x {x}");
                        let s = &v[c * seg + pad + x - m..c * seg + pad + x + m + 1];
                        let direct: f64 = s.iter().sum::<f64>() * scale;
                        assert!((a - direct).abs() < 1e-9, "w {w} m {m} x {x}: {a} {direct}");
                    }
                }
            }
        }
    }

    /// The flow of some columns of a row is that of the whole row there: the Gaussian bit for
    /// bit, the box up to the rounding of its running sums (which start at another column).
    #[test]
    fn column_ranges_match_whole_rows() {
        let (w, h) = (40usize, 30usize);
        let mut rnd = crate::synthetic::noise(5);
        let mat: Vec<f32> = (0..C * w * h)
            .map(|i| {
                let c = (i / w) % C;
                // Positive definite systems: large diagonal entries.
                if c == 0 || c == 2 {
                    20.0 + rnd() * 5.0
                } else {
                    rnd() * 5.0
                }
            })
            .collect();
        let get = |r: usize| -> &[f32] { &mat[r * C * w..(r + 1) * C * w] };
        for winsize in [5usize, 15] {
            let bx = WindowKernel::new(winsize, false);
            let WindowKernel::Box { m, scale } = bx else {
                panic!()
            };
            let gs = WindowKernel::new(winsize, true);
            let WindowKernel::Gaussian { k } = &gs else {
                panic!()
            };
            let mut vsum = vec![0f64; vsum_len(&bx, w)];
            let mut planes = vec![0f64; planes_len(&bx, w)];
            let mut tmp = vec![0f32; gauss_len(&gs, w)];
            for y in [0usize, 9, 29] {
                let mut whole = vec![0f32; 2 * w];
                box_row(
                    &mut vsum,
                    (w, h, m),
                    y,
                    0..w,
                    true,
                    &get,
                    scale,
                    &mut planes,
                    &mut whole,
                );
                let mut gwhole = vec![0f32; 2 * w];
                gauss_solve(k, w, h, y, 0..w, &get, &mut tmp, &mut gwhole);
                for cols in [0..7, 5..23, 30..40, 39..40, 12..13] {
                    let mut part = vec![f32::NAN; 2 * w];
                    box_row(
                        &mut vsum,
                        (w, h, m),
                        y,
                        cols.clone(),
                        true,
                        &get,
                        scale,
                        &mut planes,
                        &mut part,
                    );
                    let mut gpart = vec![f32::NAN; 2 * w];
                    gauss_solve(k, w, h, y, cols.clone(), &get, &mut tmp, &mut gpart);
                    for x in 0..w {
                        for j in 0..2 {
                            let i = 2 * x + j;
                            if cols.contains(&x) {
                                let d = (part[i] - whole[i]).abs();
                                assert!(d <= 1e-6 * whole[i].abs().max(1.0), "box {cols:?} x {x}");
                                assert_eq!(
                                    gpart[i].to_bits(),
                                    gwhole[i].to_bits(),
                                    "gauss {cols:?} x {x}"
                                );
                            } else {
                                assert!(
                                    part[i].is_nan() && gpart[i].is_nan(),
                                    "{cols:?} wrote x {x}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
