//! `gazestab calibration-motion`: a short self-motion exciting every neck and eye axis
//! within the joints' limits, written as a trajectory file (a scenario's `self_motion`).

use gazestab::robot::Robot;
use gazestab_core::calibration::motion::{calibration_motion, LIMIT_FRACTION, SAMPLE_RATE_HZ};
use std::path::PathBuf;

use super::args::{positive_seconds, RobotArg};

/// Arguments of `gazestab calibration-motion`.
#[derive(Debug, clap::Args)]
pub struct CalibrationMotionArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// The trajectory file to write (CSV: `t_s` and one column per joint, the displacement
    /// from its start position, rad).
    #[arg(long, default_value = "calibration_motion.csv")]
    pub out: PathBuf,
    /// Length of the motion (s), 6 to 600.
    #[arg(long, default_value_t = 20.0, value_parser = positive_seconds)]
    pub duration: f64,
}

/// Runs `gazestab calibration-motion`.
pub fn run(a: CalibrationMotionArgs) -> Result<(), String> {
    let robot: Robot = a.robot.load()?;
    // Around the zero configuration (each joint within its limits): the motion is a
    // displacement from wherever the run starts, and keeps its room from the limits there.
    let q0: Vec<f64> = (0..robot.nq())
        .map(|qi| {
            let (lo, hi) = robot.model.q_limits(qi);
            0.0f64.clamp(lo, hi)
        })
        .collect();
    let m = calibration_motion(&robot, &q0, a.duration).map_err(|e| e.to_string())?;
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    }
    std::fs::write(&a.out, m.to_csv())
        .map_err(|e| format!("{}: cannot write: {e}", a.out.display()))?;
    let dt = 1.0 / SAMPLE_RATE_HZ;
    println!(
        "{} s calibration motion of {} ({} joints, at most {:.0} % of each limit):",
        a.duration,
        robot.name,
        m.joints.len(),
        100.0 * LIMIT_FRACTION
    );
    for (name, x) in m.joints.iter().zip(&m.values) {
        let peak = x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let v = x
            .windows(2)
            .map(|w| ((w[1] - w[0]) / dt).abs())
            .fold(0.0, f64::max);
        println!("  {name}: ±{peak:.3} rad, up to {v:.3} rad/s");
    }
    println!(
        "wrote {} (use it as a scenario's self_motion = \"{}\", and record with `gazestab run`)",
        a.out.display(),
        a.out.display()
    );
    Ok(())
}
