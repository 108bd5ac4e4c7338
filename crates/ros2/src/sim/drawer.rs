//! What draws the simulated camera's images: the renderer's kitchen or a procedural
//! texture on the TV plane.

use super::Images;
use crate::texture::TextureCamera;
use gazestab_core::robot::Robot;
use gazestab_sim::experiment::CameraError;
use gazestab_sim::world::CameraView;

/// The image source, ready to draw.
pub(super) enum Drawer {
    Rendered(Box<RenderedDrawer>),
    Texture(TextureCamera),
}

/// The renderer's scene, renderer and camera.
pub(super) struct RenderedDrawer {
    scene: gazestab_render::Scene,
    renderer: gazestab_render::Renderer,
    camera: gazestab_render::PinholeCamera,
}

impl Drawer {
    /// The source `kind` for `robot`'s camera (`seed`: the texture's; `square_m`: the side of
    /// the rendered TV picture's chessboard squares).
    pub(super) fn new(
        kind: Images,
        robot: &Robot,
        seed: u64,
        square_m: f64,
    ) -> Result<Drawer, CameraError> {
        let k = robot.intrinsics;
        Ok(match kind {
            Images::Texture => Drawer::Texture(TextureCamera::new(k, seed)),
            Images::Rendered => {
                let camera: gazestab_render::PinholeCamera = k;
                camera.validate()?;
                Drawer::Rendered(Box::new(RenderedDrawer {
                    scene: gazestab_render::Scene::kitchen().with_chessboard_square(square_m),
                    renderer: gazestab_render::Renderer::new(),
                    camera,
                }))
            }
        })
    }

    /// Draws `view` into `out` (mono8, resized to the image).
    pub(super) fn draw(&mut self, view: &CameraView, out: &mut Vec<u8>) {
        match self {
            Drawer::Texture(t) => t.render(view, out),
            Drawer::Rendered(r) => {
                let RenderedDrawer {
                    scene,
                    renderer,
                    camera,
                } = &mut **r;
                out.resize(camera.width * camera.height, 0);
                // As experiment::RenderedCamera's.
                let state = gazestab_sim::experiment::scene_state(view, scene);
                if renderer
                    .render(scene, &state, camera, &view.scene_from_camera(), out)
                    .is_err()
                {
                    out.fill(128);
                }
            }
        }
    }

    /// What draws the images, for the report.
    pub(super) fn describe(&self) -> &'static str {
        match self {
            Drawer::Rendered(_) => "gazestab::render (kitchen scene, TV chessboard)",
            Drawer::Texture(_) => {
                "gazestab::ros2::TextureCamera (procedural texture on the TV plane)"
            }
        }
    }
}
