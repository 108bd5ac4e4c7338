//! `--backend` (the simulator of `run` and `paper`) and `gazestab export-mjcf` (the
//! experiment's world as MuJoCo's MJCF, docs/mujoco.md).

use gazestab::backend::BackendKind;

use super::args::{EvaluationRobotArgs, ScenarioArgs};
use std::path::PathBuf;

/// `--backend`: which simulator runs the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendArg {
    /// The built-in kinematic world (first-order servos at 1 kHz).
    #[default]
    Builtin,
    /// MuJoCo 3.17: rigid-body dynamics (needs a build with `--features mujoco`).
    Mujoco,
}

impl From<BackendArg> for BackendKind {
    fn from(b: BackendArg) -> BackendKind {
        match b {
            BackendArg::Builtin => BackendKind::Builtin,
            BackendArg::Mujoco => BackendKind::Mujoco,
        }
    }
}

impl std::fmt::Display for BackendArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(BackendKind::from(*self).as_str())
    }
}

/// Arguments of `gazestab export-mjcf`.
#[derive(Debug, clap::Args)]
pub struct ExportMjcfArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub robot: EvaluationRobotArgs,
    /// The MJCF file to write.
    #[arg(long, default_value = "out/mujoco/world.xml")]
    pub out: PathBuf,
}

/// Runs `gazestab export-mjcf`.
pub fn export(args: ExportMjcfArgs) -> Result<(), String> {
    let scenario = args.scenario.load()?;
    let robot = args.robot.load_for(&[&scenario])?;
    let world = gazestab_mujoco::world_mjcf(&robot, &scenario).map_err(|e| e.to_string())?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    }
    std::fs::write(&args.out, &world.xml)
        .map_err(|e| format!("{}: cannot write: {e}", args.out.display()))?;
    println!(
        "wrote {} ({} / {}: {} joints, {} actuators, gyro '{}' at site '{}', camera '{}')",
        args.out.display(),
        robot.name,
        scenario.name,
        world.names.joints.len(),
        world.names.actuators.len(),
        world.names.gyro,
        world.names.imu_site,
        world.names.eye_camera
    );
    Ok(())
}
