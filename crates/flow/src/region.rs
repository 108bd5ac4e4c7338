//! Flow of a window only: which part of every pyramid level a window of the full-resolution
//! field depends on.
//!
//! Eq. 9 and the OKR's slip read the flow over the centred half of the frame only. Each
//! Farnebäck iteration reads the matrices m = winsize/2 pixels around a pixel, so the
//! `iterations` of a level need its starting flow `iterations·m` pixels around the window; that
//! starting flow is the upsampled flow of the next coarser level, whose window is the source
//! pixels of those upsampling taps, and so on up the pyramid. The second frame's expansion is
//! sampled at displaced positions: it is made over the starting region plus a margin
//! ([`r1_margin`]), and the matrix update reports the cells it sampled; if any lies outside,
//! the call is redone with complete expansions (exact whatever the motion).
//!
//! Every pixel of the window is computed by the same operations as in the whole-frame
//! computation; only the box window's running sums start at other rows and columns, which
//! changes the last bits (~10⁻⁷ px, as between thread counts).

use std::ops::Range;

use super::pyramid::{Level, Tap};

/// Margin (px at the level) around a level's starting region over which the second frame's
/// expansion is made: 1/32 of the level's width, at least 8 px (20 px at 640×480, 10 at the
/// next level, 8 above; 10 at 320×240). Displaced samples that leave it make the call fall
/// back to complete expansions: in the paper's runs, never (`gazestab run --method none` of
/// `combined`, `external-robot`, `gaze-shift`, 30 s each: 0 of 2,700 frames; with 1/40, 28).
pub(crate) fn r1_margin(level_width: usize) -> usize {
    (level_width / 32).max(8)
}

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

/// Columns of the vector code's blocks: `r` extended to a whole number of 16-column blocks
/// where the row (`0..n`) allows. The extra columns' values are computed but never read.
pub(crate) fn whole_blocks(r: &Range<usize>, n: usize) -> Range<usize> {
    r.start..(r.start + r.len().next_multiple_of(16)).min(n)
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
    /// Where the second frame's expansion is made: `start` grown by [`r1_margin`] (the whole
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
            start.grow(r1_margin(w), w, h)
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

/// Whether the cells a row's matrix update sampled (see [`super::matrices::Cells`]) lie in
/// `r1`: cell (x₁, y₁) reads columns x₁, x₁ + 1 of rows y₁, y₁ + 1.
pub(crate) fn cells_inside(cells: [f32; 4], r1: &Region) -> bool {
    let [lx, hx, ly, hy] = cells;
    if !(lx <= hx && ly <= hy) {
        return true;
    }
    // Cells are inside the frame, so these conversions are exact and in range.
    let needed = Region {
        cols: lx as usize..hx as usize + 2,
        rows: ly as usize..hy as usize + 2,
    };
    r1.contains(&needed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pyramid::plan_levels;

    #[test]
    fn the_central_window_needs_a_third_of_the_finest_level() {
        let levels = plan_levels(640, 480, 0.5, 3);
        let mut plans = Vec::new();
        plan(&levels, &Region::central(640, 480), 7, 3, false, &mut plans);
        assert_eq!(plans.len(), 4);
        assert_eq!(plans[0].out, Region::central(640, 480));
        assert_eq!(plans[0].start.cols, 139..501);
        assert_eq!(plans[0].start.rows, 99..381);
        assert_eq!(plans[0].r1.cols, 119..521);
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
    fn cells_are_checked_against_the_expansion_region() {
        let r1 = Region {
            cols: 20..80,
            rows: 10..70,
        };
        assert!(cells_inside([20.0, 78.0, 10.0, 68.0], &r1));
        assert!(!cells_inside([20.0, 79.0, 10.0, 68.0], &r1));
        assert!(!cells_inside([19.0, 40.0, 10.0, 68.0], &r1));
        assert!(!cells_inside([30.0, 40.0, 9.0, 20.0], &r1));
        assert!(!cells_inside([30.0, 40.0, 30.0, 69.0], &r1));
        // No cell sampled.
        assert!(cells_inside(crate::matrices::NO_CELLS, &r1));
    }
}
