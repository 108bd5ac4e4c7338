//! The node's message handlers driven in-process by the simulator (no DDS): the same
//! stabilization index as `experiment::run`, so the message conversions lose nothing.

use gazestab::control::{ControllerConfig, Method};
use gazestab::experiment::{self, EvaluationCamera, GeometricCamera};
use gazestab::robot::Robot;
use gazestab::ros2::msg::Image;
use gazestab::ros2::msg::{Header, Imu, JointState, Point, Time, Vector3};
use gazestab::ros2::{NodeConfig, NodeCore, SlipTracker, TextureCamera};
use gazestab::sim::sensors::{CaptureRequest, FrameInfo, NearestView, SlipEstimate, SlipSource};
use gazestab::sim::world::CameraView;

/// The metric of GeometricCamera plus, with `images`, a drawn frame for each exposure.
struct Cam {
    geo: GeometricCamera,
    tex: Option<TextureCamera>,
    best: NearestView,
    frames: Vec<(FrameInfo, Vec<u8>)>,
}

impl SlipSource for Cam {
    fn capture(&mut self, r: &CaptureRequest, v: &CameraView) {
        self.geo.capture(r, v);
        self.best.offer(r, v);
    }
    fn frame_complete(&mut self, f: &FrameInfo) -> Option<SlipEstimate> {
        let geometric = self.geo.frame_complete(f);
        match (&self.tex, self.best.take()) {
            (Some(tex), Some(v)) => {
                let mut img = Vec::new();
                tex.render(&v, &mut img);
                self.frames.push((*f, img));
                None
            }
            _ => geometric,
        }
    }
}
use gazestab::sim::backend::{Backend, SimBackend};
use gazestab::sim::Scenario;

fn stamp(t: f64) -> Header {
    Header {
        stamp: Time::from_secs(t).unwrap(),
        frame_id: String::new(),
    }
}

/// Runs `method` in `scenario` through the node core; returns the index (deg/s).
fn core_index(
    robot: &Robot,
    scenario: &Scenario,
    method: Method,
    delay_ticks: usize,
    images: bool,
) -> f64 {
    let config = NodeConfig {
        controller: scenario.controller,
        ..NodeConfig::default()
    };
    let mut core = NodeCore::new(robot, method, &config, 0).unwrap();
    let cam = Cam {
        geo: GeometricCamera::new(robot.intrinsics),
        tex: images.then(|| TextureCamera::new(robot.intrinsics, scenario.seed ^ 0x7e57)),
        best: NearestView::new(),
        frames: Vec::new(),
    };
    let mut backend = SimBackend::new(robot, scenario, cam).unwrap();
    let mut tracker = SlipTracker::new(robot, 2).unwrap();
    let mut slips = std::collections::VecDeque::new();
    let mut slip = Vec::new();
    let names: Vec<String> = (0..robot.nq())
        .map(|i| robot.joint_name(i).to_string())
        .collect();
    let mut gyro = Vec::new();
    let mut metrics = Vec::new();
    let mut phi = Vec::new();
    let mut full = vec![0.0; robot.nq()];
    let mut queue: std::collections::VecDeque<Vec<f64>> = Default::default();
    // A 1 s offset keeps every stamp positive.
    let t0 = 1.0;
    let g = backend.world().gaze_target();
    core.on_target(&Point {
        x: g.x,
        y: g.y,
        z: g.z,
    });
    while !backend.is_finished() {
        let t = backend.time();
        let e = backend.encoders();
        assert!(core.on_joint_state(&JointState {
            header: stamp(t0 + e.t),
            name: names.clone(),
            position: e.q.to_vec(),
            velocity: e.qd.to_vec(),
            effort: vec![],
        }));
        backend.drain_gyro(&mut gyro);
        for s in gyro.drain(..) {
            core.on_imu(&Imu {
                header: stamp(t0 + s.t),
                angular_velocity: Vector3 {
                    x: s.omega.x,
                    y: s.omega.y,
                    z: s.omega.z,
                },
                ..Imu::default()
            });
        }
        backend.drain_slip(&mut slip);
        for s in slip.drain(..) {
            core.push_slip(gazestab::control::SlipSample {
                t_prev: t0 + s.t_prev,
                t_next: t0 + s.t_next,
                ..s
            });
        }
        while slips.front().is_some_and(|(due, _)| *due <= t + 1e-9) {
            let (_, s) = slips.pop_front().unwrap();
            core.push_slip(s);
        }
        let out = core.tick(t0 + t);
        queue.push_back(out.command);
        let cmd = if queue.len() > delay_ticks {
            queue.pop_front().unwrap()
        } else {
            vec![0.0; robot.controlled.len()]
        };
        full.fill(0.0);
        for (k, &i) in robot.controlled.iter().enumerate() {
            full[i] = cmd[k];
        }
        backend.command(&full).unwrap();
        let cam = backend.source_mut();
        for (f, data) in cam.frames.drain(..) {
            let frame = core
                .on_image(&Image {
                    header: stamp(t0 + f.t),
                    height: robot.intrinsics.height as u32,
                    width: robot.intrinsics.width as u32,
                    encoding: "mono8".into(),
                    step: robot.intrinsics.width as u32,
                    data,
                    ..Image::default()
                })
                .unwrap();
            if let Some(s) = tracker.process(frame).unwrap() {
                // Delivered as the simulator's pipeline would: 25 ms after the exposure.
                slips.push_back((f.exposure_end + 0.025, s));
            }
        }
        cam.geo.drain_frame_metrics(&mut metrics);
        phi.extend(metrics.drain(..).map(|m| m.1));
    }
    phi.iter().sum::<f64>() / phi.len() as f64
}

#[test]
fn node_core_in_the_loop_matches_the_in_process_run() {
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load("self-robot").unwrap();
    scenario.duration_s = 8.0;
    let method = Method::Ik;
    let reference = experiment::run(
        &robot,
        &scenario,
        method,
        scenario.controller,
        GeometricCamera::new(robot.intrinsics),
        |_, _| {},
    )
    .unwrap()
    .summary
    .stabilization_index_deg_s;
    let ours = core_index(&robot, &scenario, method, 0, false);
    let delayed = core_index(&robot, &scenario, method, 1, false);
    println!(
        "{method}: in-process {reference:.4}, node core {ours:.4}, node core one tick late {delayed:.4}"
    );
    assert!(
        (ours - reference).abs() < 1e-6 * reference.max(1.0),
        "{ours} vs {reference}"
    );
    let _: ControllerConfig = scenario.controller;
}

#[test]
fn slip_from_drawn_images_in_the_loop_is_close_to_the_geometric_slip() {
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load("self-robot").unwrap();
    scenario.duration_s = 8.0;
    // OKR alone shows the slip's quality most; Reafference is the paper's method.
    for method in [Method::Reafference, Method::Okr] {
        let geometric = core_index(&robot, &scenario, method, 0, false);
        let images = core_index(&robot, &scenario, method, 0, true);
        println!("{method}: geometric slip {geometric:.4}, Farnebäck on drawn images {images:.4}");
        assert!(
            (images - geometric).abs() < 0.1 * geometric,
            "{method}: {images} vs {geometric}"
        );
    }
}
