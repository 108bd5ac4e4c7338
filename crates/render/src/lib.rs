//! CPU renderer of the robot's cameras, and ground-truth optical flow.
//!
//! A kitchen-like room of axis-aligned boxes with band-limited procedural
//! textures ([`texture`]), a TV screen showing a chessboard that can move
//! (SPEC §5, External Target), a pinhole camera model ([`camera`]), a fast
//! anti-aliased ray caster ([`trace`]) and the geometric optical flow between
//! two instants ([`ground_truth`]).
//!
//! # Conventions
//!
//! * World frame: ROS, metres, x forward, y left, z up, floor at z = 0; the
//!   robot stands at the origin facing +x; its left wide camera is at
//!   (0.243, 0.0465, 1.6675) m at zero pose.
//! * Camera poses are `world_from_camera: Isometry3<f64>` of the **optical
//!   frame** (z forward, x right, y down).
//! * Pixels follow OpenCV: integer coordinates at pixel centres, default
//!   principal point `((w − 1)/2, (h − 1)/2)`.
//! * Images are 8-bit gray, row-major, `width × height` bytes.
//!
//! # Scene layout (default [`Scene::kitchen`])
//!
//! | element | extent (m) |
//! |---|---|
//! | room | x ∈ [−2.5, 3.0], y ∈ [−2.5, 2.5], z ∈ [0, 2.7] |
//! | TV screen (picture on the −x face) | x = 2.200, y ∈ [−0.60, 0.60], z ∈ [1.26, 1.94]; centre (2.2, 0, 1.6) = fixation point; shows a chessboard of 8 cm squares (≈ 19 px) filling the screen, an inner corner at the centre at rest |
//! | TV body, pole, sideboard | behind/below the screen, x ∈ [2.2, 2.75] |
//! | counters + countertops | x ∈ [2.38, 3.0], |y| ∈ [0.95, 2.5], z ∈ [0, 0.92] |
//! | wall cabinets | x ∈ [2.65, 3.0], |y| ∈ [1.0, 2.5], z ∈ [1.45, 2.25] |
//! | island (+ 2 packages) | x ∈ [1.52, 2.08], y ∈ [0.67, 1.63], z ∈ [0, 0.94] (packages to 1.24) |
//! | table (+ 1 box) | x ∈ [1.4, 2.1], y ∈ [−1.7, −0.8], top z = 0.76 |
//! | pendant lamp | x ∈ [1.45, 1.7], y ∈ [0.45, 0.7], z ∈ [2.05, 2.25] + cord to the ceiling |
//! | tall shelf | x ∈ [1.9, 2.3], y ∈ [−2.5, −1.9], z ∈ [0, 2.0] |
//! | pictures | front wall above the TV, left and right walls |
//!
//! Lighting is a fixed diffuse term per face orientation
//! ([`Scene::shading`]); the TV picture is emissive (not shaded).
//!
//! # Example
//!
//! ```
//! use gazestab_render::{left_camera_zero_pose, PinholeCamera, Renderer, Scene, SceneState};
//! let scene = Scene::kitchen();
//! let camera = PinholeCamera::wide_default(); // 640×480, 70° HFOV
//! let mut image = vec![0u8; camera.pixel_count()];
//! Renderer::new()
//!     .render(&scene, &SceneState::default(), &camera, &left_camera_zero_pose(), &mut image)
//!     .unwrap();
//! ```

#![warn(missing_docs)]

pub mod camera;
pub mod ground_truth;
pub mod png;
pub mod scene;
pub mod texture;
pub mod trace;

pub use camera::{
    left_camera_position_zero_pose, left_camera_zero_pose, optical_pose, PinholeCamera,
};
pub use ground_truth::{ground_truth_flow, FlowStats};
pub use scene::{Scene, SceneState};
pub use trace::{RenderStats, Renderer};

/// Errors of the renderer and the ground-truth flow.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RenderError {
    /// An output buffer has the wrong length.
    BufferSize {
        /// Required length (elements).
        expected: usize,
        /// Given length (elements).
        got: usize,
    },
    /// The camera intrinsics are unusable (the reason is given).
    InvalidCamera(&'static str),
    /// A camera pose is not finite (NaN or infinite component).
    InvalidPose,
    /// A scene-state value is not finite.
    InvalidState,
    /// The scene has too many boxes for the 16-bit surface ids.
    SceneTooLarge,
    /// Writing a debug image failed (I/O or encoding).
    Image(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::BufferSize { expected, got } => {
                write!(f, "output buffer has {got} elements, {expected} required")
            }
            RenderError::InvalidCamera(why) => write!(f, "invalid camera: {why}"),
            RenderError::InvalidPose => write!(f, "camera pose is not finite"),
            RenderError::InvalidState => write!(f, "scene state is not finite"),
            RenderError::SceneTooLarge => write!(f, "scene has too many boxes"),
            RenderError::Image(why) => write!(f, "could not write image: {why}"),
        }
    }
}

impl std::error::Error for RenderError {}

impl From<gazestab_core::robot::IntrinsicsError> for RenderError {
    fn from(e: gazestab_core::robot::IntrinsicsError) -> Self {
        RenderError::InvalidCamera(e.0)
    }
}
