//! The checks of a scenario file, one per section, in the order [`super::Scenario::parse`]
//! runs them: the first problem found is the error, naming the source, the key and the
//! problem.

use super::file::{
    GazeShiftFile, JointPerturbationFile, ScenarioFile, SceneFile, SinusoidFile,
    TargetPerturbationFile,
};
use super::{
    JointPerturbation, Placement, ScenarioError, SceneSpec, TargetPerturbation,
    MAX_TARGET_ANGLE_RAD,
};
use crate::faults::{FaultFile, ScheduledFault};
use crate::perturbation::{GazeShift, GazeTarget, Signal, Sinusoid, Trajectory};
use crate::sensors::SensorParams;
use gazestab_core::control::ControllerConfig;
use std::path::{Path, PathBuf};

/// Where the text comes from: its name in errors and the directory of its relative paths.
pub(super) struct Checker<'a> {
    /// Names the text in errors.
    pub(super) source: &'a str,
    /// Resolves relative CSV and robot paths (`None`: the working directory).
    pub(super) base_dir: Option<&'a Path>,
}

impl Checker<'_> {
    /// An error about `key`.
    fn err(&self, key: &str, problem: String) -> ScenarioError {
        ScenarioError {
            source: self.source.to_string(),
            key: key.to_string(),
            problem,
        }
    }

    /// `p` resolved against the base directory if relative.
    fn resolve(&self, p: &str) -> PathBuf {
        match self.base_dir {
            Some(d) if Path::new(p).is_relative() => d.join(p),
            _ => PathBuf::from(p),
        }
    }

    /// The TOML text read into the schema (syntax, unknown keys, types), errors with the line.
    pub(super) fn toml(&self, text: &str) -> Result<ScenarioFile, ScenarioError> {
        toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
            match line {
                Some(l) => self.err("", format!("line {l}: {}", e.message().trim_end())),
                None => self.err("", e.message().trim_end().to_string()),
            }
        })
    }

    /// The top-level keys: name, duration, fixation point, rates, initial positions.
    pub(super) fn top_level(&self, file: &ScenarioFile) -> Result<(), ScenarioError> {
        let err = |key: &str, problem: String| self.err(key, problem);
        if file.name.trim().is_empty() {
            return Err(err("name", "must not be empty".into()));
        }
        if !(file.duration_s.is_finite() && file.duration_s > 0.0) {
            return Err(err(
                "duration_s",
                format!("{} s must be positive and finite", file.duration_s),
            ));
        }
        if file.duration_s > super::MAX_DURATION_S {
            return Err(err(
                "duration_s",
                format!("{} s is more than a day", file.duration_s),
            ));
        }
        if let Some(p) = file.fixation_point {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(err("fixation_point", format!("{p:?} must be finite (m)")));
            }
        }
        if !(file.control_rate_hz.is_finite() && file.control_rate_hz > 0.0) {
            return Err(err(
                "control_rate_hz",
                format!("{} Hz must be positive and finite", file.control_rate_hz),
            ));
        }
        if !(file.servo_tau_s.is_finite() && file.servo_tau_s >= 0.0) {
            return Err(err(
                "servo_tau_s",
                format!("{} s must be finite and ≥ 0", file.servo_tau_s),
            ));
        }
        for (name, &v) in &file.initial_q {
            if !v.is_finite() {
                return Err(err(
                    &format!("initial_q.{name}"),
                    format!("{v} is not finite"),
                ));
            }
        }
        Ok(())
    }

    /// A signal: a finite sinusoid with a positive frequency, or a readable CSV trajectory.
    fn signal(
        &self,
        key: &str,
        sinusoid: Option<SinusoidFile>,
        csv: Option<String>,
    ) -> Result<Signal, ScenarioError> {
        let err = |key: &str, problem: String| self.err(key, problem);
        match (sinusoid, csv) {
            (Some(s), None) => {
                for (k, v) in [
                    ("amplitude", s.amplitude),
                    ("phase_rad", s.phase_rad),
                    ("offset", s.offset),
                ] {
                    if !v.is_finite() {
                        return Err(err(
                            &format!("{key}.sinusoid.{k}"),
                            format!("{v} is not finite"),
                        ));
                    }
                }
                if !(s.frequency_hz.is_finite() && s.frequency_hz > 0.0) {
                    return Err(err(
                        &format!("{key}.sinusoid.frequency_hz"),
                        format!("{} Hz must be positive and finite", s.frequency_hz),
                    ));
                }
                Ok(Signal::Sinusoid(Sinusoid {
                    amplitude: s.amplitude,
                    frequency_hz: s.frequency_hz,
                    phase_rad: s.phase_rad,
                    offset: s.offset,
                }))
            }
            (None, Some(path)) => Trajectory::from_csv_file(&self.resolve(&path))
                .map(Signal::Trajectory)
                .map_err(|e| err(&format!("{key}.csv"), e.to_string())),
            (Some(_), Some(_)) => Err(err(key, "give either sinusoid or csv, not both".into())),
            (None, None) => Err(err(key, "give a sinusoid or a csv trajectory".into())),
        }
    }

    /// The `[[joint_perturbation]]` tables: each joint once, each with a signal.
    pub(super) fn joint_perturbations(
        &self,
        file: Vec<JointPerturbationFile>,
    ) -> Result<Vec<JointPerturbation>, ScenarioError> {
        let err = |key: &str, problem: String| self.err(key, problem);
        let mut joint_perturbations = Vec::new();
        for (i, jp) in file.into_iter().enumerate() {
            let key = format!("joint_perturbation[{i}]");
            if joint_perturbations
                .iter()
                .any(|p: &JointPerturbation| p.joint == jp.joint)
            {
                return Err(err(
                    &format!("{key}.joint"),
                    format!("joint '{}' is perturbed twice", jp.joint),
                ));
            }
            let signal = self.signal(&key, jp.sinusoid, jp.csv)?;
            joint_perturbations.push(JointPerturbation {
                joint: jp.joint,
                about: jp.about,
                signal,
            });
        }
        Ok(joint_perturbations)
    }

    /// The `[target_perturbation]` table: each axis's signal, below the largest angle.
    pub(super) fn target_perturbation(
        &self,
        tp: TargetPerturbationFile,
    ) -> Result<TargetPerturbation, ScenarioError> {
        let err = |key: &str, problem: String| self.err(key, problem);
        let mut target = TargetPerturbation::default();
        for (axis, spec, slot) in [
            ("horizontal", tp.horizontal, &mut target.horizontal),
            ("vertical", tp.vertical, &mut target.vertical),
        ] {
            if let Some(s) = spec {
                let key = format!("target_perturbation.{axis}");
                let sig = self.signal(&key, s.sinusoid, s.csv)?;
                if sig.max_abs_value() >= MAX_TARGET_ANGLE_RAD {
                    return Err(err(
                        &key,
                        format!(
                            "the target angle reaches {:.3} rad; it must stay below {MAX_TARGET_ANGLE_RAD} rad",
                            sig.max_abs_value()
                        ),
                    ));
                }
                *slot = Some(sig);
            }
        }
        Ok(target)
    }

    /// The `[[gaze_shift]]` tables: in time order, each with one finite target.
    pub(super) fn gaze_shifts(
        &self,
        file: &[GazeShiftFile],
    ) -> Result<Vec<GazeShift>, ScenarioError> {
        let err = |key: &str, problem: String| self.err(key, problem);
        let mut gaze_shifts: Vec<GazeShift> = Vec::new();
        for (i, g) in file.iter().enumerate() {
            let key = format!("gaze_shift[{i}]");
            if !(g.t_s.is_finite() && g.t_s >= 0.0) {
                return Err(err(
                    &format!("{key}.t_s"),
                    format!("{} s must be finite and ≥ 0", g.t_s),
                ));
            }
            if let Some(prev) = gaze_shifts.last() {
                if g.t_s <= prev.t_s {
                    return Err(err(
                        &format!("{key}.t_s"),
                        format!(
                            "{} s does not come after the previous shift ({} s)",
                            g.t_s, prev.t_s
                        ),
                    ));
                }
            }
            let target = match (g.point, g.tv_offset_m) {
                (Some(p), None) if p.iter().all(|v| v.is_finite()) => GazeTarget::Point(p),
                (None, Some(o)) if o.iter().all(|v| v.is_finite()) => GazeTarget::TvOffset(o),
                (Some(p), None) => {
                    return Err(err(
                        &format!("{key}.point"),
                        format!("{p:?} must be finite (m)"),
                    ))
                }
                (None, Some(o)) => {
                    return Err(err(
                        &format!("{key}.tv_offset_m"),
                        format!("{o:?} must be finite (m)"),
                    ))
                }
                _ => return Err(err(&key, "give exactly one of point or tv_offset_m".into())),
            };
            gaze_shifts.push(GazeShift { t_s: g.t_s, target });
        }
        Ok(gaze_shifts)
    }

    /// The `[scene]` table: a TV distance only with the robot placement, within the room.
    pub(super) fn scene(&self, scene: &SceneFile) -> Result<SceneSpec, ScenarioError> {
        if let Some(d) = scene.tv_distance_m {
            let (lo, hi) = crate::layout::TV_DISTANCE_RANGE_M;
            if !(d.is_finite() && (lo..=hi).contains(&d)) {
                return Err(self.err(
                    "scene.tv_distance_m",
                    format!(
                        "{d} m must lie in [{lo}, {hi}] m (the eye must stay inside the kitchen)"
                    ),
                ));
            }
            if scene.placement == Placement::World {
                return Err(self.err(
                    "scene.tv_distance_m",
                    "applies to placement = \"robot\" only; with \"world\" the TV stays at its world position".into(),
                ));
            }
        }
        if let Some(s) = scene.chessboard_square_m {
            let (lo, hi) = crate::layout::CHESSBOARD_SQUARE_RANGE_M;
            if !(s.is_finite() && (lo..=hi).contains(&s)) {
                return Err(self.err(
                    "scene.chessboard_square_m",
                    format!("{s} m must lie in [{lo}, {hi}] m"),
                ));
            }
        }
        Ok(SceneSpec {
            placement: scene.placement,
            tv_distance_m: scene.tv_distance_m,
            chessboard_square_m: scene.chessboard_square_m,
        })
    }

    /// The `[sensors.*]` tables.
    pub(super) fn sensors(&self, sensors: &SensorParams) -> Result<(), ScenarioError> {
        sensors
            .check()
            .map_err(|(k, p)| self.err(&format!("sensors.{k}"), p))
    }

    /// The `[[fault]]` tables.
    pub(super) fn faults(&self, file: &[FaultFile]) -> Result<Vec<ScheduledFault>, ScenarioError> {
        let mut faults = Vec::new();
        for (i, f) in file.iter().enumerate() {
            let fault = ScheduledFault::from_file(f)
                .map_err(|(k, p)| self.err(&format!("fault[{i}].{k}"), p))?;
            faults.push(fault);
        }
        Ok(faults)
    }

    /// The `[controller]` table (the key at fault taken from the controller's message).
    pub(super) fn controller(&self, controller: &ControllerConfig) -> Result<(), ScenarioError> {
        controller.validate().map_err(|e| {
            let m = e.to_string();
            let (key, problem) = m.split_once(": ").unwrap_or(("controller", m.as_str()));
            self.err(key.split(" = ").next().unwrap_or(key), problem.to_string())
        })
    }

    /// The robot: a built-in name as is, a path resolved against the base directory.
    /// The `[miscalibration]` table (joint names are checked against the robot later).
    pub(super) fn miscalibration(
        &self,
        m: &Option<gazestab_core::calibration::SensorErrorsFile>,
    ) -> Result<gazestab_core::calibration::HeadCalibration, ScenarioError> {
        match m {
            None => Ok(Default::default()),
            Some(f) => gazestab_core::calibration::HeadCalibration::from_file(f)
                .map_err(|(k, p)| self.err(&format!("miscalibration.{k}"), p)),
        }
    }

    /// The `self_motion` trajectory file (joint names are checked against the robot later).
    pub(super) fn self_motion(
        &self,
        path: &Option<String>,
    ) -> Result<Option<super::SelfMotion>, ScenarioError> {
        let Some(p) = path else { return Ok(None) };
        let file = self.resolve(p);
        let text = std::fs::read_to_string(&file).map_err(|e| {
            self.err(
                "self_motion",
                format!("{}: cannot read: {e}", file.display()),
            )
        })?;
        let motion = gazestab_core::calibration::motion::Motion::from_csv(&text)
            .map_err(|e| self.err("self_motion", format!("{}: {e}", file.display())))?;
        Ok(Some(super::SelfMotion {
            source: file.display().to_string(),
            motion,
        }))
    }

    pub(super) fn robot(&self, robot: String) -> String {
        if gazestab_core::robot::builtin_names().any(|n| n == robot) {
            robot
        } else {
            self.resolve(&robot).display().to_string()
        }
    }
}
