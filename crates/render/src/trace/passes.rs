//! The two passes over the rows: one primary sample per pixel, then the supersampling
//! of the pixels on visible geometric edges.

#[cfg(target_arch = "x86_64")]
use super::gather::{Avx2Gather, Avx512Gather};
use super::gather::{Gather, ScalarGather};
use super::lanes::to_u8;
use super::{
    Renderer, Simd, EDGE_MIN_CONTRAST, EDGE_OFFSETS, LANES, MAX_EDGE_PIXELS_PER_PACKET, TILE,
};
#[cfg(target_arch = "x86_64")]
use super::{LANES_AVX2, LANES_AVX512, LANES_AVX512_WIDE};
use crate::texture::FlatTextures;

impl Renderer {
    /// Pass 1 on row `j`, with the best available instruction set.
    pub(super) fn pass1_row(
        &self,
        simd: Simd,
        tex: &FlatTextures<'_>,
        j: usize,
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx512 {
            // SAFETY: `Simd::Avx512` is only produced by `Simd::detect` after
            // `is_x86_feature_detected!` confirmed avx512f/vl/bw/dq (see below).
            unsafe { self.pass1_row_avx512(tex, j, row, id_row) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx2 {
            // SAFETY: `Simd::Avx2` is only produced by `Simd::detect` after
            // `is_x86_feature_detected!("avx2")` returned true, so the CPU
            // supports every instruction the AVX2-compiled copy may use. The
            // function body is ordinary safe Rust (identical results: no FMA
            // contraction, IEEE operations lane by lane; see the test
            // `simd_paths_are_bit_identical`).
            unsafe { self.pass1_row_avx2(tex, j, row, id_row) };
            return;
        }
        let _ = simd;
        self.pass1_row_impl::<LANES, LANES, _>(ScalarGather, tex, j, row, id_row);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn pass1_row_avx2(&self, tex: &FlatTextures<'_>, j: usize, row: &mut [u8], id_row: &mut [u16]) {
        self.pass1_row_impl::<LANES_AVX2, LANES_AVX2, _>(Avx2Gather(()), tex, j, row, id_row);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    fn pass1_row_avx512(
        &self,
        tex: &FlatTextures<'_>,
        j: usize,
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        self.pass1_row_impl::<LANES_AVX512, LANES_AVX512_WIDE, _>(
            Avx512Gather(()),
            tex,
            j,
            row,
            id_row,
        );
    }

    /// One sample per pixel of row `j`, in packets of `L` (`TILE` is a
    /// multiple of `L`, so a packet never straddles two tiles), or of `W = 2L
    /// = 2 TILE` over two tiles with equal candidate lists when `W > L`.
    #[inline(always)]
    fn pass1_row_impl<const L: usize, const W: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        j: usize,
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        let w = row.len().min(id_row.len());
        let ty = j / TILE;
        let wide = W > L && L == TILE && W.is_multiple_of(TILE);
        let mut i0 = 0;
        while i0 < w {
            let cands = self.candidates(ty, i0 / TILE);
            if wide
                && i0 + W <= w
                && (1..W / TILE).all(|k| cands == self.candidates(ty, i0 / TILE + k))
            {
                self.pass1_packet::<W, G>(g, tex, i0, j, cands, row, id_row);
                i0 += W;
            } else {
                self.pass1_packet::<L, G>(g, tex, i0, j, cands, row, id_row);
                i0 += L;
            }
        }
    }

    /// One sample per pixel of pixels `i0..i0 + L` (clipped to the row) of
    /// row `j`, all with the candidate list `cands`.
    #[inline(always)]
    fn pass1_packet<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        i0: usize,
        j: usize,
        cands: &[u16],
        row: &mut [u8],
        id_row: &mut [u16],
    ) {
        let w = row.len().min(id_row.len());
        let v = [j as f32; L];
        let mut u = [0.0f32; L];
        for l in 0..L {
            u[l] = i0 as f32 + l as f32;
        }
        let mut vals = [0.0f32; L];
        let mut sids = [0u16; L];
        self.frame
            .trace_packet(g, tex, &u, &v, cands, &mut vals, &mut sids);
        let mut bytes = [0u8; L];
        for l in 0..L {
            bytes[l] = to_u8(vals[l]);
        }
        if i0 + L <= w {
            // Full packet: fixed-size copies (no `memcpy` call).
            row[i0..i0 + L].copy_from_slice(&bytes);
            id_row[i0..i0 + L].copy_from_slice(&sids);
        } else if i0 < w {
            let n = w - i0;
            row[i0..i0 + n].copy_from_slice(&bytes[..n]);
            id_row[i0..i0 + n].copy_from_slice(&sids[..n]);
        }
    }

    /// Pass 2 on row `j`, with the best available instruction set; returns
    /// the number of supersampled pixels.
    pub(super) fn pass2_row(
        &self,
        simd: Simd,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx512 {
            // SAFETY: as in `pass1_row`: AVX-512 support was detected at run time.
            return unsafe { self.pass2_row_avx512(tex, ids, base, j, h, row) };
        }
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Avx2 {
            // SAFETY: as in `pass1_row`: AVX2 support was detected at run time.
            return unsafe { self.pass2_row_avx2(tex, ids, base, j, h, row) };
        }
        let _ = simd;
        self.pass2_row_impl::<LANES, _>(ScalarGather, tex, ids, base, j, h, row)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn pass2_row_avx2(
        &self,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        self.pass2_row_impl::<LANES_AVX2, _>(Avx2Gather(()), tex, ids, base, j, h, row)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    fn pass2_row_avx512(
        &self,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        self.pass2_row_impl::<LANES_AVX512_WIDE, _>(Avx512Gather(()), tex, ids, base, j, h, row)
    }

    /// Copies row `j` of the pass-1 image `base` into `row` and re-renders
    /// with `EDGE_OFFSETS.len()` samples the pixels with a 4-neighbour on
    /// another surface and of visibly different brightness. Edge pixels with
    /// the same candidate list (same tile, or tiles with equal lists) share
    /// packets of `L` samples, `L / EDGE_OFFSETS.len()` pixels each.
    #[inline(always)]
    fn pass2_row_impl<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        ids: &[u16],
        base: &[u8],
        j: usize,
        h: usize,
        row: &mut [u8],
    ) -> usize {
        const CHUNK: usize = 64;
        let per_packet = (L / EDGE_OFFSETS.len()).clamp(1, MAX_EDGE_PIXELS_PER_PACKET);
        let w = row.len();
        if ids.len() < w * h || base.len() < w * h || w == 0 {
            return 0;
        }
        row.copy_from_slice(&base[j * w..(j + 1) * w]);
        let ty = j / TILE;
        let rows = |r: usize| (&ids[r * w..(r + 1) * w], &base[r * w..(r + 1) * w]);
        let (cur, bcur) = rows(j);
        let (up, bup) = if j > 0 { rows(j - 1) } else { (cur, bcur) };
        let (down, bdown) = if j + 1 < h { rows(j + 1) } else { (cur, bcur) };
        let mut n = 0;
        // Pending edge pixels, all of tile column `pend_tile` or of tiles with
        // the same candidate list `pend_cands`.
        let mut pend = [0usize; MAX_EDGE_PIXELS_PER_PACKET];
        let mut np = 0;
        let mut pend_tile = usize::MAX;
        let mut pend_cands: &[u16] = &[];
        for c0 in (0..w).step_by(CHUNK) {
            let m = CHUNK.min(w - c0);
            // Edge mask of the chunk (1 = edge): a neighbour on another
            // surface whose pass-1 brightness differs by more than
            // EDGE_MIN_CONTRAST.
            let mut edge = [0u8; CHUNK];
            let differs = |c: u16, bc: u8, id: u16, b: u8| {
                (id != c) & ((i16::from(b) - i16::from(bc)).abs() > EDGE_MIN_CONTRAST)
            };
            // Pixels with both horizontal neighbours in the row, `lo..hi`:
            // contiguous, equal-length slices (vectorizes); the first and
            // last pixel of the row clamp their missing neighbour to
            // themselves (never "another surface").
            let (lo, hi) = (c0.max(1), (c0 + m).min(w - 1));
            if lo < hi {
                let n = hi - lo;
                let (c, bc) = (&cur[lo..hi], &bcur[lo..hi]);
                let (l, bl) = (&cur[lo - 1..hi - 1], &bcur[lo - 1..hi - 1]);
                let (r, br) = (&cur[lo + 1..hi + 1], &bcur[lo + 1..hi + 1]);
                let (u, bu) = (&up[lo..hi], &bup[lo..hi]);
                let (d, bd) = (&down[lo..hi], &bdown[lo..hi]);
                let e = &mut edge[lo - c0..hi - c0];
                for k in 0..n {
                    e[k] = u8::from(
                        differs(c[k], bc[k], l[k], bl[k])
                            | differs(c[k], bc[k], r[k], br[k])
                            | differs(c[k], bc[k], u[k], bu[k])
                            | differs(c[k], bc[k], d[k], bd[k]),
                    );
                }
            }
            for i in [0, w - 1] {
                if (c0..c0 + m).contains(&i) && !(lo..hi).contains(&i) {
                    let (il, ir) = (i.saturating_sub(1), (i + 1).min(w - 1));
                    let (c, bc) = (cur[i], bcur[i]);
                    edge[i - c0] = u8::from(
                        differs(c, bc, cur[il], bcur[il])
                            | differs(c, bc, cur[ir], bcur[ir])
                            | differs(c, bc, up[i], bup[i])
                            | differs(c, bc, down[i], bdown[i]),
                    );
                }
            }
            // Visit the edge pixels 8 mask bytes at a time (most are 0).
            for (wi, bytes) in edge.chunks_exact(8).enumerate() {
                let mut word = u64::from_le_bytes(bytes.try_into().unwrap_or([0; 8]));
                while word != 0 {
                    // Each mask byte is 0 or 1: the lowest set bit is bit 0 of
                    // the first edge byte.
                    let i = c0 + 8 * wi + (word.trailing_zeros() / 8) as usize;
                    word &= word - 1;
                    n += 1;
                    let tile = i / TILE;
                    if tile != pend_tile {
                        let cands = self.candidates(ty, tile);
                        if np > 0 && cands != pend_cands {
                            self.supersample::<L, G>(g, tex, pend_cands, &pend[..np], j, row);
                            np = 0;
                        }
                        pend_tile = tile;
                        pend_cands = cands;
                    }
                    pend[np] = i;
                    np += 1;
                    if np == per_packet {
                        self.supersample::<L, G>(g, tex, pend_cands, &pend[..np], j, row);
                        np = 0;
                    }
                }
            }
        }
        if np > 0 {
            self.supersample::<L, G>(g, tex, pend_cands, &pend[..np], j, row);
        }
        n
    }

    /// Supersamples the pixels `pixels` (1 to `L / EDGE_OFFSETS.len()`) of
    /// row `j`, which share the candidate list `cands`, in one packet of `L`
    /// samples (unused lanes repeat the last pixel).
    #[inline(always)]
    fn supersample<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        cands: &[u16],
        pixels: &[usize],
        j: usize,
        row: &mut [u8],
    ) {
        const K: usize = EDGE_OFFSETS.len();
        let Some(&last) = pixels.last() else {
            return;
        };
        let mut u = [0.0f32; L];
        let mut v = [0.0f32; L];
        for slot in 0..L / K {
            let p = pixels.get(slot).copied().unwrap_or(last);
            for (o, &(du, dv)) in EDGE_OFFSETS.iter().enumerate() {
                u[slot * K + o] = p as f32 + du;
                v[slot * K + o] = j as f32 + dv;
            }
        }
        let mut vals = [0.0f32; L];
        let mut sids = [0u16; L];
        self.frame
            .trace_packet(g, tex, &u, &v, cands, &mut vals, &mut sids);
        let scale = 1.0 / K as f32;
        for (slot, &p) in pixels.iter().enumerate().take(L / K) {
            if let Some(px) = row.get_mut(p) {
                *px = to_u8(vals[slot * K..slot * K + K].iter().sum::<f32>() * scale);
            }
        }
    }
}
