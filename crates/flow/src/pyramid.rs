//! The image pyramid as OpenCV's `calcOpticalFlowFarneback` builds it, and the resampling of
//! flow between levels.
//!
//! Level k (scale s = pyr_scaleᵏ) is made from the **full-resolution** frame: a Gaussian blur
//! with σ = (1/s − 1)/2 and an odd kernel of `max(round(5σ) | 1, 3)` taps (level 0, σ = 0,
//! gets OpenCV's fixed 3-tap kernel [¼, ½, ¼]), border `BORDER_REFLECT_101`, then a bilinear
//! resize to `round(W s) × round(H s)` (OpenCV's `INTER_LINEAR` sample positions
//! `(d + ½)·W/w − ½`, clamped at the edges).
//!
//! The blur is separable (rows first, as OpenCV's `sepFilter2D`), and only the rows that the
//! bilinear resize reads are computed in the column pass (at scale ⅛ a quarter of them), each
//! resized as soon as it is filtered. The values computed are the same as those of a full blur.

use std::ops::Range;

use super::bands::{par_rows, Scratch};
use super::simd::kernel;
use super::team::Team;
use super::GrayView;

/// Smallest side of a pyramid level (OpenCV's `min_size`).
pub(crate) const MIN_SIDE: usize = 32;

/// One bilinear tap pair: `value = src[i0]·w0 + src[i1]·w1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Tap {
    pub i0: u32,
    pub i1: u32,
    pub w0: f32,
    pub w1: f32,
}

/// Bilinear taps of OpenCV's `resize(…, INTER_LINEAR)` from `src` to `dst` samples.
/// Horizontal taps (`clamp_weights`) move an out-of-range position onto the edge sample with
/// weight 1, as OpenCV does for columns; vertical taps keep the weights and clamp the rows.
pub(crate) fn linear_taps(src: usize, dst: usize, clamp_weights: bool) -> Vec<Tap> {
    let scale = src as f64 / dst as f64;
    let last = src as i64 - 1;
    (0..dst)
        .map(|d| {
            let f = ((d as f64 + 0.5) * scale - 0.5) as f32;
            let fl = f.floor();
            let mut s = fl as i64;
            let mut frac = f - fl;
            if clamp_weights {
                if s < 0 {
                    s = 0;
                    frac = 0.0;
                }
                if s >= last {
                    s = last;
                    frac = 0.0;
                }
            }
            Tap {
                i0: s.clamp(0, last) as u32,
                i1: (s + 1).clamp(0, last) as u32,
                w0: 1.0 - frac,
                w1: frac,
            }
        })
        .collect()
}

/// OpenCV's `borderInterpolate(p, len, BORDER_REFLECT_101)`.
pub(crate) fn reflect101(mut p: i64, len: usize) -> usize {
    let n = len as i64;
    if n == 1 {
        return 0;
    }
    while p < 0 || p >= n {
        p = if p < 0 { -p } else { 2 * n - 2 - p };
    }
    p as usize
}

/// Half of OpenCV's `getGaussianKernel(n, sigma, CV_32F)`: `[k₀, k₁, …, k_r]`, n = 2r + 1.
pub(crate) fn gaussian_half_kernel(n: usize, sigma: f64) -> Vec<f32> {
    let r = n / 2;
    if sigma <= 0.0 && n == 3 {
        return vec![0.5, 0.25];
    }
    let sigma = if sigma > 0.0 {
        sigma
    } else {
        ((n as f64 - 1.0) * 0.5 - 1.0) * 0.3 + 0.8
    };
    let c = -0.5 / (sigma * sigma);
    let full: Vec<f64> = (0..n)
        .map(|i| {
            let x = i as f64 - r as f64;
            (c * x * x).exp()
        })
        .collect();
    let sum: f64 = full.iter().sum();
    full[r..].iter().map(|v| (v / sum) as f32).collect()
}

/// Everything about one pyramid level that depends only on the frame size and parameters.
#[derive(Debug)]
pub(crate) struct Level {
    /// Level width (px).
    pub width: usize,
    /// Level height (px).
    pub height: usize,
    /// pyr_scaleᵏ.
    pub scale: f64,
    /// Half of the pre-blur kernel.
    pub blur: Vec<f32>,
    /// Horizontal resize taps (full resolution → level).
    pub down_x: Vec<Tap>,
    /// `s` when every tap of `down_x` averages the two neighbours `s·x + s/2 − 1` and
    /// `s·x + s/2` (OpenCV's taps for the scales ½, ¼, ⅛, 1/16 of a width divisible by s), for
    /// which [`hresize_pairs`] gives the table's values as a vectorized loop; 0 otherwise.
    pub down_x_stride: usize,
    /// Vertical resize taps (full resolution → level).
    pub down_y: Vec<Tap>,

    /// Per-column weight of the matrix update's border attenuation (1 inside).
    pub border_x: Vec<f32>,
    /// Taps that upsample the next coarser level's flow to this one (empty at the coarsest).
    pub up_x: Vec<Tap>,
    /// `Some([o₀, o₁, e₀, e₁])` when `up_x` doubles the width with the fixed weights of the
    /// 2× bilinear upsampling inside the row (odd output 2j + 1 = o₀·in j + o₁·in j + 1, even
    /// output 2j + 2 = e₀·in j + e₁·in j + 1), for [`hresize_double`].
    pub up_x_double: Option<[f32; 4]>,
    /// See `up_x`.
    pub up_y: Vec<Tap>,
}

/// OpenCV's attenuation of the 5 pixels nearest each edge in the matrix update.
const BORDER_WEIGHTS: [f32; 5] = [0.14, 0.14, 0.4472, 0.4472, 0.4472];

/// Border attenuation along one axis of length `n` at position `i`.
pub(crate) fn border_weight(i: usize, n: usize) -> f32 {
    let b = BORDER_WEIGHTS.len();
    let a = if i < b { BORDER_WEIGHTS[i] } else { 1.0 };
    let z = if i + b >= n {
        BORDER_WEIGHTS[n - 1 - i]
    } else {
        1.0
    };
    a * z
}

/// Number of coarser levels OpenCV uses: it stops before a side would drop below 32 px.
pub(crate) fn effective_levels(width: usize, height: usize, pyr_scale: f64, levels: u32) -> usize {
    let mut scale = 1.0;
    let mut k = 0;
    while k < levels as usize {
        scale *= pyr_scale;
        if (width as f64) * scale < MIN_SIDE as f64 || (height as f64) * scale < MIN_SIDE as f64 {
            break;
        }
        k += 1;
    }
    k
}

/// The stride `s` ∈ {2, 4, 8, 16} when every tap of `taps` (from `src` samples) is
/// `(s·x + s/2 − 1, s·x + s/2, ½, ½)` and the taps cover whole blocks of `s` samples; 0
/// otherwise.
fn pair_stride(taps: &[Tap], src: usize) -> usize {
    let Some(t1) = taps.get(1) else { return 0 };
    let s = (t1.i0 - taps[0].i0) as usize;
    let fits = matches!(s, 2 | 4 | 8 | 16) && s * taps.len() <= src;
    let all = taps.iter().enumerate().all(|(x, t)| {
        let i0 = (s * x + s / 2 - 1) as u32;
        (t.i0, t.i1, t.w0, t.w1) == (i0, i0 + 1, 0.5, 0.5)
    });
    if fits && all {
        s
    } else {
        0
    }
}

/// The weights `[o₀, o₁, e₀, e₁]` when `taps` (from `src` samples) double the width with
/// inner taps `2j + 1 → (j, j + 1, o₀, o₁)` and `2j + 2 → (j, j + 1, e₀, e₁)`.
fn double_weights(taps: &[Tap], src: usize) -> Option<[f32; 4]> {
    if src < 2 || taps.len() != 2 * src {
        return None;
    }
    let (o, e) = (taps[1], taps[2]);
    let wts = [o.w0, o.w1, e.w0, e.w1];
    let all = (0..src - 1).all(|j| {
        let (to, te) = (taps[2 * j + 1], taps[2 * j + 2]);
        let ij = (j as u32, j as u32 + 1);
        (to.i0, to.i1) == ij && (te.i0, te.i1) == ij && [to.w0, to.w1, te.w0, te.w1] == wts
    });
    all.then_some(wts)
}

/// Plans levels 0 (full resolution) ..= `effective_levels`.
pub(crate) fn plan_levels(width: usize, height: usize, pyr_scale: f64, levels: u32) -> Vec<Level> {
    let top = effective_levels(width, height, pyr_scale, levels);
    let mut out: Vec<Level> = Vec::with_capacity(top + 1);
    for k in 0..=top {
        let mut scale = 1.0f64;
        for _ in 0..k {
            scale *= pyr_scale;
        }
        let sigma = (1.0 / scale - 1.0) * 0.5;
        let ksize = (((sigma * 5.0).round_ties_even() as usize) | 1).max(3);
        let blur = gaussian_half_kernel(ksize, sigma);
        let w = ((width as f64) * scale).round_ties_even() as usize;
        let h = ((height as f64) * scale).round_ties_even() as usize;
        let down_x = linear_taps(width, w, true);
        let down_y = linear_taps(height, h, false);
        out.push(Level {
            width: w,
            height: h,
            scale,
            blur,
            down_x_stride: pair_stride(&down_x, width),
            down_x,
            down_y,
            border_x: (0..w).map(|x| border_weight(x, w)).collect(),
            up_x: Vec::new(),
            up_x_double: None,
            up_y: Vec::new(),
        });
    }
    for k in 0..top {
        let (cw, ch) = (out[k + 1].width, out[k + 1].height);
        out[k].up_x = linear_taps(cw, out[k].width, true);
        out[k].up_x_double = double_weights(&out[k].up_x, cw);
        out[k].up_y = linear_taps(ch, out[k].height, false);
    }
    out
}

kernel! {
    /// Row pass of the separable blur: `dst[x] = k₀ p[x] + Σₜ kₜ (p[x−t] + p[x+t])` where `p` is
    /// `src` padded by reflection (`pad` holds `src.len() + 2r` values).
    fn blur_row(src: &[u8], k: &[f32], pad: &mut [f32], dst: &mut [f32]) {
        let n = src.len();
        let r = k.len() - 1;
        let pad = &mut pad[..n + 2 * r];
        for (p, &s) in pad[r..r + n].iter_mut().zip(src) {
            *p = s as f32;
        }
        for j in 0..r {
            pad[r - 1 - j] = src[reflect101(-(j as i64) - 1, n)] as f32;
            pad[r + n + j] = src[reflect101((n + j) as i64, n)] as f32;
        }
        let dst = &mut dst[..n];
        let k0 = k[0];
        for (d, &p) in dst.iter_mut().zip(&pad[r..r + n]) {
            *d = p * k0;
        }
        for (t, &kt) in k.iter().enumerate().skip(1) {
            let lo = &pad[r - t..r - t + n];
            let hi = &pad[r + t..r + t + n];
            for ((d, &a), &b) in dst.iter_mut().zip(lo).zip(hi) {
                *d += kt * (a + b);
            }
        }
    }
}

kernel! {
    /// Column pass of the separable blur for row `y` of an image `h` high whose row-filtered
    /// rows y − r ..= y + r (reflected at the top and bottom) are in the ring `ring` (row yy
    /// at slot yy mod `cap`, `w` values each).
    fn blur_col(ring: &[f32], cap: usize, w: usize, h: usize, y: usize, k: &[f32], dst: &mut [f32]) {
        let row = |t: i64| {
            let slot = reflect101(y as i64 + t, h) % cap;
            &ring[slot * w..(slot + 1) * w]
        };
        let dst = &mut dst[..w];
        let k0 = k[0];
        for (d, &c) in dst.iter_mut().zip(row(0)) {
            *d = c * k0;
        }
        for (t, &kt) in k.iter().enumerate().skip(1) {
            let lo = row(-(t as i64));
            let hi = row(t as i64);
            for ((d, &a), &b) in dst.iter_mut().zip(lo).zip(hi) {
                *d += kt * (a + b);
            }
        }
    }
}

kernel! {
    /// Horizontal part of the bilinear resize: `dst[x] = src[i₀]·w₀ + src[i₁]·w₁` per channel
    /// (`channels` interleaved values per pixel, 1 or 2).
    fn hresize(src: &[f32], xt: &[Tap], channels: usize, dst: &mut [f32]) {
        if channels == 1 {
            for (d, t) in dst.iter_mut().zip(xt) {
                *d = src[t.i0 as usize] * t.w0 + src[t.i1 as usize] * t.w1;
            }
        } else {
            for (d, t) in dst.chunks_exact_mut(2).zip(xt) {
                let (i0, i1) = (2 * t.i0 as usize, 2 * t.i1 as usize);
                d[0] = src[i0] * t.w0 + src[i1] * t.w1;
                d[1] = src[i0 + 1] * t.w0 + src[i1 + 1] * t.w1;
            }
        }
    }
}

/// One channel of [`hresize`] for taps at the fixed stride `S` ([`Level::down_x_stride`]):
/// `dst[x] = src[S·x + S/2 − 1]·½ + src[S·x + S/2]·½`, the table's operations.
#[inline(always)]
fn pairs<const S: usize>(src: &[f32], dst: &mut [f32]) {
    for (d, p) in dst.iter_mut().zip(src.chunks_exact(S)) {
        *d = p[S / 2 - 1] * 0.5 + p[S / 2] * 0.5;
    }
}

kernel! {
    /// [`hresize`] of one channel for the strided taps of [`Level::down_x_stride`] `stride`
    /// (2, 4, 8 or 16; `src` holds at least `stride · dst.len()` values).
    fn hresize_pairs(src: &[f32], stride: usize, dst: &mut [f32]) {
        match stride {
            2 => pairs::<2>(src, dst),
            4 => pairs::<4>(src, dst),
            8 => pairs::<8>(src, dst),
            _ => pairs::<16>(src, dst),
        }
    }
}

kernel! {
    /// [`hresize`] of a 2-channel row doubled in width with the inner weights `wts` of
    /// [`Level::up_x_double`]; the first and last output pixels from the taps `xt`.
    fn hresize_double(src: &[f32], xt: &[Tap], wts: &[f32; 4], dst: &mut [f32]) {
        let [o0, o1, e0, e1] = *wts;
        let n = src.len() / 2;
        let inner = &mut dst[2..2 + 4 * (n - 1)];
        for ((d, a), b) in inner
            .chunks_exact_mut(4)
            .zip(src.chunks_exact(2))
            .zip(src[2..].chunks_exact(2))
        {
            d[0] = a[0] * o0 + b[0] * o1;
            d[1] = a[1] * o0 + b[1] * o1;
            d[2] = a[0] * e0 + b[0] * e1;
            d[3] = a[1] * e0 + b[1] * e1;
        }
        for x in [0, 2 * n - 1] {
            let t = xt[x];
            let (i0, i1) = (2 * t.i0 as usize, 2 * t.i1 as usize);
            dst[2 * x] = src[i0] * t.w0 + src[i1] * t.w1;
            dst[2 * x + 1] = src[i0 + 1] * t.w0 + src[i1 + 1] * t.w1;
        }
    }
}

kernel! {
    /// Vertical part of the bilinear resize: `dst = a·b₀ + b·b₁`, times `gain`.
    fn vresize(a: &[f32], b: &[f32], b0: f32, b1: f32, gain: f32, dst: &mut [f32]) {
        if gain == 1.0 {
            for ((d, &x), &y) in dst.iter_mut().zip(a).zip(b) {
                *d = x * b0 + y * b1;
            }
        } else {
            for ((d, &x), &y) in dst.iter_mut().zip(a).zip(b) {
                *d = (x * b0 + y * b1) * gain;
            }
        }
    }
}

/// Bilinear resize of the rows `rows` (`len` values each) of an image whose horizontally
/// resized source rows `fill(r, slot)` writes; two of them are cached in `ca`, `cb` (`len`
/// values each) so each source row is computed once.
fn resize_rows(
    fill: &mut dyn FnMut(usize, &mut [f32]),
    yt: &[Tap],
    len: usize,
    gain: f32,
    rows: Range<usize>,
    (ca, cb): (&mut [f32], &mut [f32]),
    dst: &mut [f32],
) {
    let mut slots = [(usize::MAX, &mut ca[..len]), (usize::MAX, &mut cb[..len])];
    for (i, y) in rows.enumerate() {
        let t = yt[y];
        for want in [t.i0 as usize, t.i1 as usize] {
            if slots[0].0 != want && slots[1].0 != want {
                // Replace the slot not holding the other row this output needs.
                let other = if want == t.i0 as usize { t.i1 } else { t.i0 } as usize;
                let k = usize::from(slots[0].0 == other);
                fill(want, slots[k].1);
                slots[k].0 = want;
            }
        }
        let pick = |r: usize| usize::from(slots[0].0 != r);
        let (ka, kb) = (pick(t.i0 as usize), pick(t.i1 as usize));
        vresize(
            slots[ka].1,
            slots[kb].1,
            t.w0,
            t.w1,
            gain,
            &mut dst[i * len..(i + 1) * len],
        );
    }
}

/// The rows of the row pass that one band of [`build_band`] keeps: a ring of `2r + 1`
/// row-filtered source rows (r = the kernel's half-width), enough for one column-pass row, so
/// that the blur never leaves the cache (no full-resolution intermediate image).
struct RowRing<'a> {
    buf: &'a mut [f32],
    cap: usize,
    /// The highest source row in the ring (rows `hi + 1 − cap ..= hi` are valid).
    hi: Option<usize>,
    /// The last row `fill` was asked for.
    last: usize,
}

impl RowRing<'_> {
    /// Row-filters the source rows `y − r ..= y + r` (clamped) that the ring lacks with
    /// `blur(source row, ring row)` (ring rows of `len` values); rows are requested in
    /// increasing order of `y`.
    fn fill(
        &mut self,
        src: GrayView<'_>,
        r: usize,
        len: usize,
        y: usize,
        blur: &mut dyn FnMut(&[u8], &mut [f32]),
    ) {
        let h = src.height();
        let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
        if y < self.last {
            // Out of order (not the case for OpenCV's taps): start afresh.
            self.hi = None;
        }
        self.last = y;
        let from = match self.hi {
            Some(top) if top >= lo => top + 1,
            _ => lo,
        };
        for yy in from..=hi {
            let slot = yy % self.cap;
            blur(src.row(yy), &mut self.buf[slot * len..(slot + 1) * len]);
        }
        self.hi = Some(self.hi.map_or(hi, |top| top.max(hi)));
    }
}

kernel! {
    /// [`blur_row`] at the columns a strided resize reads only: `S·x + S/2 − 1` into the first
    /// half of `dst` and `S·x + S/2` into the second (x < `dst.len()/2`, S = `stride`, with
    /// `src.len() = S·dst.len()/2`), the same operations per value. The padded row is split
    /// into its S phases (`phases`: `src.len() + 2r + S` values) so that every tap is a
    /// contiguous run: 2/S of the full row pass.
    fn blur_row_pairs(src: &[u8], k: &[f32], stride: usize, pad: &mut [f32], phases: &mut [f32], dst: &mut [f32]) {
        let n = src.len();
        let r = k.len() - 1;
        let sz = stride;
        let padded = n + 2 * r;
        let pad = &mut pad[..padded];
        for (p, &v) in pad[r..r + n].iter_mut().zip(src) {
            *p = v as f32;
        }
        for j in 0..r {
            pad[r - 1 - j] = src[reflect101(-(j as i64) - 1, n)] as f32;
            pad[r + n + j] = src[reflect101((n + j) as i64, n)] as f32;
        }
        // Phase q holds pad[S·i + q] (the last, partial block padded with zeros, never read).
        let np = padded.div_ceil(sz);
        let phases = &mut phases[..sz * np];
        let (whole, part) = pad.split_at(padded / sz * sz);
        let mut last = [0f32; 16];
        last[..part.len()].copy_from_slice(part);
        match sz {
            4 => split_phases::<4>(whole, &last, np, phases),
            8 => split_phases::<8>(whole, &last, np, phases),
            _ => split_phases::<16>(whole, &last, np, phases),
        }
        let lw = dst.len() / 2;
        // pad[S·x + off] for x < lw.
        let at = |off: usize| {
            let (q, base) = (off % sz, off / sz);
            &phases[q * np + base..q * np + base + lw]
        };
        let k0 = k[0];
        for (j, out) in dst.chunks_exact_mut(lw.max(1)).enumerate().take(2) {
            let b = sz / 2 - 1 + j + r;
            for (d, &c) in out.iter_mut().zip(at(b)) {
                *d = c * k0;
            }
            for (t, &kt) in k.iter().enumerate().skip(1) {
                for ((d, &a), &e) in out.iter_mut().zip(at(b - t)).zip(at(b + t)) {
                    *d += kt * (a + e);
                }
            }
        }
    }
}

/// `phases[q·np + i] = src[S·i + q]` for the whole blocks of `src`, then block `i = src.len()/S`
/// from `last` (if `np` has room for it).
#[inline(always)]
fn split_phases<const S: usize>(src: &[f32], last: &[f32; 16], np: usize, phases: &mut [f32]) {
    let blocks = src.chunks_exact(S).chain(std::iter::once(&last[..S]));
    for (i, b) in blocks.enumerate().take(np) {
        let b: &[f32; S] = b.try_into().expect("a block of S values");
        for (q, &v) in b.iter().enumerate() {
            phases[q * np + i] = v;
        }
    }
}

/// f32 scratch per band that [`build_band`] needs for frames `w` wide and kernels of
/// half-width up to `max_r`.
pub(crate) fn level_scratch_len(w: usize, max_r: usize) -> usize {
    (2 * max_r + 1) * w + 2 * (w + 2 * max_r + 16) + 3 * w
}

/// Rows `rows` of level `level` of `src` into `dst` (`level.width` values a row): the band
/// row-filters the source rows it needs into a ring ([`RowRing`]), column-filters each source
/// row the resize reads from there and resizes it at once. At level 0 (no resize) the column
/// pass writes `dst` directly. With the strided taps of the 1/2ᵏ levels (k ≥ 2) only the two
/// columns of every 2ᵏ that the resize reads are filtered ([`blur_row_pairs`]). Each band
/// recomputes 2r rows at its edges, so a level is cut into one band per thread.
pub(crate) fn build_band(
    src: GrayView<'_>,
    level: &Level,
    rows: Range<usize>,
    dst: &mut [f32],
    s: &mut Scratch,
) {
    let (w, h) = (src.width(), src.height());
    let k = &level.blur[..];
    let r = k.len() - 1;
    let cap = 2 * r + 1;
    let lw = level.width;
    let identity = lw == w && level.height == h;
    let (ring, rest) = s.f.split_at_mut(cap * w);
    let (pad, rest) = rest.split_at_mut(w + 2 * r + 16);
    let (phases, rest) = rest.split_at_mut(w + 2 * r + 16);
    let mut ring = RowRing {
        buf: ring,
        cap,
        hi: None,
        last: 0,
    };
    if identity {
        let mut blur = |row: &[u8], out: &mut [f32]| blur_row(row, k, pad, out);
        for (i, y) in rows.enumerate() {
            ring.fill(src, r, w, y, &mut blur);
            blur_col(ring.buf, cap, w, h, y, k, &mut dst[i * w..(i + 1) * w]);
        }
        return;
    }
    let (col, rest) = rest.split_at_mut(w);
    let (ca, cb) = rest.split_at_mut(lw);
    let stride = level.down_x_stride;
    if stride >= 4 {
        // The two columns of every `stride` that the resize reads, as two planes.
        let len = 2 * lw;
        let mut blur =
            |row: &[u8], out: &mut [f32]| blur_row_pairs(row, k, stride, pad, phases, out);
        let mut fill = |yy: usize, slot: &mut [f32]| {
            ring.fill(src, r, len, yy, &mut blur);
            blur_col(ring.buf, cap, len, h, yy, k, &mut col[..len]);
            let (a, b) = col[..len].split_at(lw);
            for ((d, &p), &q) in slot.iter_mut().zip(a).zip(b) {
                *d = p * 0.5 + q * 0.5;
            }
        };
        resize_rows(&mut fill, &level.down_y, lw, 1.0, rows, (ca, cb), dst);
        return;
    }
    let mut blur = |row: &[u8], out: &mut [f32]| blur_row(row, k, pad, out);
    let mut fill = |yy: usize, slot: &mut [f32]| {
        ring.fill(src, r, w, yy, &mut blur);
        blur_col(ring.buf, cap, w, h, yy, k, col);
        if stride > 0 {
            hresize_pairs(col, stride, slot);
        } else {
            hresize(col, &level.down_x, 1, slot);
        }
    };
    resize_rows(&mut fill, &level.down_y, lw, 1.0, rows, (ca, cb), dst);
}

/// Upsamples the coarser flow `src` (`sw × sh`, interleaved u, v) to the rows `rows` of
/// `level` in `dst` (the level's layout) and multiplies it by `gain` (= 1/pyr_scale), as
/// OpenCV's `resize(…, INTER_LINEAR)` then `flow *= 1/pyr_scale`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn upsample_flow(
    team: &Team<'_>,
    src: &[f32],
    sw: usize,
    level: &Level,
    gain: f32,
    rows: Range<usize>,
    dst: &mut [f32],
    scratch: &mut [Scratch],
) {
    let lw = level.width;
    let y0 = rows.start;
    par_rows(
        team,
        &mut dst[2 * lw * y0..2 * lw * rows.end],
        2 * lw,
        rows.len(),
        scratch,
        8,
        |rows, out, s| {
            let rows = rows.start + y0..rows.end + y0;
            let (ca, cb) = s.f.split_at_mut(2 * lw);
            let mut fill = |r: usize, slot: &mut [f32]| {
                let row = &src[2 * r * sw..2 * (r + 1) * sw];
                match &level.up_x_double {
                    Some(wts) => hresize_double(row, &level.up_x, wts, slot),
                    None => hresize(row, &level.up_x, 2, slot),
                }
            };
            resize_rows(&mut fill, &level.up_y, 2 * lw, gain, rows, (ca, cb), out);
        },
    );
}

/// One entry of an area-resampling table: destination index, source index, weight.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AreaTap {
    pub d: u32,
    pub s: u32,
    pub w: f32,
}

/// OpenCV's `INTER_AREA` table for shrinking `src` samples to `dst` (dst ≤ src): every source
/// sample overlapping the destination cell `[d·S, (d+1)·S)`, S = src/dst, weighted by its
/// overlap divided by the cell width; slivers ≤ 10⁻³ are dropped.
pub(crate) fn area_taps(src: usize, dst: usize) -> Vec<AreaTap> {
    let scale = src as f64 / dst as f64;
    let mut out = Vec::new();
    for d in 0..dst {
        let f1 = d as f64 * scale;
        let f2 = f1 + scale;
        let cell = scale.min(src as f64 - f1);
        let s2 = (f2.floor() as usize).min(src - 1);
        let s1 = (f1.ceil() as usize).min(s2);
        if s1 as f64 - f1 > 1e-3 {
            out.push(AreaTap {
                d: d as u32,
                s: (s1 - 1) as u32,
                w: ((s1 as f64 - f1) / cell) as f32,
            });
        }
        for s in s1..s2 {
            out.push(AreaTap {
                d: d as u32,
                s: s as u32,
                w: (1.0 / cell) as f32,
            });
        }
        if f2 - s2 as f64 > 1e-3 {
            out.push(AreaTap {
                d: d as u32,
                s: s2 as u32,
                w: ((f2 - s2 as f64).min(1.0).min(cell) / cell) as f32,
            });
        }
    }
    out
}

/// Area-resamples the 2-channel field `src` (`sw` wide) to `dw × dh` with the tables `xt`, `yt`
/// (from [`area_taps`]) and multiplies it by `gain`; `row` is scratch of `2 dw` values.
#[allow(clippy::too_many_arguments)]
pub(crate) fn area_resize_flow(
    src: &[f32],
    sw: usize,
    xt: &[AreaTap],
    yt: &[AreaTap],
    dw: usize,
    gain: f32,
    row: &mut [f32],
    dst: &mut [f32],
) {
    dst[..2 * dw * (yt.last().map_or(0, |t| t.d as usize + 1))].fill(0.0);
    let row = &mut row[..2 * dw];
    for ty in yt {
        row.fill(0.0);
        let s = &src[2 * ty.s as usize * sw..];
        for tx in xt {
            let (d, si) = (2 * tx.d as usize, 2 * tx.s as usize);
            row[d] += s[si] * tx.w;
            row[d + 1] += s[si + 1] * tx.w;
        }
        let out = &mut dst[2 * ty.d as usize * dw..2 * (ty.d as usize + 1) * dw];
        for (o, &v) in out.iter_mut().zip(row.iter()) {
            *o += v * ty.w;
        }
    }
    dst.iter_mut().for_each(|v| *v *= gain);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::same_bits;

    #[test]
    fn levels_follow_opencv() {
        // 320×240: scales 1, ½, ¼ (⅛ would give a 30-px side).
        assert_eq!(effective_levels(320, 240, 0.5, 3), 2);
        assert_eq!(effective_levels(640, 480, 0.5, 3), 3);
        assert_eq!(effective_levels(32, 32, 0.5, 3), 0);
        let lv = plan_levels(640, 480, 0.5, 3);
        let sizes: Vec<_> = lv
            .iter()
            .map(|l| (l.width, l.height, l.blur.len()))
            .collect();
        // Kernel taps: 3 (fixed), 3 (σ ½), 9 (σ 1.5), 19 (σ 3.5).
        assert_eq!(
            sizes,
            vec![(640, 480, 2), (320, 240, 2), (160, 120, 5), (80, 60, 10)]
        );
        assert_eq!(lv[0].blur, vec![0.5, 0.25]);
        // Scales ½, ¼, ⅛ of 640: pairs at strides 2, 4, 8; each finer level doubles the next.
        let strides: Vec<_> = lv.iter().map(|l| l.down_x_stride).collect();
        assert_eq!(strides, vec![0, 2, 4, 8]);
        let doubles: Vec<_> = lv.iter().map(|l| l.up_x_double.is_some()).collect();
        assert_eq!(doubles, vec![true, true, true, false]);
        assert_eq!(plan_levels(640, 480, 0.6, 3)[1].down_x_stride, 0);
        assert!(plan_levels(641, 481, 0.5, 3)[0].up_x_double.is_none());
    }

    /// The table-free horizontal resizes give the table's values bit for bit, in every SIMD
    /// build, and are chosen only where the table has their shape.
    /// The levels whose row pass filters only the columns the resize reads are those of the
    /// full row pass, bit for bit, in every SIMD build.
    #[test]
    fn strided_levels_match_the_full_row_pass() {
        let _guard = super::super::simd::FORCE_LOCK
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        for (w, h, levels) in [(640usize, 480usize, 3u32), (320, 240, 3), (1024, 768, 4)] {
            let img: Vec<u8> = (0..w * h).map(|i| ((i * 7919) % 251) as u8).collect();
            let src = GrayView::new(w, h, &img).unwrap();
            let fast = plan_levels(w, h, 0.5, levels);
            let mut table = plan_levels(w, h, 0.5, levels);
            for lv in &mut table {
                lv.down_x_stride = 0;
            }
            let max_r = fast.iter().map(|l| l.blur.len()).max().unwrap();
            for simd in super::super::simd::available() {
                super::super::simd::force(simd);
                for (a, b) in fast.iter().zip(&table).skip(1) {
                    let n = a.width * a.height;
                    let mut out = [vec![f32::NAN; n], vec![f32::NAN; n]];
                    for (lv, o) in [a, b].into_iter().zip(out.iter_mut()) {
                        let mut s = Scratch::new(level_scratch_len(w, max_r), 0, 0);
                        build_band(src, lv, 0..lv.height, o, &mut s);
                    }
                    assert!(
                        same_bits(&out[0], &out[1]),
                        "{w}×{h} level {}×{} stride {} (SIMD {simd})",
                        a.width,
                        a.height,
                        a.down_x_stride
                    );
                }
            }
            super::super::simd::force(0);
        }
    }

    #[test]
    fn fixed_resizes_match_the_table() {
        let _guard = super::super::simd::FORCE_LOCK
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let row = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|i| ((i * 37) % 101) as f32 * 0.37 - 9.0)
                .collect()
        };
        for level in super::super::simd::available() {
            super::super::simd::force(level);
            for (src, dst) in [
                (640usize, 320usize),
                (640, 160),
                (640, 80),
                (64, 4),
                (321, 160),
                (99, 25),
                (90, 60),
            ] {
                let taps = linear_taps(src, dst, true);
                let r = row(src);
                let mut want = vec![0f32; dst];
                hresize(&r, &taps, 1, &mut want);
                let s = pair_stride(&taps, src);
                assert_eq!(
                    s != 0,
                    src % dst == 0 && matches!(src / dst, 2 | 4 | 8 | 16),
                    "{src} → {dst}"
                );
                if s != 0 {
                    let mut got = vec![f32::NAN; dst];
                    hresize_pairs(&r, s, &mut got);
                    assert!(same_bits(&got, &want), "{src} → {dst}");
                }
            }
            for (src, dst) in [
                (80usize, 160usize),
                (320, 640),
                (2, 4),
                (17, 34),
                (40, 81),
                (40, 60),
            ] {
                let taps = linear_taps(src, dst, true);
                let r = row(2 * src);
                let mut want = vec![0f32; 2 * dst];
                hresize(&r, &taps, 2, &mut want);
                let wts = double_weights(&taps, src);
                assert_eq!(wts.is_some(), dst == 2 * src, "{src} → {dst}");
                if let Some(wts) = wts {
                    let mut got = vec![f32::NAN; 2 * dst];
                    hresize_double(&r, &taps, &wts, &mut got);
                    assert!(same_bits(&got, &want), "{src} → {dst}");
                }
            }
        }
        super::super::simd::force(0);
    }

    #[test]
    fn gaussian_kernel_is_normalised() {
        for (n, s) in [(3, 0.5), (9, 1.5), (19, 3.5)] {
            let k = gaussian_half_kernel(n, s);
            let sum: f64 = k[0] as f64 + 2.0 * k[1..].iter().map(|&v| v as f64).sum::<f64>();
            assert!((sum - 1.0).abs() < 1e-6);
            assert!(k.windows(2).all(|p| p[0] > p[1]));
        }
    }

    #[test]
    fn reflect_and_border() {
        assert_eq!(reflect101(-1, 5), 1);
        assert_eq!(reflect101(-2, 5), 2);
        assert_eq!(reflect101(5, 5), 3);
        assert_eq!(reflect101(6, 5), 2);
        assert_eq!(reflect101(3, 1), 0);
        assert_eq!(border_weight(0, 40), 0.14);
        assert_eq!(border_weight(39, 40), 0.14);
        assert_eq!(border_weight(4, 40), 0.4472);
        assert_eq!(border_weight(5, 40), 1.0);
    }

    #[test]
    fn linear_taps_match_opencv_positions() {
        // Halving: sample at 2d + ½.
        let t = linear_taps(8, 4, true);
        assert_eq!((t[1].i0, t[1].i1, t[1].w1), (2, 3, 0.5));
        // Doubling: first sample clamps to 0 horizontally, keeps weights vertically.
        let t = linear_taps(4, 8, true);
        assert_eq!((t[0].i0, t[0].w0, t[0].w1), (0, 1.0, 0.0));
        assert_eq!((t[7].i0, t[7].w0), (3, 1.0));
        let t = linear_taps(4, 8, false);
        assert_eq!((t[0].i0, t[0].i1, t[0].w1), (0, 0, 0.75));
    }

    #[test]
    fn area_taps_average_blocks() {
        let t = area_taps(8, 2);
        assert_eq!(t.len(), 8);
        assert!(t.iter().all(|a| (a.w - 0.25).abs() < 1e-7));
        let t = area_taps(5, 2);
        let total: f32 = t.iter().filter(|a| a.d == 0).map(|a| a.w).sum();
        assert!((total - 1.0).abs() < 1e-6);
    }
}
