//! The iterations of one pyramid level, run as a row pipeline over bands.
//!
//! OpenCV alternates, over the whole level, "window-average the matrices and solve for the
//! flow" and "recompute the matrices from the new flow". Each row of iteration i needs only
//! rows y − m ..= y + m of iteration i − 1's matrices, so a band of rows can run all
//! iterations as a wavefront: stage 0 computes the matrices of the starting flow, stage i
//! solves iteration i (and, before the last, recomputes that row's matrices), each stage a few
//! rows behind the one before. The matrices live in ring buffers of 2m + 3 rows per stage, so
//! they never leave the cache; the second frame's expansion is read from memory once per level
//! instead of once per iteration, and the first frame's is made row by row as stage 0 reaches
//! each row, into a ring of [`first_rows`] rows ([`FirstExpansion::Expand`]; in a video stream
//! it is the expansion the previous call stored, [`FirstExpansion::Stored`]). Every row is
//! computed by the same arithmetic as in the level-wide order, so the result is OpenCV's.
//!
//! A band of rows [y₀, y₁) recomputes a halo of (stages − s)·m rows on each side at stage s; at
//! most [`MAX_STAGES`] iterations share one pipeline (more run as successive passes, each
//! starting from the previous flow, exactly as OpenCV continues). For a region of the level
//! (a windowed call, [`super::Region`]) the columns shrink the same way: stage s computes the
//! region's columns ± (stages − s)·m.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

use super::bands::Scratch;
use super::matrices::{update_row, RowInputs, M_CHANNELS};
use super::poly_exp::{expand_row, PolyBasis, CHANNELS};
use super::pyramid::border_weight;
use super::region::{cells_inside, grow, whole_blocks, Region};
use super::team::Team;
use super::window::{box_row, gauss_len, gauss_solve, planes_len, vsum_len, WindowKernel};

/// Most iterations run in one pipeline.
pub(crate) const MAX_STAGES: usize = 4;

/// Rows in each stage's ring of matrix rows (the consumer may still subtract row p − m − 1
/// while the producer writes row p + m + 1).
fn ring_rows(m: usize) -> usize {
    2 * m + 3
}

/// Where the first frame's expansion comes from.
#[derive(Clone, Copy)]
pub(crate) enum FirstExpansion<'a> {
    /// Stored for the whole level (row-planar), e.g. the last call's second frame in a stream.
    Stored(&'a [f32]),
    /// Expanded row by row inside the pipeline from the level image (`w × h`), into a ring
    /// of [`first_rows`] rows per band: never written to memory as a whole.
    Expand {
        img: &'a [f32],
        basis: &'a PolyBasis,
    },
}

/// The inputs of a level that every band reads.
pub(crate) struct LevelInputs<'a> {
    /// Level width (px).
    pub w: usize,
    /// Level height (px).
    pub h: usize,
    /// Expansion of the first frame.
    pub r0: FirstExpansion<'a>,
    /// Expansion of the second frame (row-planar), sampled at displaced positions.
    pub r1: &'a [f32],
    /// Border weights per column.
    pub border_x: &'a [f32],
    /// Where `r1` holds the expansion (the whole level, or the region of a windowed call).
    pub r1_region: &'a Region,
    /// Set when a displaced sample falls outside `r1_region` (the call must then be redone
    /// with the whole expansion).
    pub r1_short: &'a AtomicBool,
}

/// Rows in a band's ring of first-frame expansion rows: stage 0 expands row y when it first
/// needs it, and the stages that also update the matrices (1 ..= stages − 1) trail it by at
/// most m + 2 rows each (a stage can run at most m + 2 rows ahead of the next one before its
/// output ring is full).
pub(crate) fn first_rows(m: usize) -> usize {
    MAX_STAGES * (m + 2) + 2
}

/// f32 values of [`Scratch::rows`] for one band at width `w` (ring of first-frame rows plus
/// the expansion's scratch).
pub(crate) fn rows_len(window: &WindowKernel, basis: &PolyBasis, w: usize) -> usize {
    first_rows(window.half()) * CHANNELS * w + basis.scratch_len(w)
}

/// Scratch sizes (f32 ring, f32 other, f64) for one band at width `w`.
pub(crate) fn scratch_len(window: &WindowKernel, w: usize) -> (usize, usize, usize) {
    let m = window.half();
    let ring = MAX_STAGES * ring_rows(m) * M_CHANNELS * w;
    let f = gauss_len(window, w) + 2 * w;
    let d = MAX_STAGES * vsum_len(window, w) + planes_len(window, w);
    (ring, f, d)
}

/// Runs `iterations` iterations of the level for the pixels of `region`: `init` is the
/// starting flow, needed over `region` grown by iterations·m (overwritten there when more than
/// [`MAX_STAGES`] iterations need several passes), `out` (the level's `2 w h` values) receives
/// the result in `region` (and the earlier passes' around it); both keep the level's layout,
/// and their values beyond are left as they are.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_level(
    team: &Team<'_>,
    window: &WindowKernel,
    iterations: usize,
    inp: &LevelInputs<'_>,
    init: &mut [f32],
    out: &mut [f32],
    pool: &mut [Scratch],
    region: &Region,
) {
    let (w, h) = (inp.w, inp.h);
    let m = window.half();
    let mut done = 0;
    while done < iterations {
        let stages = (iterations - done).min(MAX_STAGES);
        // This pass's output: what the remaining passes read.
        let pass = region.grow((iterations - done - stages) * m, w, h);
        let (y0, y1) = (pass.rows.start, pass.rows.end);
        let src = &*init;
        // One band per thread: every extra band boundary recomputes (stages − s)·m halo rows
        // on each side at every stage s (~12 % more matrix updates at 640×480 with four bands
        // on two threads than with two).
        let bands = team.threads().min(y1 - y0).max(1);
        super::bands::par_rows(
            team,
            &mut out[2 * w * y0..2 * w * y1],
            2 * w,
            y1 - y0,
            pool,
            (y1 - y0).div_ceil(bands),
            |rows, dst, s| {
                let rows = rows.start + y0..rows.end + y0;
                band(window, stages, inp, src, rows, pass.cols.clone(), dst, s)
            },
        );
        done += stages;
        if done < iterations {
            init[2 * w * y0..2 * w * y1].copy_from_slice(&out[2 * w * y0..2 * w * y1]);
        }
    }
}

/// Rows of stage `s` (0 ..= stages) for the band `rows`.
fn stage_rows(rows: &Range<usize>, s: usize, stages: usize, m: usize, h: usize) -> Range<usize> {
    let halo = (stages - s) * m;
    rows.start.saturating_sub(halo)..(rows.end + halo).min(h)
}

/// One band of a pass: output rows `rows`, columns `cols` (into `dst`, the band's rows).
#[allow(clippy::too_many_arguments)]
fn band(
    window: &WindowKernel,
    stages: usize,
    inp: &LevelInputs<'_>,
    src: &[f32],
    rows: Range<usize>,
    cols: Range<usize>,
    dst: &mut [f32],
    s: &mut Scratch,
) {
    let (w, h) = (inp.w, inp.h);
    let m = window.half();
    let cap = ring_rows(m);
    let row_len = M_CHANNELS * w;
    let ring_len = cap * row_len;
    let ranges: [Range<usize>; MAX_STAGES + 1] = std::array::from_fn(|i| {
        if i <= stages {
            stage_rows(&rows, i, stages, m, h)
        } else {
            0..0
        }
    });
    // Stage s computes the columns `cols` ± (stages − s)·m, as it does the rows.
    let xs: [Range<usize>; MAX_STAGES + 1] =
        std::array::from_fn(|i| grow(&cols, stages.saturating_sub(i) * m, w));
    let mut next: [usize; MAX_STAGES + 1] = std::array::from_fn(|i| ranges[i].start);
    // Reports a displaced sample outside the second frame's computed expansion.
    let check = |cells| {
        if !cells_inside(cells, inp.r1_region) {
            inp.r1_short.store(true, Ordering::Relaxed);
        }
    };
    let Scratch {
        f,
        d,
        ring,
        rows: r0rows,
        ..
    } = s;
    let r0cap = first_rows(m);
    let r0len = CHANNELS * w;
    let (r0ring, r0scratch) = r0rows.split_at_mut(match inp.r0 {
        FirstExpansion::Stored(_) => 0,
        FirstExpansion::Expand { .. } => r0cap * r0len,
    });
    let (gtmp, frow) = f.split_at_mut(gauss_len(window, w));
    let frow = &mut frow[..2 * w];
    let vlen = vsum_len(window, w);
    let (vsums, planes) = d.split_at_mut(MAX_STAGES * vlen);
    let clamp = |r: i64| r.clamp(0, h as i64 - 1) as usize;
    loop {
        let mut progressed = false;
        for st in 0..=stages {
            let y = next[st];
            if y >= ranges[st].end {
                continue;
            }
            // Inputs ready: the previous stage has produced rows up to y + m.
            if st > 0 && next[st - 1] <= (y + m).min(h - 1) {
                continue;
            }
            // Output slot free: the row it replaces is no longer needed by the next stage.
            if st < stages && y >= cap {
                let c = st + 1;
                let needed_from = if next[c] >= ranges[c].end {
                    usize::MAX
                } else {
                    clamp(next[c] as i64 - m as i64 - 1)
                };
                if y - cap >= needed_from {
                    continue;
                }
            }
            // Stage st reads ring st − 1 and (before the last stage) writes ring st.
            let (before, after) = ring.split_at_mut(st * ring_len);
            let slot = (y % cap) * row_len;
            let out_ring = &mut after[..if st < stages { ring_len } else { 0 }];
            if st == 0 {
                if let FirstExpansion::Expand { img, basis } = inp.r0 {
                    let o = (y % r0cap) * r0len;
                    let r0ring = &mut r0ring[o..o + r0len];
                    expand_row(
                        img,
                        w,
                        h,
                        y,
                        whole_blocks(&xs[0], w),
                        basis,
                        r0scratch,
                        r0ring,
                    );
                }
                let r0 = first_row(inp, r0ring, r0cap, y);
                let flow = &src[2 * y * w..2 * (y + 1) * w];
                check(update_row(
                    &row_inputs(inp, y, &xs[0], r0, flow),
                    &mut out_ring[slot..slot + row_len],
                ));
            } else {
                let in_ring = &before[(st - 1) * ring_len..st * ring_len];
                let get = |r: usize| -> &[f32] {
                    let o = (r % cap) * row_len;
                    &in_ring[o..o + row_len]
                };
                let flow: &mut [f32] = if st == stages {
                    &mut dst[2 * (y - rows.start) * w..2 * (y - rows.start + 1) * w]
                } else {
                    &mut *frow
                };
                match window {
                    WindowKernel::Box { m, scale } => {
                        let vsum = &mut vsums[(st - 1) * vlen..st * vlen];
                        let start = y == ranges[st].start;
                        let x = xs[st].clone();
                        box_row(vsum, (w, h, *m), y, x, start, &get, *scale, planes, flow);
                    }
                    WindowKernel::Gaussian { k } => {
                        gauss_solve(k, w, h, y, xs[st].clone(), &get, gtmp, flow)
                    }
                }
                if st < stages {
                    let r0 = first_row(inp, r0ring, r0cap, y);
                    check(update_row(
                        &row_inputs(inp, y, &xs[st], r0, flow),
                        &mut out_ring[slot..slot + row_len],
                    ));
                }
            }
            next[st] += 1;
            progressed = true;
        }
        if next[stages] >= ranges[stages].end || !progressed {
            debug_assert!(
                progressed || next[stages] >= ranges[stages].end,
                "pipeline stalled"
            );
            break;
        }
    }
}

/// Row y of the first frame's expansion: from the stored level or from the band's ring.
fn first_row<'a>(inp: &LevelInputs<'a>, ring: &'a [f32], cap: usize, y: usize) -> &'a [f32] {
    let len = CHANNELS * inp.w;
    match inp.r0 {
        FirstExpansion::Stored(r0) => &r0[y * len..(y + 1) * len],
        FirstExpansion::Expand { .. } => &ring[(y % cap) * len..(y % cap + 1) * len],
    }
}

fn row_inputs<'a>(
    inp: &LevelInputs<'a>,
    y: usize,
    cols: &Range<usize>,
    r0: &'a [f32],
    flow: &'a [f32],
) -> RowInputs<'a> {
    let (w, h) = (inp.w, inp.h);
    RowInputs {
        y,
        w,
        h,
        flow,
        r0,
        r1: inp.r1,
        border_x: inp.border_x,
        border_y: border_weight(y, h),
        // Whole vector blocks; only the columns asked for report their cells.
        cols: {
            let b = whole_blocks(cols, w);
            (b.start, b.end)
        },
        report_end: cols.end,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pyramid::border_weight;
    use crate::synthetic::{noise, same_bits};
    use crate::team::with_team;
    use crate::window::{box_row, gauss_len, gauss_solve, planes_len, vsum_len};

    /// The level-wide order of OpenCV, written plainly: all matrices, then all flow rows, …
    fn reference(
        window: &WindowKernel,
        iterations: usize,
        inp: &LevelInputs<'_>,
        init: &[f32],
    ) -> Vec<f32> {
        let (w, h) = (inp.w, inp.h);
        let rl = M_CHANNELS * w;
        let mut flow = init.to_vec();
        let mut mat = vec![0f32; rl * h];
        let update_all = |flow: &[f32], mat: &mut [f32]| {
            for y in 0..h {
                let FirstExpansion::Stored(r0) = inp.r0 else {
                    panic!("the reference reads a stored expansion")
                };
                update_row(
                    &row_inputs(
                        inp,
                        y,
                        &(0..w),
                        &r0[y * CHANNELS * w..(y + 1) * CHANNELS * w],
                        &flow[2 * y * w..2 * (y + 1) * w],
                    ),
                    &mut mat[y * rl..(y + 1) * rl],
                );
            }
        };
        update_all(&flow, &mut mat);
        let mut vsum = vec![0f64; vsum_len(window, w)];
        let mut planes = vec![0f64; planes_len(window, w)];
        let mut tmp = vec![0f32; gauss_len(window, w)];
        for it in 0..iterations {
            for y in 0..h {
                let get = |r: usize| -> &[f32] { &mat[r * rl..(r + 1) * rl] };
                let f = &mut flow[2 * y * w..2 * (y + 1) * w];
                match window {
                    WindowKernel::Box { m, scale } => {
                        box_row(
                            &mut vsum,
                            (w, h, *m),
                            y,
                            0..w,
                            true,
                            &get,
                            *scale,
                            &mut planes,
                            f,
                        );
                    }
                    WindowKernel::Gaussian { k } => {
                        gauss_solve(k, w, h, y, 0..w, &get, &mut tmp, f)
                    }
                }
            }
            if it + 1 < iterations {
                update_all(&flow, &mut mat);
            }
        }
        let _ = border_weight(0, h);
        flow
    }

    /// The banded pipeline gives the level-wide result for any number of iterations (one
    /// pipeline or several passes) and any number of bands.
    #[test]
    fn pipeline_matches_level_wide_order() {
        let (w, h) = (37usize, 70usize);
        let mut rnd = noise(3);
        let img: Vec<f32> = (0..w * h).map(|_| 128.0 + rnd() * 100.0).collect();
        let basis = PolyBasis::new(5, 1.2).unwrap();
        let mut r0 = vec![0f32; CHANNELS * w * h];
        let mut ex = vec![Scratch::new(basis.scratch_len(w), 0, 0)];
        with_team(1, |t| {
            crate::poly_exp::expand(t, &img, w, h, &basis, &mut r0, &mut ex)
        });
        let r1: Vec<f32> = r0.iter().map(|v| v + rnd()).collect();
        let border_x: Vec<f32> = (0..w).map(|x| border_weight(x, w)).collect();
        let full = Region::full(w, h);
        let short = AtomicBool::new(false);
        let inp = LevelInputs {
            w,
            h,
            r0: FirstExpansion::Stored(&r0),
            r1: &r1,
            border_x: &border_x,
            r1_region: &full,
            r1_short: &short,
        };
        // The same inputs with the first expansion made row by row inside the pipeline.
        let inline = LevelInputs {
            r0: FirstExpansion::Expand {
                img: &img,
                basis: &basis,
            },
            ..inp
        };
        let init: Vec<f32> = (0..2 * w * h).map(|_| rnd() * 2.0).collect();
        for window in [WindowKernel::new(9, false), WindowKernel::new(7, true)] {
            for iterations in 1..=9 {
                let want = reference(&window, iterations, &inp, &init);
                // One band per thread of the team.
                for bands in [1usize, 3, 5] {
                    let (nr, nf, nd) = scratch_len(&window, w);
                    let nrows = rows_len(&window, &basis, w);
                    let mut pool: Vec<Scratch> = (0..bands)
                        .map(|_| Scratch::new(nf, nd, nr).with_rows(nrows))
                        .collect();
                    let threads = rayon::ThreadPoolBuilder::new()
                        .num_threads(bands)
                        .build()
                        .expect("pool");
                    let mut solve = |inp: &LevelInputs<'_>, region: &Region| {
                        let mut start = init.clone();
                        let mut out = vec![f32::NAN; 2 * w * h];
                        threads.install(|| {
                            with_team(bands, |t| {
                                assert_eq!(t.threads(), bands);
                                solve_level(
                                    t, &window, iterations, inp, &mut start, &mut out, &mut pool,
                                    region,
                                )
                            })
                        });
                        out
                    };
                    let out = solve(&inp, &full);
                    let fused = solve(&inline, &full);
                    assert!(
                        same_bits(&out, &fused),
                        "{window:?} iterations {iterations} bands {bands}: the inline expansion differs"
                    );
                    let worst = out
                        .iter()
                        .zip(&want)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0f32, f32::max);
                    assert!(
                        worst < 1e-4,
                        "{window:?} iterations {iterations} bands {bands}: {worst}"
                    );
                    // A region of the level: the same values there (up to the rounding of the
                    // box window's running sums), nothing written elsewhere; with the second
                    // expansion limited to a margin around it, samples beyond are reported.
                    for region in [
                        Region {
                            cols: 9..20,
                            rows: 30..41,
                        },
                        Region {
                            cols: 0..5,
                            rows: 60..70,
                        },
                        Region {
                            cols: 36..37,
                            rows: 0..1,
                        },
                    ] {
                        for (fused, inp) in [(false, &inp), (true, &inline)] {
                            let part = solve(inp, &region);
                            let passes = iterations.saturating_sub(MAX_STAGES) * window.half();
                            let touched = region.grow(passes, w, h);
                            for y in 0..h {
                                for x in 0..w {
                                    for j in 0..2 {
                                        let i = 2 * (y * w + x) + j;
                                        if region.cols.contains(&x) && region.rows.contains(&y) {
                                            let d = (part[i] - out[i]).abs();
                                            assert!(
                                                d <= 1e-5 * out[i].abs().max(1.0),
                                                "{window:?} it {iterations} bands {bands} {region:?} fused {fused}: ({x}, {y}) {} vs {}",
                                                part[i],
                                                out[i]
                                            );
                                        } else if !(touched.cols.contains(&x)
                                            && touched.rows.contains(&y))
                                        {
                                            assert!(
                                                part[i].is_nan(),
                                                "{region:?} wrote ({x}, {y})"
                                            );
                                        }
                                    }
                                }
                            }
                        }
                        assert!(!short.load(Ordering::Relaxed));
                        let near = region.grow(iterations * window.half(), w, h);
                        let limited = LevelInputs {
                            r1_region: &near,
                            ..inp
                        };
                        let _ = solve(&limited, &region);
                        // The starting flow is up to ±2 px: some samples leave the starting
                        // region unless it reaches the frame's edges on every side.
                        if near != full {
                            assert!(short.swap(false, Ordering::Relaxed), "{region:?}");
                        }
                    }
                }
            }
        }
    }
}
