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
//! [`Farneback::calc_window`] computes the flow of a window of the frame only (eq. 9 and the
//! OKR's slip read the centred half): steps 2–3 then run, at every level, only over the
//! pixels the window depends on ([`super::Region`]); at 640×480 that is a third of the finest
//! level and 2.5× less time for the centred window. [`Farneback::calc_window_at`] stops at a
//! coarser level (the half-resolution flow for the OKR's slip, without the finest level's
//! cost), and [`Farneback::set_level_tap`] keeps such a level's flow from a full-resolution
//! call (the simulation's eq. 9 flow gives the slip this way, for free).
//!
//! Every stage is row-parallel over bands with preallocated scratch, run by a team of the
//! rayon pool's threads that stays awake for the whole call ([`super::team`]): a stage is
//! often only a few hundred µs, shorter than waking a sleeping worker on a virtual machine.
//! The field is the same for every run with the same thread count
//! ([`Farneback::set_max_threads`]) and window; between thread counts or windows it differs in
//! the last bits only (each band of the solve starts the box window's running sums afresh,
//! ~10⁻⁷ px: 1 and 2 threads give centre flows 3.3678021 and 3.3678024 px).

use super::bands::{par_bands, Part, Scratch, MAX_BANDS};
use super::error::invalid;
use super::poly_exp::{expand_band, PolyBasis, CHANNELS};
use super::pyramid::{
    area_resize_flow, area_taps, build_band, level_scratch_len, plan_levels, upsample_flow,
    AreaTap, Level, MIN_SIDE,
};
use super::region::{plan, whole_blocks, LevelPlan, Region};
use super::solver::{self, solve_level, FirstExpansion, LevelInputs};
use super::team::{with_team, Team};
use super::window::WindowKernel;
use super::{FlowError, FlowField, GrayView};
use std::sync::atomic::{AtomicBool, Ordering};

/// The averaging window of the solve (OpenCV's `OPTFLOW_FARNEBACK_GAUSSIAN` flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Window {
    /// A winsize × winsize box (flags = 0).
    #[default]
    Box,
    /// A Gaussian of σ = 0.3·(winsize/2) over the same support (`OPTFLOW_FARNEBACK_GAUSSIAN`).
    Gaussian,
}

/// The parameters of `cv::calcOpticalFlowFarneback`, with the same names and meanings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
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
/// use gazestab_flow::{Farneback, FarnebackParams, FlowField, GrayView};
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
    completed: u64,
    max_threads: usize,
    /// The level and region whose flow every call also keeps ([`Farneback::set_level_tap`]).
    tap: Option<(usize, Region)>,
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
    /// Where `r1` holds the expansion, per level.
    r1_done: Vec<Region>,
    /// The window of `plans` and `complete`, and the plans themselves: for the window, and for
    /// the window with whole second-frame expansions (the fallback).
    window: Region,
    plans: Vec<LevelPlan>,
    complete: Vec<LevelPlan>,
    init: Vec<f32>,
    coarse: Vec<f32>,
    scratch: Vec<Scratch>,
    area_x: Vec<AreaTap>,
    area_y: Vec<AreaTap>,
    area_row: Vec<f32>,
    /// The finest level of `plans` (0, or that of [`Farneback::calc_window_at`]).
    finest: usize,
    /// The tapped level's flow of the last call ([`Farneback::set_level_tap`]), valid when
    /// `tap_ok`.
    tap_field: FlowField,
    tap_ok: bool,
    /// Whether the last call succeeded (its level images are those of its second frame).
    last_ok: bool,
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
            completed: 0,
            max_threads: usize::MAX,
            tap: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &FarnebackParams {
        &self.params
    }

    /// Runs every call on at most `n` threads (≥ 1; default: all of the rayon pool's). The
    /// field's last bits depend on the number of threads (see the module docs), so a fixed
    /// count makes results independent of the machine's core count; one thread is also the
    /// fastest choice inside a parallel batch whose other threads are busy anyway.
    pub fn set_max_threads(&mut self, n: usize) {
        self.max_threads = n.max(1);
        self.ws = None;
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
        self.forget_last();
        let (w, h) = check_pair(prev, next)?;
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
        self.calc_in(prev, next, 0, &Region::full(w, h), flow);
        Ok(())
    }

    /// The flow from `prev` to `next` at the pixels of `window` only, into `flow` (resized to
    /// the window: frame pixel (x, y) is field pixel (x − x₀, y − y₀)). Each value is the one
    /// [`Farneback::calc`] gives, up to the rounding of the box window's running sums (~10⁻⁷
    /// px), for a fraction of the work: the pyramid is computed only where the window depends on
    /// it (see [`super::Region`]). A call whose displaced samples leave the margin of the second
    /// frame's expansion is redone with whole expansions ([`Farneback::completed_calls`]).
    /// `use_initial_flow` is not supported here.
    ///
    /// ```
    /// use gazestab_flow::{Farneback, FarnebackParams, FlowField, GrayView, Region};
    /// let (w, h) = (96, 64);
    /// let a: Vec<u8> = (0..w * h).map(|i| ((i % w) * 5 + (i / w) * 3) as u8).collect();
    /// let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    /// let mut flow = FlowField::default();
    /// let view = GrayView::new(w, h, &a).unwrap();
    /// fb.calc_window(view, view, &Region::central(w, h), &mut flow).unwrap();
    /// assert_eq!((flow.width(), flow.height()), (w / 2, h / 2));
    /// ```
    pub fn calc_window(
        &mut self,
        prev: GrayView<'_>,
        next: GrayView<'_>,
        window: &Region,
        flow: &mut FlowField,
    ) -> Result<(), FlowError> {
        self.calc_window_at(prev, next, 0, window, flow)
    }

    /// The flow of pyramid level `level` (frames reduced by `pyr_scale^level`: half size at
    /// level 1 with the paper's parameters) at the pixels of `window` (pixels of that level),
    /// into `flow` (resized to the window): OpenCV's coarse-to-fine computation stopped after
    /// that level, i.e. the estimate from which the finer levels would start, for the cost of
    /// the coarser levels only. Level 0 is [`Farneback::calc_window`]. The levels are made from
    /// the full-resolution frames as OpenCV makes them (pre-blur, then bilinear resize), so
    /// the values are those the level has inside a full computation, up to the rounding of
    /// the box window's running sums (see [`Farneback::set_level_tap`]).
    ///
    /// ```
    /// use gazestab_flow::{Farneback, FarnebackParams, FlowField, GrayView, Region};
    /// let (w, h) = (128, 96);
    /// let a: Vec<u8> = (0..w * h).map(|i| ((i % w) * 5 + (i / w) * 3) as u8).collect();
    /// let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    /// let mut flow = FlowField::default();
    /// let view = GrayView::new(w, h, &a).unwrap();
    /// // The centred half window of level 1 (64 × 48).
    /// fb.calc_window_at(view, view, 1, &Region::central(w / 2, h / 2), &mut flow).unwrap();
    /// assert_eq!((flow.width(), flow.height()), (32, 24));
    /// ```
    pub fn calc_window_at(
        &mut self,
        prev: GrayView<'_>,
        next: GrayView<'_>,
        level: usize,
        window: &Region,
        flow: &mut FlowField,
    ) -> Result<(), FlowError> {
        self.forget_last();
        let (w, h) = check_pair(prev, next)?;
        if self.params.use_initial_flow {
            return Err(invalid(
                "use_initial_flow",
                true,
                "is not supported by calc_window (use calc)",
            ));
        }
        let (lw, lh) = self.level_size(w, h, level)?;
        if window.is_empty() || window.cols.end > lw || window.rows.end > lh {
            return Err(invalid(
                "window",
                format_args!(
                    "{:?} × {:?} (level {level} is {lw} × {lh})",
                    window.cols, window.rows
                ),
                "must be a non-empty part of the level",
            ));
        }
        if (flow.width(), flow.height()) != (window.width(), window.height()) {
            flow.resize(window.width(), window.height());
        }
        self.calc_in(prev, next, level, window, flow);
        Ok(())
    }

    /// A call begins: what the last one left (its level tap and level images) is no longer
    /// this call's, whether or not this one succeeds.
    fn forget_last(&mut self) {
        if let Some(ws) = self.ws.as_mut() {
            ws.tap_ok = false;
            ws.last_ok = false;
        }
    }

    /// The size of pyramid level `level` for `w × h` frames; an error if the pyramid of such
    /// frames has no such level (OpenCV stops early for small frames).
    pub fn level_size(
        &self,
        w: usize,
        h: usize,
        level: usize,
    ) -> Result<(usize, usize), FlowError> {
        // The workspace's levels when it serves this size (no allocation in a stream).
        let planned;
        let levels = match &self.ws {
            Some(ws) if (ws.width, ws.height) == (w, h) => &ws.levels,
            _ => {
                planned = plan_levels(w, h, self.params.pyr_scale, self.params.levels);
                &planned
            }
        };
        match levels.get(level) {
            Some(l) => Ok((l.width, l.height)),
            None => Err(invalid(
                "level",
                format_args!(
                    "{level} (the pyramid of {w} × {h} frames has levels 0 ..= {})",
                    levels.len() - 1
                ),
                "must be a level of the pyramid",
            )),
        }
    }

    /// Also keep, after every call, the flow of the coarser pyramid level `level` (≥ 1) over
    /// `region` (pixels of that level), the estimate from which the finer levels start: a
    /// half-resolution flow for free, e.g. for the OKR's slip ([`super::SlipEstimator::estimate_from`])
    /// while the full-resolution call serves eq. 9. `None` stops it. Read it with
    /// [`Farneback::level_tap`]. The values are those [`Farneback::calc_window_at`] gives for
    /// that level and region, up to the rounding of the box window's running sums (~10⁻⁷ px;
    /// bit for bit with the Gaussian window).
    pub fn set_level_tap(&mut self, tap: Option<(usize, Region)>) -> Result<(), FlowError> {
        if let Some((level, region)) = &tap {
            if *level == 0 || *level > self.params.levels as usize {
                return Err(invalid(
                    "level_tap",
                    format_args!("level {level} (levels = {})", self.params.levels),
                    "must be a coarser level, 1 ..= levels",
                ));
            }
            if region.is_empty() {
                return Err(invalid(
                    "level_tap",
                    format_args!("{:?} × {:?}", region.cols, region.rows),
                    "must be a non-empty region",
                ));
            }
        }
        self.tap = tap;
        if let Some(ws) = self.ws.as_mut() {
            ws.tap_ok = false;
        }
        Ok(())
    }

    /// The tapped level's flow over the tap's region from the last call
    /// ([`Farneback::set_level_tap`]): pixel (i, j) is the level's pixel (x₀ + i, y₀ + j).
    /// `None` without a tap, before the first call, after a call that failed, or when the last
    /// call did not compute the whole region at that level (it computes only what its window
    /// needs: the region must lie within the part of the level that the window depends on, as
    /// eq. 9's window at level 0 covers the centred half of level 1).
    pub fn level_tap(&self) -> Option<&FlowField> {
        self.ws
            .as_ref()
            .filter(|ws| ws.tap_ok)
            .map(|ws| &ws.tap_field)
    }

    /// Pyramid level `level` of the last call's second frame (`width × height` grey levels,
    /// row-major, as OpenCV's pre-blurred, resized level), if that call succeeded and computed
    /// the level.
    pub fn last_level_image(&self, level: usize) -> Option<(usize, usize, &[f32])> {
        let ws = self
            .ws
            .as_ref()
            .filter(|ws| ws.last_ok && level >= ws.finest)?;
        let lv = ws.levels.get(level)?;
        Some((
            lv.width,
            lv.height,
            &ws.img[1][level][..lv.width * lv.height],
        ))
    }

    /// Calls of [`Farneback::calc_window`] so far that had to be redone with the second frame's
    /// whole expansion (a displacement beyond the margin of its region; see
    /// [`super::Region`]).
    pub fn completed_calls(&self) -> u64 {
        self.completed
    }

    /// [`Farneback::calc`] or [`Farneback::calc_window`] on checked inputs; `flow` has the
    /// window's size.
    fn calc_in(
        &mut self,
        prev: GrayView<'_>,
        next: GrayView<'_>,
        finest: usize,
        window: &Region,
        flow: &mut FlowField,
    ) {
        let (w, h) = (prev.width(), prev.height());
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
                self.max_threads,
            ));
        }
        let ws = self.ws.as_mut().expect("workspace was just created");
        if ws.window != *window || ws.finest != finest || ws.plans.is_empty() {
            let (m, it) = (self.window.half(), self.params.iterations as usize);
            let levels = &ws.levels[finest..];
            plan(levels, window, m, it, false, &mut ws.plans);
            plan(levels, window, m, it, true, &mut ws.complete);
            ws.window = window.clone();
            if ws.finest != finest {
                // The expansions kept cover other levels' plans.
                ws.cached = false;
                ws.finest = finest;
            }
        }
        // The tap, as a level of this call's plans (`None` if it is not one of them).
        let tap = self.tap.as_ref().and_then(|(level, region)| {
            let k = level
                .checked_sub(finest)
                .filter(|&k| k > 0 && k < ws.plans.len())?;
            ws.plans[k].out.contains(region).then_some((k, region))
        });
        ws.tap_ok = false;
        if let Some((_, region)) = tap {
            if (ws.tap_field.width(), ws.tap_field.height()) != (region.width(), region.height()) {
                ws.tap_field.resize(region.width(), region.height());
            }
        }
        let (params, basis, kernel) = (&self.params, &self.basis, &self.window);
        // The parallel stages (12 with 4 levels) run on a team of the pool's threads kept
        // awake for the call (from outside the pool, the whole computation moves into it once).
        let threads = ws.scratch.len();
        let completed = with_team(threads, |team| {
            run(team, params, basis, kernel, ws, tap, (prev, next), flow)
        });
        self.completed += u64::from(completed);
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

/// The common size of two frames, checked.
fn check_pair(prev: GrayView<'_>, next: GrayView<'_>) -> Result<(usize, usize), FlowError> {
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
    Ok((w, h))
}

impl Workspace {
    fn new(
        w: usize,
        h: usize,
        p: &FarnebackParams,
        basis: &PolyBasis,
        window: &WindowKernel,
        max_threads: usize,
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
        let threads = rayon::current_num_threads().min(max_threads).max(1);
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
            r1_done: Vec::with_capacity(levels.len()),
            window: Region::default(),
            plans: Vec::with_capacity(levels.len()),
            complete: Vec::with_capacity(levels.len()),
            init: vec![0.0; 2 * n],
            coarse: vec![0.0; 2 * n],
            scratch: (0..threads)
                .map(|_| Scratch::new(nf, wd, nr).with_rows(solver::rows_len(window, basis, w)))
                .collect(),
            levels,
            area_x,
            area_y,
            area_row,
            finest: 0,
            tap_field: FlowField::default(),
            tap_ok: false,
            last_ok: false,
        }
    }
}

/// One call on the team, for the levels from `ws.finest` up; `out` has the size of the window
/// planned in `ws`; `tap` is the plan index and region of the level tap. Returns whether the
/// call had to be redone with whole second-frame expansions.
#[allow(clippy::too_many_arguments)]
fn run(
    team: &Team<'_>,
    p: &FarnebackParams,
    basis: &PolyBasis,
    window: &WindowKernel,
    ws: &mut Workspace,
    tap: Option<(usize, &Region)>,
    (prev, next): (GrayView<'_>, GrayView<'_>),
    out: &mut FlowField,
) -> bool {
    let width = ws.width;
    let f = ws.finest;
    // A stream: this call's first frame is the last call's second one, whose expansions are
    // still in `r1` (the same values recomputing them would give) wherever this call needs
    // them.
    let reuse = ws.cached
        && ws
            .r1_done
            .iter()
            .zip(&ws.plans)
            .all(|(done, plan)| done.contains(&plan.start))
        && (0..prev.height()).all(|y| prev.row(y) == &ws.last_next[y * width..(y + 1) * width]);
    ws.cached = false;
    if reuse {
        for (a, b) in ws.r0.iter_mut().zip(ws.r1.iter_mut()) {
            std::mem::swap(a, b);
        }
    }
    let levels = &ws.levels[f..];
    let [img0, img1] = &mut ws.img;
    images(
        team,
        levels,
        [prev, next],
        reuse,
        [&mut img0[f..], &mut img1[f..]],
        &mut ws.scratch,
    );
    let short = AtomicBool::new(false);
    let mut redone = false;
    for plans in [&ws.plans, &ws.complete] {
        expansions(
            team,
            levels,
            plans,
            &ws.img[1][f..],
            &mut ws.r1[f..],
            basis,
            &mut ws.scratch,
        );
        ws.r1_done.clear();
        ws.r1_done.extend(plans.iter().map(|p| p.r1.clone()));
        let first = if reuse {
            First::Stored(&ws.r0[f..])
        } else {
            First::Expand(&ws.img[0][f..])
        };
        let bufs = Buffers {
            init: &mut ws.init,
            coarse: &mut ws.coarse,
            scratch: &mut ws.scratch,
            area: (&ws.area_x, &ws.area_y, &mut ws.area_row),
        };
        let r1 = &ws.r1[f..];
        let tap = tap.map(|(k, region)| (k, region, &mut ws.tap_field));
        solve_levels(
            team, p, basis, window, levels, plans, first, r1, &short, bufs, tap, out,
        );
        if !short.load(Ordering::Relaxed) {
            break;
        }
        // A displaced sample left the second frame's computed expansion: again, with all of it.
        short.store(false, Ordering::Relaxed);
        redone = true;
    }
    ws.tap_ok = tap.is_some();
    ws.last_ok = true;
    for y in 0..next.height() {
        ws.last_next[y * width..(y + 1) * width].copy_from_slice(next.row(y));
    }
    ws.cached = true;
    redone
}

/// The first frame's expansions: kept from the last call, or made inside the solve.
#[derive(Clone, Copy)]
enum First<'a> {
    Stored(&'a [Vec<f32>]),
    Expand(&'a [Vec<f32>]),
}

/// Buffers the level loop writes.
struct Buffers<'a> {
    init: &'a mut [f32],
    coarse: &'a mut [f32],
    scratch: &'a mut [Scratch],
    area: (&'a [AreaTap], &'a [AreaTap], &'a mut [f32]),
}

/// The levels, coarse to fine: starting flow, then the iterations, for the regions of `plans`;
/// the window's flow into `out`.
#[allow(clippy::too_many_arguments)]
fn solve_levels(
    team: &Team<'_>,
    p: &FarnebackParams,
    basis: &PolyBasis,
    window: &WindowKernel,
    levels: &[Level],
    plans: &[LevelPlan],
    first: First<'_>,
    r1: &[Vec<f32>],
    short: &AtomicBool,
    bufs: Buffers<'_>,
    mut tap: Option<(usize, &Region, &mut FlowField)>,
    out: &mut FlowField,
) {
    let Buffers {
        init,
        coarse,
        scratch,
        area: (area_x, area_y, area_row),
    } = bufs;
    let top = levels.len() - 1;
    let (width, height) = (levels[0].width, levels[0].height);
    let whole = plans[0].out == Region::full(width, height);
    for k in (0..=top).rev() {
        let level = &levels[k];
        let plan = &plans[k];
        let (lw, lh) = (level.width, level.height);
        let n = lw * lh;
        let init = &mut init[..2 * n];
        // The starting flow of this level.
        if k < top {
            let cw = levels[k + 1].width;
            let gain = (1.0 / p.pyr_scale) as f32;
            let rows = plan.start.rows.clone();
            upsample_flow(team, coarse, cw, level, gain, rows, init, scratch);
        } else if !p.use_initial_flow {
            init.fill(0.0);
        } else if k > 0 {
            // OPTFLOW_USE_INITIAL_FLOW: area-resample the given flow to the coarsest level.
            let scale = level.scale as f32;
            area_resize_flow(out.data(), width, area_x, area_y, lw, scale, area_row, init);
        } else {
            init.copy_from_slice(out.data());
        }
        let len = CHANNELS * n;
        // The first frame's expansion is computed row by row inside the solve (or kept from
        // the last call in a stream).
        let inputs = LevelInputs {
            w: lw,
            h: lh,
            r0: match first {
                First::Stored(r0) => FirstExpansion::Stored(&r0[k][..len]),
                First::Expand(img) => FirstExpansion::Expand {
                    img: &img[k][..n],
                    basis,
                },
            },
            r1: &r1[k][..len],
            border_x: &level.border_x,
            r1_region: &plan.r1,
            r1_short: short,
        };
        // The finest level of a whole-frame call writes the output directly.
        let dst = if k == 0 && whole {
            out.data_mut()
        } else {
            &mut coarse[..2 * n]
        };
        let it = p.iterations as usize;
        solve_level(team, window, it, &inputs, init, dst, scratch, &plan.out);
        if let Some((_, region, field)) = tap.as_mut().filter(|t| t.0 == k) {
            copy_region(dst, lw, region, field.data_mut());
        }
    }
    if !whole {
        copy_region(coarse, width, &plans[0].out, out.data_mut());
    }
}

/// The flow of `region` of a `w`-wide level's field `src` (interleaved u, v) into `dst`
/// (the region's size).
fn copy_region(src: &[f32], w: usize, region: &Region, dst: &mut [f32]) {
    let rw = region.width();
    for (i, y) in region.rows.clone().enumerate() {
        let row = &src[2 * (y * w + region.cols.start)..2 * (y * w + region.cols.end)];
        dst[2 * i * rw..2 * (i + 1) * rw].copy_from_slice(row);
    }
}

/// Every level of both frames (of the second only in a stream, whose first frame's expansions
/// are kept), as stages of many bands (so that no thread waits long for another, and a helper
/// that joins late finds work), coarse levels first: their bands are the longest. (More than
/// [`GROUP`] levels take several stages.)
fn images(
    team: &Team<'_>,
    levels: &[Level],
    frames: [GrayView<'_>; 2],
    reuse: bool,
    mut img: [&mut [Vec<f32>]; 2],
    scratch: &mut [Scratch],
) {
    let first_frame = usize::from(reuse);
    let threads = team.threads();
    for (lo, hi) in groups(levels.len()) {
        let count = hi - lo;
        let mut parts: [Part<'_, f32>; 2 * GROUP] = std::array::from_fn(|_| Part::empty());
        let mut which = [(0usize, 0usize); 2 * GROUP];
        let mut np = 0;
        let max_bands = threads.min(MAX_BANDS / (2 * count)).max(1);
        let [img0, img1] = &mut img;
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
}

/// The levels `0..n` in groups of at most [`GROUP`], `(lo, hi)` for levels `lo..hi`, the
/// coarsest group first (one stage each).
fn groups(n: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n.div_ceil(GROUP)).map(move |g| {
        let hi = n - g * GROUP;
        (hi.saturating_sub(GROUP), hi)
    })
}

/// The second frame's expansion of every level over the regions `plans[k].r1`, as stages of
/// many bands, coarse levels first.
fn expansions(
    team: &Team<'_>,
    levels: &[Level],
    plans: &[LevelPlan],
    img1: &[Vec<f32>],
    r1: &mut [Vec<f32>],
    basis: &PolyBasis,
    scratch: &mut [Scratch],
) {
    let threads = team.threads();
    for (lo, hi) in groups(levels.len()) {
        let count = hi - lo;
        let mut parts: [Part<'_, f32>; 2 * GROUP] = std::array::from_fn(|_| Part::empty());
        let mut which = [0usize; 2 * GROUP];
        let mut np = 0;
        let max_bands = (4 * threads).min(MAX_BANDS / count).max(1);
        for (k, r) in r1.iter_mut().enumerate().take(hi).skip(lo).rev() {
            let lv = &levels[k];
            let rows = &plans[k].r1.rows;
            let len = CHANNELS * lv.width;
            parts[np] = Part {
                out: &mut r[len * rows.start..len * rows.end],
                row_len: len,
                rows: rows.len(),
                min_rows: 8,
                max_bands,
            };
            which[np] = k;
            np += 1;
        }
        par_bands(team, &mut parts[..np], scratch, |p, rows, out, s| {
            let k = which[p];
            let (lv, region) = (&levels[k], &plans[k].r1);
            let src = &img1[k][..lv.width * lv.height];
            let y0 = region.rows.start;
            let rows = rows.start + y0..rows.end + y0;
            let cols = whole_blocks(&region.cols, lv.width);
            expand_band(src, lv.width, lv.height, basis, rows, cols, out, s)
        });
    }
}

/// Levels per pair of [`prepare`] stages.
const GROUP: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::same_bits;

    fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
        crate::synthetic::sine_texture(w, h, dx, dy, [0.31, 0.23, 0.11]).data
    }

    /// Four frames of the texture moving by `step` px a frame.
    fn moving(w: usize, h: usize, (dx, dy): (f64, f64)) -> Vec<Vec<u8>> {
        (0..4)
            .map(|i| texture(w, h, dx * i as f64, dy * i as f64))
            .collect()
    }

    #[test]
    fn levels_go_in_groups_coarse_first() {
        assert_eq!(groups(4).collect::<Vec<_>>(), [(0, 4)]);
        assert_eq!(groups(20).collect::<Vec<_>>(), [(4, 20), (0, 4)]);
        assert_eq!(groups(32).collect::<Vec<_>>(), [(16, 32), (0, 16)]);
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
        let frames = moving(w, h, (0.7, -0.4));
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

    /// The flow of a window equals the whole field's there (up to the rounding of the box
    /// window's running sums), in a stream too, for windows anywhere in the frame.
    #[test]
    fn a_window_has_the_whole_fields_values() {
        let (w, h) = (150, 110);
        let frames = moving(w, h, (1.3, -0.6));
        let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
        let windows = [
            Region::central(w, h),
            Region {
                cols: 0..20,
                rows: 0..15,
            },
            Region {
                cols: 140..150,
                rows: 50..110,
            },
            Region {
                cols: 75..76,
                rows: 3..4,
            },
            Region::full(w, h),
        ];
        for window in [Window::Box, Window::Gaussian] {
            let p = FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            };
            for r in &windows {
                let mut stream = Farneback::new(p).unwrap();
                let mut part = FlowField::default();
                for (a, b) in [(0, 1), (1, 2), (2, 3), (1, 0)] {
                    stream.calc_window(view(a), view(b), r, &mut part).unwrap();
                    let whole = Farneback::new(p)
                        .unwrap()
                        .compute(view(a), view(b))
                        .unwrap();
                    assert_eq!((part.width(), part.height()), (r.width(), r.height()));
                    for (j, y) in r.rows.clone().enumerate() {
                        for (i, x) in r.cols.clone().enumerate() {
                            let (got, want) = (part.get(i, j).unwrap(), whole.get(x, y).unwrap());
                            for c in 0..2 {
                                assert!(
                                    (got[c] - want[c]).abs() <= 1e-5,
                                    "{window:?} {r:?} {a}→{b} ({x}, {y}): {got:?} vs {want:?}"
                                );
                            }
                        }
                    }
                }
                assert_eq!(stream.completed_calls(), 0, "{r:?}");
            }
        }
    }

    /// A coarser level's flow, computed alone (`calc_window_at`) or kept from a finer call
    /// (`set_level_tap`), is the same: bit for bit with the Gaussian window, up to the running
    /// sums' rounding with the box; a tap outside what the finer call computes is absent.
    #[test]
    fn a_level_tap_has_the_coarser_calls_values() {
        let (w, h) = (160, 120);
        let frames = moving(w, h, (2.3, -1.1));
        let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
        let half = Region::central(w / 2, h / 2);
        for window in [Window::Box, Window::Gaussian] {
            let p = FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            };
            let mut fine = Farneback::new(p).unwrap();
            fine.set_max_threads(1);
            fine.set_level_tap(Some((1, half.clone()))).unwrap();
            let mut alone = Farneback::new(p).unwrap();
            alone.set_max_threads(1);
            let (mut out, mut coarse) = (FlowField::default(), FlowField::default());
            assert!(fine.level_tap().is_none());
            for (a, b) in [(0, 1), (1, 2), (2, 3), (1, 0)] {
                fine.calc_window(view(a), view(b), &Region::central(w, h), &mut out)
                    .unwrap();
                alone
                    .calc_window_at(view(a), view(b), 1, &half, &mut coarse)
                    .unwrap();
                let tap = fine.level_tap().expect("the tap is inside the cone");
                assert_eq!((tap.width(), tap.height()), (half.width(), half.height()));
                for (t, c) in tap.data().iter().zip(coarse.data()) {
                    match window {
                        Window::Gaussian => assert_eq!(t.to_bits(), c.to_bits()),
                        Window::Box => assert!((t - c).abs() <= 1e-5, "{t} vs {c}"),
                    }
                }
                // The level image: the second frame's, at half size.
                let (lw, lh, img) = fine.last_level_image(1).unwrap();
                assert_eq!((lw, lh, img.len()), (w / 2, h / 2, w * h / 4));
                assert_eq!(alone.last_level_image(1).unwrap().2, img);
            }
            // The last pair, 1 → 0, at half resolution: 2.3 px / 2 to the left, 1.1 / 2 down.
            let c = coarse.get(half.width() / 2, half.height() / 2).unwrap();
            assert!(
                (c[0] + 1.15).abs() < 0.1 && (c[1] - 0.55).abs() < 0.1,
                "{c:?}"
            );
            // Level 0 is not computed by a level-1 call.
            assert!(alone.last_level_image(0).is_none());
            // The whole of level 1 is beyond a small window's cone: no tap.
            fine.set_level_tap(Some((1, Region::full(w / 2, h / 2))))
                .unwrap();
            let small = Region {
                cols: 70..90,
                rows: 50..70,
            };
            fine.calc_window(view(0), view(1), &small, &mut out)
                .unwrap();
            assert!(fine.level_tap().is_none());
        }
        // A failed call leaves neither the last tap nor the last level images.
        let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
        fb.set_level_tap(Some((1, half.clone()))).unwrap();
        let mut out = FlowField::default();
        fb.calc_window(view(0), view(1), &Region::central(w, h), &mut out)
            .unwrap();
        assert!(fb.level_tap().is_some() && fb.last_level_image(1).is_some());
        let small = GrayView::new(8, 8, &frames[0][..64]).unwrap();
        assert!(fb.calc_window(small, small, &half, &mut out).is_err());
        assert!(fb.level_tap().is_none() && fb.last_level_image(1).is_none());
        let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
        assert!(fb.set_level_tap(Some((0, half.clone()))).is_err());
        assert!(fb.set_level_tap(Some((4, half.clone()))).is_err());
        let v = view(0);
        assert!(fb
            .calc_window_at(v, v, 9, &half, &mut FlowField::default())
            .is_err());
        let beyond = Region {
            cols: 0..w / 2 + 1,
            rows: 0..4,
        };
        assert!(fb
            .calc_window_at(v, v, 1, &beyond, &mut FlowField::default())
            .is_err());
    }

    /// A displacement beyond the margin of the second frame's expansion makes the call use the
    /// whole expansion: the values stay those of the whole field.
    #[test]
    fn a_large_motion_completes_the_expansion() {
        // 40 px: within reach of a four-level pyramid, beyond the 20-px margin at 640×480.
        let (w, h) = (640, 480);
        // Value noise of 48-px and 5-px cells (smoothly interpolated random values), moved by
        // 40 px.
        let mut rnd = crate::synthetic::noise(4);
        let mut octave = |cell: usize| {
            let (gw, gh) = ((w + 40) / cell + 3, h / cell + 3);
            let grid: Vec<f64> = (0..gw * gh).map(|_| rnd() as f64).collect();
            move |x: f64, y: f64| {
                let (fx, fy) = (x / cell as f64, y / cell as f64);
                let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
                let s = |t: f64| t * t * (3.0 - 2.0 * t);
                let (tx, ty) = (s(fx - ix as f64), s(fy - iy as f64));
                let g = |i: usize, j: usize| grid[j * gw + i];
                let top = g(ix, iy) * (1.0 - tx) + g(ix + 1, iy) * tx;
                let bottom = g(ix, iy + 1) * (1.0 - tx) + g(ix + 1, iy + 1) * tx;
                top * (1.0 - ty) + bottom * ty
            }
        };
        let (coarse, fine) = (octave(48), octave(5));
        let frame = |dx: f64| -> Vec<u8> {
            (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as f64 + 40.0 - dx, (i / w) as f64);
                    let v = 128.0 + 70.0 * coarse(x, y) + 40.0 * fine(x, y);
                    v.round().clamp(0.0, 255.0) as u8
                })
                .collect()
        };
        let (a, b) = (frame(0.0), frame(40.0));
        let (va, vb) = (
            GrayView::new(w, h, &a).unwrap(),
            GrayView::new(w, h, &b).unwrap(),
        );
        let p = FarnebackParams::PAPER;
        let r = Region::central(w, h);
        let mut fb = Farneback::new(p).unwrap();
        let mut part = FlowField::default();
        fb.calc_window(va, vb, &r, &mut part).unwrap();
        let whole = Farneback::new(p).unwrap().compute(va, vb).unwrap();
        let c = whole.get(w / 2, h / 2).unwrap();
        assert!((c[0] - 40.0).abs() < 2.0, "{c:?}");
        assert_eq!(fb.completed_calls(), 1);
        for (j, y) in r.rows.clone().enumerate() {
            for (i, x) in r.cols.clone().enumerate() {
                let (got, want) = (part.get(i, j).unwrap(), whole.get(x, y).unwrap());
                assert!((got[0] - want[0]).abs() <= 1e-4 && (got[1] - want[1]).abs() <= 1e-4);
            }
        }
        // A small motion afterwards needs no completion.
        fb.calc_window(va, va, &r, &mut part).unwrap();
        assert_eq!(fb.completed_calls(), 1);
    }

    #[test]
    fn a_bad_window_is_an_error() {
        let (w, h) = (64, 48);
        let a = texture(w, h, 0.0, 0.0);
        let v = GrayView::new(w, h, &a).unwrap();
        let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
        let mut f = FlowField::default();
        for r in [
            Region {
                cols: 10..10,
                rows: 0..5,
            },
            Region {
                cols: 0..65,
                rows: 0..5,
            },
            Region {
                cols: 0..5,
                rows: 40..49,
            },
        ] {
            let e = fb.calc_window(v, v, &r, &mut f).unwrap_err();
            assert!(e.to_string().contains("window"), "{e}");
        }
        let mut init = Farneback::new(FarnebackParams {
            use_initial_flow: true,
            ..FarnebackParams::PAPER
        })
        .unwrap();
        let e = init
            .calc_window(v, v, &Region::central(w, h), &mut f)
            .unwrap_err();
        assert!(e.to_string().contains("use_initial_flow"), "{e}");
    }
}
