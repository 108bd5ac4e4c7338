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

use super::bands::Scratch;
use super::error::invalid;
use super::poly_exp::{PolyBasis, CHANNELS};
use super::pyramid::{area_taps, level_scratch_len, plan_levels, AreaTap, Level, MIN_SIDE};
use super::region::{plan, LevelPlan, Region};
use super::solver;
use super::team::with_team;
use super::window::WindowKernel;
use super::{FlowError, FlowField, GrayView};
use levels::run;

mod levels;
mod params;

#[cfg(test)]
mod tests;

pub use params::{FarnebackParams, Window};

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
