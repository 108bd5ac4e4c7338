//! Packet tracing: `L` samples traced and shaded together against the room and the
//! candidate boxes.

use super::gather::Gather;
use super::lanes::{fast_log2, fmax, fmin, two_values};
use super::shading::{bilinear_quad, quad_index};
use super::{Frame, LOD_BIAS, T_MIN};
use crate::texture::{floor_i32, FlatTextures};

impl Frame {
    /// Traces and shades `L` samples at continuous pixel coordinates
    /// `(u[l], v[l])` against the room and the candidate boxes `cands`; writes
    /// the brightness (0–1) and the surface id of each sample.
    #[inline(always)]
    pub(super) fn trace_packet<const L: usize, G: Gather>(
        &self,
        g: G,
        tex: &FlatTextures<'_>,
        u: &[f32; L],
        v: &[f32; L],
        cands: &[u16],
        vals: &mut [f32; L],
        ids: &mut [u16; L],
    ) {
        // Ray directions (world, optical z component 1) and their inverses.
        let mut d = [[0.0f32; L]; 3];
        let mut inv = [[0.0f32; L]; 3];
        for k in 0..3 {
            for l in 0..L {
                let xn = (u[l] - self.cx) * self.inv_fx;
                let yn = (v[l] - self.cy) * self.inv_fy;
                d[k][l] = self.ez[k] + xn * self.ex[k] + yn * self.ey[k];
                inv[k][l] = 1.0 / d[k][l];
            }
        }
        // Room, seen from inside: exit distance = min over axes of the farther
        // slab plane (branch-free: `&`, min/max and selects only).
        let mut best = [f32::INFINITY; L];
        let mut axis = [0i32; L];
        for k in 0..3 {
            for l in 0..L {
                let t = fmax(self.room_min[k] * inv[k][l], self.room_max[k] * inv[k][l]);
                let c = t < best[l];
                best[l] = if c { t } else { best[l] };
                axis[l] = if c { k as i32 } else { axis[l] };
            }
        }
        // Candidate boxes: slab test, keep the nearest entry.
        let mut prim = [0i32; L];
        for &c in cands {
            let Some(b) = self.boxes.get(c as usize) else {
                continue;
            };
            for l in 0..L {
                let (x0, x1) = (b.min[0] * inv[0][l], b.max[0] * inv[0][l]);
                let (y0, y1) = (b.min[1] * inv[1][l], b.max[1] * inv[1][l]);
                let (z0, z1) = (b.min[2] * inv[2][l], b.max[2] * inv[2][l]);
                let (nx, ny, nz) = (fmin(x0, x1), fmin(y0, y1), fmin(z0, z1));
                let far = fmin(fmin(fmax(x0, x1), fmax(y0, y1)), fmax(z0, z1));
                let near = fmax(fmax(nx, ny), nz);
                let na = if (nx >= ny) & (nx >= nz) {
                    0
                } else if ny >= nz {
                    1
                } else {
                    2
                };
                let hit = (near <= far) & (near > T_MIN) & (near < best[l]);
                best[l] = if hit { near } else { best[l] };
                prim[l] = if hit { c as i32 + 1 } else { prim[l] };
                axis[l] = if hit { na } else { axis[l] };
            }
        }
        // Hit points, face coordinates and pixel footprints. The footprint is
        // the length on the face of the pixel's major axis, (t/f)·|d|/|d_a|:
        // the ray-normal footprint (≤ depth/f) stretched by 1/cos(incidence).
        let inv_f2 = self.inv_fx * self.inv_fy;
        let mut pb = [0.0f32; L];
        let mut pc = [0.0f32; L];
        let mut py = [0.0f32; L];
        let mut pz = [0.0f32; L];
        let mut fp2 = [0.0f32; L];
        let mut face = [0u32; L];
        let mut mat_idx = [0u32; L];
        let mut ok = [0u32; L];
        for l in 0..L {
            let t = best[l];
            let a = axis[l];
            let (d0, d1, d2) = (d[0][l], d[1][l], d[2][l]);
            let (x, y, z) = (
                self.origin[0] + t * d0,
                self.origin[1] + t * d1,
                self.origin[2] + t * d2,
            );
            let da = if a == 0 {
                d0
            } else if a == 1 {
                d1
            } else {
                d2
            };
            pb[l] = if a == 0 { y } else { x };
            pc[l] = if a == 2 { y } else { z };
            py[l] = y;
            pz[l] = z;
            fp2[l] = t * t * inv_f2 * (d0 * d0 + d1 * d1 + d2 * d2) / (da * da);
            let f = 2 * a as u32 + u32::from(da < 0.0);
            face[l] = f;
            mat_idx[l] = prim[l] as u32 * 6 + f;
            ok[l] = u32::from((t > 0.0) & (t < f32::INFINITY));
        }
        for l in 0..L {
            ids[l] = (prim[l] as u32 * 8 + face[l]) as u16;
        }
        // Materials (a gather from a small table; one lookup when the whole
        // packet is on one face, the common case).
        let mut ma = [0.0f32; L];
        let mut mb = [0.0f32; L];
        let mut s = [0.0f32; L];
        let mut q = [0.0f32; L];
        let mut tpm = [0.0f32; L];
        let mut base = [0u32; L];
        let mut screen = [false; L];
        // (An OR of XORs rather than `all`: one vector reduction, no early
        // exit through lane-by-lane reloads.)
        let mut mixed = 0u32;
        for l in 0..L {
            mixed |= mat_idx[l] ^ mat_idx[0];
        }
        if mixed == 0 {
            let m = self
                .mats
                .get(mat_idx[0] as usize)
                .copied()
                .unwrap_or_default();
            let (o1, o2) = if m.swap {
                (m.offset[1], m.offset[0])
            } else {
                (m.offset[0], m.offset[1])
            };
            for l in 0..L {
                let (s0, q0) = if m.swap {
                    (pc[l], pb[l])
                } else {
                    (pb[l], pc[l])
                };
                s[l] = (s0 + o1) * m.texels_per_m;
                q[l] = (q0 + o2) * m.texels_per_m;
            }
            ma = [m.a; L];
            mb = [m.b; L];
            tpm = [m.texels_per_m; L];
            base = [m.tex_base; L];
            screen = [m.screen; L];
        } else if let Some((i0, i1)) = two_values(&mat_idx).filter(|_| L >= 16) {
            // Two faces (the common case on edges): per-lane selects between
            // two materials, the same arithmetic as the general case below.
            // (Only with 16 lanes: with 8, the loop below is as fast.)
            let get = |i: u32| self.mats.get(i as usize).copied().unwrap_or_default();
            let (m0, m1) = (get(i0), get(i1));
            for l in 0..L {
                let c = mat_idx[l] == i0;
                let sel = |x: f32, y: f32| if c { x } else { y };
                let (a, b, t) = (
                    sel(m0.a, m1.a),
                    sel(m0.b, m1.b),
                    sel(m0.texels_per_m, m1.texels_per_m),
                );
                let (o0, o1) = (
                    sel(m0.offset[0], m1.offset[0]),
                    sel(m0.offset[1], m1.offset[1]),
                );
                let swap = if c { m0.swap } else { m1.swap };
                ma[l] = a;
                mb[l] = b;
                let (s0, q0) = (pb[l] + o0, pc[l] + o1);
                let (s0, q0) = if swap { (q0, s0) } else { (s0, q0) };
                s[l] = s0 * t;
                q[l] = q0 * t;
                tpm[l] = t;
                base[l] = if c { m0.tex_base } else { m1.tex_base };
                screen[l] = if c { m0.screen } else { m1.screen };
            }
        } else {
            for l in 0..L {
                let m = self
                    .mats
                    .get(mat_idx[l] as usize)
                    .copied()
                    .unwrap_or_default();
                ma[l] = m.a;
                mb[l] = m.b;
                let (s0, q0) = (pb[l] + m.offset[0], pc[l] + m.offset[1]);
                let (s0, q0) = if m.swap { (q0, s0) } else { (s0, q0) };
                s[l] = s0 * m.texels_per_m;
                q[l] = q0 * m.texels_per_m;
                tpm[l] = m.texels_per_m;
                base[l] = m.tex_base;
                screen[l] = m.screen;
            }
        }
        let any_screen = screen.iter().any(|&x| x);
        // Trilinear texture lookup: level of detail, indices, then loads.
        let max_level = tex.levels.saturating_sub(1) as i32;
        let n_log2 = tex.size_log2 as i32;
        let mut idx0 = [0u32; L];
        let mut idx1 = [0u32; L];
        let mut fr = [[0.0f32; L]; 4];
        let mut wl = [0.0f32; L];
        for l in 0..L {
            let lod = 0.5 * fast_log2(fp2[l] * tpm[l] * tpm[l]) + LOD_BIAS;
            let lod = fmin(fmax(lod, 0.0), max_level as f32);
            let l0 = floor_i32(lod).0;
            let l1 = if l0 + 1 < max_level {
                l0 + 1
            } else {
                max_level
            };
            wl[l] = lod - l0 as f32;
            let (i0, ax0, ay0) = quad_index(s[l], q[l], l0, n_log2, base[l]);
            let (i1, ax1, ay1) = quad_index(s[l], q[l], l1, n_log2, base[l]);
            idx0[l] = i0;
            idx1[l] = i1;
            fr[0][l] = ax0;
            fr[1][l] = ay0;
            fr[2][l] = ax1;
            fr[3][l] = ay1;
        }
        let quad0 = g.gather(tex.data, &idx0);
        let quad1 = g.gather(tex.data, &idx1);
        // Masks as bit patterns (all ones / zero), so that the selects below
        // are bitwise operations the compiler always vectorizes.
        let mut okm = [0u32; L];
        for l in 0..L {
            okm[l] = 0u32.wrapping_sub(ok[l]);
        }
        for l in 0..L {
            let a0 = bilinear_quad(quad0[l], fr[0][l], fr[1][l]);
            let a1 = bilinear_quad(quad1[l], fr[2][l], fr[3][l]);
            let tv = a0 + wl[l] * (a1 - a0);
            let r = ma[l] + mb[l] * tv;
            vals[l] = f32::from_bits(r.to_bits() & okm[l]);
        }
        if any_screen {
            for l in 0..L {
                let sv = self.screen.shade(py[l], pz[l], fp2[l].sqrt());
                let m = okm[l] & 0u32.wrapping_sub(u32::from(screen[l]));
                vals[l] = f32::from_bits((sv.to_bits() & m) | (vals[l].to_bits() & !m));
            }
        }
    }
}
