//! Argument groups and value types that several subcommands share.

use clap::builder::PossibleValue;
use gazestab::control::Method;
use gazestab::paper::CameraKind;
use gazestab::robot::Robot;
use gazestab::ros2::sim::Images;
use gazestab::ros2::NodeConfig;
use gazestab::sim::scenario::MAX_DURATION_S;
use gazestab::sim::Scenario;
use std::path::PathBuf;

/// The robot of the subcommands that have no scenario (`inspect`, `ros2`) unless `--robot`
/// says otherwise; the built-in scenarios name it too.
pub const DEFAULT_ROBOT: &str = "armar3";

/// `--robot`: which head.
#[derive(Debug, clap::Args)]
pub struct RobotArg {
    /// Built-in robot name (armar3) or path to a head configuration TOML (its URDF beside it).
    /// Default: the scenario's `robot` key, armar3 where there is no scenario.
    #[arg(long = "robot", value_name = "ROBOT")]
    pub name: Option<String>,
}

impl RobotArg {
    /// Loads `--robot`, or the default robot; prints the loading warnings once.
    pub fn load(&self) -> Result<Robot, String> {
        load_warning_once(self.name.as_deref().unwrap_or(DEFAULT_ROBOT))
    }

    /// The robot of a run of `scenarios`: `--robot` if given, saying so in one line when it
    /// overrides a scenario's `robot` key; else the scenarios' `robot` key (they must agree),
    /// an error naming the scenario file and key if it cannot be loaded.
    pub fn load_for(&self, scenarios: &[&Scenario]) -> Result<Robot, String> {
        if let Some(r) = &self.name {
            if let Some(s) = scenarios.iter().find(|s| &s.robot != r) {
                eprintln!(
                    "--robot {r} overrides the robot '{}' of {} (key robot)",
                    s.robot, s.source
                );
            }
            return load_warning_once(r);
        }
        let Some(first) = scenarios.first() else {
            return self.load();
        };
        if let Some(other) = scenarios.iter().find(|s| s.robot != first.robot) {
            return Err(format!(
                "{}: robot: '{}' differs from {}'s '{}'; give --robot",
                other.source, other.robot, first.source, first.robot
            ));
        }
        load_warning_once(&first.robot).map_err(|e| {
            format!(
                "{}: robot: cannot load '{}': {e}",
                first.source, first.robot
            )
        })
    }
}

/// Prints, once, what placing the scene for `scenario` on `robot` found suspicious (a
/// fixation point off the TV); an unusable layout is reported by the run itself.
pub fn warn_about_layout(robot: &Robot, scenario: &Scenario) {
    let layout = gazestab::sim::layout::Layout::of(robot, scenario);
    for w in layout.map(|l| l.warnings).unwrap_or_default() {
        eprintln!("warning: {w}");
    }
}

/// Loads a robot and prints what loading found suspicious ([`Robot::warnings`]).
fn load_warning_once(name_or_path: &str) -> Result<Robot, String> {
    let path = std::path::Path::new(name_or_path);
    let robot = if gazestab_mujoco::mjcf_model::is_mjcf_head(path) {
        // A robot described only in MJCF (docs/mujoco.md).
        gazestab_mujoco::mjcf_model::robot_from_mjcf_file(path)?
    } else {
        Robot::load(name_or_path).map_err(|e| e.to_string())?
    };
    for w in &robot.warnings {
        eprintln!("warning: {w}");
    }
    Ok(robot)
}

/// `--robot` and `--resolution`: the head whose evaluation camera measures the runs.
#[derive(Debug, clap::Args)]
pub struct EvaluationRobotArgs {
    #[command(flatten)]
    pub head: RobotArg,
    /// The evaluation camera's image size, WIDTHxHEIGHT (same field of view; default the
    /// robot's, 640x480 for ARMAR-III), e.g. 320x240 for runs about 3.5× shorter.
    #[arg(long)]
    pub resolution: Option<String>,
}

impl EvaluationRobotArgs {
    /// The robot of a run of `scenarios` ([`RobotArg::load_for`]) and, with `--resolution`,
    /// its evaluation camera at that image size (same field of view).
    pub fn load_for(&self, scenarios: &[&Scenario]) -> Result<Robot, String> {
        let mut robot = self.head.load_for(scenarios)?;
        if let Some(r) = &self.resolution {
            let bad = |why: String| format!("--resolution {r}: {why}");
            let (w, h) = r
                .split_once(['x', 'X', '×'])
                .and_then(|(w, h)| {
                    Some((
                        w.trim().parse::<usize>().ok()?,
                        h.trim().parse::<usize>().ok()?,
                    ))
                })
                .ok_or_else(|| bad("expected WIDTHxHEIGHT in pixels, e.g. 320x240".into()))?;
            robot.intrinsics = robot.intrinsics.resized(w, h).map_err(bad)?;
        }
        Ok(robot)
    }
}

/// `--scenario` with the `--duration` and `--seed` overrides.
#[derive(Debug, clap::Args)]
pub struct ScenarioArgs {
    /// Built-in scenario name or path to a scenario TOML (an unknown name lists the built-in
    /// ones).
    #[arg(long)]
    pub scenario: String,
    /// Simulated duration (s; for `sim` also the wall-clock time); default: the scenario's.
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Random seed of the sensors; default: the scenario's.
    #[arg(long)]
    pub seed: Option<u64>,
}

impl ScenarioArgs {
    /// Loads the scenario and applies the overrides.
    pub fn load(&self) -> Result<Scenario, String> {
        let mut scenario = Scenario::load(&self.scenario).map_err(|e| e.to_string())?;
        if let Some(d) = self.duration {
            scenario.duration_s = d;
        }
        if let Some(s) = self.seed {
            scenario.seed = s;
        }
        Ok(scenario)
    }
}

/// `--config` and `--domain-id`: the ROS 2 node configuration.
#[derive(Debug, clap::Args)]
pub struct NodeConfigArgs {
    /// Node configuration (domain, topics, QoS, timeouts, command joints, controller);
    /// default: the built-in one.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// DDS domain, overriding the configuration's `domain_id`.
    #[arg(long)]
    pub domain_id: Option<u16>,
}

impl NodeConfigArgs {
    /// Loads the configuration and applies `--domain-id`.
    pub fn load(&self) -> Result<NodeConfig, String> {
        let mut config = match &self.config {
            Some(p) => NodeConfig::load(p).map_err(|e| e.to_string())?,
            None => NodeConfig::default(),
        };
        if let Some(d) = self.domain_id {
            config.domain_id = d;
            config.check().map_err(|e| format!("--domain-id: {e}"))?;
        }
        Ok(config)
    }
}

/// A number of seconds for `--duration`: finite, positive and at most a day (the limit of a
/// scenario file's `duration_s`).
pub fn positive_seconds(text: &str) -> Result<f64, String> {
    let d: f64 = text
        .trim()
        .parse()
        .map_err(|_| "not a number of seconds".to_string())?;
    if !(d.is_finite() && d > 0.0) {
        return Err("must be a positive number of seconds".into());
    }
    if d > MAX_DURATION_S {
        return Err(format!("more than a day (at most {MAX_DURATION_S} s)"));
    }
    Ok(d)
}

/// `--camera`: how the runs' frames are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraArg {
    /// Frames rendered and measured with Farnebäck flow, the paper's metric (the OKR sees the
    /// rendered frames).
    Rendered,
    /// Exact image motion of a planar scene, no rendering, ~100× faster.
    Geometric,
}

impl From<CameraArg> for CameraKind {
    fn from(c: CameraArg) -> CameraKind {
        match c {
            CameraArg::Rendered => CameraKind::Rendered,
            CameraArg::Geometric => CameraKind::Geometric,
        }
    }
}

impl std::fmt::Display for CameraArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let value = clap::ValueEnum::to_possible_value(self).expect("no value is skipped");
        f.write_str(value.get_name())
    }
}

/// `--images`: what draws the simulated camera's images.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImagesArg {
    /// gazestab::render's kitchen, ray cast.
    Rendered,
    /// A procedural texture on the TV plane (cheaper).
    Texture,
}

impl From<ImagesArg> for Images {
    fn from(i: ImagesArg) -> Images {
        match i {
            ImagesArg::Rendered => Images::Rendered,
            ImagesArg::Texture => Images::Texture,
        }
    }
}

/// `--method`: a stabilization method, its names those of [`Method::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodArg(pub Method);

/// Every method, in [`Method::ALL`]'s order.
static METHODS: [MethodArg; Method::ALL.len()] = {
    let mut all = [MethodArg(Method::None); Method::ALL.len()];
    let mut i = 0;
    while i < all.len() {
        all[i] = MethodArg(Method::ALL[i]);
        i += 1;
    }
    all
};

impl clap::ValueEnum for MethodArg {
    fn value_variants<'a>() -> &'a [Self] {
        &METHODS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.as_str()))
    }
}
