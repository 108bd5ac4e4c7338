//! MuJoCo's offscreen renderer as the evaluation camera's image source: [`MujocoFrames`]
//! draws the MJCF kitchen and chessboard ([`crate::mjcf`]) from a view's pose, for
//! [`RenderedCamera::with_frame_source`], so eq. 9 and the OKR's slip come from Farnebäck flow
//! of frames rendered by a renderer we did not write. The robot's own bodies (geom group 3)
//! are hidden; the camera sits at the eye's optical frame.
//!
//! Rendering is headless through EGL (Mesa's software renderer on a machine without a GPU:
//! `scripts/setup-mujoco.sh` installs it).

use crate::backend::{load, set_mocap, Loaded, MujocoError};
use crate::mjcf::board_pose;
use gazestab_core::robot::Robot;
use gazestab_sim::experiment::{CameraError, FrameSource, RenderedCamera};
use gazestab_sim::{CameraView, Scenario};
use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use std::sync::Arc;

/// See the module documentation.
pub struct MujocoFrames {
    loaded: Loaded,
    data: MjData<Arc<MjModel>>,
    renderer: MjRenderer,
    width: usize,
    height: usize,
}

impl MujocoFrames {
    /// A renderer of `scenario`'s MJCF world at the robot's image size.
    pub fn new(robot: &Robot, scenario: &Scenario) -> Result<MujocoFrames, MujocoError> {
        let loaded = load(robot, scenario)?;
        let (width, height) = (robot.intrinsics.width, robot.intrinsics.height);
        let mut renderer = MjRenderer::builder()
            .width(width as u32)
            .height(height as u32)
            .rgb(true)
            .depth(false)
            .camera(MjvCamera::new_fixed(loaded.render_camera))
            .build(&loaded.model)
            .map_err(|e| MujocoError::Model(format!("MuJoCo's offscreen renderer (EGL): {e}")))?;
        // Group 3 holds the robot's mass boxes: hidden from its own eye.
        renderer.opts_mut().geomgroup[3] = 0;
        let data = MjData::new(loaded.model.clone());
        Ok(MujocoFrames {
            loaded,
            data,
            renderer,
            width,
            height,
        })
    }

    /// A [`RenderedCamera`] whose frames MuJoCo renders.
    pub fn camera(robot: &Robot, scenario: &Scenario) -> Result<RenderedCamera, String> {
        let frames = MujocoFrames::new(robot, scenario).map_err(|e| e.to_string())?;
        RenderedCamera::with_frame_source(robot.intrinsics, robot.camera_rate_hz, Box::new(frames))
            .map_err(|e: CameraError| e.to_string())
    }
}

impl FrameSource for MujocoFrames {
    fn render(&mut self, view: &CameraView, out: &mut [u8]) -> Result<(), String> {
        if out.len() != self.width * self.height {
            return Err(format!(
                "frame buffer of {} pixels for a {}×{} camera",
                out.len(),
                self.width,
                self.height
            ));
        }
        let l = &self.loaded;
        set_mocap(&mut self.data, l.render_eye, &view.world_from_camera);
        let board = board_pose(&l.world.board_plane, view.target_centre);
        set_mocap(&mut self.data, l.board, &board);
        self.data.kinematics();
        self.data.camlight();
        self.renderer
            .sync_data(&mut self.data)
            .map_err(|e| e.to_string())?;
        self.renderer.render().map_err(|e| e.to_string())?;
        let rgb = self
            .renderer
            .rgb_flat()
            .ok_or_else(|| "the renderer returned no RGB image".to_string())?;
        for (g, p) in out.iter_mut().zip(rgb.chunks_exact(3)) {
            // ITU-R BT.601 luma, as a gray camera sees it.
            let y = 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32;
            *g = y.round().clamp(0.0, 255.0) as u8;
        }
        Ok(())
    }

    fn name(&self) -> String {
        "MuJoCo's offscreen renderer".into()
    }
}
