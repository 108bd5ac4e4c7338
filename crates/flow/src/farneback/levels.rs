//! The level driver: one call's levels, coarse to fine, on the team.

use super::{FarnebackParams, Workspace};
use crate::bands::{par_bands, Part, Scratch, MAX_BANDS};
use crate::poly_exp::{expand_band, PolyBasis, CHANNELS};
use crate::pyramid::{area_resize_flow, build_band, upsample_flow, AreaTap, Level};
use crate::region::{whole_blocks, LevelPlan, Region};
use crate::solver::{solve_level, FirstExpansion, LevelInputs};
use crate::team::Team;
use crate::window::WindowKernel;
use crate::{FlowField, GrayView};
use std::sync::atomic::{AtomicBool, Ordering};

/// One call on the team, for the levels from `ws.finest` up; `out` has the size of the window
/// planned in `ws`; `tap` is the plan index and region of the level tap. Returns whether the
/// call had to be redone with whole second-frame expansions.
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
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
pub(super) fn groups(n: usize) -> impl Iterator<Item = (usize, usize)> {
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
