//! The paper's evaluation camera: frames rendered by [`gazestab_render`] from the simulated
//! camera pose, eq. (9) from OpenCV-exact Farnebäck flow of consecutive full-resolution frames
//! (what the paper measured), and the OKR's slip from [`SlipEstimator`] (what the robot
//! perceives: the same flow's half-resolution level, see [`SlipEstimator::estimate_from`]; one
//! computation serves both).

use super::{CameraError, EvaluationCamera, StageTimes};
use gazestab_flow::{
    stabilization_index_of_window, Farneback, FlowField, GrayView, Region, SlipConfig,
    SlipEstimator,
};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use crate::sensors::{CaptureRequest, FrameInfo, ImageNoise, SlipEstimate, SlipSource};
use crate::world::CameraView;
use gazestab_core::robot::Intrinsics;
use gazestab_render::{PinholeCamera, Renderer, Scene, SceneState};

/// Keeps every `every`-th frame, downscaled, for animations.
#[derive(Debug, Clone, Default)]
pub struct FrameRecorder {
    /// Keep one frame in `every`.
    pub every: u64,
    /// Keep frames up to this time (s).
    pub until_s: f64,
    /// Downscaling factor (1, 2, 4…).
    pub downscale: usize,
    /// Frames kept: (time, width, height, gray pixels).
    pub frames: Vec<(f64, usize, usize, Vec<u8>)>,
}

/// The built-in kitchen, built (its textures baked) once per process: the runs of a batch
/// share it.
fn kitchen() -> Arc<Scene> {
    static KITCHEN: OnceLock<Arc<Scene>> = OnceLock::new();
    KITCHEN.get_or_init(|| Arc::new(Scene::kitchen())).clone()
}

/// The renderer's scene state for `view`: the picture displaced by the world's offset on the
/// TV plane. The simulator's displacement is `+` to the right and the renderer's azimuth `+` to
/// the robot's left. The renderer turns angles into an offset at its own viewing distance
/// (the kitchen's 1.957 m); where the world's TV is at another distance from the eye
/// (`[scene] tv_distance_m`), the angles are those that give the world's offset, so the
/// rendered picture moves as the world's (and the geometric camera's) board does. At the
/// kitchen's own distance the angles pass unchanged (bit for bit).
pub fn scene_state(view: &CameraView, scene: &Scene) -> SceneState {
    let d = scene.tv.viewing_distance();
    let [h, v] = if (view.tv.distance_m - d).abs() <= 1e-9 * d {
        view.target_displacement
    } else {
        view.target_offset_m.map(|o| (o / d).atan())
    };
    SceneState {
        tv_azimuth_rad: -h,
        tv_elevation_rad: v,
        tv_roll_rad: 0.0,
    }
}

/// Another renderer than the built-in ray caster (e.g. MuJoCo's, in gazestab-mujoco): draws
/// the gray frame of a view into `out` (width × height of the camera, row-major).
pub trait FrameSource {
    /// Draws `view`; an error skips the sub-frame (counted in [`RenderedCamera::errors`]).
    fn render(&mut self, view: &CameraView, out: &mut [u8]) -> Result<(), String>;
    /// What draws the frames, for the metric's name.
    fn name(&self) -> String;
}

/// See the module documentation.
pub struct RenderedCamera {
    /// Draws the frames instead of the built-in renderer, if set.
    frames: Option<Box<dyn FrameSource>>,
    scene: Arc<Scene>,
    renderer: Renderer,
    camera: PinholeCamera,
    rate_hz: f64,
    /// The first sub-frame of the exposure (the frame itself without motion blur).
    sub: Vec<u8>,
    /// Later sub-frames, and the sum of all of them.
    extra: Vec<u8>,
    accum: Vec<u32>,
    subframes: u32,
    frame: Vec<u8>,
    prev: Vec<u8>,
    prev_t: Option<f64>,
    flow: Farneback,
    field: FlowField,
    slip: SlipEstimator,
    metrics: Vec<(f64, f64)>,
    /// Optional recording of frames (for the report's animations).
    pub recorder: Option<FrameRecorder>,
    /// Render or flow errors met (frames skipped).
    pub errors: u64,
    times: StageTimes,
    /// Read noise added to each completed frame (`[sensors.camera] noise_std`).
    noise: Option<ImageNoise>,
}

impl RenderedCamera {
    /// A camera with the robot's intrinsics looking into the built-in kitchen.
    ///
    /// Its flow (eq. 9's, whose half-resolution level is the OKR's slip) runs on one thread:
    /// the flow's last bits depend on its thread count, which the closed loop then carries into
    /// the trajectory, so a fixed count gives every run the same numbers whatever the machine's
    /// core count, whether alone (`gazestab run`) or in a parallel batch (`gazestab paper`,
    /// where one thread per flow is also the fastest).
    pub fn new(intrinsics: Intrinsics, rate_hz: f64) -> Result<RenderedCamera, CameraError> {
        let camera: PinholeCamera = intrinsics;
        camera.validate()?;
        let n = camera.width * camera.height;
        let slip = SlipEstimator::new(SlipConfig::default())?;
        let mut flow = Farneback::new(slip.config().params)?;
        flow.set_max_threads(1);
        // Eq. 9's flow also keeps the level and window the slip reads.
        let tap = slip.tap_for(camera.width, camera.height)?;
        flow.set_level_tap(Some(tap))?;
        Ok(RenderedCamera {
            frames: None,
            scene: kitchen(),
            renderer: Renderer::new(),
            camera,
            rate_hz,
            sub: vec![0; n],
            extra: vec![0; n],
            accum: vec![0; n],
            subframes: 0,
            frame: vec![0; n],
            prev: vec![0; n],
            prev_t: None,
            flow,
            field: FlowField::default(),
            slip,
            metrics: Vec::with_capacity(16),
            recorder: None,
            errors: 0,
            times: StageTimes::default(),
            noise: None,
        })
    }

    /// A camera like [`RenderedCamera::new`] whose frames `frames` draws (the flow, eq. 9 and
    /// the slip unchanged).
    pub fn with_frame_source(
        intrinsics: Intrinsics,
        rate_hz: f64,
        frames: Box<dyn FrameSource>,
    ) -> Result<RenderedCamera, CameraError> {
        let mut c = RenderedCamera::new(intrinsics, rate_hz)?;
        c.frames = Some(frames);
        Ok(c)
    }
}

impl SlipSource for RenderedCamera {
    fn capture(&mut self, _request: &CaptureRequest, view: &CameraView) {
        let start = Instant::now();
        let state = scene_state(view, &self.scene);
        let first = self.subframes == 0;
        let target = if first {
            &mut self.sub
        } else {
            &mut self.extra
        };
        let drawn = match self.frames.as_mut() {
            Some(f) => f.render(view, target).is_ok(),
            None => self
                .renderer
                .render(
                    &self.scene,
                    &state,
                    &self.camera,
                    &view.scene_from_camera(),
                    target,
                )
                .is_ok(),
        };
        if drawn {
            {
                if self.subframes == 1 {
                    for ((a, &p), &q) in self.accum.iter_mut().zip(&self.sub).zip(&self.extra) {
                        *a = p as u32 + q as u32;
                    }
                } else if !first {
                    for (a, &p) in self.accum.iter_mut().zip(&self.extra) {
                        *a += p as u32;
                    }
                }
                self.subframes += 1;
            }
        } else {
            self.errors += 1;
        }
        self.times.render_s += start.elapsed().as_secs_f64();
    }

    fn frame_complete(&mut self, frame: &FrameInfo) -> Option<SlipEstimate> {
        let n = std::mem::take(&mut self.subframes);
        if n == 0 {
            return None;
        }
        if n == 1 {
            // One sub-frame (no motion blur): the frame itself.
            std::mem::swap(&mut self.frame, &mut self.sub);
        } else {
            for (f, &a) in self.frame.iter_mut().zip(&self.accum) {
                *f = ((a + n / 2) / n) as u8;
            }
        }
        if let Some(noise) = self.noise.as_mut() {
            noise.apply(&mut self.frame);
        }
        if let Some(rec) = self.recorder.as_mut() {
            let k = rec.downscale.max(1);
            if rec.every > 0 && frame.frame.is_multiple_of(rec.every) && frame.t <= rec.until_s {
                let (w, h) = (self.camera.width / k, self.camera.height / k);
                let mut small = Vec::with_capacity(w * h);
                for y in 0..h {
                    for x in 0..w {
                        let mut s = 0u32;
                        for dy in 0..k {
                            let row = (k * y + dy) * self.camera.width + k * x;
                            s += self.frame[row..row + k]
                                .iter()
                                .map(|&p| p as u32)
                                .sum::<u32>();
                        }
                        small.push(((s + (k * k) as u32 / 2) / (k * k) as u32) as u8);
                    }
                }
                rec.frames.push((frame.t, w, h, small));
            }
        }
        let (w, h) = (self.camera.width, self.camera.height);
        let mut out = None;
        let start = Instant::now();
        if let Some(t0) = self.prev_t {
            let dt = frame.t - t0;
            if let (Ok(prev), Ok(next)) = (
                GrayView::new(w, h, &self.prev),
                GrayView::new(w, h, &self.frame),
            ) {
                // Eq. 9 reads the centred window only: its flow alone is computed (the same
                // values as in the whole field, see `Farneback::calc_window`).
                let window = Region::central(w, h);
                match self.flow.calc_window(prev, next, &window, &mut self.field) {
                    Ok(()) => {
                        let rate = 1.0 / dt;
                        if let Ok(phi) =
                            stabilization_index_of_window(&self.field, self.camera.fx, rate)
                        {
                            self.metrics.push((frame.t, phi));
                        }
                        // The slip from the same call's half-resolution level.
                        match self.slip.estimate_from(&self.flow, self.camera.fx, dt) {
                            Ok(s) => {
                                out = Some(SlipEstimate {
                                    rate: s.rate_rad_s.into(),
                                    confidence: s.confidence,
                                    window_mean: Some(s.mean_rate_rad_s.into()),
                                })
                            }
                            Err(_) => self.errors += 1,
                        }
                    }
                    Err(_) => self.errors += 1,
                }
            }
        }
        self.times.flow_s += start.elapsed().as_secs_f64();
        std::mem::swap(&mut self.prev, &mut self.frame);
        self.prev_t = Some(frame.t);
        let _ = self.rate_hz;
        out
    }

    fn set_image_noise(&mut self, std: f64, seed: u64) {
        self.noise = ImageNoise::new(std, seed);
    }

    fn set_chessboard_square(&mut self, square_m: f64) {
        if square_m != self.scene.tv.square_m {
            self.scene = Arc::new((*kitchen()).clone().with_chessboard_square(square_m));
        }
    }
}

impl EvaluationCamera for RenderedCamera {
    fn drain_frame_metrics(&mut self, out: &mut Vec<(f64, f64)>) {
        out.append(&mut self.metrics);
    }

    fn metric_name(&self) -> String {
        let by = self
            .frames
            .as_ref()
            .map_or(String::new(), |f| format!(" ({})", f.name()));
        format!(
            "eq. 9 on Farnebäck flow (OpenCV-exact) of rendered {}×{} frames{by}",
            self.camera.width, self.camera.height
        )
    }

    fn stage_times(&self) -> StageTimes {
        self.times
    }

    fn vision_parameters(&self) -> serde_json::Value {
        serde_json::json!({
            "eq9_flow": self.flow.params(),
            "eq9_window": "centred half of the frame (calc_window)",
            "slip": self.slip.config(),
            "slip_source": format!(
                "level {} of eq. 9's flow (SlipEstimator::estimate_from), median (and mean, which reafference-full compares) over its centred window",
                self.slip.config().downscale.trailing_zeros()
            ),
            "flow_threads": 1,
            "image_noise_std": self.noise.as_ref().map_or(0.0, |n| n.std()),
        })
    }
}
