//! Farnebäck dense optical flow with the exact semantics of OpenCV's
//! `cv::calcOpticalFlowFarneback` (OpenCV 5.1), computed on a reusable workspace.
//!
//! Pipeline over the levels planned by [`super::pyramid`]:
//! 1. build every level of both frames (pre-blur + bilinear resize from full resolution, in row
//!    bands that keep the blur's rows in a small ring);
//! 2. polynomial expansion ([`super::poly_exp`]) of the second frame at every level, stored
//!    (the matrix update samples it at displaced positions);
//! 3. then, coarse to fine: start from the upsampled coarser flow (×1/pyr_scale), or zero / the
//!    initial flow at the coarsest level, and `iterations` times compute the matrices
//!    ([`super::matrices`]), window-average them and solve for the flow ([`super::window`]), as
//!    a row pipeline ([`super::solver`]) that also expands the first frame row by row as it
//!    needs it — or, in a video stream, reads the expansion the previous call made of this
//!    frame.
//!
//! Every stage is row-parallel over bands with preallocated scratch, run by a team of the
//! rayon pool's threads that stays awake for the whole call ([`super::team`]): a stage is
//! often only a few hundred µs, shorter than waking a sleeping worker on a virtual machine.
//! The field is the same for every run with the same thread count; between thread counts it
//! differs in the last bits only (each band of the solve starts the box window's running sums
//! afresh, ~10⁻⁷ px: 1 and 2 threads give centre flows 3.3678021 and 3.3678024 px).

use super::bands::{par_bands, Part, Scratch, MAX_BANDS};
use super::error::invalid;
use super::poly_exp::{expand_band, PolyBasis, CHANNELS};
use super::pyramid::{
    area_resize_flow, area_taps, build_band, level_scratch_len, plan_levels, upsample_flow,
    AreaTap, Level, MIN_SIDE,
};
use super::solver::{self, solve_level, FirstExpansion, LevelInputs};
use super::team::{with_team, Team};
use super::window::WindowKernel;
use super::{FlowError, FlowField, GrayView};

/// The averaging window of the solve (OpenCV's `OPTFLOW_FARNEBACK_GAUSSIAN` flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Window {
    /// A winsize × winsize box (flags = 0).
    #[default]
    Box,
    /// A Gaussian of σ = 0.3·(winsize/2) over the same support (`OPTFLOW_FARNEBACK_GAUSSIAN`).
    Gaussian,
}

/// The parameters of `cv::calcOpticalFlowFarneback`, with the same names and meanings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FarnebackParams {
    /// Scale between pyramid levels, in (0, 1); 0.5 is the classical pyramid.
    pub pyr_scale: f64,
    /// Number of levels **besides** the full-resolution one (OpenCV's `levels`); fewer are used
    /// when a side would drop below 32 px.
    pub levels: u32,
    /// Averaging window size (px), ≥ 3; OpenCV uses 2·(winsize/2) + 1 taps and, for the box,
    /// normalises by winsize².
    pub winsize: u32,
    /// Iterations of the solve at every level, ≥ 1.
    pub iterations: u32,
    /// Half-width of the polynomial-expansion neighbourhood (5 → 11×11 taps), 1 ..= 15.
    pub poly_n: u32,
    /// σ of the expansion's Gaussian applicability; ≤ f32::EPSILON means 0.3·poly_n.
    pub poly_sigma: f64,
    /// Box or Gaussian averaging window.
    pub window: Window,
    /// Start from the flow already in the output field (`OPTFLOW_USE_INITIAL_FLOW`): it is
    /// area-resampled to the coarsest level and scaled; the field must match the frame size.
    pub use_initial_flow: bool,
}

impl FarnebackParams {
    /// The paper's parameters (Habra et al., §IV-A): pyr_scale 0.5, levels 3, winsize 15,
    /// iterations 3, poly_n 5, poly_sigma 1.2, box window, no initial flow.
    pub const PAPER: FarnebackParams = FarnebackParams {
        pyr_scale: 0.5,
        levels: 3,
        winsize: 15,
        iterations: 3,
        poly_n: 5,
        poly_sigma: 1.2,
        window: Window::Box,
        use_initial_flow: false,
    };

    /// Checks every parameter; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), FlowError> {
        if !(self.pyr_scale > 0.0 && self.pyr_scale < 1.0) {
            return Err(invalid(
                "pyr_scale",
                self.pyr_scale,
                "must be in (0, 1) (each level is pyr_scale times the previous)",
            ));
        }
        if self.levels > 64 {
            return Err(invalid("levels", self.levels, "must be at most 64"));
        }
        if !(3..=255).contains(&self.winsize) {
            return Err(invalid(
                "winsize",
                self.winsize,
                "must be in 3 ..= 255 (OpenCV's box filter needs a window of at least 3)",
            ));
        }
        if !(1..=1000).contains(&self.iterations) {
            return Err(invalid(
                "iterations",
                self.iterations,
                "must be in 1 ..= 1000",
            ));
        }
        if !(1..=15).contains(&self.poly_n) {
            return Err(invalid(
                "poly_n",
                self.poly_n,
                "must be in 1 ..= 15 (typically 5 or 7)",
            ));
        }
        if !self.poly_sigma.is_finite() {
            return Err(invalid("poly_sigma", self.poly_sigma, "must be finite"));
        }
        PolyBasis::new(self.poly_n as usize, self.poly_sigma).map(|_| ())
    }
}

impl Default for FarnebackParams {
    /// [`FarnebackParams::PAPER`].
    fn default() -> Self {
        FarnebackParams::PAPER
    }
}

/// Dense optical flow by Farnebäck's algorithm, matching OpenCV's `calcOpticalFlowFarneback`.
///
/// Holds the parameters and a workspace sized for the last frame size: after the first call
/// at a given size, [`Farneback::calc`] allocates nothing (when called on a rayon worker
/// thread, e.g. inside `ThreadPool::install`; from another thread rayon's injector may
/// allocate one small block every 63 calls).
///
/// ```
/// use gazestab::flow::{Farneback, FarnebackParams, FlowField, GrayView};
/// let (w, h) = (64, 48);
/// let a: Vec<u8> = (0..w * h).map(|i| ((i % w) * 4 + (i / w) * 3) as u8).collect();
/// let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
/// let mut flow = FlowField::default();
/// fb.calc(GrayView::new(w, h, &a).unwrap(), GrayView::new(w, h, &a).unwrap(), &mut flow).unwrap();
/// assert_eq!((flow.width(), flow.height()), (w, h));
/// ```
#[derive(Debug)]
pub struct Farneback {
    params: FarnebackParams,
    basis: PolyBasis,
    window: WindowKernel,
    ws: Option<Workspace>,
}

#[derive(Debug)]
struct Workspace {
    width: usize,
    height: usize,
    levels: Vec<Level>,
    /// Both frames at every level.
    img: [Vec<Vec<f32>>; 2],
    /// Expansion of the first frame at every level (row-planar).
    r0: Vec<Vec<f32>>,
    /// Expansion of the second frame at every level (row-planar); kept after the call so
    /// that the next call, when its first frame is this call's second one (a video stream),
    /// takes the first frame's expansions from here (a buffer swap) instead of recomputing
    /// them.
    r1: Vec<Vec<f32>>,
    /// The second frame of the last call (`width × height`), valid when `cached`.
    last_next: Vec<u8>,
    cached: bool,
    init: Vec<f32>,
    coarse: Vec<f32>,
    scratch: Vec<Scratch>,
    area_x: Vec<AreaTap>,
    area_y: Vec<AreaTap>,
    area_row: Vec<f32>,
}

impl Farneback {
    /// A flow estimator with these parameters (validated).
    pub fn new(params: FarnebackParams) -> Result<Self, FlowError> {
        params.validate()?;
        Ok(Farneback {
            params,
            basis: PolyBasis::new(params.poly_n as usize, params.poly_sigma)?,
            window: WindowKernel::new(params.winsize as usize, params.window == Window::Gaussian),
            ws: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &FarnebackParams {
        &self.params
    }

    /// Computes the flow from `prev` to `next` into `flow`, so that
    /// `prev(y, x) ≈ next(y + v, x + u)`. Without `use_initial_flow` the field is resized to
    /// the frames (keeping its allocation); with it, its contents are the initial estimate and
    /// its size must match.
    pub fn calc(
        &mut self,
        prev: GrayView<'_>,
        next: GrayView<'_>,
        flow: &mut FlowField,
    ) -> Result<(), FlowError> {
        let (w, h) = (prev.width(), prev.height());
        if (next.width(), next.height()) != (w, h) {
            return Err(FlowError::SizeMismatch {
                prev: (w, h),
                next: (next.width(), next.height()),
            });
        }
        if w < MIN_SIDE || h < MIN_SIDE {
            return Err(FlowError::ImageTooSmall {
                width: w,
                height: h,
                min_side: MIN_SIDE,
            });
        }
        if self.params.use_initial_flow {
            if (flow.width(), flow.height()) != (w, h) {
                return Err(FlowError::InitialFlowSize {
                    expected: (w, h),
                    found: (flow.width(), flow.height()),
                });
            }
        } else if (flow.width(), flow.height()) != (w, h) {
            flow.resize(w, h);
        }
        if self
            .ws
            .as_ref()
            .is_none_or(|ws| (ws.width, ws.height) != (w, h))
        {
            self.ws = Some(Workspace::new(
                w,
                h,
                &self.params,
                &self.basis,
                &self.window,
            ));
        }
        let ws = self.ws.as_mut().expect("workspace was just created");
        let (params, basis, window) = (&self.params, &self.basis, &self.window);
        // The parallel stages (12 with 4 levels) run on a team of the pool's threads kept
        // awake for the call (from outside the pool, the whole computation moves into it once).
        let threads = ws.scratch.len();
        with_team(threads, |team| {
            run(team, params, basis, window, ws, (prev, next), flow)
        });
        Ok(())
    }

    /// Convenience: a new field with the flow from `prev` to `next` (allocates the result).
    pub fn compute(
        &mut self,
        prev: GrayView<'_>,
        next: GrayView<'_>,
    ) -> Result<FlowField, FlowError> {
        let mut flow = FlowField::new(prev.width(), prev.height());
        self.calc(prev, next, &mut flow)?;
        Ok(flow)
    }
}

impl Workspace {
    fn new(
        w: usize,
        h: usize,
        p: &FarnebackParams,
        basis: &PolyBasis,
        window: &WindowKernel,
    ) -> Self {
        let levels = plan_levels(w, h, p.pyr_scale, p.levels);
        let n = w * h;
        let max_r = levels.iter().map(|l| l.blur.len()).max().unwrap_or(1);
        let (nr, wf, wd) = solver::scratch_len(window, w);
        let nf = level_scratch_len(w, max_r)
            .max(basis.scratch_len(w))
            .max(wf)
            .max(4 * w);
        // One scratch per thread of the team that runs the stages.
        let threads = rayon::current_num_threads().max(1);
        let top = levels.last().expect("at least one level");
        let (area_x, area_y) = if p.use_initial_flow && levels.len() > 1 {
            (area_taps(w, top.width), area_taps(h, top.height))
        } else {
            (Vec::new(), Vec::new())
        };
        let area_row = vec![0.0; 2 * top.width];
        Workspace {
            width: w,
            height: h,
            img: [0, 1].map(|_| {
                levels
                    .iter()
                    .map(|l| vec![0.0; l.width * l.height])
                    .collect()
            }),
            r0: levels
                .iter()
                .map(|l| vec![0.0; CHANNELS * l.width * l.height])
                .collect(),
            r1: levels
                .iter()
                .map(|l| vec![0.0; CHANNELS * l.width * l.height])
                .collect(),
            last_next: vec![0; n],
            cached: false,
            init: vec![0.0; 2 * n],
            coarse: vec![0.0; 2 * n],
            scratch: (0..threads)
                .map(|_| Scratch::new(nf, wd, nr).with_rows(solver::rows_len(window, basis, w)))
                .collect(),
            levels,
            area_x,
            area_y,
            area_row,
        }
    }
}

fn run(
    team: &Team<'_>,
    p: &FarnebackParams,
    basis: &PolyBasis,
    window: &WindowKernel,
    ws: &mut Workspace,
    (prev, next): (GrayView<'_>, GrayView<'_>),
    out: &mut FlowField,
) {
    let Workspace {
        levels,
        img,
        r0,
        r1,
        last_next,
        cached,
        init,
        coarse,
        scratch,
        area_x,
        area_y,
        area_row,
        width,
        ..
    } = ws;
    let top = levels.len() - 1;
    // A stream: this call's first frame is the last call's second one, whose expansions are
    // still in `r1` (the same values recomputing them would give).
    let reuse = *cached
        && (0..prev.height()).all(|y| prev.row(y) == &last_next[y * *width..(y + 1) * *width]);
    *cached = false;
    if reuse {
        for (a, b) in r0.iter_mut().zip(r1.iter_mut()) {
            std::mem::swap(a, b);
        }
    }
    prepare(team, levels, [prev, next], reuse, img, r1, basis, scratch);
    for k in (0..=top).rev() {
        let level = &levels[k];
        let (lw, lh) = (level.width, level.height);
        let n = lw * lh;
        let init = &mut init[..2 * n];
        // The starting flow of this level.
        if k < top {
            let cw = levels[k + 1].width;
            upsample_flow(
                team,
                coarse,
                cw,
                level,
                (1.0 / p.pyr_scale) as f32,
                init,
                scratch,
            );
        } else if !p.use_initial_flow {
            init.fill(0.0);
        } else if k > 0 {
            // OPTFLOW_USE_INITIAL_FLOW: area-resample the given flow to the coarsest level.
            let scale = level.scale as f32;
            area_resize_flow(
                out.data(),
                *width,
                area_x,
                area_y,
                lw,
                scale,
                area_row,
                init,
            );
        } else {
            init.copy_from_slice(out.data());
        }
        let len = CHANNELS * n;
        // The first frame's expansion is computed row by row inside the solve (or kept from
        // the last call in a stream).
        let inputs = LevelInputs {
            w: lw,
            h: lh,
            r0: if reuse {
                FirstExpansion::Stored(&r0[k][..len])
            } else {
                FirstExpansion::Expand {
                    img: &img[0][k][..n],
                    basis,
                }
            },
            r1: &r1[k][..len],
            border_x: &level.border_x,
        };
        let dst = if k == 0 {
            out.data_mut()
        } else {
            &mut coarse[..2 * n]
        };
        solve_level(
            team,
            window,
            p.iterations as usize,
            &inputs,
            init,
            dst,
            scratch,
        );
    }
    for y in 0..next.height() {
        last_next[y * *width..(y + 1) * *width].copy_from_slice(next.row(y));
    }
    *cached = true;
}

/// The part of a call that does not depend on the flow, as two stages of many bands (so that
/// no thread waits long for another, and a helper that joins late finds work): every level of
/// both frames (of the second only in a stream, whose first frame's expansions are kept), then
/// the second frame's expansion of every level. Coarse levels first: their bands are the
/// longest. (More than [`GROUP`] levels take several such pairs of stages.)
#[allow(clippy::too_many_arguments)]
fn prepare(
    team: &Team<'_>,
    levels: &[Level],
    frames: [GrayView<'_>; 2],
    reuse: bool,
    img: &mut [Vec<Vec<f32>>; 2],
    r1: &mut [Vec<f32>],
    basis: &PolyBasis,
    scratch: &mut [Scratch],
) {
    let first_frame = usize::from(reuse);
    let threads = team.threads();
    let mut hi = levels.len();
    while hi > 0 {
        let lo = hi.saturating_sub(GROUP);
        let count = hi - lo;
        {
            let mut parts: [Part<'_, f32>; 2 * GROUP] = std::array::from_fn(|_| Part::empty());
            let mut which = [(0usize, 0usize); 2 * GROUP];
            let mut np = 0;
            let max_bands = threads.min(MAX_BANDS / (2 * count)).max(1);
            let [img0, img1] = &mut *img;
            let pairs = img0.iter_mut().zip(img1.iter_mut()).enumerate();
            for (k, (a, b)) in pairs.take(hi).skip(lo).rev() {
                let lv = &levels[k];
                let n = lv.width * lv.height;
                for (f, buf) in [(0, a), (1, b)] {
                    if f < first_frame {
                        continue;
                    }
                    parts[np] = Part {
                        out: &mut buf[..n],
                        row_len: lv.width,
                        rows: lv.height,
                        // One band per thread: each band row-filters 2r extra source rows.
                        min_rows: lv.height.div_ceil(threads),
                        max_bands,
                    };
                    which[np] = (f, k);
                    np += 1;
                }
            }
            par_bands(team, &mut parts[..np], scratch, |p, rows, dst, s| {
                let (f, k) = which[p];
                build_band(frames[f], &levels[k], rows, dst, s)
            });
        }
        {
            let mut parts: [Part<'_, f32>; 2 * GROUP] = std::array::from_fn(|_| Part::empty());
            let mut which = [0usize; 2 * GROUP];
            let mut np = 0;
            let max_bands = (4 * threads).min(MAX_BANDS / count).max(1);
            for (k, r) in r1.iter_mut().enumerate().take(hi).skip(lo).rev() {
                let lv = &levels[k];
                parts[np] = Part {
                    out: &mut r[..CHANNELS * lv.width * lv.height],
                    row_len: CHANNELS * lv.width,
                    rows: lv.height,
                    min_rows: 8,
                    max_bands,
                };
                which[np] = k;
                np += 1;
            }
            let img1 = &img[1];
            par_bands(team, &mut parts[..np], scratch, |p, rows, out, s| {
                let lv = &levels[which[p]];
                let src = &img1[which[p]][..lv.width * lv.height];
                expand_band(src, lv.width, lv.height, basis, rows, out, s)
            });
        }
        hi = lo;
    }
}

/// Levels per pair of [`prepare`] stages.
const GROUP: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::synthetic::same_bits;

    fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
        crate::flow::synthetic::sine_texture(w, h, dx, dy, [0.31, 0.23, 0.11]).data
    }

    #[test]
    fn recovers_a_shift() {
        let (w, h) = (96, 80);
        let a = texture(w, h, 0.0, 0.0);
        let b = texture(w, h, 1.5, -0.75);
        for window in [Window::Box, Window::Gaussian] {
            let mut fb = Farneback::new(FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            })
            .unwrap();
            let flow = fb
                .compute(
                    GrayView::new(w, h, &a).unwrap(),
                    GrayView::new(w, h, &b).unwrap(),
                )
                .unwrap();
            let c = flow.get(w / 2, h / 2).unwrap();
            assert!(
                (c[0] - 1.5).abs() < 0.05 && (c[1] + 0.75).abs() < 0.05,
                "{c:?}"
            );
        }
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
        let small = vec![0u8; 31 * 40];
        let v = GrayView::new(31, 40, &small).unwrap();
        assert!(matches!(
            fb.compute(v, v),
            Err(FlowError::ImageTooSmall { .. })
        ));
        let a = vec![0u8; 40 * 40];
        let b = vec![0u8; 41 * 40];
        assert!(matches!(
            fb.compute(
                GrayView::new(40, 40, &a).unwrap(),
                GrayView::new(41, 40, &b).unwrap()
            ),
            Err(FlowError::SizeMismatch { .. })
        ));
        for bad in [
            FarnebackParams {
                pyr_scale: 1.0,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                pyr_scale: 0.0,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                pyr_scale: f64::NAN,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                winsize: 1,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                iterations: 0,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                poly_n: 0,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                poly_sigma: f64::INFINITY,
                ..FarnebackParams::PAPER
            },
            FarnebackParams {
                poly_sigma: 1e-3,
                ..FarnebackParams::PAPER
            },
        ] {
            let e = Farneback::new(bad).unwrap_err();
            assert!(matches!(e, FlowError::InvalidParameter { .. }), "{e}");
        }
        let mut init = Farneback::new(FarnebackParams {
            use_initial_flow: true,
            ..FarnebackParams::PAPER
        })
        .unwrap();
        let v = GrayView::new(40, 40, &a).unwrap();
        let mut f = FlowField::new(10, 10);
        assert!(matches!(
            init.calc(v, v, &mut f),
            Err(FlowError::InitialFlowSize { .. })
        ));
    }

    #[test]
    fn simd_paths_are_bit_identical() {
        use super::super::simd;
        let (w, h) = (130, 97);
        let a = texture(w, h, 0.0, 0.0);
        let b = texture(w, h, 2.2, 1.1);
        let (va, vb) = (
            GrayView::new(w, h, &a).unwrap(),
            GrayView::new(w, h, &b).unwrap(),
        );
        for window in [Window::Box, Window::Gaussian] {
            let p = FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            };
            let _guard = simd::FORCE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
            let builds: Vec<(u8, FlowField)> = simd::available()
                .into_iter()
                .map(|l| {
                    simd::force(l);
                    (l, Farneback::new(p).unwrap().compute(va, vb).unwrap())
                })
                .collect();
            simd::force(0);
            let portable = &builds[0].1;
            for (l, wide) in &builds[1..] {
                assert!(
                    same_bits(wide.data(), portable.data()),
                    "{window:?}: level {l} differs from the portable build"
                );
            }
        }
    }

    /// In a stream (each call's first frame is the previous call's second one) the first
    /// frame's expansions are reused; the flow is bit for bit that of a fresh estimator.
    #[test]
    fn stream_reuse_is_bit_identical() {
        let (w, h) = (130, 97);
        let frames: Vec<Vec<u8>> = (0..4)
            .map(|i| texture(w, h, 0.7 * i as f64, -0.4 * i as f64))
            .collect();
        let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
        for window in [Window::Box, Window::Gaussian] {
            let p = FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            };
            let mut stream = Farneback::new(p).unwrap();
            let mut flow = FlowField::default();
            // 0→1, 1→2 (reuse), 2→3 (reuse), 1→0 (no reuse), 0→1 (reuse).
            for (a, b) in [(0, 1), (1, 2), (2, 3), (1, 0), (0, 1)] {
                stream.calc(view(a), view(b), &mut flow).unwrap();
                let fresh = Farneback::new(p)
                    .unwrap()
                    .compute(view(a), view(b))
                    .unwrap();
                assert!(same_bits(flow.data(), fresh.data()), "{window:?} {a}→{b}");
            }
        }
    }

    #[test]
    fn initial_flow_is_used() {
        let (w, h) = (96, 80);
        let a = texture(w, h, 0.0, 0.0);
        let b = texture(w, h, 6.0, 0.0);
        let (va, vb) = (
            GrayView::new(w, h, &a).unwrap(),
            GrayView::new(w, h, &b).unwrap(),
        );
        // One level only: a 6-px shift is beyond reach without a good start.
        let p = FarnebackParams {
            levels: 0,
            ..FarnebackParams::PAPER
        };
        let cold = Farneback::new(p).unwrap().compute(va, vb).unwrap();
        let mut warm = Farneback::new(FarnebackParams {
            use_initial_flow: true,
            ..p
        })
        .unwrap();
        let mut f = FlowField::from_data(w, h, [5.5f32, 0.0].repeat(w * h)).unwrap();
        warm.calc(va, vb, &mut f).unwrap();
        let (c, wm) = (cold.get(48, 40).unwrap(), f.get(48, 40).unwrap());
        assert!((wm[0] - 6.0).abs() < 0.1, "warm {wm:?}");
        assert!(
            (c[0] - 6.0).abs() > (wm[0] - 6.0).abs(),
            "cold {c:?} warm {wm:?}"
        );
        // With a pyramid the initial flow is area-resampled to the coarsest level.
        let mut warm = Farneback::new(FarnebackParams {
            use_initial_flow: true,
            ..FarnebackParams::PAPER
        })
        .unwrap();
        let mut f = FlowField::from_data(w, h, [5.5f32, 0.0].repeat(w * h)).unwrap();
        warm.calc(va, vb, &mut f).unwrap();
        let wm = f.get(48, 40).unwrap();
        assert!((wm[0] - 6.0).abs() < 0.1, "warm pyramid {wm:?}");
    }
}
