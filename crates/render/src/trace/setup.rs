//! The per-frame set-up: constants of the frame and the tile culling lists.

use nalgebra::Isometry3;

use super::{BoxRel, FaceMat, Renderer, ScreenF32, TILE};
use crate::camera::PinholeCamera;
use crate::scene::{Material, Scene, SceneState};

impl Renderer {
    /// Candidate boxes of tile `(ty, tx)`.
    #[inline]
    pub(super) fn candidates(&self, ty: usize, tx: usize) -> &[u16] {
        let stride = self.frame.boxes.len();
        let t = ty * self.tiles_x + tx;
        let n = self.tile_counts.get(t).copied().unwrap_or(0) as usize;
        self.tile_items
            .get(t * stride..t * stride + n)
            .unwrap_or(&[])
    }

    /// Fills the per-frame constants and the tile culling lists.
    pub(super) fn setup(
        &mut self,
        scene: &Scene,
        state: &SceneState,
        camera: &PinholeCamera,
        pose: &Isometry3<f64>,
    ) {
        let f = &mut self.frame;
        let o = pose.translation.vector;
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        f.origin = [o.x as f32, o.y as f32, o.z as f32];
        for k in 0..3 {
            f.ex[k] = m[(k, 0)] as f32;
            f.ey[k] = m[(k, 1)] as f32;
            f.ez[k] = m[(k, 2)] as f32;
        }
        f.inv_fx = (1.0 / camera.fx) as f32;
        f.inv_fy = (1.0 / camera.fy) as f32;
        f.cx = camera.cx as f32;
        f.cy = camera.cy as f32;
        let rel = |p: &nalgebra::Point3<f64>| {
            [(p.x - o.x) as f32, (p.y - o.y) as f32, (p.z - o.z) as f32]
        };
        f.room_min = rel(&scene.room.min);
        f.room_max = rel(&scene.room.max);
        f.boxes.clear();
        f.boxes.extend(scene.boxes.iter().map(|b| BoxRel {
            min: rel(&b.aabb.min),
            max: rel(&b.aabb.max),
        }));
        let tex = scene.textures.flat();
        let face_mat = |mat: &Material, face: usize| {
            let shade = scene.shading[face];
            FaceMat {
                a: shade * (mat.mean - 0.5 * mat.contrast),
                b: shade * mat.contrast,
                texels_per_m: mat.texels_per_m,
                offset: mat.offset_m,
                swap: mat.swap_axes,
                screen: false,
                tex_base: tex.stride * mat.texture.index() as u32,
            }
        };
        f.mats.clear();
        for face in 0..6 {
            let fm = face_mat(&scene.room_materials[face], face);
            f.mats.push(fm);
        }
        for (bi, b) in scene.boxes.iter().enumerate() {
            for face in 0..6 {
                let mut fm = face_mat(&b.material, face);
                fm.screen = bi == scene.screen_box && face == 0;
                f.mats.push(fm);
            }
        }
        let tv = &scene.tv;
        let (cos, sin, shift) = tv.content_placement(state);
        f.screen = ScreenF32 {
            cy: tv.centre.y as f32,
            cz: tv.centre.z as f32,
            cos: cos as f32,
            sin: sin as f32,
            shift: [shift.x as f32, shift.y as f32],
            square: tv.square_m as f32,
            half_board: [
                (0.5 * tv.squares[0] as f64 * tv.square_m) as f32,
                (0.5 * tv.squares[1] as f64 * tv.square_m) as f32,
            ],
            white: tv.levels[0],
            black: tv.levels[1],
            background: tv.levels[2],
        };

        // Tile culling: projected bounding rectangle of each box, 1.5 px margin
        // (covers the ±0.5 px supersampling offsets); boxes crossing the
        // camera plane are kept everywhere.
        let (w, h) = (camera.width, camera.height);
        self.tiles_x = w.div_ceil(TILE);
        let tiles_y = h.div_ceil(TILE);
        let nb = scene.boxes.len();
        self.tile_counts.clear();
        self.tile_counts.resize(self.tiles_x * tiles_y, 0);
        self.tile_items.resize(self.tiles_x * tiles_y * nb, 0);
        let world_to_cam = pose.inverse();
        for (bi, b) in scene.boxes.iter().enumerate() {
            let mut lo = [f64::INFINITY; 2];
            let mut hi = [f64::NEG_INFINITY; 2];
            let mut all_behind = true;
            let mut straddles = false;
            for c in b.aabb.corners() {
                let pc = world_to_cam * c;
                if pc.z > 1e-3 {
                    all_behind = false;
                    let u = camera.fx * pc.x / pc.z + camera.cx;
                    let v = camera.fy * pc.y / pc.z + camera.cy;
                    lo = [lo[0].min(u), lo[1].min(v)];
                    hi = [hi[0].max(u), hi[1].max(v)];
                } else {
                    straddles = true;
                }
            }
            if all_behind {
                continue;
            }
            let (tx0, tx1, ty0, ty1) = if straddles {
                (0, self.tiles_x - 1, 0, tiles_y - 1)
            } else {
                let margin = 1.5;
                let (u0, u1) = (lo[0] - margin, hi[0] + margin);
                let (v0, v1) = (lo[1] - margin, hi[1] + margin);
                if u1 < -0.5 || v1 < -0.5 || u0 > w as f64 || v0 > h as f64 {
                    continue;
                }
                let clamp_tile = |x: f64, n: usize| ((x.max(0.0) as usize) / TILE).min(n - 1);
                (
                    clamp_tile(u0, self.tiles_x),
                    clamp_tile(u1, self.tiles_x),
                    clamp_tile(v0, tiles_y),
                    clamp_tile(v1, tiles_y),
                )
            };
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    let t = ty * self.tiles_x + tx;
                    let n = self.tile_counts[t] as usize;
                    self.tile_items[t * nb + n] = bi as u16;
                    self.tile_counts[t] += 1;
                }
            }
        }
    }
}
