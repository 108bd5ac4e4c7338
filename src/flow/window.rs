//! The windowed solve: the matrix field is averaged over a window (box or Gaussian) and every
//! pixel's displacement is the solution of the 2×2 system `G d = h` (Farnebäck 2003, eq. 12;
//! OpenCV's `FarnebackUpdateFlow_Blur` and `_GaussianBlur`), with 10⁻³ added to det G.
//!
//! Each band of rows is solved independently: the box path keeps a running sum of the 2m + 1
//! rows in f64 (as OpenCV does) and slides a running sum along each row; the Gaussian path
//! applies the separable kernel (f32, as OpenCV). Both replicate the edge rows and columns.
//! When another iteration follows, the new flow row is fed straight into the matrix update of
//! that row (written to a second matrix buffer), while the row is still in cache.

use std::ops::Range;

use super::bands::Scratch;
use super::matrices::{update_row, M_CHANNELS};
use super::simd::kernel;

const C: usize = M_CHANNELS;

/// What a band needs to update the matrices after solving a row.
pub(crate) struct UpdateInputs<'a> {
    /// Expansion of the first frame.
    pub r0: &'a [f32],
    /// Expansion of the second frame.
    pub r1: &'a [f32],
    /// Border weights per column.
    pub border_x: &'a [f32],
}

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

    fn half(&self) -> usize {
        match self {
            WindowKernel::Box { m, .. } => *m,
            WindowKernel::Gaussian { k } => k.len() - 1,
        }
    }

    /// (f32, f64) scratch values a band needs for rows `width` wide.
    pub fn scratch_len(&self, width: usize) -> (usize, usize) {
        let pad = self.half() + 1;
        match self {
            WindowKernel::Box { .. } => (0, (width + 2 * pad) * C + C * width),
            WindowKernel::Gaussian { .. } => ((width + 2 * pad) * C + C * width, 0),
        }
    }
}

kernel! {
    /// `acc[i] += (new[i] − old[i])` in f64.
    fn slide_rows(acc: &mut [f64], new: &[f32], old: &[f32]) {
        for ((a, &n), &o) in acc.iter_mut().zip(new).zip(old) {
            *a += n as f64 - o as f64;
        }
    }
}

kernel! {
    /// Solves `G d = h` for a row of window sums given as five planes `g11 … h2`.
    fn solve_planes(s: &[f64], w: usize, flow: &mut [f32]) {
        let (g11, rest) = s.split_at(w);
        let (g12, rest) = rest.split_at(w);
        let (g22, rest) = rest.split_at(w);
        let (h1, h2) = rest.split_at(w);
        for (x, f) in flow[..2 * w].chunks_exact_mut(2).enumerate() {
            let idet = 1.0 / (g11[x] * g22[x] - g12[x] * g12[x] + 1e-3);
            f[0] = ((g11[x] * h2[x] - g12[x] * h1[x]) * idet) as f32;
            f[1] = ((g22[x] * h1[x] - g12[x] * h2[x]) * idet) as f32;
        }
    }
}

/// Sliding horizontal box sum of the padded row `v` (pixel x at `v[C (x + pad)]`, edges
/// replicated), scaled, into five planes.
fn box_rows(v: &[f64], w: usize, m: usize, pad: usize, scale: f64, planes: &mut [f64]) {
    let mut acc = [0f64; C];
    let at = |x: usize, c: usize| v[C * x + c];
    for c in 0..C {
        // Window of pixel 0: pixels −m ..= m (padded positions pad−m ..= pad+m).
        acc[c] = (pad - m..=pad + m).map(|x| at(x, c)).sum();
    }
    for x in 0..w {
        if x > 0 {
            for (c, a) in acc.iter_mut().enumerate() {
                *a += at(pad + x + m, c) - at(pad + x - m - 1, c);
            }
        }
        for (c, a) in acc.iter().enumerate() {
            planes[c * w + x] = a * scale;
        }
    }
}

/// Solves rows `rows` of the flow (`flow` holds exactly those rows) from the matrix field `mat`
/// (`w × h`), and, when `update` is given, writes the matrices of the new flow for those rows
/// into `mat_out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_band(
    window: &WindowKernel,
    rows: Range<usize>,
    w: usize,
    h: usize,
    mat: &[f32],
    flow: &mut [f32],
    mat_out: &mut [f32],
    update: Option<&UpdateInputs<'_>>,
    s: &mut Scratch,
) {
    let row = |y: i64| {
        let y = y.clamp(0, h as i64 - 1) as usize;
        &mat[y * C * w..(y + 1) * C * w]
    };
    let y0 = rows.start;
    match window {
        WindowKernel::Box { m, scale } => {
            let (m, pad) = (*m, *m + 1);
            let (vsum, planes) = s.d.split_at_mut((w + 2 * pad) * C);
            let vrow = &mut vsum[pad * C..(pad + w) * C];
            vrow.fill(0.0);
            for t in -(m as i64)..=(m as i64) {
                for (a, &b) in vrow.iter_mut().zip(row(y0 as i64 + t)) {
                    *a += b as f64;
                }
            }
            for (i, y) in rows.clone().enumerate() {
                let yi = y as i64;
                if i > 0 {
                    slide_rows(
                        &mut vsum[pad * C..(pad + w) * C],
                        row(yi + m as i64),
                        row(yi - m as i64 - 1),
                    );
                }
                let (first, last) = (pad * C, (pad + w - 1) * C);
                for j in 0..pad {
                    for c in 0..C {
                        vsum[j * C + c] = vsum[first + c];
                        vsum[(pad + w + j) * C + c] = vsum[last + c];
                    }
                }
                box_rows(vsum, w, m, pad, *scale, planes);
                let frow = &mut flow[2 * i * w..2 * (i + 1) * w];
                solve_planes(planes, w, frow);
                if let Some(u) = update {
                    update_one(u, y, w, h, frow, &mut mat_out[i * C * w..(i + 1) * C * w]);
                }
            }
        }
        WindowKernel::Gaussian { k } => {
            let m = k.len() - 1;
            let pad = m + 1;
            let (vsum, hsum) = s.f.split_at_mut((w + 2 * pad) * C);
            for (i, y) in rows.clone().enumerate() {
                let yi = y as i64;
                gauss_col(&mut vsum[pad * C..(pad + w) * C], k, &row, yi);
                let (first, last) = (pad * C, (pad + w - 1) * C);
                for j in 0..pad {
                    for c in 0..C {
                        vsum[j * C + c] = vsum[first + c];
                        vsum[(pad + w + j) * C + c] = vsum[last + c];
                    }
                }
                gauss_row(vsum, k, pad, &mut hsum[..C * w]);
                let frow = &mut flow[2 * i * w..2 * (i + 1) * w];
                solve_interleaved(&hsum[..C * w], frow);
                if let Some(u) = update {
                    update_one(u, y, w, h, frow, &mut mat_out[i * C * w..(i + 1) * C * w]);
                }
            }
        }
    }
}

fn update_one(u: &UpdateInputs<'_>, y: usize, w: usize, h: usize, flow: &[f32], out: &mut [f32]) {
    use super::poly_exp::CHANNELS;
    update_row(
        y,
        w,
        h,
        flow,
        &u.r0[y * CHANNELS * w..(y + 1) * CHANNELS * w],
        u.r1,
        u.border_x,
        super::pyramid::border_weight(y, h),
        out,
    );
}

/// Vertical Gaussian of the matrix rows around `y` into `dst` (rows clamped).
fn gauss_col<'a>(dst: &mut [f32], k: &[f32], row: &dyn Fn(i64) -> &'a [f32], y: i64) {
    gauss_col_kernel(dst, k[0], row(y));
    for (t, &kt) in k.iter().enumerate().skip(1) {
        gauss_col_add(dst, kt, row(y + t as i64), row(y - t as i64));
    }
}

kernel! {
    fn gauss_col_kernel(dst: &mut [f32], k0: f32, src: &[f32]) {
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
    /// Horizontal Gaussian of the padded interleaved row `v` (pixel x at `v[C (x + pad)]`).
    fn gauss_row(v: &[f32], k: &[f32], pad: usize, dst: &mut [f32]) {
        let n = dst.len();
        let base = pad * C;
        for (d, &s) in dst.iter_mut().zip(&v[base..base + n]) {
            *d = s * k[0];
        }
        for (t, &kt) in k.iter().enumerate().skip(1) {
            let lo = &v[base - C * t..base - C * t + n];
            let hi = &v[base + C * t..base + C * t + n];
            for ((d, &a), &b) in dst.iter_mut().zip(lo).zip(hi) {
                *d += kt * (a + b);
            }
        }
    }
}

kernel! {
    /// Solves `G d = h` per pixel from interleaved f32 sums `[g11, g12, g22, h1, h2]`.
    fn solve_interleaved(s: &[f32], flow: &mut [f32]) {
        for (p, f) in s.chunks_exact(C).zip(flow.chunks_exact_mut(2)) {
            let (g11, g12, g22, h1, h2) =
                (p[0] as f64, p[1] as f64, p[2] as f64, p[3] as f64, p[4] as f64);
            let idet = 1.0 / (g11 * g22 - g12 * g12 + 1e-3);
            f[0] = ((g11 * h2 - g12 * h1) * idet) as f32;
            f[1] = ((g22 * h1 - g12 * h2) * idet) as f32;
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

    /// The box path with a constant matrix field solves the constant system exactly.
    #[test]
    fn constant_system() {
        let (w, h) = (40usize, 33usize);
        let cell = [2.0f32, 0.5, 1.0, 1.0, -0.5];
        let mat: Vec<f32> = (0..w * h).flat_map(|_| cell).collect();
        for gaussian in [false, true] {
            let win = WindowKernel::new(15, gaussian);
            let (nf, nd) = win.scratch_len(w);
            let mut s = Scratch::new(nf, nd);
            let mut flow = vec![0f32; 2 * w * h];
            solve_band(&win, 0..h, w, h, &mat, &mut flow, &mut [], None, &mut s);
            // Box: window sums are (225/225)·cell; Gaussian: normalised kernel.
            let (g11, g12, g22, h1, h2) = (2.0f64, 0.5, 1.0, 1.0, -0.5);
            let det = g11 * g22 - g12 * g12 + 1e-3;
            let want = [(g11 * h2 - g12 * h1) / det, (g22 * h1 - g12 * h2) / det];
            for p in flow.chunks_exact(2) {
                assert!((p[0] as f64 - want[0]).abs() < 1e-5, "{p:?} {want:?}");
                assert!((p[1] as f64 - want[1]).abs() < 1e-5, "{p:?} {want:?}");
            }
        }
    }
}
