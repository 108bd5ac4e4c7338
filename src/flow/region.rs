//! Flow of a window only: which part of every pyramid level a window of the full-resolution
//! field depends on.
//!
//! Eq. 9 and the OKR's slip read the flow over the centred half of the frame only. Each
//! Farnebäck iteration reads the matrices m = winsize/2 pixels around a pixel, so the
//! `iterations` of a level need its starting flow `iterations·m` pixels around the window; that
//! starting flow is the upsampled flow of the next coarser level, whose window is the source
//! pixels of those upsampling taps, and so on up the pyramid. The second frame's expansion is
//! sampled at displaced positions: it is made over the starting region plus a margin
//! ([`R1_MARGIN`]), and the matrix update reports any sample outside it, in which case the call
//! is redone with complete expansions (exact whatever the motion).
//!
//! Every pixel of the window is computed by the same operations as in the whole-frame
//! computation; only the box window's running sums start at other rows and columns, which
//! changes the last bits (~10⁻⁷ px, as between thread counts).

use std::ops::Range;

use super::pyramid::{Level, Tap};

/// Margin (px at the level) around a level's starting region over which the second frame's
/// expansion is made; flows whose displaced samples leave it (≈ 32 px per frame at full
/// resolution, 16 at the next level, …) make the call fall back to complete expansions.
pub(crate) const R1_MARGIN: [usize; 4] = [32, 16, 8, 8];

/// A rectangle of pixels: columns `cols` × rows `rows`.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Region {
    /// Columns (x).
    pub cols: Range<usize>,
    /// Rows (y).
    pub rows: Range<usize>,
}

impl Region {
    /// The whole `w × h` frame.
    pub fn full(w: usize, h: usize) -> Region {
        Region {
            cols: 0..w,
            rows: 0..h,
        }
    }

    /// The centred window of half the width and height (eq. 9's window, see
    /// [`super::central_window`]).
    pub fn central(w: usize, h: usize) -> Region {
        let (cols, rows) = super::central_window(w, h);
        Region { cols, rows }
    }

    /// Width (columns).
    pub fn width(&self) -> usize {
        self.cols.len()
    }

    /// Height (rows).
    pub fn height(&self) -> usize {
        self.rows.len()
    }

    /// Whether the region holds no pixel.
    pub fn is_empty(&self) -> bool {
        self.cols.is_empty() || self.rows.is_empty()
    }

    /// Grown by `by` pixels on every side, clipped to `w × h`.
    pub(crate) fn grow(&self, by: usize, w: usize, h: usize) -> Region {
        Region {
            cols: grow(&self.cols, by, w),
            rows: grow(&self.rows, by, h),
        }
    }

    /// Whether `other` lies inside.
    pub(crate) fn contains(&self, other: &Region) -> bool {
        other.is_empty()
            || (self.cols.start <= other.cols.start
                && other.cols.end <= self.cols.end
                && self.rows.start <= other.rows.start
                && other.rows.end <= self.rows.end)
    }
}

/// `r` grown by `by` on both sides, clipped to `0..n`.
pub(crate) fn grow(r: &Range<usize>, by: usize, n: usize) -> Range<usize> {
    r.start.saturating_sub(by)..(r.end + by).min(n)
}

/// What a level computes for a window of the full-resolution field.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub(crate) struct LevelPlan {
    /// Where the level's final flow is needed (the window at level 0; what the finer level's
    /// upsampling reads above).
    pub out: Region,
    /// Where the starting flow and the first frame's expansion are needed: `out` grown by
    /// iterations·m.
    pub start: Region,
    /// Where the second frame's expansion is made: `start` grown by [`R1_MARGIN`] (the whole
    /// level when `complete`).
    pub r1: Region,
}

/// The source range of `taps[range]` (the samples they read), clipped to `0..n`.
fn sources(taps: &[Tap], range: &Range<usize>, n: usize) -> Range<usize> {
    let mut lo = usize::MAX;
    let mut hi = 0;
    for t in &taps[range.clone()] {
        lo = lo.min(t.i0.min(t.i1) as usize);
        hi = hi.max(t.i0.max(t.i1) as usize + 1);
    }
    if lo >= hi {
        return 0..0;
    }
    lo..hi.min(n)
}

/// The plan of every level for `window` (inside level 0), with windows of half-width `m` and
/// `iterations` iterations; with `complete`, the second frame's expansions cover whole levels.
/// Writes into `plans` (cleared; no allocation once it has the capacity).
pub(crate) fn plan(
    levels: &[Level],
    window: &Region,
    m: usize,
    iterations: usize,
    complete: bool,
    plans: &mut Vec<LevelPlan>,
) {
    plans.clear();
    let halo = iterations.saturating_mul(m);
    let mut out = window.clone();
    for (k, lv) in levels.iter().enumerate() {
        let (w, h) = (lv.width, lv.height);
        let start = out.grow(halo, w, h);
        let r1 = if complete {
            Region::full(w, h)
        } else {
            start.grow(R1_MARGIN[k.min(R1_MARGIN.len() - 1)], w, h)
        };
        let next = levels.get(k + 1).map(|c| Region {
            cols: sources(&lv.up_x, &start.cols, c.width),
            rows: sources(&lv.up_y, &start.rows, c.height),
        });
        plans.push(LevelPlan {
            out: out.clone(),
            start,
            r1,
        });
        match next {
            Some(n) => out = n,
            None => break,
        }
    }
}

/// Whether every bilinear cell that the matrix update samples in the second frame's
/// expansion, for the flow `flow` (a row of `2 w` interleaved values) at the columns `cols` of
/// row `y` of a `w × h` level, lies in `r1` (a conservative test: it may say no for a few
/// samples just inside).
pub(crate) fn samples_inside(
    flow: &[f32],
    cols: Range<usize>,
    y: usize,
    (w, h): (usize, usize),
    r1: &Region,
) -> bool {
    if r1.contains(&Region::full(w, h)) || cols.is_empty() || w < 2 || h < 2 {
        return true;
    }
    let mut ext = [
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    ];
    extent(&flow[2 * cols.start..2 * cols.end], &mut ext);
    let [lx, hx, ly, hy] = ext;
    // A lane whose displacement is NaN samples nothing; if every lane's is, nothing is read.
    if !(lx <= hx && ly <= hy) {
        return true;
    }
    // Cells x₁ = ⌊x + dx⌋ with 0 ≤ x₁ < w − 1 read columns x₁ and x₁ + 1 (one more on each
    // side for the rounding of x + dx in f32).
    let needed = |lo: f64, hi: f64, n: usize| -> Option<Range<usize>> {
        let lo = (lo.floor() - 1.0).max(0.0);
        let hi = (hi.floor() + 1.0).min(n as f64 - 2.0);
        (lo <= hi).then(|| lo as usize..hi as usize + 2)
    };
    let xs = needed(
        cols.start as f64 + lx as f64,
        (cols.end - 1) as f64 + hx as f64,
        w,
    );
    let ys = needed(y as f64 + ly as f64, y as f64 + hy as f64, h);
    match (xs, ys) {
        (Some(cols), Some(rows)) => r1.contains(&Region { cols, rows }),
        _ => true,
    }
}

super::simd::kernel! {
    /// `[min u, max u, min v, max v]` of interleaved (u, v) values into `ext` (NaN ignored), in
    /// 16 lanes (even lanes u, odd lanes v) that the compiler vectorizes.
    fn extent(flow: &[f32], ext: &mut [f32; 4]) {
        const L: usize = 16;
        let mut lo = [f32::INFINITY; L];
        let mut hi = [f32::NEG_INFINITY; L];
        let mut blocks = flow.chunks_exact(L);
        for b in &mut blocks {
            let b: &[f32; L] = b.try_into().expect("a block of L values");
            for j in 0..L {
                lo[j] = if b[j] < lo[j] { b[j] } else { lo[j] };
                hi[j] = if b[j] > hi[j] { b[j] } else { hi[j] };
            }
        }
        // The rest has an even length: lane parity still tells u from v.
        for (j, &v) in blocks.remainder().iter().enumerate() {
            lo[j] = if v < lo[j] { v } else { lo[j] };
            hi[j] = if v > hi[j] { v } else { hi[j] };
        }
        let [mut lx, mut hx, mut ly, mut hy] = *ext;
        for j in (0..L).step_by(2) {
            lx = lx.min(lo[j]);
            hx = hx.max(hi[j]);
            ly = ly.min(lo[j + 1]);
            hy = hy.max(hi[j + 1]);
        }
        *ext = [lx, hx, ly, hy];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::pyramid::plan_levels;

    #[test]
    fn the_central_window_needs_a_third_of_the_finest_level() {
        let levels = plan_levels(640, 480, 0.5, 3);
        let mut plans = Vec::new();
        plan(&levels, &Region::central(640, 480), 7, 3, false, &mut plans);
        assert_eq!(plans.len(), 4);
        assert_eq!(plans[0].out, Region::central(640, 480));
        assert_eq!(plans[0].start.cols, 139..501);
        assert_eq!(plans[0].start.rows, 99..381);
        assert_eq!(plans[0].r1.cols, 107..533);
        // Every level's output covers what the finer level's upsampling reads.
        for k in 0..3 {
            let lv = &levels[k];
            for x in plans[k].start.cols.clone() {
                let t = lv.up_x[x];
                assert!(plans[k + 1].out.cols.contains(&(t.i0 as usize)));
                assert!(plans[k + 1].out.cols.contains(&(t.i1 as usize)));
            }
            for y in plans[k].start.rows.clone() {
                let t = lv.up_y[y];
                assert!(plans[k + 1].out.rows.contains(&(t.i0 as usize)));
                assert!(plans[k + 1].out.rows.contains(&(t.i1 as usize)));
            }
        }
        // The coarsest level is needed whole.
        assert_eq!(plans[3].start, Region::full(80, 60));
        let area = |r: &Region| r.width() * r.height();
        assert!(area(&plans[0].start) * 3 < 640 * 480 + 640 * 10);
        plan(&levels, &Region::central(640, 480), 7, 3, true, &mut plans);
        assert!(plans
            .iter()
            .zip(&levels)
            .all(|(p, l)| p.r1 == Region::full(l.width, l.height)));
    }

    #[test]
    fn regions_grow_within_the_frame() {
        let r = Region {
            cols: 3..10,
            rows: 0..4,
        };
        assert_eq!(
            r.grow(5, 12, 20),
            Region {
                cols: 0..12,
                rows: 0..9
            }
        );
        assert!(r.grow(1, 12, 20).contains(&r));
        assert!(!r.contains(&r.grow(1, 12, 20)));
        assert!(r.contains(&Region::default()));
    }

    #[test]
    fn samples_are_checked_against_the_expansion_region() {
        let (w, h) = (100usize, 80usize);
        let r1 = Region {
            cols: 20..80,
            rows: 10..70,
        };
        let flow = |u: f32, v: f32| -> Vec<f32> { [u, v].repeat(w) };
        let check = |f: &[f32], y| samples_inside(f, 30..60, y, (w, h), &r1);
        assert!(check(&flow(0.0, 0.0), 40));
        assert!(check(&flow(15.0, -20.0), 40));
        assert!(!check(&flow(25.0, 0.0), 40));
        assert!(!check(&flow(0.0, -35.0), 40));
        assert!(!check(&flow(0.0, 0.0), 5));
        // NaN samples nothing; one stray NaN does not hide the others.
        assert!(check(&flow(f32::NAN, f32::NAN), 40));
        let mut f = flow(0.0, 0.0);
        f[2 * 40] = f32::NAN;
        f[2 * 41] = 30.0;
        assert!(!check(&f, 40));
        // Displacements that leave the frame sample nothing there.
        assert!(samples_inside(
            &flow(0.0, 0.0),
            30..60,
            40,
            (w, h),
            &Region::full(w, h)
        ));
        let r1 = Region {
            cols: 0..100,
            rows: 60..80,
        };
        assert!(samples_inside(&flow(0.0, 1e6), 30..60, 70, (w, h), &r1));
        assert!(samples_inside(
            &flow(0.0, f32::INFINITY),
            30..60,
            70,
            (w, h),
            &r1
        ));
    }
}
