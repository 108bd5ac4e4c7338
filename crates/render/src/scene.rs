//! Scene geometry: a kitchen-like room made of axis-aligned boxes, with a TV
//! screen showing a movable chessboard (SPEC §5, External Target).
//!
//! World frame: ROS convention, metres, x forward, y left, z up; the floor is
//! `z = 0`; the robot stands at the origin facing +x. All solids are
//! axis-aligned boxes (their faces are the only surfaces), the room is a box
//! seen from inside. Ray casting against ≈ 30 boxes is exact and fast.

use std::sync::{Arc, OnceLock};

use nalgebra::{Point2, Point3, Vector2, Vector3};

use super::texture::{TextureBank, TextureKind};

/// Axis-aligned box, `min ≤ max` componentwise (metres, world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Minimum corner (m).
    pub min: Point3<f64>,
    /// Maximum corner (m).
    pub max: Point3<f64>,
}

impl Aabb {
    /// Box from two opposite corners (m), in any order.
    pub fn new(a: [f64; 3], b: [f64; 3]) -> Self {
        Self {
            min: Point3::new(a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])),
            max: Point3::new(a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])),
        }
    }

    /// The eight corners.
    pub fn corners(&self) -> [Point3<f64>; 8] {
        let (a, b) = (self.min, self.max);
        [
            Point3::new(a.x, a.y, a.z),
            Point3::new(b.x, a.y, a.z),
            Point3::new(a.x, b.y, a.z),
            Point3::new(b.x, b.y, a.z),
            Point3::new(a.x, a.y, b.z),
            Point3::new(b.x, a.y, b.z),
            Point3::new(a.x, b.y, b.z),
            Point3::new(b.x, b.y, b.z),
        ]
    }

    /// `true` if `p` is inside or on the boundary.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
}

/// Appearance of a textured surface: albedo = `mean + contrast · (tex − 0.5)`,
/// with `tex` the baked texture sampled at `texels_per_m` (texture texels per
/// metre of surface) and offset `offset_m` (m), then multiplied by the
/// per-orientation shading of the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Which baked texture.
    pub texture: TextureKind,
    /// Texture density on the surface (texels per metre); 400 ↔ 2.5 mm texels,
    /// i.e. ≈ 1 texel per pixel at 1.1 m with the default 70° camera.
    pub texels_per_m: f32,
    /// Mean albedo (0–1).
    pub mean: f32,
    /// Albedo contrast (0–2): peak-to-peak range for a texture spanning 0–1.
    pub contrast: f32,
    /// Offset of the texture on the surface (m, along the two face axes), to
    /// decorrelate surfaces sharing a texture.
    pub offset_m: [f32; 2],
    /// Swap the two face axes (turns wood grain by 90°).
    pub swap_axes: bool,
}

impl Material {
    /// A material with the default density of 400 texels/m (2.5 mm texels).
    pub const fn new(texture: TextureKind, mean: f32, contrast: f32, offset_m: [f32; 2]) -> Self {
        Self {
            texture,
            texels_per_m: 400.0,
            mean,
            contrast,
            offset_m,
            swap_axes: false,
        }
    }

    /// Same material with the face axes swapped.
    pub const fn swapped(mut self) -> Self {
        self.swap_axes = true;
        self
    }
}

/// A solid box of the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneBox {
    /// Human-readable name (for debugging and tests).
    pub name: &'static str,
    /// Extent (m).
    pub aabb: Aabb,
    /// Appearance of all its faces (except the screen face of the TV screen).
    pub material: Material,
}

/// The TV screen and the chessboard it displays (SPEC §5, External Target).
///
/// The screen is the −x face (facing the robot) of the scene box
/// [`Scene::screen_box`]. Screen coordinates `(a, b)` (m) have their origin at
/// the screen centre, `a` to the robot's right (−y) and `b` up (+z). The
/// displayed picture — a chessboard on a uniform dark background — moves
/// rigidly in the screen plane according to [`SceneState`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TvScreen {
    /// Centre of the screen surface (m, world); also the fixation point.
    pub centre: Point3<f64>,
    /// Half width (m) along the screen's `a` axis (−y world): 0.60 m, a 55″ 16:9 TV.
    pub half_width: f64,
    /// Half height (m) along `b` (+z world): 0.34 m.
    pub half_height: f64,
    /// Viewpoint (m, world) from which the content displacement angles of
    /// [`SceneState`] are measured: the cyclopean point between the two eye
    /// cameras at zero pose, (0.243, 0, 1.6675).
    pub viewpoint: Point3<f64>,
    /// Side of a chessboard square (m): 8 cm, ≈ 19 px at 1.96 m.
    pub square_m: f64,
    /// Number of squares along `a` and `b`: 30 × 20 (2.4 × 1.6 m), so the
    /// board fills the whole screen even when displaced by 0.2 m; the count
    /// is even so that an inner corner lies at the board centre, which is the
    /// fixation point at rest.
    pub squares: [u32; 2],
    /// Brightness of white squares, black squares and the background (0–1).
    pub levels: [f32; 3],
}

impl TvScreen {
    /// Distance (m) from [`Self::viewpoint`] to the screen plane.
    pub fn viewing_distance(&self) -> f64 {
        self.centre.x - self.viewpoint.x
    }

    /// Screen coordinates `(a, b)` (m) of a world point (projected on the plane).
    pub fn screen_coords(&self, p: &Point3<f64>) -> Point2<f64> {
        Point2::new(-(p.y - self.centre.y), p.z - self.centre.z)
    }

    /// World point of screen coordinates `(a, b)` (m).
    pub fn world_point(&self, s: &Point2<f64>) -> Point3<f64> {
        Point3::new(self.centre.x, self.centre.y - s.x, self.centre.z + s.y)
    }

    /// `true` if screen coordinates `s` are on the screen.
    pub fn on_screen(&self, s: &Point2<f64>) -> bool {
        s.x.abs() <= self.half_width && s.y.abs() <= self.half_height
    }

    /// Rigid placement of the picture at `state`: returns `(cos θ, sin θ,
    /// shift)` such that a picture point `c` appears at screen coordinates
    /// `R(θ) c + shift`.
    pub fn content_placement(&self, state: &SceneState) -> (f64, f64, Vector2<f64>) {
        let d = self.viewing_distance();
        // Azimuth + = to the robot's left (+y world) = −a; elevation + = up (+b).
        let shift = Vector2::new(
            -d * state.tv_azimuth_rad.tan(),
            d * state.tv_elevation_rad.tan(),
        );
        let (s, c) = state.tv_roll_rad.sin_cos();
        (c, s, shift)
    }

    /// Picture coordinates of screen coordinates `s` at `state`.
    pub fn screen_to_picture(&self, state: &SceneState, s: &Point2<f64>) -> Point2<f64> {
        let (c, sn, shift) = self.content_placement(state);
        let r = s.coords - shift;
        Point2::new(c * r.x + sn * r.y, -sn * r.x + c * r.y)
    }

    /// Screen coordinates of picture coordinates `p` at `state`.
    pub fn picture_to_screen(&self, state: &SceneState, p: &Point2<f64>) -> Point2<f64> {
        let (c, sn, shift) = self.content_placement(state);
        Point2::new(c * p.x - sn * p.y + shift.x, sn * p.x + c * p.y + shift.y)
    }
}

/// Time-varying state of the scene read by the renderer: the displacement of
/// the TV picture (External Target perturbation, SPEC §5: 0.1 rad amplitude).
///
/// The angles are those under which the picture's displacement is seen from
/// [`TvScreen::viewpoint`]: the shift in the screen plane is `D · tan(angle)`
/// with `D` = [`TvScreen::viewing_distance`] (≈ 1.957 m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SceneState {
    /// Horizontal displacement of the picture (rad), positive to the robot's
    /// left (+y, the ROS yaw sense).
    pub tv_azimuth_rad: f64,
    /// Vertical displacement of the picture (rad), positive up (+z).
    pub tv_elevation_rad: f64,
    /// In-plane rotation of the picture about its centre (rad), positive
    /// counter-clockwise as seen by the robot.
    pub tv_roll_rad: f64,
}

/// Which surface a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// An inner face of the room (walls, floor, ceiling).
    Room,
    /// A face of scene box `i` (index into [`Scene::boxes`]).
    Box(usize),
}

/// A ray–scene intersection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Ray parameter: hit point = origin + `t` · direction (units of the direction).
    pub t: f64,
    /// Hit point (m, world).
    pub point: Point3<f64>,
    /// Axis (0 = x, 1 = y, 2 = z) of the face normal.
    pub axis: usize,
    /// Sign of the face normal (towards the viewer): +1 or −1.
    pub normal_sign: f64,
    /// Which surface.
    pub surface: Surface,
}

impl RayHit {
    /// Face normal (unit, towards the viewer).
    pub fn normal(&self) -> Vector3<f64> {
        let mut n = Vector3::zeros();
        n[self.axis] = self.normal_sign;
        n
    }
}

/// The static scene: room, furniture, TV, textures and lighting. Built once;
/// the time-varying part is [`SceneState`].
#[derive(Debug, Clone)]
pub struct Scene {
    /// The room, seen from inside (m).
    pub room: Aabb,
    /// Materials of the room's faces, indexed by inward normal
    /// (0: −x, 1: +x, 2: −y, 3: +y, 4: −z, 5: +z), i.e. front wall, back
    /// wall, left wall, right wall, ceiling, floor.
    pub room_materials: [Material; 6],
    /// Solid boxes (furniture, objects, the TV).
    pub boxes: Vec<SceneBox>,
    /// Index in [`Self::boxes`] of the TV screen box; its −x face shows the picture.
    pub screen_box: usize,
    /// The TV screen and its picture.
    pub tv: TvScreen,
    /// Diffuse shading factor per face normal direction (same indexing as
    /// [`Self::room_materials`]): ambient 0.55 + 0.45 · max(0, n · L) for a
    /// light from above, slightly from the robot's side and left,
    /// L ∝ (−0.35, 0.25, 1).
    pub shading: [f32; 6],
    /// Baked textures (shared between clones).
    pub textures: Arc<TextureBank>,
}

/// The shared texture bank, baked on first use.
fn texture_bank() -> Arc<TextureBank> {
    static BANK: OnceLock<Arc<TextureBank>> = OnceLock::new();
    BANK.get_or_init(|| Arc::new(TextureBank::bake())).clone()
}

/// Index of a face by its normal: axis `k` and sign `s` → `2k + (s > 0)`.
pub fn normal_index(axis: usize, positive: bool) -> usize {
    2 * axis + usize::from(positive)
}

impl Scene {
    /// This scene with the TV picture's chessboard squares `square_m` wide (m, > 0): as many
    /// more squares (an even count, so that an inner corner stays at the board's centre) as
    /// keep the board at least as large as before. The same scene for its own square size.
    pub fn with_chessboard_square(mut self, square_m: f64) -> Scene {
        let tv = &mut self.tv;
        if !(square_m.is_finite() && square_m > 0.0) || square_m == tv.square_m {
            return self;
        }
        for n in &mut tv.squares {
            let extent = f64::from(*n) * tv.square_m;
            // (less a hair, so that an exact multiple is not rounded up by its last bit)
            *n = 2 * (extent / (2.0 * square_m) - 1e-9).ceil() as u32;
        }
        tv.square_m = square_m;
        self
    }

    /// The default kitchen-like room (see the [`crate`] docs for the
    /// layout): room x ∈ [−2.5, 3.0], y ∈ [−2.5, 2.5], z ∈ [0, 2.7] m; TV
    /// screen at x = 2.2 m centred on (2.2, 0, 1.6); kitchen counters and wall
    /// cabinets along the front wall; an island with objects on the left, a
    /// table with a box on the right, a pendant lamp, a tall shelf, pictures.
    pub fn kitchen() -> Self {
        use TextureKind::{Blotches, Plaster, Tiles, Wood};
        let m = Material::new;
        let wood_a = m(Wood, 0.55, 0.55, [0.0, 0.0]);
        let wood_b = m(Wood, 0.45, 0.6, [0.7, 0.3]).swapped();
        let wood_c = m(Wood, 0.62, 0.5, [1.3, 0.9]);
        let stone = m(Blotches, 0.5, 0.45, [0.2, 1.1]);
        let plastic = m(Plaster, 0.08, 0.08, [0.0, 0.0]);
        let metal = m(Plaster, 0.35, 0.25, [0.4, 0.4]);
        let pack1 = m(Blotches, 0.55, 0.8, [0.9, 0.1]);
        let pack2 = m(Blotches, 0.45, 0.8, [1.7, 2.1]);
        let poster = m(Blotches, 0.5, 0.9, [0.3, 1.9]);
        let mut boxes = Vec::new();
        let mut add = |name: &'static str, a: [f64; 3], b: [f64; 3], material: Material| {
            boxes.push(SceneBox {
                name,
                aabb: Aabb::new(a, b),
                material,
            });
            boxes.len() - 1
        };
        // TV: a thin screen slab on a body, on a pole, above a sideboard.
        let screen_box = add(
            "tv_screen",
            [2.200, -0.600, 1.260],
            [2.205, 0.600, 1.940],
            plastic,
        );
        add(
            "tv_body",
            [2.205, -0.625, 1.235],
            [2.260, 0.625, 1.965],
            plastic,
        );
        add(
            "tv_pole",
            [2.260, -0.040, 0.550],
            [2.340, 0.040, 1.300],
            metal,
        );
        add(
            "sideboard",
            [2.250, -0.800, 0.000],
            [2.750, 0.800, 0.550],
            wood_b,
        );
        // Kitchen counters along the front wall, left (+y) and right (−y).
        add(
            "counter_left",
            [2.400, 0.950, 0.000],
            [3.000, 2.500, 0.880],
            wood_a,
        );
        add(
            "countertop_left",
            [2.380, 0.950, 0.880],
            [3.000, 2.500, 0.920],
            stone,
        );
        add(
            "counter_right",
            [2.400, -2.500, 0.000],
            [3.000, -0.950, 0.880],
            wood_a,
        );
        add(
            "countertop_right",
            [2.380, -2.500, 0.880],
            [3.000, -0.950, 0.920],
            stone,
        );
        add(
            "wall_cabinet_left",
            [2.650, 1.000, 1.450],
            [3.000, 2.500, 2.250],
            wood_c,
        );
        add(
            "wall_cabinet_right",
            [2.650, -2.500, 1.450],
            [3.000, -1.000, 2.250],
            wood_c,
        );
        // Island with two packages (left, 1.3–1.8 m away).
        add(
            "island",
            [1.550, 0.700, 0.000],
            [2.050, 1.600, 0.900],
            wood_b,
        );
        add(
            "island_top",
            [1.520, 0.670, 0.900],
            [2.080, 1.630, 0.940],
            stone,
        );
        add(
            "package_tall",
            [1.700, 0.850, 0.940],
            [1.780, 1.050, 1.240],
            pack1,
        );
        add(
            "package_flat",
            [1.800, 1.200, 0.940],
            [1.950, 1.450, 1.060],
            pack2,
        );
        // Table with a box (right, 1.2–1.9 m away).
        add(
            "table_top",
            [1.400, -1.700, 0.720],
            [2.100, -0.800, 0.760],
            wood_c,
        );
        for (name, x, y) in [
            ("table_leg_1", 1.42, -1.68),
            ("table_leg_2", 2.03, -1.68),
            ("table_leg_3", 1.42, -0.87),
            ("table_leg_4", 2.03, -0.87),
        ] {
            add(name, [x, y, 0.0], [x + 0.05, y + 0.05, 0.72], wood_c);
        }
        add(
            "table_box",
            [1.600, -1.300, 0.760],
            [1.800, -1.050, 0.980],
            pack2,
        );
        // Pendant lamp hanging from the ceiling (upper left, ≈ 1.3 m away).
        add(
            "lamp_shade",
            [1.450, 0.450, 2.050],
            [1.700, 0.700, 2.250],
            metal,
        );
        add(
            "lamp_cord",
            [1.570, 0.570, 2.250],
            [1.580, 0.580, 2.700],
            plastic,
        );
        // Tall shelf on the right, pictures on the walls.
        add(
            "shelf",
            [1.900, -2.500, 0.000],
            [2.300, -1.900, 2.000],
            wood_a,
        );
        add(
            "picture_front",
            [2.980, -0.500, 2.020],
            [3.000, 0.500, 2.550],
            poster,
        );
        add(
            "picture_left",
            [0.500, 2.480, 1.200],
            [1.500, 2.500, 1.900],
            pack1,
        );
        add(
            "picture_right",
            [0.300, -2.500, 1.100],
            [1.200, -2.480, 1.800],
            poster,
        );

        let light = Vector3::new(-0.35, 0.25, 1.0).normalize();
        let mut shading = [0.0f32; 6];
        for (k, s) in shading.iter_mut().enumerate() {
            let mut n = Vector3::<f64>::zeros();
            n[k / 2] = if k % 2 == 1 { 1.0 } else { -1.0 };
            *s = (0.55 + 0.45 * n.dot(&light).max(0.0)) as f32;
        }
        Self {
            room: Aabb::new([-2.5, -2.5, 0.0], [3.0, 2.5, 2.7]),
            room_materials: [
                m(Plaster, 0.62, 0.55, [0.0, 0.0]), // front wall (x = 3.0)
                m(Plaster, 0.62, 0.55, [1.1, 0.5]), // back wall (x = −2.5)
                m(Plaster, 0.58, 0.55, [0.6, 1.7]), // left wall (y = 2.5)
                m(Plaster, 0.58, 0.55, [2.0, 0.2]), // right wall (y = −2.5)
                m(Plaster, 0.78, 0.35, [0.3, 0.8]), // ceiling (z = 2.7)
                m(Tiles, 0.55, 0.75, [0.0, 0.0]),   // floor (z = 0)
            ],
            boxes,
            screen_box,
            tv: TvScreen {
                centre: Point3::new(2.2, 0.0, 1.6),
                half_width: 0.60,
                half_height: 0.34,
                viewpoint: Point3::new(0.243, 0.0, 1.6675),
                square_m: 0.08,
                squares: [30, 20],
                levels: [0.92, 0.08, 0.22],
            },
            shading,
            textures: texture_bank(),
        }
    }

    /// The fixation point: the centre of the TV screen (m, world).
    pub fn fixation_point(&self) -> Point3<f64> {
        self.tv.centre
    }

    /// Casts the ray `origin + t · dir`, `t > t_min`, and returns the nearest
    /// hit (f64, exact). The geometry does not depend on the [`SceneState`].
    /// Returns `None` for non-finite input or if nothing is hit (only possible
    /// from outside the room).
    pub fn cast_ray(&self, origin: &Point3<f64>, dir: &Vector3<f64>, t_min: f64) -> Option<RayHit> {
        self.cast_ray_where(origin, dir, t_min, |_| true)
    }

    /// [`Self::cast_ray`] testing only the boxes `i` with `keep(i)` (and the
    /// room): for callers that know, e.g. from projected bounds, which boxes
    /// the ray cannot hit.
    pub fn cast_ray_where(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        t_min: f64,
        keep: impl Fn(usize) -> bool,
    ) -> Option<RayHit> {
        if !(origin
            .coords
            .iter()
            .chain(dir.iter())
            .all(|c| c.is_finite()))
            || dir.norm_squared() == 0.0
        {
            return None;
        }
        let inv = dir.map(|c| 1.0 / c);
        let mut best: Option<(f64, usize, Surface)> = None;
        for (i, b) in self.boxes.iter().enumerate() {
            if !keep(i) {
                continue;
            }
            let mut t_near = f64::NEG_INFINITY;
            let mut t_far = f64::INFINITY;
            let mut axis = 0;
            for k in 0..3 {
                let t1 = (b.aabb.min[k] - origin[k]) * inv[k];
                let t2 = (b.aabb.max[k] - origin[k]) * inv[k];
                let (lo, hi) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                if lo > t_near {
                    t_near = lo;
                    axis = k;
                }
                t_far = t_far.min(hi);
            }
            if t_near <= t_far && t_near > t_min && best.is_none_or(|(bt, _, _)| t_near < bt) {
                best = Some((t_near, axis, Surface::Box(i)));
            }
        }
        // Room seen from inside: exit distance.
        let mut t_exit = f64::INFINITY;
        let mut exit_axis = 0;
        for k in 0..3 {
            // Farther of the two slab planes (robust to dir[k] = 0).
            let t = ((self.room.min[k] - origin[k]) * inv[k])
                .max((self.room.max[k] - origin[k]) * inv[k]);
            if t < t_exit {
                t_exit = t;
                exit_axis = k;
            }
        }
        if t_exit > t_min && t_exit.is_finite() && best.is_none_or(|(bt, _, _)| t_exit < bt) {
            best = Some((t_exit, exit_axis, Surface::Room));
        }
        best.map(|(t, axis, surface)| RayHit {
            t,
            point: origin + dir * t,
            axis,
            normal_sign: if dir[axis] > 0.0 { -1.0 } else { 1.0 },
            surface,
        })
    }

    /// `true` if the hit is on the TV screen face (where the picture is shown).
    pub fn is_screen(&self, hit: &RayHit) -> bool {
        hit.surface == Surface::Box(self.screen_box) && hit.axis == 0 && hit.normal_sign < 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smaller_squares_keep_the_board_covering_the_screen() {
        let k = Scene::kitchen();
        let s = Scene::kitchen().with_chessboard_square(0.03);
        assert_eq!(s.tv.square_m, 0.03);
        assert_eq!(s.tv.squares, [80, 54]); // 2.4 m / 0.03 = 80; 1.6 m / 0.03 = 53.3 → 54
        for i in 0..2 {
            assert_eq!(s.tv.squares[i] % 2, 0);
            let (new, old) = (
                f64::from(s.tv.squares[i]) * s.tv.square_m,
                f64::from(k.tv.squares[i]) * k.tv.square_m,
            );
            assert!(new >= old - 1e-12, "{new} < {old}");
        }
        assert_eq!(Scene::kitchen().with_chessboard_square(0.08).tv, k.tv);
        assert_eq!(Scene::kitchen().with_chessboard_square(f64::NAN).tv, k.tv);
    }

    #[test]
    fn central_ray_hits_the_tv_screen() {
        let s = Scene::kitchen();
        let o = Point3::new(0.243, 0.0465, 1.6675);
        let h = s.cast_ray(&o, &Vector3::x(), 0.0).unwrap();
        assert!(s.is_screen(&h));
        assert!((h.t - (2.2 - 0.243)).abs() < 1e-12);
        assert_eq!(s.fixation_point(), Point3::new(2.2, 0.0, 1.6));
    }

    #[test]
    fn rays_hit_walls_floor_and_ceiling_at_the_right_place() {
        let s = Scene::kitchen();
        let o = Point3::new(0.0, 0.0, 1.0);
        let up = s.cast_ray(&o, &Vector3::z(), 0.0).unwrap();
        assert_eq!(up.surface, Surface::Room);
        assert!((up.point.z - 2.7).abs() < 1e-12 && up.axis == 2 && up.normal_sign < 0.0);
        let down = s.cast_ray(&o, &-Vector3::z(), 0.0).unwrap();
        assert!(down.point.z.abs() < 1e-12 && down.normal_sign > 0.0);
        let back = s.cast_ray(&o, &-Vector3::x(), 0.0).unwrap();
        assert!((back.point.x + 2.5).abs() < 1e-12);
    }

    #[test]
    fn picture_placement_round_trips_and_has_the_stated_signs() {
        let tv = Scene::kitchen().tv;
        let st = SceneState {
            tv_azimuth_rad: 0.1,
            tv_elevation_rad: -0.05,
            tv_roll_rad: 0.3,
        };
        let p = Point2::new(0.12, -0.07);
        let back = tv.screen_to_picture(&st, &tv.picture_to_screen(&st, &p));
        assert!((back - p).norm() < 1e-12);
        // Azimuth > 0 moves the picture centre to +y (robot's left) by D·tan(0.1).
        let left = SceneState {
            tv_azimuth_rad: 0.1,
            ..Default::default()
        };
        let c = tv.world_point(&tv.picture_to_screen(&left, &Point2::origin()));
        assert!((c.y - tv.viewing_distance() * 0.1f64.tan()).abs() < 1e-12);
        let angle = ((c.y - tv.viewpoint.y) / (c.x - tv.viewpoint.x)).atan();
        assert!(
            (angle - 0.1).abs() < 1e-12,
            "seen from the viewpoint under 0.1 rad"
        );
    }

    #[test]
    fn nan_rays_do_not_hit() {
        let s = Scene::kitchen();
        assert!(s
            .cast_ray(&Point3::new(f64::NAN, 0.0, 1.0), &Vector3::x(), 0.0)
            .is_none());
        assert!(s
            .cast_ray(&Point3::new(0.0, 0.0, 1.0), &Vector3::zeros(), 0.0)
            .is_none());
    }
}
