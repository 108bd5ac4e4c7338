//! Row-parallel execution over horizontal bands, with preallocated scratch per thread.
//!
//! Every stage of the flow computation writes whole output rows, so the image is cut into
//! bands of consecutive rows that the threads of a [`Team`] claim one by one. A band runs
//! with the [`Scratch`] of the thread that claimed it, from a pool allocated with the
//! workspace (one entry per thread): no heap allocation happens per call.

use std::ops::Range;

use super::team::Team;

/// One thread's scratch buffers, sized once for the largest image the workspace serves.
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

/// One output of a [`par_bands`] stage: the first `rows` rows (of `row_len` values) of `out`,
/// cut into at most `max_bands` bands of at least `min_rows` rows.
pub(crate) struct Part<'a, T> {
    pub out: &'a mut [T],
    pub row_len: usize,
    pub rows: usize,
    pub min_rows: usize,
    pub max_bands: usize,
}

impl<T> Part<'_, T> {
    /// A part without rows (no bands).
    pub(crate) fn empty() -> Self {
        Part {
            out: &mut [],
            row_len: 0,
            rows: 0,
            min_rows: 1,
            max_bands: 1,
        }
    }
}

/// Calls `f(part, rows, out_rows, scratch)` for every band of every part, in parallel on
/// `team`, the bands in the order of the parts; `scratch` holds one entry per thread of the
/// team (a band gets the one of the thread that runs it).
pub(crate) fn par_bands<T, F>(
    team: &Team<'_>,
    parts: &mut [Part<'_, T>],
    scratch: &mut [Scratch],
    f: F,
) where
    T: Send,
    F: Fn(usize, Range<usize>, &mut [T], &mut Scratch) + Sync + Send,
{
    assert!(
        scratch.len() >= team.threads(),
        "{} scratch entries for {} threads",
        scratch.len(),
        team.threads()
    );
    // Each band's rows in a slot that exactly one claimer takes.
    let mut slots: [Band<'_, T>; MAX_BANDS] = std::array::from_fn(|_| Band::default());
    let mut n = 0;
    for (p, part) in parts.iter_mut().enumerate() {
        if part.rows == 0 || part.row_len == 0 {
            continue;
        }
        let per = rows_per_band(part.rows, part.max_bands, part.min_rows);
        let out = &mut part.out[..part.rows * part.row_len];
        for (b, chunk) in out.chunks_mut(per * part.row_len).enumerate() {
            assert!(n < MAX_BANDS, "more than {MAX_BANDS} bands in one stage");
            let y0 = b * per;
            let y1 = y0 + chunk.len() / part.row_len;
            *slots[n].0.get_mut() = Some((p, y0..y1, chunk));
            n += 1;
        }
    }
    let pool = PerThread(scratch.as_mut_ptr());
    let job = |b: usize, t: usize| {
        // SAFETY: the team runs every band index of a stage exactly once, so slot b is taken
        // by this call alone; the slots outlive the stage (`run` returns after it).
        if let Some((p, rows, chunk)) = unsafe { (*slots[b].0.get()).take() } {
            // SAFETY: thread indices are below `team.threads() <= scratch.len()` (asserted
            // above), each thread runs one band at a time, and no two threads share an index,
            // so this is the only reference to entry t while the band runs.
            let s = unsafe { &mut *pool.entry(t) };
            f(p, rows, chunk, s);
        }
    };
    team.run(n, &job);
}

/// Calls `f(rows, out_rows, scratch)` for bands of the first `rows` rows of `out` (rows of
/// `row_len` values), in parallel on `team`: at most four bands per thread, of at least
/// `min_rows` rows; `scratch` holds one entry per thread.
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
    let max_bands = 4 * team.threads();
    let mut parts = [Part {
        out,
        row_len,
        rows,
        min_rows,
        max_bands,
    }];
    par_bands(team, &mut parts, scratch, |_, r, o, s| f(r, o, s));
}

/// Most bands of one [`par_bands`] stage.
pub(crate) const MAX_BANDS: usize = 64;

/// One band: its part, its rows and their values, taken by the thread that claims the band.
#[allow(clippy::type_complexity)]
struct Band<'a, T>(std::cell::UnsafeCell<Option<(usize, Range<usize>, &'a mut [T])>>);

impl<T> Default for Band<'_, T> {
    fn default() -> Self {
        Band(std::cell::UnsafeCell::new(None))
    }
}

// SAFETY: a band slot is only accessed through `take` by the one thread that claimed it (see
// `par_bands`), and what it holds (`&mut [T]` with `T: Send`) may move between threads.
unsafe impl<T: Send> Sync for Band<'_, T> {}

/// The per-thread scratch entries, shared by the threads of a stage (each uses its own).
struct PerThread(*mut Scratch);

impl PerThread {
    /// Entry `t` (the caller keeps `t` within the slice).
    fn entry(&self, t: usize) -> *mut Scratch {
        self.0.wrapping_add(t)
    }
}

// SAFETY: each thread dereferences only its own entry (see `par_bands`); `Scratch` is `Send`.
unsafe impl Sync for PerThread {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_every_row_once() {
        let check = |team: &Team<'_>| {
            for rows in [1usize, 7, 31, 100, 481] {
                let mut out = vec![0u32; rows * 3];
                let mut pool: Vec<Scratch> =
                    (0..team.threads()).map(|_| Scratch::default()).collect();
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
        super::super::team::with_team(usize::MAX, |team| check(team));
    }
}
