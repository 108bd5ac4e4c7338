//! `gazestab sim --ros2` applies a scenario's `[[fault]]`s to what it publishes: driven
//! without DDS at the level where the simulated robot yields its samples.

use gazestab::robot::Robot;
use gazestab::ros2::sim::{Images, SimRobot};
use gazestab::sim::faults::{FaultKind, ScheduledFault};
use gazestab::sim::Scenario;

/// What one run published: `(tick time, sample)` of every IMU sample and every image.
struct Published {
    imu: Vec<(f64, f64)>,
    images: Vec<(f64, f64)>,
}

/// Runs 3 s of Self Robot under `faults` with zero commands.
fn publish(faults: &[ScheduledFault]) -> Published {
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load("self-robot").unwrap();
    scenario.duration_s = 3.0;
    scenario.faults = faults.to_vec();
    let mut sim = SimRobot::new(&robot, &scenario, Images::Texture).unwrap();
    let zero = vec![0.0; robot.nq()];
    let (mut gyro, mut images) = (Vec::new(), Vec::new());
    let mut out = Published {
        imu: Vec::new(),
        images: Vec::new(),
    };
    while !sim.is_finished() {
        sim.command(&zero).unwrap();
        let t = sim.time();
        sim.drain_imu(&mut gyro);
        out.imu.extend(gyro.drain(..).map(|g| (t, g.omega.x)));
        sim.drain_images(&mut images);
        for (stamp, data) in images.drain(..) {
            let n = robot.intrinsics.width * robot.intrinsics.height;
            assert_eq!(data.len(), n);
            out.images.push((t, stamp));
        }
    }
    out
}

fn fault(kind: FaultKind, start_s: f64, duration_s: f64) -> ScheduledFault {
    ScheduledFault {
        kind,
        start_s,
        duration_s,
    }
}

#[test]
fn gyro_nan_and_camera_dropped_reach_the_published_samples() {
    let p = publish(&[
        fault(FaultKind::GyroNan, 0.5, 0.5),
        fault(FaultKind::CameraDropped, 1.5, 0.5),
    ]);
    let nan_window = |t: f64| (0.5..1.0).contains(&t);
    let in_window = p.imu.iter().filter(|(t, _)| nan_window(*t)).count();
    assert!(in_window > 10, "{in_window} IMU samples in the NaN window");
    for &(t, x) in &p.imu {
        assert_eq!(
            x.is_nan(),
            nan_window(t),
            "IMU sample published at {t} s: x = {x}"
        );
    }
    let dropped = |t: f64| (1.5..2.0).contains(&t);
    assert!(
        p.images.iter().all(|(t, _)| !dropped(*t)),
        "an image published in the camera_dropped window"
    );
    let before = p
        .images
        .iter()
        .filter(|(t, _)| (1.0..1.5).contains(t))
        .count();
    let after = p
        .images
        .iter()
        .filter(|(t, _)| (2.0..2.5).contains(t))
        .count();
    assert!(
        before >= 10 && after >= 10,
        "{before} images before, {after} after"
    );
}

#[test]
fn without_faults_every_frame_is_published_on_time() {
    let p = publish(&[]);
    assert!(p.imu.iter().all(|(_, x)| x.is_finite()));
    assert!(
        p.images
            .iter()
            .filter(|(t, _)| (1.5..2.0).contains(t))
            .count()
            >= 10
    );
    let late = publish(&[fault(FaultKind::CameraLate, 1.0, 1.0)]);
    assert_eq!(
        late.images.len(),
        p.images.len(),
        "late images are still published"
    );
    let lag = |(t, stamp): &(f64, f64)| t - stamp;
    let on_time = p.images.iter().map(lag).fold(0.0f64, f64::max);
    let worst = late.images.iter().map(lag).fold(0.0f64, f64::max);
    assert!(
        on_time < 0.1 && worst > 0.25,
        "lag {on_time} s without, {worst} s with the fault"
    );
}

/// `[sensors.camera] noise_std` reaches the published images too (the same sensor model as
/// the in-process rendered camera's), reproducibly.
#[test]
fn camera_read_noise_reaches_the_published_images() {
    let robot = Robot::load("armar3").unwrap();
    let first_image = |noise: f64| {
        let mut scenario = Scenario::load("self-robot").unwrap();
        scenario.duration_s = 0.2;
        scenario.sensors.camera.noise_std = noise;
        let mut sim = SimRobot::new(&robot, &scenario, Images::Texture).unwrap();
        let zero = vec![0.0; robot.nq()];
        let mut images = Vec::new();
        while images.is_empty() && !sim.is_finished() {
            sim.command(&zero).unwrap();
            sim.drain_images(&mut images);
        }
        images.swap_remove(0).1
    };
    let (clean, noisy) = (first_image(0.0), first_image(2.0));
    let n = clean.len() as f64;
    let var = clean
        .iter()
        .zip(&noisy)
        .map(|(&a, &b)| (f64::from(a) - f64::from(b)).powi(2))
        .sum::<f64>()
        / n;
    // 2² grey levels² plus rounding's 1/12, less a little where the image clips at 0 or 255.
    assert!((3.0..4.2).contains(&var), "noise variance {var}");
    assert_eq!(noisy, first_image(2.0));
}
