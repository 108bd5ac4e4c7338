//! The node's logic without the transport: ROS messages in, the command and diagnostics
//! out. The DDS node ([`super::node`]) calls these handlers from its receive thread and
//! [`NodeCore::tick`] from its control timer; tests call them directly.
//!
//! Handlers only check and store samples (in the [`Controller`], which holds the latest of
//! each); every problem is counted, reported as a [`NodeFaults`] flag and never stops the
//! node. Samples whose stamp is not newer than the last accepted one of the same sensor
//! (late, duplicated, out of order) are dropped.

use super::config::NodeConfig;
use super::error::NodeError;
use super::msg::{
    CameraInfo, DiagnosticArray, Float64MultiArray, Image, Imu, JointState, Point, Time,
};
use super::ros_diagnostics::{DiagnosticsAggregator, SensorStamps};
use gazestab_core::calibration::SensorCorrection;
use gazestab_core::control::{Controller, EncoderSample, GyroSample, Method, SlipSample};
use gazestab_core::robot::{Intrinsics, Robot};
use gazestab_flow::{rgb_to_gray, GrayView, SlipConfig, SlipEstimator};
use nalgebra::Vector3;
use std::collections::HashMap;

gazestab_core::flag_set! {
    /// Node-level problems (bit flags), beside the controller's
    /// [`gazestab_core::control::Faults`].
    pub struct NodeFaults {
        /// The last joint state lacked a joint the controllers need (held until one is
        /// complete).
        const JOINT_MISSING = 1 << 0, "joint_missing";
        /// A joint state with inconsistent array lengths or a bad stamp (since the last tick).
        const JOINT_STATE_MALFORMED = 1 << 1, "joint_state_malformed";
        /// An IMU message with a bad stamp (since the last tick).
        const IMU_MALFORMED = 1 << 2, "imu_malformed";
        /// The last image had an unsupported encoding (held until a readable image).
        const IMAGE_ENCODING = 1 << 3, "image_encoding";
        /// An image whose size, step or data length disagree, or a bad stamp (since the last
        /// tick).
        const IMAGE_MALFORMED = 1 << 4, "image_malformed";
        /// A sample not newer than the last of its sensor was dropped (since the last tick).
        const OUT_OF_ORDER = 1 << 5, "out_of_order";
        /// An unknown method name arrived (since the last tick).
        const BAD_METHOD = 1 << 6, "bad_method";
        /// A non-finite target arrived (since the last tick).
        const BAD_TARGET = 1 << 7, "bad_target";
        /// A message could not be decoded (since the last tick).
        const UNDECODABLE = 1 << 8, "undecodable";
        /// The optical flow failed on a frame pair (since the last tick).
        const FLOW_FAILED = 1 << 9, "flow_failed";
        /// A publisher's clock jumped back: the controller was restarted (since the last
        /// tick).
        const CLOCK_RESET = 1 << 10, "clock_reset";
        /// The last camera info was unusable (size unlike the images', non-finite or
        /// non-positive focal lengths, principal point outside the image), or the images
        /// changed size under it: the intrinsics in use were kept, or the configured ones
        /// restored (held until a usable camera info).
        const CAMERA_INFO_MISMATCH = 1 << 11, "camera_info_mismatch";
    }
}

impl NodeFaults {
    /// Flags that describe a condition, held until a good message clears them.
    const HELD: NodeFaults = NodeFaults(
        NodeFaults::JOINT_MISSING.0
            | NodeFaults::IMAGE_ENCODING.0
            | NodeFaults::CAMERA_INFO_MISMATCH.0,
    );
}

/// Counters of what the handlers received and dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeCounters {
    /// Joint states accepted.
    pub joint_states: u64,
    /// IMU samples accepted.
    pub imu: u64,
    /// Images accepted.
    pub images: u64,
    /// Slip samples computed.
    pub slips: u64,
    /// Samples dropped as late, duplicated or out of order.
    pub out_of_order: u64,
    /// Messages rejected as malformed (any sensor) or undecodable.
    pub malformed: u64,
    /// Control ticks run.
    pub ticks: u64,
}

/// A sensor's samples this many seconds older than its newest accepted one, `RESET_COUNT`
/// times in a row, mean that its clock jumped back (a restarted publisher, a corrected clock,
/// or one bogus future stamp accepted before): the node then restarts the controller instead
/// of dropping that sensor for ever. Isolated old samples are only dropped.
pub const CLOCK_RESET_S: f64 = 1.0;

/// See [`CLOCK_RESET_S`].
pub const RESET_COUNT: u32 = 10;

/// Per-sensor order check: the newest accepted stamp and the run of samples far behind it.
#[derive(Debug, Clone, Copy)]
struct Order {
    last: f64,
    behind: u32,
}

#[derive(Debug, PartialEq)]
enum Verdict {
    Accept,
    Drop,
    Reset,
}

impl Order {
    const NEW: Order = Order {
        last: f64::NEG_INFINITY,
        behind: 0,
    };

    fn check(&mut self, t: f64) -> Verdict {
        if t > self.last {
            self.last = t;
            self.behind = 0;
            return Verdict::Accept;
        }
        if t < self.last - CLOCK_RESET_S {
            self.behind += 1;
            if self.behind >= RESET_COUNT {
                return Verdict::Reset;
            }
        } else {
            self.behind = 0;
        }
        Verdict::Drop
    }
}

/// The layout of the diagnostics array (`/gazestab/diagnostics`), index by index: node time
/// (s), gyro afference / reafference / exafference (rad/s, IMU frame, x y z each), slip
/// afference / reafference / exafference (rad/s, u̇ v̇ each), the controller's fault bits
/// ([`gazestab_core::control::Faults`]), the node's fault bits ([`NodeFaults`]).
pub const DIAGNOSTICS_LAYOUT: [&str; 18] = [
    "t_s",
    "gyro_afference_x",
    "gyro_afference_y",
    "gyro_afference_z",
    "gyro_reafference_x",
    "gyro_reafference_y",
    "gyro_reafference_z",
    "gyro_exafference_x",
    "gyro_exafference_y",
    "gyro_exafference_z",
    "slip_afference_u",
    "slip_afference_v",
    "slip_reafference_u",
    "slip_reafference_v",
    "slip_exafference_u",
    "slip_exafference_v",
    "controller_faults",
    "node_faults",
];

/// A camera frame reduced to gray, with its capture time on the node's clock.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayFrame {
    /// Capture time (s, node clock).
    pub t: f64,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Pixels, row-major, `width × height`.
    pub pixels: Vec<u8>,
    /// The camera info's intrinsics in force for this frame (of its size), or `None`: the
    /// robot's configured intrinsics.
    pub camera: Option<Intrinsics>,
}

/// What one control tick produced.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// Joint velocities (rad/s) in the configured command order.
    pub command: Vec<f64>,
    /// The diagnostics array, [`DIAGNOSTICS_LAYOUT`].
    pub diagnostics: Vec<f64>,
    /// Fault names, `|`-separated, or `none`.
    pub faults: String,
}

/// See the module documentation.
#[derive(Debug)]
pub struct NodeCore {
    ctl: Controller,
    joint_index: HashMap<String, usize>,
    required: Vec<usize>,
    command_joints: Vec<usize>,
    origin_sec: i64,
    q: Vec<f64>,
    qd: Vec<f64>,
    seen: Vec<bool>,
    prev_enc: Option<(f64, Vec<f64>)>,
    enc_order: Order,
    gyro_order: Order,
    image_order: Order,
    camera: Option<Intrinsics>,
    image_size: Option<(usize, usize)>,
    faults: NodeFaults,
    counters: NodeCounters,
    ros_diag: DiagnosticsAggregator,
    /// The head configuration's `[calibration]`, applied to every raw sample before the
    /// controller sees it (as `gazestab run --controller-head` does in the simulation).
    correction: SensorCorrection,
}

fn stamp(t: Time, origin_sec: i64) -> Option<f64> {
    t.secs_since(origin_sec).filter(|x| x.is_finite())
}

impl NodeCore {
    /// A core for `robot` running `method`, with the node configuration; `origin_sec` is the
    /// node clock's origin (whole seconds since the epoch: stamps and ticks are seconds since
    /// it). Errors name the configuration key.
    pub fn new(
        robot: &Robot,
        method: Method,
        config: &NodeConfig,
        origin_sec: i64,
    ) -> Result<NodeCore, NodeError> {
        let ctl = Controller::new(robot, config.controller_config(), method)?;
        let nq = robot.nq();
        let joint_index: HashMap<String, usize> = (0..nq)
            .map(|i| (robot.joint_name(i).to_string(), i))
            .collect();
        let command_joints = match &config.command_joints {
            None => robot.controlled.clone(),
            Some(names) => names
                .iter()
                .map(|n| {
                    joint_index
                        .get(n)
                        .copied()
                        .ok_or_else(|| NodeError::CommandJoint {
                            name: n.clone(),
                            robot: robot.name.clone(),
                            joints: (0..nq).map(|i| robot.joint_name(i).to_string()).collect(),
                        })
                })
                .collect::<Result<Vec<_>, _>>()?,
        };
        let required = (0..nq)
            .filter(|&i| robot.joints[i].role.is_known())
            .collect();
        Ok(NodeCore {
            ctl,
            joint_index,
            required,
            command_joints,
            origin_sec,
            q: vec![0.0; nq],
            qd: vec![0.0; nq],
            seen: vec![false; nq],
            prev_enc: None,
            enc_order: Order::NEW,
            gyro_order: Order::NEW,
            image_order: Order::NEW,
            camera: None,
            image_size: None,
            faults: NodeFaults::default(),
            counters: NodeCounters::default(),
            ros_diag: DiagnosticsAggregator::new(config.diagnostics_rate_hz, &robot.name),
            correction: robot.sensor_correction(),
        })
    }

    /// True if the head configuration's `[calibration]` corrects the raw samples (its IMU
    /// rotation, gyro bias and scale, time offsets, camera roll and encoder offsets).
    pub fn applies_calibration(&self) -> bool {
        !self.correction.is_identity()
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.ctl
    }

    /// Names of the command array's joints, in order.
    pub fn command_joint_names(&self) -> Vec<String> {
        self.command_joints
            .iter()
            .map(|&i| self.ctl.robot().joint_name(i).to_string())
            .collect()
    }

    /// The node clock's origin (s since the epoch).
    pub fn origin_sec(&self) -> i64 {
        self.origin_sec
    }

    /// Stamp (s, node clock) of the last accepted joint state.
    pub fn last_joint_state_t(&self) -> Option<f64> {
        self.prev_enc.as_ref().map(|p| p.0)
    }

    /// The joint positions of the last accepted joint state (rad or m, the robot's order;
    /// zeros before the first).
    pub fn joint_positions(&self) -> &[f64] {
        &self.q
    }

    /// The counters.
    pub fn counters(&self) -> NodeCounters {
        self.counters
    }

    /// The node faults pending for the next tick's report.
    pub fn faults(&self) -> NodeFaults {
        self.faults
    }

    /// The intrinsics of the last usable camera info, in force for the slip; `None`: the
    /// robot's configured intrinsics.
    pub fn camera_info(&self) -> Option<Intrinsics> {
        self.camera
    }

    /// Notes a message that could not be decoded.
    pub fn on_undecodable(&mut self) {
        self.counters.malformed += 1;
        self.faults.insert(NodeFaults::UNDECODABLE);
    }

    /// A `sensor_msgs/JointState`: matched by name (unknown names ignored); a joint the
    /// controllers need that is missing is a fault and the sample is not used. Without
    /// velocities they are estimated by difference with the previous sample. Returns true if
    /// the sample was accepted.
    pub fn on_joint_state(&mut self, m: &JointState) -> bool {
        let n = m.name.len();
        let Some(t) = stamp(m.header.stamp, self.origin_sec) else {
            return self.malformed(NodeFaults::JOINT_STATE_MALFORMED);
        };
        if m.position.len() != n || !(m.velocity.is_empty() || m.velocity.len() == n) {
            return self.malformed(NodeFaults::JOINT_STATE_MALFORMED);
        }
        match self.enc_order.check(t) {
            Verdict::Accept => {}
            Verdict::Drop => return self.out_of_order(),
            Verdict::Reset => {
                self.reset_clock();
                self.enc_order.check(t);
            }
        }
        self.seen.fill(false);
        for (k, name) in m.name.iter().enumerate() {
            if let Some(&i) = self.joint_index.get(name) {
                self.q[i] = m.position[k];
                self.qd[i] = m.velocity.get(k).copied().unwrap_or(f64::NAN);
                self.seen[i] = true;
            }
        }
        if self.required.iter().any(|&i| !self.seen[i]) {
            self.faults.insert(NodeFaults::JOINT_MISSING);
            return false;
        }
        self.faults.remove(NodeFaults::JOINT_MISSING);
        for i in 0..self.q.len() {
            if !self.seen[i] {
                self.q[i] = 0.0;
                self.qd[i] = 0.0;
            }
        }
        // The head's encoder offsets (constant: the differences below are unchanged).
        self.correction.encoders(&mut self.q);
        if m.velocity.is_empty() {
            match &self.prev_enc {
                Some((tp, qp)) => {
                    let dt = t - tp;
                    for ((v, q), q0) in self.qd.iter_mut().zip(&self.q).zip(qp) {
                        *v = (q - q0) / dt;
                    }
                }
                None => self.qd.fill(0.0),
            }
        }
        match &mut self.prev_enc {
            Some((tp, qp)) => {
                *tp = t;
                qp.copy_from_slice(&self.q);
            }
            None => self.prev_enc = Some((t, self.q.clone())),
        }
        self.ctl.set_encoders(EncoderSample {
            t,
            q: &self.q,
            qd: &self.qd,
        });
        self.counters.joint_states += 1;
        true
    }

    /// A `sensor_msgs/Imu`: its angular velocity and stamp feed the VOR. Returns true if
    /// accepted.
    pub fn on_imu(&mut self, m: &Imu) -> bool {
        let Some(t) = stamp(m.header.stamp, self.origin_sec) else {
            return self.malformed(NodeFaults::IMU_MALFORMED);
        };
        match self.gyro_order.check(t) {
            Verdict::Accept => {}
            Verdict::Drop => return self.out_of_order(),
            Verdict::Reset => {
                self.reset_clock();
                self.gyro_order.check(t);
            }
        }
        let w = &m.angular_velocity;
        self.ctl.push_gyro(self.correction.gyro(GyroSample {
            t,
            omega: Vector3::new(w.x, w.y, w.z),
        }));
        self.counters.imu += 1;
        true
    }

    /// A `sensor_msgs/Image` (`mono8`, `rgb8` or `bgr8`) reduced to gray, or `None` if it
    /// is unreadable (a fault) or not newer than the last image.
    pub fn on_image(&mut self, m: &Image) -> Option<GrayFrame> {
        let Some(t) = stamp(m.header.stamp, self.origin_sec) else {
            self.malformed(NodeFaults::IMAGE_MALFORMED);
            return None;
        };
        let channels = match m.encoding.as_str() {
            "mono8" => 1,
            "rgb8" | "bgr8" => 3,
            _ => {
                self.counters.malformed += 1;
                self.faults.insert(NodeFaults::IMAGE_ENCODING);
                return None;
            }
        };
        let (w, h, step) = (m.width as usize, m.height as usize, m.step as usize);
        if w == 0 || h == 0 || step < w * channels || m.data.len() < step * h {
            self.malformed(NodeFaults::IMAGE_MALFORMED);
            return None;
        }
        match self.image_order.check(t) {
            Verdict::Accept => {}
            Verdict::Drop => {
                self.out_of_order();
                return None;
            }
            Verdict::Reset => {
                self.reset_clock();
                self.image_order.check(t);
            }
        }
        self.faults.remove(NodeFaults::IMAGE_ENCODING);
        self.image_size = Some((w, h));
        if self.camera.is_some_and(|c| (c.width, c.height) != (w, h)) {
            self.camera = None;
            self.faults.insert(NodeFaults::CAMERA_INFO_MISMATCH);
        }
        let mut pixels = Vec::with_capacity(w * h);
        for y in 0..h {
            let row = &m.data[y * step..y * step + w * channels];
            match m.encoding.as_str() {
                "mono8" => pixels.extend_from_slice(row),
                "rgb8" => pixels.extend(row.chunks_exact(3).map(|p| rgb_to_gray(p[0], p[1], p[2]))),
                _ => pixels.extend(row.chunks_exact(3).map(|p| rgb_to_gray(p[2], p[1], p[0]))),
            }
        }
        self.counters.images += 1;
        Some(GrayFrame {
            t,
            width: w,
            height: h,
            pixels,
            camera: self.camera,
        })
    }

    /// A `sensor_msgs/CameraInfo`: its K (`fx = k[0]`, `cx = k[2]`, `fy = k[4]`,
    /// `cy = k[5]`) and size replace the configured intrinsics for the slip. Returns
    /// `Ok(true)` if the intrinsics in force changed, `Ok(false)` if they were already these;
    /// `Err` (the reason) for an unusable one (size unlike the last image's, non-finite or
    /// non-positive focal lengths, principal point outside the image): a fault, and the
    /// intrinsics in force are kept.
    pub fn on_camera_info(&mut self, m: &CameraInfo) -> Result<bool, String> {
        match self.check_camera_info(m) {
            Ok(c) => {
                self.faults.remove(NodeFaults::CAMERA_INFO_MISMATCH);
                let changed = self.camera != Some(c);
                self.camera = Some(c);
                Ok(changed)
            }
            Err(e) => {
                self.counters.malformed += 1;
                self.faults.insert(NodeFaults::CAMERA_INFO_MISMATCH);
                Err(e)
            }
        }
    }

    fn check_camera_info(&self, m: &CameraInfo) -> Result<Intrinsics, String> {
        let (w, h) = (m.width as usize, m.height as usize);
        if w == 0 || h == 0 {
            return Err(format!("size {w}x{h}"));
        }
        if let Some((iw, ih)) = self.image_size.filter(|&s| s != (w, h)) {
            return Err(format!("size {w}x{h}, the images are {iw}x{ih}"));
        }
        let (fx, cx, fy, cy) = (m.k[0], m.k[2], m.k[4], m.k[5]);
        if !(fx.is_finite() && fx > 0.0 && fy.is_finite() && fy > 0.0) {
            return Err(format!("focal lengths fx = {fx}, fy = {fy}"));
        }
        // The image spans −0.5 … size − 0.5 (OpenCV: integer coordinates at pixel centres).
        let inside = |c: f64, n: usize| c.is_finite() && c >= -0.5 && c <= n as f64 - 0.5;
        if !(inside(cx, w) && inside(cy, h)) {
            return Err(format!(
                "principal point ({cx}, {cy}) outside the {w}x{h} image"
            ));
        }
        Ok(Intrinsics {
            width: w,
            height: h,
            fx,
            fy,
            cx,
            cy,
        })
    }

    /// A slip sample computed from two frames (by a [`SlipTracker`]).
    pub fn push_slip(&mut self, s: SlipSample) {
        self.counters.slips += 1;
        self.ctl.push_slip(self.correction.slip(s));
    }

    /// Notes that the optical flow failed on a frame pair.
    pub fn on_flow_failed(&mut self) {
        self.faults.insert(NodeFaults::FLOW_FAILED);
    }

    /// A `std_msgs/String` naming the method. Returns the error for an unknown name (the
    /// method in force is kept).
    pub fn on_method(&mut self, name: &str) -> Result<Method, String> {
        match name.trim().parse::<Method>() {
            Ok(m) => {
                self.ctl.set_method(m);
                Ok(m)
            }
            Err(e) => {
                self.faults.insert(NodeFaults::BAD_METHOD);
                Err(e.to_string())
            }
        }
    }

    /// A `geometry_msgs/Point`: the gaze target (m, robot base frame). Returns false if
    /// ignored (non-finite).
    pub fn on_target(&mut self, p: &Point) -> bool {
        let ok = self.ctl.set_target(Vector3::new(p.x, p.y, p.z));
        if !ok {
            self.faults.insert(NodeFaults::BAD_TARGET);
        }
        ok
    }

    /// One control step at node time `t` (s): the command in the configured joint order,
    /// the diagnostics array and the fault names. Clears the per-tick node faults.
    pub fn tick(&mut self, t: f64) -> TickOutput {
        let full = self.ctl.step(t);
        let command: Vec<f64> = self.command_joints.iter().map(|&i| full[i]).collect();
        let d = self.ctl.diagnostics();
        let mut diagnostics = Vec::with_capacity(DIAGNOSTICS_LAYOUT.len());
        diagnostics.push(t);
        for v in [d.gyro.afference, d.gyro.reafference, d.gyro.exafference] {
            diagnostics.extend_from_slice(v.as_slice());
        }
        for v in [d.slip.afference, d.slip.reafference, d.slip.exafference] {
            diagnostics.extend_from_slice(&v.to_array());
        }
        diagnostics.push(d.faults.0 as f64);
        diagnostics.push(self.faults.0 as f64);
        let names: Vec<&str> = d.faults.names().chain(self.faults.names()).collect();
        let faults = if names.is_empty() {
            "none".to_string()
        } else {
            names.join("|")
        };
        self.counters.ticks += 1;
        let stamps = SensorStamps {
            joint_state: self.enc_order.last,
            imu: self.gyro_order.last,
            image: self.image_order.last,
        };
        self.ros_diag
            .on_tick(t, d, self.faults, self.counters, stamps);
        self.faults = NodeFaults(self.faults.0 & NodeFaults::HELD.0);
        TickOutput {
            command,
            diagnostics,
            faults,
        }
    }

    /// The `/diagnostics` array (one status per pathway, see [`crate::ros_diagnostics`])
    /// when its period has passed at node time `now` (call after [`NodeCore::tick`]);
    /// `None` otherwise. Allocates only when it returns an array.
    pub fn ros_diagnostics(&mut self, now: f64) -> Option<DiagnosticArray> {
        self.ros_diag
            .build(now, self.ctl.method(), self.ctl.config(), self.origin_sec)
    }

    /// The command as the ros2_control message.
    pub fn command_message(&self, out: &TickOutput) -> Float64MultiArray {
        Float64MultiArray::vector("joints", out.command.clone())
    }

    /// The simulated clock (`/clock`, `use_sim_time`) went back: restarts the controller
    /// as for a sensor whose stamps jumped back ([`NodeFaults::CLOCK_RESET`]).
    pub fn on_clock_reset(&mut self) {
        self.reset_clock();
    }

    /// Restarts the controller (same robot, parameters, method and target) and forgets every
    /// sensor's order, after a publisher's clock jumped back.
    fn reset_clock(&mut self) {
        let robot = self.ctl.robot().clone();
        let (config, method, target) = (*self.ctl.config(), self.ctl.method(), self.ctl.target());
        if let Ok(mut c) = Controller::new(&robot, config, method) {
            if let Some(t) = target {
                c.set_target(t);
            }
            self.ctl = c;
        }
        self.prev_enc = None;
        self.enc_order = Order::NEW;
        self.gyro_order = Order::NEW;
        self.image_order = Order::NEW;
        self.faults.insert(NodeFaults::CLOCK_RESET);
    }

    fn malformed(&mut self, f: NodeFaults) -> bool {
        self.counters.malformed += 1;
        self.faults.insert(f);
        false
    }

    fn out_of_order(&mut self) -> bool {
        self.counters.out_of_order += 1;
        self.faults.insert(NodeFaults::OUT_OF_ORDER);
        false
    }
}

/// Retinal slip between consecutive frames with [`SlipEstimator`]; the dt is the difference
/// of the frames' capture stamps.
#[derive(Debug)]
pub struct SlipTracker {
    estimator: SlipEstimator,
    prev: Option<GrayFrame>,
    focal_px: f64,
    width: usize,
}

impl SlipTracker {
    /// A tracker for the robot's camera (focal length scaled if frames are not of the
    /// intrinsics' width), downscale 1, 2 or 4. A frame carrying a camera info's intrinsics
    /// ([`GrayFrame::camera`]) uses those instead.
    pub fn new(robot: &Robot, downscale: usize) -> Result<SlipTracker, NodeError> {
        let estimator = SlipEstimator::new(SlipConfig {
            downscale,
            ..SlipConfig::default()
        })
        .map_err(NodeError::Slip)?;
        Ok(SlipTracker {
            estimator,
            prev: None,
            focal_px: robot.intrinsics.fx,
            width: robot.intrinsics.width,
        })
    }

    /// The slip between the previous frame and `frame` (none for the first frame, after a
    /// size change, or for a frame not newer than the previous); `Err` if the flow failed.
    pub fn process(&mut self, frame: GrayFrame) -> Result<Option<SlipSample>, String> {
        let result = match &self.prev {
            Some(p) if p.width == frame.width && p.height == frame.height && frame.t > p.t => {
                let (focal_px, width) = frame
                    .camera
                    .map_or((self.focal_px, self.width), |c| (c.fx, c.width));
                let focal = focal_px * frame.width as f64 / width as f64;
                let a = GrayView::new(p.width, p.height, &p.pixels).map_err(|e| e.to_string())?;
                let b = GrayView::new(frame.width, frame.height, &frame.pixels)
                    .map_err(|e| e.to_string())?;
                let e = self
                    .estimator
                    .estimate(a, b, focal, frame.t - p.t)
                    .map_err(|e| e.to_string());
                Some(e.map(|e| SlipSample {
                    t_prev: p.t,
                    t_next: frame.t,
                    rate: e.rate_rad_s.into(),
                    confidence: e.confidence,
                    window_mean: Some(e.mean_rate_rad_s.into()),
                }))
            }
            Some(p) if frame.t <= p.t => return Ok(None),
            _ => None,
        };
        self.prev = Some(frame);
        result.transpose()
    }
}
