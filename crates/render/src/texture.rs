//! Procedural textures, baked once into periodic mip-mapped images.
//!
//! Each texture is a square, periodic (wrap-around) image of `2^k × 2^k`
//! texels, computed from a procedural function (multi-octave value noise, floor
//! tiles, wood grain, blotches) and box-filtered into a mip pyramid. The
//! renderer samples it trilinearly, with the level of detail given by the
//! pixel footprint (see [`Texture::sample`]): this is the analytic
//! anti-aliasing of texture detail, so a moving camera sees no shimmer.
//!
//! All procedural patterns are *band-limited by construction*: the finest
//! octave has a wavelength of 4 texels (1 cm at the default 2.5 mm texel), the
//! coarsest a quarter of the period, with roughly equal amplitude per octave,
//! so that images show contrast at every scale from ≈ 2 to ≈ 100 pixels.

use rayon::prelude::*;

/// Identifies one of the baked textures of a [`TextureBank`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextureKind {
    /// Plaster / painted wall: isotropic multi-octave value noise.
    Plaster,
    /// Floor tiles: 32 cm square tiles (at 2.5 mm/texel) with smooth dark
    /// grout lines, per-tile shade and fine marble-like noise.
    Tiles,
    /// Wood grain: wavy rings elongated along the texture's first axis, plus
    /// fine noise.
    Wood,
    /// High-contrast smooth blotches (packaging, stone, posters).
    Blotches,
}

impl TextureKind {
    /// All kinds, in bank order.
    pub const ALL: [TextureKind; 4] = [
        TextureKind::Plaster,
        TextureKind::Tiles,
        TextureKind::Wood,
        TextureKind::Blotches,
    ];

    /// Index of this kind in a [`TextureBank`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A periodic, mip-mapped, single-channel texture with values in `[0, 1]`.
#[derive(Debug, Clone)]
pub struct Texture {
    /// Mip levels, level 0 first; level `k` has `size >> k` texels a side.
    levels: Vec<Level>,
    /// `2^-k` for each level, to scale level-0 texel coordinates.
    inv_scale: Vec<f32>,
}

#[derive(Debug, Clone)]
struct Level {
    size: u32,
    mask: u32,
    data: Vec<f32>,
}

impl Texture {
    /// Bakes a `2^size_log2`-texel-square texture from `f(x, y)`, a function
    /// of the periodic coordinates `x, y ∈ [0, 1)` (fractions of the period),
    /// evaluated at texel centres, then builds the mip pyramid by 2×2 box
    /// filtering down to 4×4 texels. `size_log2` is clamped to `2..=12`.
    pub fn bake<F>(size_log2: u32, f: F) -> Self
    where
        F: Fn(f64, f64) -> f64 + Sync,
    {
        let size_log2 = size_log2.clamp(2, 12);
        let n = 1usize << size_log2;
        let mut data = vec![0.0f32; n * n];
        data.par_chunks_mut(n).enumerate().for_each(|(j, row)| {
            let y = (j as f64 + 0.5) / n as f64;
            for (i, texel) in row.iter_mut().enumerate() {
                let x = (i as f64 + 0.5) / n as f64;
                *texel = f(x, y).clamp(0.0, 1.0) as f32;
            }
        });
        let mut levels = vec![Level {
            size: n as u32,
            mask: n as u32 - 1,
            data,
        }];
        while levels.last().map_or(0, |l| l.size) > 4 {
            let prev = &levels[levels.len() - 1];
            let ps = prev.size as usize;
            let s = ps / 2;
            let mut d = vec![0.0f32; s * s];
            for j in 0..s {
                for i in 0..s {
                    let a = prev.data[2 * j * ps + 2 * i];
                    let b = prev.data[2 * j * ps + 2 * i + 1];
                    let c = prev.data[(2 * j + 1) * ps + 2 * i];
                    let e = prev.data[(2 * j + 1) * ps + 2 * i + 1];
                    d[j * s + i] = 0.25 * (a + b + c + e);
                }
            }
            levels.push(Level {
                size: s as u32,
                mask: s as u32 - 1,
                data: d,
            });
        }
        let inv_scale = (0..levels.len()).map(|k| (0.5f32).powi(k as i32)).collect();
        Self { levels, inv_scale }
    }

    /// Side of level 0, in texels.
    pub fn size(&self) -> u32 {
        self.levels[0].size
    }

    /// Number of mip levels.
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// Texel `(i, j)` (wrapped) of mip level `level` (clamped to the last).
    pub fn texel(&self, level: usize, i: i64, j: i64) -> f32 {
        let l = &self.levels[level.min(self.levels.len() - 1)];
        let m = l.mask as i64;
        l.data[((j & m) * l.size as i64 + (i & m)) as usize]
    }

    /// Trilinear sample at level-0 texel coordinates `(s, t)` (texel centres at
    /// half-integers, wrap-around) and level of detail `lod` (0 = level 0;
    /// `lod = log2(footprint in level-0 texels)`), clamped to the pyramid.
    /// Non-finite inputs give a finite value (never a panic).
    #[inline]
    pub fn sample(&self, s: f32, t: f32, lod: f32) -> f32 {
        let max_level = (self.levels.len() - 1) as f32;
        let lod = if lod > 0.0 { lod.min(max_level) } else { 0.0 };
        let l0 = lod as usize; // lod ∈ [0, max_level], truncation = floor
        let w = lod - l0 as f32;
        let a = self.bilinear(l0, s, t);
        if w > 0.0 && l0 + 1 < self.levels.len() {
            let b = self.bilinear(l0 + 1, s, t);
            a + w * (b - a)
        } else {
            a
        }
    }

    #[inline(always)]
    fn bilinear(&self, level: usize, s: f32, t: f32) -> f32 {
        let l = &self.levels[level];
        let k = self.inv_scale[level];
        let x = if s.is_nan() { 0.0 } else { s * k - 0.5 };
        let y = if t.is_nan() { 0.0 } else { t * k - 0.5 };
        // Floor without a libm call (SSE2 has no rounding instruction); the
        // mask keeps the indices in range for any value, which is how the
        // texture wraps around.
        let (ix, fx) = floor_i32(x);
        let (iy, fy) = floor_i32(y);
        let ax = x - fx;
        let ay = y - fy;
        let (ix, iy) = (ix as u32, iy as u32);
        let x0 = (ix & l.mask) as usize;
        let x1 = (ix.wrapping_add(1) & l.mask) as usize;
        let y0 = (iy & l.mask) as usize * l.size as usize;
        let y1 = (iy.wrapping_add(1) & l.mask) as usize * l.size as usize;
        let d = &l.data;
        let (p00, p10, p01, p11) = (d[y0 + x0], d[y0 + x1], d[y1 + x0], d[y1 + x1]);
        let top = p00 + ax * (p10 - p00);
        let bot = p01 + ax * (p11 - p01);
        let r = top + ay * (bot - top);
        if r.is_finite() {
            r
        } else {
            0.0
        }
    }
}

/// Largest magnitude handled exactly by [`floor_i32`]: 2^21.
pub const FLOOR_RANGE: f32 = 2_097_152.0;

/// `(floor(x) as i32, floor(x) as f32)` for `|x| ≤ 2^21`; inputs beyond are
/// clamped to ±2^21 and NaN gives −2^21 (never a panic).
///
/// Implemented with the "magic number" rounding trick (adding 1.5 · 2^23
/// leaves round(x) in the low mantissa bits), not with `as i32`, whose
/// saturating semantics keep the compiler from vectorizing it.
#[inline(always)]
pub fn floor_i32(x: f32) -> (i32, f32) {
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23
    let x = if x > -FLOOR_RANGE { x } else { -FLOOR_RANGE };
    let x = if x < FLOOR_RANGE { x } else { FLOOR_RANGE };
    let y = x + MAGIC;
    let ri = (y.to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    let rf = y - MAGIC;
    if rf > x {
        (ri.wrapping_sub(1), rf - 1.0)
    } else {
        (ri, rf)
    }
}

/// The set of baked textures used by the scene, indexed by [`TextureKind`].
#[derive(Debug, Clone)]
pub struct TextureBank {
    textures: Vec<Texture>,
    /// All pyramids of all textures, concatenated (texture `k` at
    /// `k × stride`, level `l` at `level_offsets[l]` within it), for the
    /// renderer's inner loop.
    flat: Vec<u32>,
    stride: u32,
    level_offsets: [u32; 16],
}

/// Read-only view of the concatenated texture pyramids of a [`TextureBank`].
///
/// Each entry packs the 2×2 texel quad whose top-left texel it indexes, so a
/// bilinear lookup is a single 4-byte load: bits 0–7 texel `(x, y)`, 8–15
/// `(x + 1, y)`, 16–23 `(x, y + 1)`, 24–31 `(x + 1, y + 1)` (wrapped), each as
/// `round(value · 255)`. (8-bit texels: the quantisation is a fixed pattern on
/// the surface, it moves with it and creates no false flow; bilinear
/// interpolation in f32 keeps the rendered shading smooth.)
///
/// Layout: texture `k`'s pyramid starts at `k × stride`; within it, level `l`
/// (side `2^(size_log2 − l)`) starts at `level_offsets[l] =
/// (4^(size_log2+1) − 4^(size_log2+1−l)) / 3`, rows of the level contiguous.
#[derive(Debug, Clone, Copy)]
pub struct FlatTextures<'a> {
    /// Packed texel quads.
    pub data: &'a [u32],
    /// Distance between two textures' pyramids (texels).
    pub stride: u32,
    /// Offset of each mip level within a pyramid (texels); unused entries are 0.
    pub level_offsets: &'a [u32; 16],
    /// log2 of the level-0 side.
    pub size_log2: u32,
    /// Number of levels.
    pub levels: u32,
}

/// Side of the baked textures, log2 (texels): 1024 texels, i.e. a period of
/// 2.56 m at the default 2.5 mm texel, so repetitions are rarely in view.
pub const TEXTURE_SIZE_LOG2: u32 = 10;

impl TextureBank {
    /// Bakes all [`TextureKind`]s at `2^TEXTURE_SIZE_LOG2` texels a side
    /// (≈ 0.3 s on 2 cores in release; do it once and share the bank).
    pub fn bake() -> Self {
        let textures = TextureKind::ALL
            .iter()
            .map(|&k| Texture::bake(TEXTURE_SIZE_LOG2, move |x, y| pattern(k, x, y)))
            .collect::<Vec<Texture>>();
        let levels = textures[0].levels.len();
        let mut level_offsets = [0u32; 16];
        let mut off = 0u32;
        for (l, lo) in level_offsets.iter_mut().enumerate().take(levels) {
            *lo = off;
            off += textures[0].levels[l].data.len() as u32;
        }
        let stride = off;
        let mut flat = Vec::with_capacity(stride as usize * textures.len());
        let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u32;
        for t in &textures {
            for l in &t.levels {
                let n = l.size as usize;
                for y in 0..n {
                    let y1 = (y + 1) % n;
                    for x in 0..n {
                        let x1 = (x + 1) % n;
                        let d = &l.data;
                        flat.push(
                            q(d[y * n + x])
                                | (q(d[y * n + x1]) << 8)
                                | (q(d[y1 * n + x]) << 16)
                                | (q(d[y1 * n + x1]) << 24),
                        );
                    }
                }
            }
        }
        Self {
            textures,
            flat,
            stride,
            level_offsets,
        }
    }

    /// The concatenated pyramids, for the renderer.
    pub fn flat(&self) -> FlatTextures<'_> {
        FlatTextures {
            data: &self.flat,
            stride: self.stride,
            level_offsets: &self.level_offsets,
            size_log2: self.textures[0].size().trailing_zeros(),
            levels: self.textures[0].level_count() as u32,
        }
    }

    /// The texture of a given kind.
    pub fn get(&self, kind: TextureKind) -> &Texture {
        &self.textures[kind.index()]
    }
}

/// The procedural pattern of a texture kind at periodic coordinates `x, y ∈
/// [0, 1)`, in `[0, 1]` (mean ≈ 0.5).
pub fn pattern(kind: TextureKind, x: f64, y: f64) -> f64 {
    let n = (1u32 << TEXTURE_SIZE_LOG2) as f64; // texels per period
    match kind {
        TextureKind::Plaster => 0.5 + 1.3 * fbm(x, y, 4.0, n / 4.0, 1.0, 11),
        TextureKind::Tiles => {
            let tiles = n / 128.0; // 8 tiles per period: 128 texels = 32 cm each
            let (tx, ty) = (x * tiles, y * tiles);
            let (fx, fy) = (tx - tx.floor(), ty - ty.floor());
            // Distance to the nearest tile border, in texels.
            let dx = fx.min(1.0 - fx) * 128.0;
            let dy = fy.min(1.0 - fy) * 128.0;
            let d = dx.min(dy);
            let grout = (-(d / 2.5) * (d / 2.5)).exp(); // smooth line, σ ≈ 1.8 texels
            let cell = hash2(
                (tx.floor() as i64).rem_euclid(tiles as i64),
                (ty.floor() as i64).rem_euclid(tiles as i64),
                23,
            );
            let marble = fbm(x, y, 8.0, n / 4.0, 1.0, 29);
            let v = 0.55 + 0.15 * cell + 0.9 * marble;
            v * (1.0 - 0.7 * grout)
        }
        TextureKind::Wood => {
            // Rings along y (integer count per period keeps it periodic), bent by
            // low-frequency noise elongated along x.
            let bend = value_noise_periodic(x * 4.0, y * 32.0, 4, 32, 37)
                + 0.5 * value_noise_periodic(x * 8.0, y * 64.0, 8, 64, 41);
            let rings = (std::f64::consts::TAU * (y * 96.0 + 1.5 * bend)).sin();
            let fine = fbm(x, y, 16.0, n / 4.0, 1.0, 43);
            0.5 + 0.2 * rings + 0.8 * fine
        }
        TextureKind::Blotches => {
            let b = fbm(x, y, 8.0, n / 4.0, 0.85, 53);
            0.5 + 0.45 * (3.0 * b).tanh()
        }
    }
}

/// Multi-octave periodic value noise at periodic coordinates `x, y ∈ [0, 1)`:
/// octaves with `cells` lattice cells per period from `min_cells` up to
/// `max_cells` (powers of two), amplitudes multiplied by `gain` per finer
/// octave; the sum is divided by the root-sum-square of the amplitudes, so
/// its standard deviation (≈ 0.15) does not depend on the number of octaves.
fn fbm(x: f64, y: f64, min_cells: f64, max_cells: f64, gain: f64, seed: u64) -> f64 {
    let mut cells = min_cells.max(1.0);
    let mut amp = 1.0;
    let mut sum = 0.0;
    let mut norm = 0.0;
    let mut octave = 0u64;
    while cells <= max_cells {
        let c = cells as i64;
        sum +=
            amp * value_noise_periodic(x * cells, y * cells, c, c, seed.wrapping_add(octave * 101));
        norm += amp * amp;
        amp *= gain;
        cells *= 2.0;
        octave += 1;
    }
    if norm > 0.0 {
        0.5 * sum / norm.sqrt()
    } else {
        0.0
    }
}

/// Value noise in `[-1, 1]` with quintic interpolation, periodic with
/// `(px, py)` lattice cells.
fn value_noise_periodic(x: f64, y: f64, px: i64, py: i64, seed: u64) -> f64 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ax, ay) = (fade(x - fx), fade(y - fy));
    let (ix, iy) = (fx as i64, fy as i64);
    let h = |i: i64, j: i64| hash2(i.rem_euclid(px.max(1)), j.rem_euclid(py.max(1)), seed);
    let top = lerp(h(ix, iy), h(ix + 1, iy), ax);
    let bot = lerp(h(ix, iy + 1), h(ix + 1, iy + 1), ax);
    lerp(top, bot, ay)
}

fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + t * (b - a)
}

/// Deterministic hash of a lattice point to `[-1, 1]` (SplitMix64 finaliser).
fn hash2(i: i64, j: i64, seed: u64) -> f64 {
    let mut z = (i as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
        .wrapping_add(seed.wrapping_mul(0x1656_67B1_9E37_79F9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_matches_std() {
        for &x in &[
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            3.999,
            -3.001,
            1e6 + 0.5,
            -7.0,
            0.49999997,
            2.5,
            -2.5,
        ] {
            assert_eq!(floor_i32(x).1, x.floor(), "{x}");
            assert_eq!(floor_i32(x).0, x.floor() as i32, "{x}");
        }
        let mut x = -3000.0f32;
        while x < 3000.0 {
            assert_eq!(floor_i32(x).0, x.floor() as i32, "{x}");
            x += 0.0137;
        }
        assert_eq!(floor_i32(f32::NAN).0, -FLOOR_RANGE as i32);
        assert_eq!(floor_i32(1e20).0, FLOOR_RANGE as i32);
        assert_eq!(floor_i32(-1e20).0, -FLOOR_RANGE as i32);
    }

    #[test]
    fn bake_and_sample_constant() {
        let t = Texture::bake(4, |_, _| 0.25);
        assert_eq!(t.size(), 16);
        assert_eq!(t.level_count(), 3); // 16, 8, 4
        for &(s, u, l) in &[
            (0.3, 7.9, 0.0),
            (-100.0, 1e9, 1.5),
            (f32::NAN, 0.0, f32::INFINITY),
        ] {
            assert!((t.sample(s, u, l) - 0.25).abs() < 1e-6);
        }
    }

    #[test]
    fn bilinear_interpolates_between_texel_centres() {
        let t = Texture::bake(3, |x, _| if x < 0.5 { 0.0 } else { 1.0 });
        // Texel centres at 0.5, 1.5, ...; texel 3 (centre 3.5) = 0, texel 4 (4.5) = 1.
        assert!((t.sample(3.5, 0.5, 0.0) - 0.0).abs() < 1e-6);
        assert!((t.sample(4.0, 0.5, 0.0) - 0.5).abs() < 1e-6);
        assert!((t.sample(4.5, 0.5, 0.0) - 1.0).abs() < 1e-6);
        // Wrap-around: one period later, same value.
        assert!((t.sample(4.0 + 8.0, 0.5 - 8.0, 0.0) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn flat_layout_matches_the_documented_formula() {
        let bank = TextureBank::bake();
        let f = bank.flat();
        let n = f.size_log2;
        for l in 0..f.levels {
            let expect = ((1u64 << (2 * (n + 1))) - (1u64 << (2 * (n + 1 - l)))) / 3;
            assert_eq!(f.level_offsets[l as usize] as u64, expect);
        }
        assert_eq!(f.data.len(), f.stride as usize * TextureKind::ALL.len());
        // A packed quad holds the four neighbouring texels of level 2.
        let t = bank.get(TextureKind::Wood);
        let side = 1i64 << (n - 2);
        let (x, y) = (side - 1, 17);
        let w = f.data[(TextureKind::Wood.index() as u32 * f.stride + f.level_offsets[2]) as usize
            + (y * side + x) as usize];
        let q = |v: f32| (v * 255.0 + 0.5) as u32;
        assert_eq!(w & 0xFF, q(t.texel(2, x, y)));
        assert_eq!((w >> 8) & 0xFF, q(t.texel(2, x + 1, y)));
        assert_eq!((w >> 16) & 0xFF, q(t.texel(2, x, y + 1)));
        assert_eq!(w >> 24, q(t.texel(2, x + 1, y + 1)));
    }

    #[test]
    fn patterns_are_periodic_and_in_range() {
        for k in TextureKind::ALL {
            for &(x, y) in &[(0.0, 0.0), (0.1234, 0.777), (0.999, 0.5)] {
                let a = pattern(k, x, y);
                let b = pattern(k, x + 1.0, y + 1.0);
                assert!((a - b).abs() < 1e-9, "{k:?} periodic");
                assert!((-0.2..=1.2).contains(&a), "{k:?} range {a}");
            }
        }
    }
}
