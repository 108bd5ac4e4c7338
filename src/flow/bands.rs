//! Row-parallel execution over horizontal bands, each with its own preallocated scratch.
//!
//! Every stage of the flow computation writes whole output rows, so the image is cut into
//! bands of consecutive rows processed in parallel by rayon. Each band gets one [`Scratch`]
//! from a pool allocated with the workspace: no heap allocation happens per call.

use std::ops::Range;

use super::team::Team;

/// Per-band scratch buffers, sized once for the largest image the workspace serves.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    /// Single-precision scratch.
    pub f: Vec<f32>,
    /// Double-precision scratch.
    pub d: Vec<f64>,
    /// Ring buffers of matrix rows (see `solver`).
    pub ring: Vec<f32>,
    /// The ring of first-frame expansion rows and its expansion scratch (see `solver`).
    pub rows: Vec<f32>,
}

impl Scratch {
    /// Scratch with `nf` f32, `nd` f64 and `nr` ring values.
    pub fn new(nf: usize, nd: usize, nr: usize) -> Self {
        Scratch {
            f: vec![0.0; nf],
            d: vec![0.0; nd],
            ring: vec![0.0; nr],
            rows: Vec::new(),
        }
    }

    /// The same with `n` values of [`Scratch::rows`].
    pub fn with_rows(mut self, n: usize) -> Self {
        self.rows = vec![0.0; n];
        self
    }
}

/// Bands for `rows` rows: at most `pool` bands of at least `min_rows` rows; returns rows per band.
fn rows_per_band(rows: usize, pool: usize, min_rows: usize) -> usize {
    let bands = pool.min(rows.div_ceil(min_rows.max(1))).max(1);
    rows.div_ceil(bands).max(1)
}

/// A band count for `rows` rows that is a multiple of the thread count (so no thread waits for
/// a last odd band) with bands of at least `min_rows` rows where possible, at most `pool`.
pub(crate) fn balanced_bands(rows: usize, pool: usize, min_rows: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    let per_thread = (rows / (threads * min_rows.max(1))).max(1);
    (threads * per_thread).min(pool).min(rows).max(1)
}

/// Calls `f(rows, out_rows, scratch)` for bands of the first `rows` rows of `out` (rows of
/// `row_len` values), in parallel on `team`: at most `scratch.len()` bands of at least
/// `min_rows` rows.
pub(crate) fn par_rows<T, F>(
    team: &Team<'_>,
    out: &mut [T],
    row_len: usize,
    rows: usize,
    scratch: &mut [Scratch],
    min_rows: usize,
    f: F,
) where
    T: Send,
    F: Fn(Range<usize>, &mut [T], &mut Scratch) + Sync + Send,
{
    if rows == 0 || row_len == 0 {
        return;
    }
    let per = rows_per_band(rows, scratch.len().min(MAX_BANDS), min_rows);
    let out = &mut out[..rows * row_len];
    // Each band's rows and scratch in a slot that exactly one claimer takes.
    let mut slots: [Slot<'_, T>; MAX_BANDS] = std::array::from_fn(|_| Slot::default());
    let mut n = 0;
    for ((chunk, s), slot) in out
        .chunks_mut(per * row_len)
        .zip(scratch.iter_mut())
        .zip(slots.iter_mut())
    {
        *slot.0.get_mut() = Some((chunk, s));
        n += 1;
    }
    let job = |b: usize| {
        // SAFETY: the team runs every band index of a stage exactly once, so slot b is
        // taken by this call alone; the slots outlive the stage (`run` returns after it).
        if let Some((chunk, s)) = unsafe { (*slots[b].0.get()).take() } {
            let y0 = b * per;
            f(y0..y0 + chunk.len() / row_len, chunk, s);
        }
    };
    team.run(n, &job);
}

/// Most bands of one [`par_rows`] call on a team.
const MAX_BANDS: usize = 64;

/// One band's rows and scratch, taken by the thread that claims the band.
struct Slot<'a, T>(std::cell::UnsafeCell<Option<(&'a mut [T], &'a mut Scratch)>>);

impl<T> Default for Slot<'_, T> {
    fn default() -> Self {
        Slot(std::cell::UnsafeCell::new(None))
    }
}

// SAFETY: a slot is only accessed through `take` by the one thread that claimed its band (see
// `par_rows`), and what it holds (`&mut [T]` with `T: Send`, `&mut Scratch`) may move between
// threads.
unsafe impl<T: Send> Sync for Slot<'_, T> {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_every_row_once() {
        let check = |team: &Team<'_>| {
            for rows in [1usize, 7, 31, 100, 481] {
                let mut out = vec![0u32; rows * 3];
                let mut pool: Vec<Scratch> = (0..5).map(|_| Scratch::default()).collect();
                par_rows(team, &mut out, 3, rows, &mut pool, 4, |r, o, _| {
                    assert_eq!(o.len(), r.len() * 3);
                    for (i, y) in r.enumerate() {
                        o[3 * i..3 * i + 3]
                            .iter_mut()
                            .for_each(|v| *v += y as u32 + 1);
                    }
                });
                for y in 0..rows {
                    assert!(out[3 * y..3 * y + 3].iter().all(|&v| v == y as u32 + 1));
                }
            }
        };
        super::super::team::with_team(|team| check(team));
    }
}
