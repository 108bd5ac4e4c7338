//! The simulated robot behind the ROS 2 topics: the scenario's [`SimBackend`] under its
//! faults ([`Faulty`]), and the camera frames to publish, which pass the same camera faults
//! as the in-process loop's slip samples ([`CameraFaults`]).

use super::drawer::Drawer;
use super::{Images, SimError};
use gazestab_core::control::{EncoderSample, GyroSample};
use gazestab_core::robot::{Intrinsics, Robot};
use gazestab_sim::backend::{Backend, SimBackend, Simulated};
use gazestab_sim::experiment::{EvaluationCamera, GeometricCamera};
use gazestab_sim::faults::{CameraFaults, Faulty};
use gazestab_sim::sensors::{
    CaptureRequest, FrameInfo, ImageNoise, NearestView, SlipEstimate, SlipSource,
};
use gazestab_sim::world::CameraView;
use gazestab_sim::Scenario;
use nalgebra::Point3;

/// Gray level of a degraded frame ([`gazestab_sim::faults::FaultKind::SlipLowConfidence`]:
/// a blank view).
const BLANK: u8 = 128;

/// The simulator's camera: the exact metric of [`GeometricCamera`] plus the view of each
/// frame at the capture instant nearest the frame's timestamp, to draw. Any simulated
/// backend serves its capture requests to it ([`SimRobot::with_backend`]).
pub struct RosCamera {
    geo: GeometricCamera,
    nearest: NearestView,
    /// Completed frames `(timestamp, view)` not yet drawn: drawing waits until the tick's
    /// joint state and IMU samples are out, so it never delays them.
    ready: Vec<(f64, CameraView)>,
    /// Read noise on the drawn images (`[sensors.camera] noise_std`).
    noise: Option<ImageNoise>,
}

impl SlipSource for RosCamera {
    fn capture(&mut self, request: &CaptureRequest, view: &CameraView) {
        self.geo.capture(request, view);
        self.nearest.offer(request, view);
    }

    fn frame_complete(&mut self, frame: &FrameInfo) -> Option<SlipEstimate> {
        let _ = self.geo.frame_complete(frame);
        if let Some(v) = self.nearest.take() {
            self.ready.push((frame.t, v));
        }
        None
    }

    fn set_image_noise(&mut self, std: f64, seed: u64) {
        self.noise = ImageNoise::new(std, seed);
    }
}

/// A completed frame on its way to the image topic.
struct Frame {
    /// Timestamp (s, simulated).
    t: f64,
    view: CameraView,
    /// Published blank (a low-confidence fault).
    blank: bool,
}

/// The scenario on the robot as a ROS 2 robot sees it, one control tick at a time: joint
/// states, IMU samples and camera images, with the scenario's `[[fault]]`s applied.
pub struct SimRobot<B: Simulated<Source = RosCamera> = SimBackend<RosCamera>> {
    backend: Faulty<B>,
    drawer: Drawer,
    intrinsics: Intrinsics,
    frames: CameraFaults<Frame>,
    incoming: Vec<Frame>,
    due: Vec<Frame>,
}

impl SimRobot {
    /// The world of `scenario` for `robot`, its sensors under the scenario's faults, and
    /// camera images from `images`.
    pub fn new(robot: &Robot, scenario: &Scenario, images: Images) -> Result<SimRobot, SimError> {
        SimRobot::with_backend(robot, scenario, images, |camera| {
            Ok(SimBackend::new(robot, scenario, camera)?)
        })
    }
}

impl<B: Simulated<Source = RosCamera>> SimRobot<B> {
    /// As [`SimRobot::new`] on another simulated backend (e.g. MuJoCo): `make` builds it for
    /// `robot` and `scenario` around the camera it is given.
    pub fn with_backend(
        robot: &Robot,
        scenario: &Scenario,
        images: Images,
        make: impl FnOnce(RosCamera) -> Result<B, SimError>,
    ) -> Result<SimRobot<B>, SimError> {
        let camera = RosCamera {
            geo: GeometricCamera::new(robot.intrinsics),
            nearest: NearestView::new(),
            ready: Vec::new(),
            noise: None,
        };
        let square = gazestab_sim::layout::Layout::of(robot, scenario)
            .map_or(gazestab_sim::layout::KITCHEN_CHESSBOARD_SQUARE_M, |l| {
                l.chessboard_square_m
            });
        let drawer = Drawer::new(images, robot, scenario.seed ^ 0x7e57, square)?;
        let sim = make(camera)?;
        Ok(SimRobot {
            backend: Faulty::new(sim, &scenario.faults, robot.eye_pan),
            drawer,
            intrinsics: robot.intrinsics,
            frames: CameraFaults::new(),
            incoming: Vec::new(),
            due: Vec::new(),
        })
    }

    /// What the stabilization metric is.
    pub fn metric(&self) -> String {
        self.backend.source().geo.metric_name()
    }

    /// What draws the images.
    pub fn images_from(&self) -> &'static str {
        self.drawer.describe()
    }

    /// Simulated time of the current tick (s).
    pub fn time(&self) -> f64 {
        self.backend.time()
    }

    /// Control period (s).
    pub fn control_period_s(&self) -> f64 {
        self.backend.control_period_s()
    }

    /// True when the scenario is over.
    pub fn is_finished(&self) -> bool {
        self.backend.is_finished()
    }

    /// The joint state at the current tick (faults applied).
    pub fn encoders(&self) -> EncoderSample<'_> {
        self.backend.encoders()
    }

    /// The scenario's gaze target now (world frame, m).
    pub fn gaze_target(&self) -> Point3<f64> {
        self.backend.gaze_target()
    }

    /// Steps the world over one control period under `velocities` (model order).
    pub fn command(&mut self, velocities: &[f64]) -> Result<(), SimError> {
        let t = self.backend.time();
        self.backend
            .command(velocities)
            .map_err(|error| SimError::Backend { t, error })
    }

    /// Appends the IMU samples delivered since the last call (faults applied), oldest first.
    pub fn drain_imu(&mut self, out: &mut Vec<GyroSample>) {
        self.backend.drain_gyro(out);
    }

    /// Appends the images due now, `(timestamp, mono8 pixels)`, oldest first: the frames
    /// completed since the last call and those a camera fault held back, drawn.
    pub fn drain_images(&mut self, out: &mut Vec<(f64, Vec<u8>)>) {
        let t = self.backend.time();
        let ready = &mut self.backend.source_mut().ready;
        self.incoming.extend(ready.drain(..).map(|(t, view)| Frame {
            t,
            view,
            blank: false,
        }));
        self.frames.pass(
            self.backend.faults(),
            t,
            self.incoming.drain(..),
            &mut self.due,
            |f| f.blank = true,
        );
        let (w, h) = (self.intrinsics.width, self.intrinsics.height);
        for f in self.due.drain(..) {
            let mut data = Vec::new();
            if f.blank {
                data.resize(w * h, BLANK);
            } else {
                self.drawer.draw(&f.view, &mut data);
                if let Some(noise) = self.backend.source_mut().noise.as_mut() {
                    noise.apply(&mut data);
                }
            }
            out.push((f.t, data));
        }
    }

    /// φ_rmse of the frame pairs completed since the last call, `(t, deg/s)`, oldest first.
    pub fn drain_frame_metrics(&mut self, out: &mut Vec<(f64, f64)>) {
        self.backend.source_mut().geo.drain_frame_metrics(out);
    }
}
