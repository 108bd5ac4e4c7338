//! Shading of a sample: the chessboard's box filter, the TV screen and the texel quads.

use super::lanes::fmax;
use super::{ScreenF32, CHESS_FILTER};
use crate::texture::floor_i32;

/// Integral of the ±1 square wave of half-period `q` (+1 on `[0, q)`): a
/// triangle wave between 0 and `q`.
#[inline(always)]
fn square_integral(x: f32, q: f32) -> f32 {
    let y = x / q;
    let m = y - 2.0 * floor_i32(0.5 * y).1;
    q * if m < 1.0 { m } else { 2.0 - m }
}

/// The ±1 square wave of half-period `q`, box-filtered over width `w > 0`.
#[inline(always)]
pub(super) fn square_filtered(x: f32, w: f32, q: f32) -> f32 {
    (square_integral(x + 0.5 * w, q) - square_integral(x - 0.5 * w, q)) / w
}

impl ScreenF32 {
    /// Brightness of the picture at world `(y, z)` on the screen, box-filtered
    /// over a footprint of `w` metres.
    #[inline(always)]
    pub(super) fn shade(&self, y: f32, z: f32, w: f32) -> f32 {
        let a = -(y - self.cy) - self.shift[0];
        let b = (z - self.cz) - self.shift[1];
        let pa = self.cos * a + self.sin * b;
        let pb = -self.sin * a + self.cos * b;
        let w = fmax(w * CHESS_FILTER, 1e-5);
        let sq = square_filtered(pa, w, self.square) * square_filtered(pb, w, self.square);
        let board = 0.5 * (self.white + self.black) + 0.5 * (self.white - self.black) * sq;
        let ma = ((self.half_board[0] - pa.abs()) / w + 0.5).clamp(0.0, 1.0);
        let mb = ((self.half_board[1] - pb.abs()) / w + 0.5).clamp(0.0, 1.0);
        self.background + (board - self.background) * (ma * mb)
    }
}

/// Index in [`FlatTextures::data`] of the packed quad for a bilinear lookup at
/// level-0 texel coordinates `(s, q)` in mip level `lev` of the texture whose
/// pyramid starts at `base`, and the bilinear weights `(ax, ay)`.
#[inline(always)]
pub(super) fn quad_index(s: f32, q: f32, lev: i32, n_log2: i32, base: u32) -> (u32, f32, f32) {
    let scale = f32::from_bits(((127 - lev) as u32) << 23); // 2^-lev
    let x = s * scale - 0.5;
    let y = q * scale - 0.5;
    let (ix, fx) = floor_i32(x);
    let (iy, fy) = floor_i32(y);
    let sl = (n_log2 - lev) as u32;
    let mask = (1u32 << sl) - 1;
    // Level offset (4^(n+1) − 4^(n+1−lev)) / 3, see `FlatTextures`: the
    // difference is a multiple of 3, so the division is a multiplication by
    // the inverse of 3 modulo 2^32.
    let n1 = (n_log2 + 1) as u32;
    let off = ((1u32 << (2 * n1)).wrapping_sub(1u32 << (2 * (n1 - lev as u32))))
        .wrapping_mul(0xAAAA_AAAB);
    let idx = base
        .wrapping_add(off)
        .wrapping_add(((iy as u32) & mask) << sl)
        .wrapping_add((ix as u32) & mask);
    (idx, x - fx, y - fy)
}

/// Bilinear interpolation of a packed quad (see [`FlatTextures`]), in `[0, 1]`.
#[inline(always)]
pub(super) fn bilinear_quad(w: u32, ax: f32, ay: f32) -> f32 {
    let t00 = (w & 0xFF) as i32 as f32;
    let t10 = ((w >> 8) & 0xFF) as i32 as f32;
    let t01 = ((w >> 16) & 0xFF) as i32 as f32;
    let t11 = (w >> 24) as i32 as f32;
    let top = t00 + ax * (t10 - t00);
    let bot = t01 + ax * (t11 - t01);
    (top + ay * (bot - top)) * (1.0 / 255.0)
}
