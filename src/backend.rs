//! Which simulator a run uses: the built-in kinematic world (`builtin`, the default) or MuJoCo
//! (`mujoco`, with the cargo feature `mujoco`; docs/mujoco.md). The closed loop, the sensor
//! models and the evaluation cameras are the same for both: only the world differs.

use crate::control::{ControllerConfig, Method};
use crate::experiment::{self, EvaluationCamera, RunLog};
use crate::robot::Robot;
use crate::sim::Scenario;

/// A simulator backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendKind {
    /// The built-in deterministic world: first-order servos, kinematics at 1 kHz.
    #[default]
    Builtin,
    /// MuJoCo 3.17: rigid-body dynamics, position loops on the perturbations, velocity loops
    /// with torque limits on the head.
    Mujoco,
}

impl BackendKind {
    /// Its name on the command line and in the report.
    pub fn as_str(self) -> &'static str {
        match self {
            BackendKind::Builtin => "builtin",
            BackendKind::Mujoco => "mujoco",
        }
    }

    /// `Err` with what to do when this build cannot run the backend.
    pub fn check_available(self) -> Result<(), String> {
        match self {
            BackendKind::Builtin => Ok(()),
            BackendKind::Mujoco if cfg!(feature = "mujoco") => Ok(()),
            BackendKind::Mujoco => Err(
                "--backend mujoco: this gazestab was built without MuJoCo; run scripts/setup-mujoco.sh, export what it prints, and build with `cargo build --release --features mujoco`".into(),
            ),
        }
    }
}

impl std::fmt::Display for BackendKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// [`experiment::run`] on `backend`: `method` in `scenario` on `robot`, through `camera`,
/// under the scenario's faults. The log's `parameters.backend` names the backend.
pub fn run<C: EvaluationCamera>(
    backend: BackendKind,
    robot: &Robot,
    scenario: &Scenario,
    method: Method,
    config: ControllerConfig,
    camera: C,
    on_tick: impl FnMut(f64, f64),
) -> Result<RunLog, String> {
    match backend {
        BackendKind::Builtin => {
            let mut log = experiment::run(robot, scenario, method, config, camera, on_tick)
                .map_err(|e| e.to_string())?;
            log.parameters["backend"] = serde_json::json!({ "name": "builtin" });
            Ok(log)
        }
        #[cfg(feature = "mujoco")]
        BackendKind::Mujoco => {
            if let Some(what) = unsupported_on_mujoco(scenario) {
                return Err(what);
            }
            gazestab_mujoco::backend::run(robot, scenario, method, config, camera, on_tick)
        }
        #[cfg(not(feature = "mujoco"))]
        BackendKind::Mujoco => {
            let _ = (robot, scenario, method, config, camera, on_tick);
            Err(BackendKind::Mujoco.check_available().unwrap_err())
        }
    }
}

/// What `scenario` asks that the MuJoCo backend does not do yet (its `[miscalibration]`, its
/// `self_motion`), as an error message; `None` when it can run there. Refusing is better than
/// running without them and reporting a result the scenario did not describe.
pub fn unsupported_on_mujoco(scenario: &Scenario) -> Option<String> {
    let mut what = Vec::new();
    if !scenario.miscalibration.is_identity() {
        what.push("[miscalibration]");
    }
    if scenario.self_motion.is_some() {
        what.push("self_motion");
    }
    (!what.is_empty()).then(|| {
        format!(
            "scenario '{}': {} not supported with --backend mujoco yet; use --backend builtin",
            scenario.name,
            what.join(" and ")
        )
    })
}

/// [`run`] with another head configuration for the controller (`gazestab run
/// --controller-head`) while the world stays `robot` with the scenario's miscalibration
/// ([`experiment::run_with_controller_head`]). Only the built-in world supports a separate
/// controller head so far; MuJoCo says so.
#[allow(clippy::too_many_arguments)]
pub fn run_with_controller_head<C: EvaluationCamera>(
    backend: BackendKind,
    robot: &Robot,
    controller_head: Option<&Robot>,
    scenario: &Scenario,
    method: Method,
    config: ControllerConfig,
    camera: C,
    on_tick: impl FnMut(f64, f64),
) -> Result<RunLog, String> {
    match (backend, controller_head) {
        (_, None) => run(backend, robot, scenario, method, config, camera, on_tick),
        (BackendKind::Builtin, Some(head)) => {
            let mut log = experiment::run_with_controller_head(
                robot, head, scenario, method, config, camera, on_tick,
            )
            .map_err(|e| e.to_string())?;
            log.parameters["backend"] = serde_json::json!({ "name": "builtin" });
            Ok(log)
        }
        (other, Some(_)) => Err(format!(
            "--controller-head is supported with --backend builtin only, not {other}"
        )),
    }
}

/// The rendered evaluation camera of `backend`: our renderer for the built-in world, MuJoCo's
/// offscreen renderer (EGL) of the MJCF kitchen for MuJoCo; Farnebäck flow on both.
pub fn rendered_camera(
    backend: BackendKind,
    robot: &Robot,
    scenario: &Scenario,
) -> Result<experiment::RenderedCamera, String> {
    match backend {
        BackendKind::Builtin => {
            experiment::RenderedCamera::new(robot.intrinsics, robot.camera_rate_hz)
                .map_err(|e| e.to_string())
        }
        #[cfg(feature = "mujoco")]
        BackendKind::Mujoco => gazestab_mujoco::camera::MujocoFrames::camera(robot, scenario),
        #[cfg(not(feature = "mujoco"))]
        BackendKind::Mujoco => {
            let _ = scenario;
            Err(BackendKind::Mujoco.check_available().unwrap_err())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mujoco_refuses_what_it_does_not_simulate() {
        let plain = Scenario::load("self-robot").unwrap();
        assert_eq!(unsupported_on_mujoco(&plain), None);
        let mis = Scenario::load("miscalibrated").unwrap();
        let e = unsupported_on_mujoco(&mis).unwrap();
        assert!(
            e.contains("[miscalibration]") && e.contains("miscalibrated"),
            "{e}"
        );
    }
}
