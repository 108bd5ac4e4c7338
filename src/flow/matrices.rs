//! The per-pixel normal equations of Farnebäck's displacement estimate (OpenCV's
//! `FarnebackUpdateMatrices`).
//!
//! With the expansions of both frames, `A = (A₁(x) + A₂(x + d))/2` and
//! `Δb = −(b₂(x + d) − b₁(x))/2 + A d` (Farnebäck 2003, eqs. 6–7, with the current displacement
//! d sampled bilinearly in the second frame), every pixel contributes `AᵀA` and `AᵀΔb` — three
//! distinct entries of the symmetric 2×2 matrix G and the two of h, stored as
//! `[G₁₁, G₁₂, G₂₂, h₁, h₂]`. A displaced sample is used only when its bilinear cell lies inside
//! the frame (otherwise A₁ alone and Δb = A d); the 5 pixels nearest each edge are attenuated
//! by OpenCV's weights.

use super::poly_exp::CHANNELS;
use super::simd::kernel;

/// Values per pixel of the matrix field.
pub(crate) const M_CHANNELS: usize = 5;

kernel! {
    /// Matrix entries of row `y` from that row's flow (`2 w` values), the expansion row of the
    /// first frame and the whole expansion of the second; `border_x` are the column weights and
    /// `border_y` this row's weight.
    pub(crate) fn update_row(
        y: usize,
        w: usize,
        h: usize,
        flow: &[f32],
        r0: &[f32],
        r1: &[f32],
        border_x: &[f32],
        border_y: f32,
        m: &mut [f32],
    ) {
        let step = CHANNELS * w;
        let (xmax, ymax) = ((w - 1) as f32, (h - 1) as f32);
        let yf = y as f32;
        for x in 0..w {
            let (dx, dy) = (flow[2 * x], flow[2 * x + 1]);
            let fx = x as f32 + dx;
            let fy = yf + dy;
            let (x1, y1) = (fx.floor(), fy.floor());
            let p0 = &r0[CHANNELS * x..CHANNELS * x + CHANNELS];
            let (mut r2, mut r3, r4, r5, r6);
            // Written as `0 <= x1 < w−1` in floating point so that NaN falls outside.
            if x1 >= 0.0 && x1 < xmax && y1 >= 0.0 && y1 < ymax {
                let (ax, ay) = (fx - x1, fy - y1);
                let a00 = (1.0 - ax) * (1.0 - ay);
                let a01 = ax * (1.0 - ay);
                let a10 = (1.0 - ax) * ay;
                let a11 = ax * ay;
                let base = y1 as usize * step + x1 as usize * CHANNELS;
                let p = &r1[base..base + 2 * CHANNELS];
                let q = &r1[base + step..base + step + 2 * CHANNELS];
                let mut s = [0f32; CHANNELS];
                for c in 0..CHANNELS {
                    s[c] = a00 * p[c] + a01 * p[CHANNELS + c] + a10 * q[c] + a11 * q[CHANNELS + c];
                }
                r2 = s[0];
                r3 = s[1];
                r4 = (p0[2] + s[2]) * 0.5;
                r5 = (p0[3] + s[3]) * 0.5;
                r6 = (p0[4] + s[4]) * 0.25;
            } else {
                r2 = 0.0;
                r3 = 0.0;
                r4 = p0[2];
                r5 = p0[3];
                r6 = p0[4] * 0.5;
            }
            r2 = (p0[0] - r2) * 0.5;
            r3 = (p0[1] - r3) * 0.5;
            r2 += r4 * dy + r6 * dx;
            r3 += r6 * dy + r5 * dx;
            let scale = border_x[x] * border_y;
            let (r2, r3, r4, r5, r6) = (r2 * scale, r3 * scale, r4 * scale, r5 * scale, r6 * scale);
            let o = &mut m[M_CHANNELS * x..M_CHANNELS * x + M_CHANNELS];
            o[0] = r4 * r4 + r6 * r6;
            o[1] = (r4 + r5) * r6;
            o[2] = r5 * r5 + r6 * r6;
            o[3] = r4 * r2 + r6 * r3;
            o[4] = r6 * r2 + r5 * r3;
        }
    }
}
