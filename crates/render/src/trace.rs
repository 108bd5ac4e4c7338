//! The CPU ray caster: one primary ray per pixel, plus supersampling of the
//! pixels on visible geometric edges.
//!
//! # Anti-aliasing
//!
//! * **Texture detail** is filtered analytically by the pixel footprint:
//!   trilinear mip-mapping of the band-limited baked textures, with the level
//!   of detail from the length of the footprint's major axis on the surface,
//!   `(depth / f) · |d| / |d · n|` (the ray-normal footprint stretched by
//!   1 / cos(incidence)), and an exact box filter of the TV chessboard over
//!   the same footprint. Surface interiors therefore need a single sample and
//!   do not shimmer when the camera moves.
//! * **Geometric edges** (silhouettes, creases between faces) are found from a
//!   per-pixel surface-id buffer: every pixel with a 4-neighbour on another
//!   surface and of visibly different brightness (more than
//!   `EDGE_MIN_CONTRAST` = 4 levels) is re-rendered with 2×2 rotated-grid
//!   supersampling (4 samples, 4 rooks), i.e. 5 coverage levels per edge
//!   direction.
//!
//! Both passes are data-parallel over rows with rayon; each pixel depends only
//! on the inputs, so results are bit-identical whatever the thread count and
//! the instruction set (see below).
//!
//! # Performance
//!
//! The scene's boxes are culled per 16×16-pixel tile from their projected
//! bounding rectangles. Samples are traced in packets written as loops over
//! lane arrays with selects, min/max and bit masks only, which the compiler
//! vectorizes; each lane's operations do not depend on the other lanes, so
//! the packet width and the packing of samples change no result. Packets
//! are 8 samples wide (portable), 16 (AVX2: two registers per lane array,
//! more instruction-level parallelism), or 16 and 32 (AVX-512: 32 over two
//! neighbouring tiles with equal candidate lists, and in pass 2). Packets on
//! two faces (edges) select each lane's material from the two instead of a
//! lane-by-lane table lookup (16 lanes and more). Texels are stored as
//! packed 2×2 quads of 8-bit values, so a trilinear lookup is two 4-byte
//! loads: masked vector gathers in the AVX2 / AVX-512 copies (which the
//! compiler does not emit by itself; the loaded words are the same).
//!
//! Pass 2 scans the id buffer in vectorized chunks of 64 pixels into a byte
//! mask, visits only its nonzero 8-byte words, and packs the edge pixels of
//! a row that share a candidate list (same tile, or neighbouring tiles with
//! equal lists) into full packets: 2, 4 or 8 pixels of 4 samples each.
//!
//! The per-row functions are compiled a second and third time with AVX2 and
//! AVX-512 enabled and chosen at run time (`is_x86_feature_detected!`); the
//! environment variable `GAZESTAB_RENDER_SIMD=portable|avx2` caps the choice.
//! No allocation per frame: all buffers live in the [`Renderer`]. The test
//! `golden::kitchen_images_match_golden_hashes` pins the bytes of 15 views at
//! every level.

// The inner loops index several lane arrays with one lane index on purpose:
// that is the shape the auto-vectorizer turns into SIMD code.
#![allow(clippy::needless_range_loop)]
// The private per-row functions take the pass buffers explicitly.
#![allow(clippy::too_many_arguments)]

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::camera::{pose_is_finite, PinholeCamera};
use super::scene::{Material, Scene, SceneState};
use super::texture::{floor_i32, FlatTextures};
use super::RenderError;

/// Side of the culling tiles (pixels).
const TILE: usize = 16;

/// Level-of-detail bias (octaves) added to `log2(footprint)`: +0.5 keeps the
/// finest rendered detail at ≈ 3 pixels per wavelength, smooth enough for
/// Farnebäck's polynomial expansion and free of aliasing.
const LOD_BIAS: f32 = 0.5;

/// Width of the chessboard's box filter, in pixel footprints: 1.0 = exact
/// pixel-area coverage of the square edges.
const CHESS_FILTER: f32 = 1.0;

/// Minimum ray parameter (m of depth) of a valid hit: 1 mm.
const T_MIN: f32 = 1e-3;

/// Supersampling offsets (pixels) for edge pixels: 2×2 rotated-grid
/// supersampling (RGSS, 4 rooks on a 1/8-pixel grid within ±0.5 px); two edge
/// pixels fill one packet of `LANES` = 8 samples.
const EDGE_OFFSETS: [(f32, f32); 4] = [
    (-0.125, -0.375),
    (0.375, -0.125),
    (0.125, 0.375),
    (-0.375, 0.125),
];
const _: () = assert!(LANES == 2 * EDGE_OFFSETS.len());

/// Most edge pixels in one supersampling packet (`LANES_AVX512_WIDE / 4`).
const MAX_EDGE_PIXELS_PER_PACKET: usize = 8;

/// Smallest brightness step (8-bit levels) across a geometric edge that is
/// supersampled: 4 levels (1.6 %). Fainter edges (e.g. creases between two
/// faces of similar shade) cannot produce visible aliasing.
const EDGE_MIN_CONTRAST: i16 = 4;

/// Instruction set used by the inner loops (chosen at run time; all give
/// bit-identical images).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Simd {
    /// Baseline of the target (SSE2 on x86_64).
    Portable,
    /// AVX2 (x86_64, detected at run time), 8 lanes.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
    /// AVX-512 F/VL/BW/DQ (x86_64, detected at run time), 16 lanes in pass 1.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx512,
}

impl Simd {
    /// The best instruction set of this CPU, detected once per process.
    /// The environment variable `GAZESTAB_RENDER_SIMD` = `portable` / `avx2`
    /// caps it (for tests and comparisons).
    fn detect() -> Self {
        static LEVEL: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
        *LEVEL.get_or_init(|| {
            let cap = std::env::var("GAZESTAB_RENDER_SIMD").unwrap_or_default();
            #[cfg(target_arch = "x86_64")]
            {
                use std::arch::is_x86_feature_detected as has;
                let avx512 =
                    has!("avx512f") && has!("avx512vl") && has!("avx512bw") && has!("avx512dq");
                if avx512 && cap.is_empty() {
                    return Simd::Avx512;
                }
                if has!("avx2") && cap != "portable" {
                    return Simd::Avx2;
                }
            }
            let _ = cap;
            Simd::Portable
        })
    }
}

/// Statistics of one rendered frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RenderStats {
    /// Number of pixels re-rendered with 4 samples (RGSS) because they lie on a
    /// geometric edge.
    pub edge_pixels: usize,
}

/// Number of samples traced together (SIMD-friendly packets; the inner loops
/// run over the lanes and auto-vectorize).
const LANES: usize = 8;

/// Packet width of the AVX2 path: two 256-bit registers per lane array,
/// i.e. two independent 8-lane streams of work (faster than 8 lanes: more
/// instruction-level parallelism around the gathers and divisions).
#[cfg(target_arch = "x86_64")]
const LANES_AVX2: usize = 16;

/// Packet width of the AVX-512 path (one 512-bit register of f32).
#[cfg(target_arch = "x86_64")]
const LANES_AVX512: usize = 16;

/// Wide packets of the AVX-512 path (two registers per lane array): pass 1
/// over two neighbouring tiles with equal candidate lists, and pass 2 (8 edge
/// pixels). Faster than 16 lanes; 64 is slower again (register spills).
#[cfg(target_arch = "x86_64")]
const LANES_AVX512_WIDE: usize = 32;

/// A box relative to the camera centre (m, world axes, f32).
#[derive(Debug, Clone, Copy, Default)]
struct BoxRel {
    min: [f32; 3],
    max: [f32; 3],
}

/// Appearance of one face of one primitive, with the face's shading folded
/// in: brightness = `a + b · tex`.
#[derive(Debug, Clone, Copy, Default)]
struct FaceMat {
    a: f32,
    b: f32,
    texels_per_m: f32,
    offset: [f32; 2],
    swap: bool,
    screen: bool,
    tex_base: u32,
}

/// Per-frame constants of the ray caster (f32).
#[derive(Debug, Clone, Default)]
struct Frame {
    origin: [f32; 3],
    ex: [f32; 3],
    ey: [f32; 3],
    ez: [f32; 3],
    inv_fx: f32,
    inv_fy: f32,
    cx: f32,
    cy: f32,
    room_min: [f32; 3],
    room_max: [f32; 3],
    boxes: Vec<BoxRel>,
    /// Face materials, index `prim × 6 + face` (prim 0 = room, i + 1 = box i).
    mats: Vec<FaceMat>,
    screen: ScreenF32,
}

/// The TV picture in f32 for the inner loop.
#[derive(Debug, Clone, Copy, Default)]
struct ScreenF32 {
    /// Screen centre, world y and z (m).
    cy: f32,
    cz: f32,
    /// Picture placement: rotation (cos, sin) and shift (m).
    cos: f32,
    sin: f32,
    shift: [f32; 2],
    square: f32,
    half_board: [f32; 2],
    white: f32,
    black: f32,
    background: f32,
}

/// Reusable CPU renderer. Create once; [`Renderer::render`] reuses its buffers
/// and allocates only when the image size or the scene's box count grows.
#[derive(Debug, Default)]
pub struct Renderer {
    frame: Frame,
    /// Surface id per pixel (box index + 1, or 0 for the room, × 8 + face).
    ids: Vec<u16>,
    /// Pass-1 image (one sample per pixel).
    base: Vec<u8>,
    /// Instruction set forced by tests (None: detected).
    simd_override: Option<Simd>,
    tiles_x: usize,
    tile_counts: Vec<u16>,
    tile_items: Vec<u16>,
}

impl Renderer {
    /// A renderer with empty buffers (they are sized by the first frame).
    pub fn new() -> Self {
        Self::default()
    }

    /// Renders the view of `camera` at pose `world_from_camera` (optical frame
    /// in the world) of `scene` in `state` into `out`, an 8-bit gray image,
    /// row-major, `camera.width × camera.height` bytes.
    ///
    /// # Errors
    /// * [`RenderError::BufferSize`] if `out` has the wrong length (nothing is written);
    /// * [`RenderError::InvalidCamera`] for unusable intrinsics (nothing is written);
    /// * [`RenderError::InvalidPose`] / [`RenderError::InvalidState`] for
    ///   non-finite inputs: `out` is filled with black (0) before returning.
    pub fn render(
        &mut self,
        scene: &Scene,
        state: &SceneState,
        camera: &PinholeCamera,
        world_from_camera: &Isometry3<f64>,
        out: &mut [u8],
    ) -> Result<RenderStats, RenderError> {
        camera.validate()?;
        let (w, h) = (camera.width, camera.height);
        if out.len() != w * h {
            return Err(RenderError::BufferSize {
                expected: w * h,
                got: out.len(),
            });
        }
        if !pose_is_finite(world_from_camera) {
            out.fill(0);
            return Err(RenderError::InvalidPose);
        }
        if ![
            state.tv_azimuth_rad,
            state.tv_elevation_rad,
            state.tv_roll_rad,
        ]
        .iter()
        .all(|a| a.is_finite())
        {
            out.fill(0);
            return Err(RenderError::InvalidState);
        }
        if scene.boxes.len() >= (u16::MAX as usize) / 8 - 1 {
            return Err(RenderError::SceneTooLarge);
        }
        self.setup(scene, state, camera, world_from_camera);
        // Moved out of `self` during the passes (no allocation), put back below.
        let mut ids = std::mem::take(&mut self.ids);
        let mut base = std::mem::take(&mut self.base);
        ids.resize(w * h, 0);
        base.resize(w * h, 0);
        let tex = scene.textures.flat();
        let this = &*self;

        // Pass 1: one sample per pixel, in packets of LANES along the row.
        let simd = self.simd_override.unwrap_or_else(Simd::detect);
        base.par_chunks_mut(w)
            .zip(ids.par_chunks_mut(w))
            .enumerate()
            .for_each(|(j, (row, id_row))| this.pass1_row(simd, &tex, j, row, id_row));
        // Pass 2: copy, and supersample the pixels on visible geometric edges.
        let (ids_ref, base_ref) = (&ids, &base);
        let edge_pixels: usize = out
            .par_chunks_mut(w)
            .enumerate()
            .map(|(j, row)| this.pass2_row(simd, &tex, ids_ref, base_ref, j, h, row))
            .sum();
        self.ids = ids;
        self.base = base;
        Ok(RenderStats { edge_pixels })
    }

    /// Pass 1 on row `j`, with the best available instruction set.
    fn pass1_row(
        &self,
        simd: Simd,
        tex: &FlatTextures<'_>,
        j: usize,
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx512 {
            // SAFETY: `Simd::Avx512` is only produced by `Simd::detect` after
            // `is_x86_feature_detected!` confirmed avx512f/vl/bw/dq (see below).
            unsafe { self.pass1_row_avx512(tex, j, row, id_row) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx2 {
            // SAFETY: `Simd::Avx2` is only produced by `Simd::detect` after
            // `is_x86_feature_detected!("avx2")` returned true, so the CPU
            // supports every instruction the AVX2-compiled copy may use. The
            // function body is ordinary safe Rust (identical results: no FMA
            // contraction, IEEE operations lane by lane; see the test
            // `simd_paths_are_bit_identical`).
            unsafe { self.pass1_row_avx2(tex, j, row, id_row) };
            return;
        }
        let _ = simd;
        self.pass1_row_impl::<LANES, LANES, _>(ScalarGather, tex, j, row, id_row);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn pass1_row_avx2(&self, tex: &FlatTextures<'_>, j: usize, row: &mut [u8], id_row: &mut [u16]) {
        self.pass1_row_impl::<LANES_AVX2, LANES_AVX2, _>(Avx2Gather(()), tex, j, row, id_row);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    fn pass1_row_avx512(
        &self,
        tex: &FlatTextures<'_>,
        j: usize,
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        self.pass1_row_impl::<LANES_AVX512, LANES_AVX512_WIDE, _>(
            Avx512Gather(()),
            tex,
            j,
            row,
            id_row,
        );
    }

    /// One sample per pixel of row `j`, in packets of `L` (`TILE` is a
    /// multiple of `L`, so a packet never straddles two tiles), or of `W = 2L
    /// = 2 TILE` over two tiles with equal candidate lists when `W > L`.
    #[inline(always)]
    fn pass1_row_impl<const L: usize, const W: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        j: usize,
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        let w = row.len().min(id_row.len());
        let ty = j / TILE;
        let wide = W > L && L == TILE && W.is_multiple_of(TILE);
        let mut i0 = 0;
        while i0 < w {
            let cands = self.candidates(ty, i0 / TILE);
            if wide
                && i0 + W <= w
                && (1..W / TILE).all(|k| cands == self.candidates(ty, i0 / TILE + k))
            {
                self.pass1_packet::<W, G>(g, tex, i0, j, cands, row, id_row);
                i0 += W;
            } else {
                self.pass1_packet::<L, G>(g, tex, i0, j, cands, row, id_row);
                i0 += L;
            }
        }
    }

    /// One sample per pixel of pixels `i0..i0 + L` (clipped to the row) of
    /// row `j`, all with the candidate list `cands`.
    #[inline(always)]
    fn pass1_packet<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        i0: usize,
        j: usize,
        cands: &[u16],
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        let w = row.len().min(id_row.len());
        let v = [j as f32; L];
        let mut u = [0.0f32; L];
        for l in 0..L {
            u[l] = i0 as f32 + l as f32;
        }
        let mut vals = [0.0f32; L];
        let mut sids = [0u16; L];
        self.frame
            .trace_packet(g, tex, &u, &v, cands, &mut vals, &mut sids);
        let mut bytes = [0u8; L];
        for l in 0..L {
            bytes[l] = to_u8(vals[l]);
        }
        if i0 + L <= w {
            // Full packet: fixed-size copies (no `memcpy` call).
            row[i0..i0 + L].copy_from_slice(&bytes);
            id_row[i0..i0 + L].copy_from_slice(&sids);
        } else if i0 < w {
            let n = w - i0;
            row[i0..i0 + n].copy_from_slice(&bytes[..n]);
            id_row[i0..i0 + n].copy_from_slice(&sids[..n]);
        }
    }

    /// Pass 2 on row `j`, with the best available instruction set; returns
    /// the number of supersampled pixels.
    fn pass2_row(
        &self,
        simd: Simd,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx512 {
            // SAFETY: as in `pass1_row`: AVX-512 support was detected at run time.
            return unsafe { self.pass2_row_avx512(tex, ids, base, j, h, row) };
        }
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx2 {
            // SAFETY: as in `pass1_row`: AVX2 support was detected at run time.
            return unsafe { self.pass2_row_avx2(tex, ids, base, j, h, row) };
        }
        let _ = simd;
        self.pass2_row_impl::<LANES, _>(ScalarGather, tex, ids, base, j, h, row)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn pass2_row_avx2(
        &self,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        self.pass2_row_impl::<LANES_AVX2, _>(Avx2Gather(()), tex, ids, base, j, h, row)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    fn pass2_row_avx512(
        &self,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        self.pass2_row_impl::<LANES_AVX512_WIDE, _>(Avx512Gather(()), tex, ids, base, j, h, row)
    }

    /// Copies row `j` of the pass-1 image `base` into `row` and re-renders
    /// with `EDGE_OFFSETS.len()` samples the pixels with a 4-neighbour on
    /// another surface and of visibly different brightness. Edge pixels with
    /// the same candidate list (same tile, or tiles with equal lists) share
    /// packets of `L` samples, `L / EDGE_OFFSETS.len()` pixels each.
    #[inline(always)]
    fn pass2_row_impl<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        const CHUNK: usize = 64;
        let per_packet = (L / EDGE_OFFSETS.len()).clamp(1, MAX_EDGE_PIXELS_PER_PACKET);
        let w = row.len();
        if ids.len() < w * h || base.len() < w * h || w == 0 {
            return 0;
        }
        row.copy_from_slice(&base[j * w..(j + 1) * w]);
        let ty = j / TILE;
        let rows = |r: usize| (&ids[r * w..(r + 1) * w], &base[r * w..(r + 1) * w]);
        let (cur, bcur) = rows(j);
        let (up, bup) = if j > 0 { rows(j - 1) } else { (cur, bcur) };
        let (down, bdown) = if j + 1 < h { rows(j + 1) } else { (cur, bcur) };
        let mut n = 0;
        // Pending edge pixels, all of tile column `pend_tile` or of tiles with
        // the same candidate list `pend_cands`.
        let mut pend = [0usize; MAX_EDGE_PIXELS_PER_PACKET];
        let mut np = 0;
        let mut pend_tile = usize::MAX;
        let mut pend_cands: &[u16] = &[];
        for c0 in (0..w).step_by(CHUNK) {
            let m = CHUNK.min(w - c0);
            // Edge mask of the chunk (1 = edge): a neighbour on another
            // surface whose pass-1 brightness differs by more than
            // EDGE_MIN_CONTRAST.
            let mut edge = [0u8; CHUNK];
            let differs = |c: u16, bc: u8, id: u16, b: u8| {
                (id != c) & ((i16::from(b) - i16::from(bc)).abs() > EDGE_MIN_CONTRAST)
            };
            // Pixels with both horizontal neighbours in the row, `lo..hi`:
            // contiguous, equal-length slices (vectorizes); the first and
            // last pixel of the row clamp their missing neighbour to
            // themselves (never "another surface").
            let (lo, hi) = (c0.max(1), (c0 + m).min(w - 1));
            if lo < hi {
                let n = hi - lo;
                let (c, bc) = (&cur[lo..hi], &bcur[lo..hi]);
                let (l, bl) = (&cur[lo - 1..hi - 1], &bcur[lo - 1..hi - 1]);
                let (r, br) = (&cur[lo + 1..hi + 1], &bcur[lo + 1..hi + 1]);
                let (u, bu) = (&up[lo..hi], &bup[lo..hi]);
                let (d, bd) = (&down[lo..hi], &bdown[lo..hi]);
                let e = &mut edge[lo - c0..hi - c0];
                for k in 0..n {
                    e[k] = u8::from(
                        differs(c[k], bc[k], l[k], bl[k])
                            | differs(c[k], bc[k], r[k], br[k])
                            | differs(c[k], bc[k], u[k], bu[k])
                            | differs(c[k], bc[k], d[k], bd[k]),
                    );
                }
            }
            for i in [0, w - 1] {
                if (c0..c0 + m).contains(&i) && !(lo..hi).contains(&i) {
                    let (il, ir) = (i.saturating_sub(1), (i + 1).min(w - 1));
                    let (c, bc) = (cur[i], bcur[i]);
                    edge[i - c0] = u8::from(
                        differs(c, bc, cur[il], bcur[il])
                            | differs(c, bc, cur[ir], bcur[ir])
                            | differs(c, bc, up[i], bup[i])
                            | differs(c, bc, down[i], bdown[i]),
                    );
                }
            }
            // Visit the edge pixels 8 mask bytes at a time (most are 0).
            for (wi, bytes) in edge.chunks_exact(8).enumerate() {
                let mut word = u64::from_le_bytes(bytes.try_into().unwrap_or([0; 8]));
                while word != 0 {
                    // Each mask byte is 0 or 1: the lowest set bit is bit 0 of
                    // the first edge byte.
                    let i = c0 + 8 * wi + (word.trailing_zeros() / 8) as usize;
                    word &= word - 1;
                    n += 1;
                    let tile = i / TILE;
                    if tile != pend_tile {
                        let cands = self.candidates(ty, tile);
                        if np > 0 && cands != pend_cands {
                            self.supersample::<L, G>(g, tex, pend_cands, &pend[..np], j, row);
                            np = 0;
                        }
                        pend_tile = tile;
                        pend_cands = cands;
                    }
                    pend[np] = i;
                    np += 1;
                    if np == per_packet {
                        self.supersample::<L, G>(g, tex, pend_cands, &pend[..np], j, row);
                        np = 0;
                    }
                }
            }
        }
        if np > 0 {
            self.supersample::<L, G>(g, tex, pend_cands, &pend[..np], j, row);
        }
        n
    }

    /// Supersamples the pixels `pixels` (1 to `L / EDGE_OFFSETS.len()`) of
    /// row `j`, which share the candidate list `cands`, in one packet of `L`
    /// samples (unused lanes repeat the last pixel).
    #[inline(always)]
    fn supersample<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        cands: &[u16],
        pixels: &[usize],
        j: usize,
        row: &mut [u8],
    ) {
        const K: usize = EDGE_OFFSETS.len();
        let Some(&last) = pixels.last() else {
            return;
        };
        let mut u = [0.0f32; L];
        let mut v = [0.0f32; L];
        for slot in 0..L / K {
            let p = pixels.get(slot).copied().unwrap_or(last);
            for (o, &(du, dv)) in EDGE_OFFSETS.iter().enumerate() {
                u[slot * K + o] = p as f32 + du;
                v[slot * K + o] = j as f32 + dv;
            }
        }
        let mut vals = [0.0f32; L];
        let mut sids = [0u16; L];
        self.frame
            .trace_packet(g, tex, &u, &v, cands, &mut vals, &mut sids);
        let scale = 1.0 / K as f32;
        for (slot, &p) in pixels.iter().enumerate().take(L / K) {
            if let Some(px) = row.get_mut(p) {
                *px = to_u8(vals[slot * K..slot * K + K].iter().sum::<f32>() * scale);
            }
        }
    }

    /// Candidate boxes of tile `(ty, tx)`.
    #[inline]
    fn candidates(&self, ty: usize, tx: usize) -> &[u16] {
        let stride = self.frame.boxes.len();
        let t = ty * self.tiles_x + tx;
        let n = self.tile_counts.get(t).copied().unwrap_or(0) as usize;
        self.tile_items
            .get(t * stride..t * stride + n)
            .unwrap_or(&[])
    }

    /// Fills the per-frame constants and the tile culling lists.
    fn setup(
        &mut self,
        scene: &Scene,
        state: &SceneState,
        camera: &PinholeCamera,
        pose: &Isometry3<f64>,
    ) {
        let f = &mut self.frame;
        let o = pose.translation.vector;
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        f.origin = [o.x as f32, o.y as f32, o.z as f32];
        for k in 0..3 {
            f.ex[k] = m[(k, 0)] as f32;
            f.ey[k] = m[(k, 1)] as f32;
            f.ez[k] = m[(k, 2)] as f32;
        }
        f.inv_fx = (1.0 / camera.fx) as f32;
        f.inv_fy = (1.0 / camera.fy) as f32;
        f.cx = camera.cx as f32;
        f.cy = camera.cy as f32;
        let rel = |p: &nalgebra::Point3<f64>| {
            [(p.x - o.x) as f32, (p.y - o.y) as f32, (p.z - o.z) as f32]
        };
        f.room_min = rel(&scene.room.min);
        f.room_max = rel(&scene.room.max);
        f.boxes.clear();
        f.boxes.extend(scene.boxes.iter().map(|b| BoxRel {
            min: rel(&b.aabb.min),
            max: rel(&b.aabb.max),
        }));
        let tex = scene.textures.flat();
        let face_mat = |mat: &Material, face: usize| {
            let shade = scene.shading[face];
            FaceMat {
                a: shade * (mat.mean - 0.5 * mat.contrast),
                b: shade * mat.contrast,
                texels_per_m: mat.texels_per_m,
                offset: mat.offset_m,
                swap: mat.swap_axes,
                screen: false,
                tex_base: tex.stride * mat.texture.index() as u32,
            }
        };
        f.mats.clear();
        for face in 0..6 {
            let fm = face_mat(&scene.room_materials[face], face);
            f.mats.push(fm);
        }
        for (bi, b) in scene.boxes.iter().enumerate() {
            for face in 0..6 {
                let mut fm = face_mat(&b.material, face);
                fm.screen = bi == scene.screen_box && face == 0;
                f.mats.push(fm);
            }
        }
        let tv = &scene.tv;
        let (cos, sin, shift) = tv.content_placement(state);
        f.screen = ScreenF32 {
            cy: tv.centre.y as f32,
            cz: tv.centre.z as f32,
            cos: cos as f32,
            sin: sin as f32,
            shift: [shift.x as f32, shift.y as f32],
            square: tv.square_m as f32,
            half_board: [
                (0.5 * tv.squares[0] as f64 * tv.square_m) as f32,
                (0.5 * tv.squares[1] as f64 * tv.square_m) as f32,
            ],
            white: tv.levels[0],
            black: tv.levels[1],
            background: tv.levels[2],
        };

        // Tile culling: projected bounding rectangle of each box, 1.5 px margin
        // (covers the ±0.5 px supersampling offsets); boxes crossing the
        // camera plane are kept everywhere.
        let (w, h) = (camera.width, camera.height);
        self.tiles_x = w.div_ceil(TILE);
        let tiles_y = h.div_ceil(TILE);
        let nb = scene.boxes.len();
        self.tile_counts.clear();
        self.tile_counts.resize(self.tiles_x * tiles_y, 0);
        self.tile_items.resize(self.tiles_x * tiles_y * nb, 0);
        let world_to_cam = pose.inverse();
        for (bi, b) in scene.boxes.iter().enumerate() {
            let mut lo = [f64::INFINITY; 2];
            let mut hi = [f64::NEG_INFINITY; 2];
            let mut all_behind = true;
            let mut straddles = false;
            for c in b.aabb.corners() {
                let pc = world_to_cam * c;
                if pc.z > 1e-3 {
                    all_behind = false;
                    let u = camera.fx * pc.x / pc.z + camera.cx;
                    let v = camera.fy * pc.y / pc.z + camera.cy;
                    lo = [lo[0].min(u), lo[1].min(v)];
                    hi = [hi[0].max(u), hi[1].max(v)];
                } else {
                    straddles = true;
                }
            }
            if all_behind {
                continue;
            }
            let (tx0, tx1, ty0, ty1) = if straddles {
                (0, self.tiles_x - 1, 0, tiles_y - 1)
            } else {
                let margin = 1.5;
                let (u0, u1) = (lo[0] - margin, hi[0] + margin);
                let (v0, v1) = (lo[1] - margin, hi[1] + margin);
                if u1 < -0.5 || v1 < -0.5 || u0 > w as f64 || v0 > h as f64 {
                    continue;
                }
                let clamp_tile = |x: f64, n: usize| ((x.max(0.0) as usize) / TILE).min(n - 1);
                (
                    clamp_tile(u0, self.tiles_x),
                    clamp_tile(u1, self.tiles_x),
                    clamp_tile(v0, tiles_y),
                    clamp_tile(v1, tiles_y),
                )
            };
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    let t = ty * self.tiles_x + tx;
                    let n = self.tile_counts[t] as usize;
                    self.tile_items[t * nb + n] = bi as u16;
                    self.tile_counts[t] += 1;
                }
            }
        }
    }
}

#[cfg(test)]
impl Renderer {
    fn with_simd(simd: Simd) -> Self {
        Self {
            simd_override: Some(simd),
            ..Self::default()
        }
    }
}

/// `Some((a, b))` if every lane of `x` is `a = x[0]` or `b` (`b` = the
/// last lane different from `a`, or `a` itself), `None` if there are more
/// than two values.
#[inline(always)]
fn two_values<const L: usize>(x: &[u32; L]) -> Option<(u32, u32)> {
    let a = x[0];
    let mut b = a;
    for l in 0..L {
        b = if x[l] != a { x[l] } else { b };
    }
    let mut third = 0u32;
    for l in 0..L {
        third |= u32::from((x[l] != a) & (x[l] != b));
    }
    (third == 0).then_some((a, b))
}

/// Brightness (0–1) to an 8-bit level, rounded, saturating, NaN → 0.
#[inline(always)]
fn to_u8(v: f32) -> u8 {
    let x = v * 255.0 + 0.5;
    let x = if x > 0.0 { x } else { 0.0 }; // also maps NaN to 0
    let x = if x < 255.0 { x } else { 255.0 };
    floor_i32(x).0 as u8
}

/// Fast, continuous approximation of log2 (error < 0.01): exponent plus a
/// quadratic in the mantissa. Used only for the texture level of detail.
#[inline(always)]
fn fast_log2(x: f32) -> f32 {
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xFF) as i32 - 127;
    let m = f32::from_bits((bits & 0x007F_FFFF) | 0x3F80_0000) - 1.0;
    e as f32 + m * (1.346_607 - 0.346_607 * m)
}

/// `min` that compiles to a single SIMD instruction (returns `b` if either is NaN).
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` that compiles to a single SIMD instruction (returns `b` if either is NaN).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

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
fn square_filtered(x: f32, w: f32, q: f32) -> f32 {
    (square_integral(x + 0.5 * w, q) - square_integral(x - 0.5 * w, q)) / w
}

impl ScreenF32 {
    /// Brightness of the picture at world `(y, z)` on the screen, box-filtered
    /// over a footprint of `w` metres.
    #[inline(always)]
    fn shade(&self, y: f32, z: f32, w: f32) -> f32 {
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
fn quad_index(s: f32, q: f32, lev: i32, n_log2: i32, base: u32) -> (u32, f32, f32) {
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

/// Texel-quad loads of a packet: `data[idx[l]]` for every lane, 0 where the
/// index is out of bounds. The loaded words are the same whatever the
/// implementation; only the instructions differ.
trait Gather: Copy {
    fn gather<const L: usize>(self, data: &[u32], idx: &[u32; L]) -> [u32; L];
}

/// Lane-by-lane loads (any CPU).
#[derive(Clone, Copy)]
struct ScalarGather;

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
struct Avx2Gather(());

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
struct Avx512Gather(());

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

/// Bilinear interpolation of a packed quad (see [`FlatTextures`]), in `[0, 1]`.
#[inline(always)]
fn bilinear_quad(w: u32, ax: f32, ay: f32) -> f32 {
    let t00 = (w & 0xFF) as i32 as f32;
    let t10 = ((w >> 8) & 0xFF) as i32 as f32;
    let t01 = ((w >> 16) & 0xFF) as i32 as f32;
    let t11 = (w >> 24) as i32 as f32;
    let top = t00 + ax * (t10 - t00);
    let bot = t01 + ax * (t11 - t01);
    (top + ay * (bot - top)) * (1.0 / 255.0)
}

impl Frame {
    /// Traces and shades `L` samples at continuous pixel coordinates
    /// `(u[l], v[l])` against the room and the candidate boxes `cands`; writes
    /// the brightness (0–1) and the surface id of each sample.
    #[inline(always)]
    fn trace_packet<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        u: &[f32; L],
        v: &[f32; L],
        cands: &[u16],
        vals: &mut [f32; L],
        ids: &mut [u16; L],
    ) {
        // Ray directions (world, optical z component 1) and their inverses.
        let mut d = [[0.0f32; L]; 3];
        let mut inv = [[0.0f32; L]; 3];
        for k in 0..3 {
            for l in 0..L {
                let xn = (u[l] - self.cx) * self.inv_fx;
                let yn = (v[l] - self.cy) * self.inv_fy;
                d[k][l] = self.ez[k] + xn * self.ex[k] + yn * self.ey[k];
                inv[k][l] = 1.0 / d[k][l];
            }
        }
        // Room, seen from inside: exit distance = min over axes of the farther
        // slab plane (branch-free: `&`, min/max and selects only).
        let mut best = [f32::INFINITY; L];
        let mut axis = [0i32; L];
        for k in 0..3 {
            for l in 0..L {
                let t = fmax(self.room_min[k] * inv[k][l], self.room_max[k] * inv[k][l]);
                let c = t < best[l];
                best[l] = if c { t } else { best[l] };
                axis[l] = if c { k as i32 } else { axis[l] };
            }
        }
        // Candidate boxes: slab test, keep the nearest entry.
        let mut prim = [0i32; L];
        for &c in cands {
            let Some(b) = self.boxes.get(c as usize) else {
                continue;
            };
            for l in 0..L {
                let (x0, x1) = (b.min[0] * inv[0][l], b.max[0] * inv[0][l]);
                let (y0, y1) = (b.min[1] * inv[1][l], b.max[1] * inv[1][l]);
                let (z0, z1) = (b.min[2] * inv[2][l], b.max[2] * inv[2][l]);
                let (nx, ny, nz) = (fmin(x0, x1), fmin(y0, y1), fmin(z0, z1));
                let far = fmin(fmin(fmax(x0, x1), fmax(y0, y1)), fmax(z0, z1));
                let near = fmax(fmax(nx, ny), nz);
                let na = if (nx >= ny) & (nx >= nz) {
                    0
                } else if ny >= nz {
                    1
                } else {
                    2
                };
                let hit = (near <= far) & (near > T_MIN) & (near < best[l]);
                best[l] = if hit { near } else { best[l] };
                prim[l] = if hit { c as i32 + 1 } else { prim[l] };
                axis[l] = if hit { na } else { axis[l] };
            }
        }
        // Hit points, face coordinates and pixel footprints. The footprint is
        // the length on the face of the pixel's major axis, (t/f)·|d|/|d_a|:
        // the ray-normal footprint (≤ depth/f) stretched by 1/cos(incidence).
        let inv_f2 = self.inv_fx * self.inv_fy;
        let mut pb = [0.0f32; L];
        let mut pc = [0.0f32; L];
        let mut py = [0.0f32; L];
        let mut pz = [0.0f32; L];
        let mut fp2 = [0.0f32; L];
        let mut face = [0u32; L];
        let mut mat_idx = [0u32; L];
        let mut ok = [0u32; L];
        for l in 0..L {
            let t = best[l];
            let a = axis[l];
            let (d0, d1, d2) = (d[0][l], d[1][l], d[2][l]);
            let (x, y, z) = (
                self.origin[0] + t * d0,
                self.origin[1] + t * d1,
                self.origin[2] + t * d2,
            );
            let da = if a == 0 {
                d0
            } else if a == 1 {
                d1
            } else {
                d2
            };
            pb[l] = if a == 0 { y } else { x };
            pc[l] = if a == 2 { y } else { z };
            py[l] = y;
            pz[l] = z;
            fp2[l] = t * t * inv_f2 * (d0 * d0 + d1 * d1 + d2 * d2) / (da * da);
            let f = 2 * a as u32 + u32::from(da < 0.0);
            face[l] = f;
            mat_idx[l] = prim[l] as u32 * 6 + f;
            ok[l] = u32::from((t > 0.0) & (t < f32::INFINITY));
        }
        for l in 0..L {
            ids[l] = (prim[l] as u32 * 8 + face[l]) as u16;
        }
        // Materials (a gather from a small table; one lookup when the whole
        // packet is on one face, the common case).
        let mut ma = [0.0f32; L];
        let mut mb = [0.0f32; L];
        let mut s = [0.0f32; L];
        let mut q = [0.0f32; L];
        let mut tpm = [0.0f32; L];
        let mut base = [0u32; L];
        let mut screen = [false; L];
        // (An OR of XORs rather than `all`: one vector reduction, no early
        // exit through lane-by-lane reloads.)
        let mut mixed = 0u32;
        for l in 0..L {
            mixed |= mat_idx[l] ^ mat_idx[0];
        }
        if mixed == 0 {
            let m = self
                .mats
                .get(mat_idx[0] as usize)
                .copied()
                .unwrap_or_default();
            let (o1, o2) = if m.swap {
                (m.offset[1], m.offset[0])
            } else {
                (m.offset[0], m.offset[1])
            };
            for l in 0..L {
                let (s0, q0) = if m.swap {
                    (pc[l], pb[l])
                } else {
                    (pb[l], pc[l])
                };
                s[l] = (s0 + o1) * m.texels_per_m;
                q[l] = (q0 + o2) * m.texels_per_m;
            }
            ma = [m.a; L];
            mb = [m.b; L];
            tpm = [m.texels_per_m; L];
            base = [m.tex_base; L];
            screen = [m.screen; L];
        } else if let Some((i0, i1)) = two_values(&mat_idx).filter(|_| L >= 16) {
            // Two faces (the common case on edges): per-lane selects between
            // two materials, the same arithmetic as the general case below.
            // (Only with 16 lanes: with 8, the loop below is as fast.)
            let get = |i: u32| self.mats.get(i as usize).copied().unwrap_or_default();
            let (m0, m1) = (get(i0), get(i1));
            for l in 0..L {
                let c = mat_idx[l] == i0;
                let sel = |x: f32, y: f32| if c { x } else { y };
                let (a, b, t) = (
                    sel(m0.a, m1.a),
                    sel(m0.b, m1.b),
                    sel(m0.texels_per_m, m1.texels_per_m),
                );
                let (o0, o1) = (
                    sel(m0.offset[0], m1.offset[0]),
                    sel(m0.offset[1], m1.offset[1]),
                );
                let swap = if c { m0.swap } else { m1.swap };
                ma[l] = a;
                mb[l] = b;
                let (s0, q0) = (pb[l] + o0, pc[l] + o1);
                let (s0, q0) = if swap { (q0, s0) } else { (s0, q0) };
                s[l] = s0 * t;
                q[l] = q0 * t;
                tpm[l] = t;
                base[l] = if c { m0.tex_base } else { m1.tex_base };
                screen[l] = if c { m0.screen } else { m1.screen };
            }
        } else {
            for l in 0..L {
                let m = self
                    .mats
                    .get(mat_idx[l] as usize)
                    .copied()
                    .unwrap_or_default();
                ma[l] = m.a;
                mb[l] = m.b;
                let (s0, q0) = (pb[l] + m.offset[0], pc[l] + m.offset[1]);
                let (s0, q0) = if m.swap { (q0, s0) } else { (s0, q0) };
                s[l] = s0 * m.texels_per_m;
                q[l] = q0 * m.texels_per_m;
                tpm[l] = m.texels_per_m;
                base[l] = m.tex_base;
                screen[l] = m.screen;
            }
        }
        let any_screen = screen.iter().any(|&x| x);
        // Trilinear texture lookup: level of detail, indices, then loads.
        let max_level = tex.levels.saturating_sub(1) as i32;
        let n_log2 = tex.size_log2 as i32;
        let mut idx0 = [0u32; L];
        let mut idx1 = [0u32; L];
        let mut fr = [[0.0f32; L]; 4];
        let mut wl = [0.0f32; L];
        for l in 0..L {
            let lod = 0.5 * fast_log2(fp2[l] * tpm[l] * tpm[l]) + LOD_BIAS;
            let lod = fmin(fmax(lod, 0.0), max_level as f32);
            let l0 = floor_i32(lod).0;
            let l1 = if l0 + 1 < max_level {
                l0 + 1
            } else {
                max_level
            };
            wl[l] = lod - l0 as f32;
            let (i0, ax0, ay0) = quad_index(s[l], q[l], l0, n_log2, base[l]);
            let (i1, ax1, ay1) = quad_index(s[l], q[l], l1, n_log2, base[l]);
            idx0[l] = i0;
            idx1[l] = i1;
            fr[0][l] = ax0;
            fr[1][l] = ay0;
            fr[2][l] = ax1;
            fr[3][l] = ay1;
        }
        let quad0 = g.gather(tex.data, &idx0);
        let quad1 = g.gather(tex.data, &idx1);
        // Masks as bit patterns (all ones / zero), so that the selects below
        // are bitwise operations the compiler always vectorizes.
        let mut okm = [0u32; L];
        for l in 0..L {
            okm[l] = 0u32.wrapping_sub(ok[l]);
        }
        for l in 0..L {
            let a0 = bilinear_quad(quad0[l], fr[0][l], fr[1][l]);
            let a1 = bilinear_quad(quad1[l], fr[2][l], fr[3][l]);
            let tv = a0 + wl[l] * (a1 - a0);
            let r = ma[l] + mb[l] * tv;
            vals[l] = f32::from_bits(r.to_bits() & okm[l]);
        }
        if any_screen {
            for l in 0..L {
                let sv = self.screen.shade(py[l], pz[l], fp2[l].sqrt());
                let m = okm[l] & 0u32.wrapping_sub(u32::from(screen[l]));
                vals[l] = f32::from_bits((sv.to_bits() & m) | (vals[l].to_bits() & !m));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 / AVX-512 copies of the inner loops give the same bytes as the
    /// portable one (no FMA contraction; lane-wise IEEE operations).
    #[test]
    fn simd_paths_are_bit_identical() {
        use crate::camera::{left_camera_position_zero_pose, optical_pose};
        let scene = Scene::kitchen();
        let cam = PinholeCamera::wide_default();
        let pose = optical_pose(
            left_camera_position_zero_pose(),
            nalgebra::UnitQuaternion::from_euler_angles(0.03, 0.12, 0.35),
        );
        let state = SceneState {
            tv_azimuth_rad: 0.05,
            tv_elevation_rad: -0.02,
            tv_roll_rad: 0.1,
        };
        let mut reference = vec![0u8; cam.pixel_count()];
        Renderer::with_simd(Simd::Portable)
            .render(&scene, &state, &cam, &pose, &mut reference)
            .unwrap();
        let mut levels = vec![];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                levels.push(Simd::Avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512bw")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                levels.push(Simd::Avx512);
            }
        }
        for simd in levels {
            let mut img = vec![0u8; cam.pixel_count()];
            Renderer::with_simd(simd)
                .render(&scene, &state, &cam, &pose, &mut img)
                .unwrap();
            assert!(img == reference, "{simd:?} differs from the portable path");
        }
    }

    #[test]
    fn fast_log2_is_close_and_continuous() {
        for &x in &[1.0f32, 1.5, 2.0, 3.0, 0.1, 1000.0, 1.0e-6] {
            assert!((fast_log2(x) - x.log2()).abs() < 0.01, "{x}");
        }
        assert!((fast_log2(2.0 - 1e-6) - fast_log2(2.0)).abs() < 1e-4);
    }

    #[test]
    fn filtered_square_wave() {
        assert_eq!(fmin(1.0, 2.0), 1.0);
        assert_eq!(
            (to_u8(f32::NAN), to_u8(-1.0), to_u8(2.0), to_u8(0.5)),
            (0, 0, 255, 128)
        );
        assert_eq!(fmax(1.0, 2.0), 2.0);
        let q = 0.07;
        assert!((square_filtered(0.035, 1e-4, q) - 1.0).abs() < 1e-3);
        assert!((square_filtered(0.105, 1e-4, q) + 1.0).abs() < 1e-3);
        assert!(
            square_filtered(0.07, 0.01, q).abs() < 1e-3,
            "edge centre is mid-grey"
        );
        assert!((square_filtered(-0.035, 1e-4, q) + 1.0).abs() < 1e-3);
    }
}

/// Bit-identity guard of the renderer: FNV-1a hashes of the kitchen rendered
/// at a set of poses and scene states, recorded from the reference
/// implementation. Any optimization of the ray caster must keep every byte
/// of these images (they feed the published optical-flow tables).
#[cfg(test)]
mod golden {
    use super::*;
    use crate::camera::{left_camera_position_zero_pose, optical_pose};
    use nalgebra::{Point3, UnitQuaternion};

    /// FNV-1a, 64 bits.
    fn fnv1a64(bytes: &[u8]) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    }

    /// A named case: camera, pose (position, link roll/pitch/yaw), scene state.
    struct Case {
        name: &'static str,
        camera: PinholeCamera,
        position: Point3<f64>,
        rpy: (f64, f64, f64),
        state: SceneState,
    }

    fn cases() -> Vec<Case> {
        let wide = PinholeCamera::wide_default();
        let eye = left_camera_position_zero_pose();
        let rest = SceneState::default();
        let moved = SceneState {
            tv_azimuth_rad: 0.07,
            tv_elevation_rad: -0.03,
            tv_roll_rad: 0.2,
        };
        let case = |name, camera, position, rpy, state| Case {
            name,
            camera,
            position,
            rpy,
            state,
        };
        vec![
            case("zero", wide, eye, (0.0, 0.0, 0.0), rest),
            case("bench_turned", wide, eye, (0.05, 0.1, 0.4), rest),
            case("yaw_left", wide, eye, (0.0, 0.0, 0.9), rest),
            case("yaw_right", wide, eye, (0.0, 0.0, -0.8), rest),
            case("pitch_down", wide, eye, (0.0, 0.45, 0.0), rest),
            case("pitch_up", wide, eye, (0.0, -0.5, 0.1), rest),
            case("rolled", wide, eye, (0.35, 0.02, -0.05), rest),
            case("tv_displaced", wide, eye, (0.0, 0.01, 0.02), moved),
            case(
                "near_left_wall",
                wide,
                Point3::new(0.5, 2.3, 1.4),
                (0.0, 0.1, 1.5),
                rest,
            ),
            case(
                "near_front_wall",
                wide,
                Point3::new(2.85, 0.3, 1.2),
                (0.1, 0.2, 0.3),
                rest,
            ),
            case(
                "ceiling_corner",
                wide,
                Point3::new(2.0, 1.6, 2.2),
                (0.2, -0.4, 0.7),
                rest,
            ),
            case(
                "many_edges",
                wide,
                Point3::new(0.6, 0.1, 1.9),
                (0.0, 0.55, -0.45),
                moved,
            ),
            case(
                "island_straddles",
                wide,
                Point3::new(1.45, 1.0, 1.05),
                (0.0, 0.3, 0.2),
                rest,
            ),
            case(
                "backwards",
                wide,
                eye,
                (0.1, -0.1, std::f64::consts::PI - 0.2),
                rest,
            ),
            case(
                "odd_size",
                PinholeCamera::from_hfov(203, 117, 65.0).unwrap(),
                eye,
                (0.05, 0.1, 0.4),
                moved,
            ),
        ]
    }

    /// (name, FNV-1a 64 of the image, edge-pixel count) of the reference code.
    const GOLDEN: &[(&str, u64, usize)] = &[
        ("zero", 0x28e0435d2d90f5d9, 12689),
        ("bench_turned", 0x828a90e756d76542, 12246),
        ("yaw_left", 0x61ca5beef757434b, 9042),
        ("yaw_right", 0xd88c44e7c7e905e3, 9479),
        ("pitch_down", 0x26cea1f91adfb3a3, 12865),
        ("pitch_up", 0x616c0825a5c29d3f, 5968),
        ("rolled", 0xb5d454d7847b887d, 12736),
        ("tv_displaced", 0x391b35d7ae1cc20f, 12846),
        ("near_left_wall", 0xa49d728d3682b307, 938),
        ("near_front_wall", 0x1f8df802cc94f94f, 0),
        ("ceiling_corner", 0x646c42797a6c5aed, 2344),
        ("many_edges", 0xf6cdf5df7a1834a9, 11849),
        ("island_straddles", 0xec29b7e83e6337b0, 3124),
        ("backwards", 0xf7c889afc7426928, 1812),
        ("odd_size", 0xcbb9b48171374021, 2869),
    ];

    fn levels() -> Vec<Simd> {
        #[allow(unused_mut)]
        let mut levels = vec![Simd::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") {
                levels.push(Simd::Avx2);
            }
            if has!("avx512f") && has!("avx512vl") && has!("avx512bw") && has!("avx512dq") {
                levels.push(Simd::Avx512);
            }
        }
        levels
    }

    /// Renders every case with the run-time choice of instruction set (capped
    /// by `GAZESTAB_RENDER_SIMD`) and with every level this CPU supports, twice
    /// with the same renderer (buffer reuse), and compares with the golden
    /// hashes. With `GAZESTAB_GOLDEN_DUMP=<dir>` the images are also written
    /// there as PNG files (to look at a failing case).
    #[test]
    fn kitchen_images_match_golden_hashes() {
        let scene = Scene::kitchen();
        let mut found = vec![];
        let mut renderers: Vec<(String, Renderer)> = vec![("detected".into(), Renderer::new())];
        for simd in levels() {
            renderers.push((format!("{simd:?}"), Renderer::with_simd(simd)));
        }
        let mut failures = vec![];
        for pass in 0..2 {
            for c in cases() {
                let pose = optical_pose(
                    c.position,
                    UnitQuaternion::from_euler_angles(c.rpy.0, c.rpy.1, c.rpy.2),
                );
                for (label, r) in renderers.iter_mut() {
                    let mut img = vec![0u8; c.camera.pixel_count()];
                    let stats = r
                        .render(&scene, &c.state, &c.camera, &pose, &mut img)
                        .unwrap();
                    let got = (fnv1a64(&img), stats.edge_pixels);
                    if let Ok(dir) = std::env::var("GAZESTAB_GOLDEN_DUMP") {
                        crate::png::save_gray_png(
                            std::path::Path::new(&format!("{dir}/{}.png", c.name)),
                            c.camera.width,
                            c.camera.height,
                            &img,
                        )
                        .unwrap();
                    }
                    if pass == 0 && label == "detected" {
                        found.push(format!(
                            "    (\"{}\", 0x{:016x}, {}),",
                            c.name, got.0, got.1
                        ));
                    }
                    let want = GOLDEN.iter().find(|g| g.0 == c.name).map(|g| (g.1, g.2));
                    if want != Some(got) {
                        failures.push(format!("{} [{label}, pass {pass}]", c.name));
                    }
                }
            }
        }
        assert!(
            failures.is_empty(),
            "images differ from the golden hashes: {failures:?}\nfound:\n{}",
            found.join("\n")
        );
    }
}
