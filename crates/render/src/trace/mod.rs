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
use super::scene::{Scene, SceneState};
use super::RenderError;

mod gather;
mod lanes;
mod packet;
mod passes;
mod setup;
mod shading;

#[cfg(test)]
mod tests;

/// Bit-identity guard: golden hashes of the kitchen's images.
#[cfg(test)]
mod golden;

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
