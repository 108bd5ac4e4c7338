//! Offline calibration around the estimators of [`gazestab_core::calibration`]: reading a
//! `gazestab run` directory into a [`Recording`], writing the calibrated head
//! configuration, the whole loop in simulation ([`simulate`]: record the calibration motion
//! on the `miscalibrated` scenario, calibrate, rerun with the calibrated head) and what each
//! sensor error costs the Reafference index ([`miscalibration_cost`]).

use crate::experiment::{self, GeometricCamera, RunLog};
use gazestab_core::calibration::motion::{calibration_motion, Motion};
use gazestab_core::calibration::pipeline::{calibrate, Calibration, Options, Recording};
use gazestab_core::calibration::HeadCalibration;
use gazestab_core::control::{Faults, GyroSample, ImageRate, Method, SlipSample};
use gazestab_core::kinematics::{forward_kinematics, Data};
use gazestab_core::robot::Robot;
use gazestab_sim::scenario::SelfMotion;
use gazestab_sim::sensors::Gyro;
use gazestab_sim::{Scenario, World, WORLD_RATE_HZ};
use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};

/// What a recording says besides its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    /// The controller head's focal lengths (px) the slip was converted with.
    pub fx_px: Option<f64>,
    /// …and the vertical one.
    pub fy_px: Option<f64>,
    /// The robot named in the summary.
    pub robot: Option<String>,
    /// Ticks flagged with a fault.
    pub faulty_ticks: usize,
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))
}

/// Parses a CSV with a header into columns by name; every value a number.
fn parse_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let text = read(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(format!("{}: empty file", path.display()));
    };
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    let mut cols = vec![Vec::new(); names.len()];
    for (ln, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(format!(
                "{}:{}: {} fields, the header has {}",
                path.display(),
                ln + 1,
                fields.len(),
                names.len()
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let f = f.trim();
            let v = if f.is_empty() {
                f64::NAN
            } else {
                f.parse::<f64>().map_err(|_| {
                    format!(
                        "{}:{}: column '{}': '{f}' is not a number",
                        path.display(),
                        ln + 1,
                        names[c]
                    )
                })?
            };
            cols[c].push(v);
        }
    }
    Ok((names, cols))
}

fn column<'a>(
    path: &Path,
    names: &[String],
    cols: &'a [Vec<f64>],
    name: &str,
) -> Result<&'a [f64], String> {
    names
        .iter()
        .position(|n| n == name)
        .map(|i| cols[i].as_slice())
        .ok_or_else(|| {
            format!(
                "{}: no column '{name}' (a recording of `gazestab run` from before issue #20 lacks the raw samples: record it again)",
                path.display()
            )
        })
}

/// Reads a `gazestab run` output directory: `timeseries.csv` (encoder columns `enc_q_*`,
/// `faults`), `gyro.csv`, `slip.csv` and `summary.json`, for `robot` (the head the
/// recording's controller was given).
pub fn read_recording(dir: &Path, robot: &Robot) -> Result<(Recording, RecordingInfo), String> {
    if !dir.is_dir() {
        return Err(format!(
            "{}: not a directory (give the output directory of `gazestab run`)",
            dir.display()
        ));
    }
    let ts = dir.join("timeseries.csv");
    let (names, cols) = parse_csv(&ts)?;
    let t = column(&ts, &names, &cols, "t_s")?.to_vec();
    let faults = column(&ts, &names, &cols, "faults")?;
    let mut q_cols = Vec::new();
    for qi in 0..robot.nq() {
        q_cols.push(column(
            &ts,
            &names,
            &cols,
            &format!("enc_q_{}", robot.joint_name(qi)),
        )?);
    }
    let extra: Vec<&String> = names
        .iter()
        .filter(|n| n.starts_with("enc_q_"))
        .filter(|n| robot.model.q_index(&n[6..]).is_none())
        .collect();
    if !extra.is_empty() {
        return Err(format!(
            "{}: columns {extra:?} are joints robot '{}' does not have: give the --robot the recording was made with",
            ts.display(),
            robot.name
        ));
    }
    let encoder_q: Vec<Vec<f64>> = (0..t.len())
        .map(|k| q_cols.iter().map(|c| c[k]).collect())
        .collect();
    let flags: Vec<u32> = faults
        .iter()
        .map(|&f| if f.is_finite() { f as u32 } else { u32::MAX })
        .collect();
    let (faulty, faulty_ticks) = faulty_stretches(&t, &flags, FaultMask::Any);
    let faulty_gyro = faulty_stretches(&t, &flags, FaultMask::Gyro).0;
    let faulty_slip = faulty_stretches(&t, &flags, FaultMask::Slip).0;
    let gp = dir.join("gyro.csv");
    let (gn, gc) = parse_csv(&gp)?;
    let (gt, gx, gy, gz) = (
        column(&gp, &gn, &gc, "t_s")?,
        column(&gp, &gn, &gc, "gyro_x")?,
        column(&gp, &gn, &gc, "gyro_y")?,
        column(&gp, &gn, &gc, "gyro_z")?,
    );
    let gyro = (0..gt.len())
        .map(|k| GyroSample {
            t: gt[k],
            omega: Vector3::new(gx[k], gy[k], gz[k]),
        })
        .collect();
    let sp = dir.join("slip.csv");
    let (sn, sc) = parse_csv(&sp)?;
    let (t0, t1, u, v, c) = (
        column(&sp, &sn, &sc, "t_prev_s")?,
        column(&sp, &sn, &sc, "t_next_s")?,
        column(&sp, &sn, &sc, "slip_u")?,
        column(&sp, &sn, &sc, "slip_v")?,
        column(&sp, &sn, &sc, "confidence")?,
    );
    let slip = (0..t0.len())
        .map(|k| SlipSample {
            t_prev: t0[k],
            t_next: t1[k],
            rate: ImageRate::new(u[k], v[k]),
            confidence: c[k],
            window_mean: None,
        })
        .collect();
    let sj = dir.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(&read(&sj)?)
        .map_err(|e| format!("{}: not JSON: {e}", sj.display()))?;
    let p = &summary["parameters"];
    let depth_m = fixation_depth(robot, p, encoder_q.first());
    let head = &p["controller_head"];
    let info = RecordingInfo {
        fx_px: head["fx_px"].as_f64().or(p["camera"]["fx_px"].as_f64()),
        fy_px: head["fy_px"].as_f64(),
        robot: p["robot"].as_str().map(str::to_string),
        faulty_ticks,
    };
    Ok((
        Recording {
            encoder_t: t,
            encoder_q,
            gyro,
            slip,
            faulty,
            faulty_gyro,
            faulty_slip,
            depth_m,
        },
        info,
    ))
}

/// Which faults a stretch is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultMask {
    /// The gyro's (stale, invalid, frozen, spikes).
    Gyro,
    /// The slip's (stale, invalid, low confidence, late).
    Slip,
    /// Every other sensor fault (the encoders', time running backwards): every sensor's
    /// samples are suspect.
    Any,
}

impl FaultMask {
    /// The fault bits.
    pub fn bits(self) -> u32 {
        let gyro = Faults::GYRO_STALE.0
            | Faults::GYRO_INVALID.0
            | Faults::GYRO_FROZEN.0
            | Faults::GYRO_SPIKE.0;
        let slip = Faults::SLIP_STALE.0
            | Faults::SLIP_INVALID.0
            | Faults::SLIP_LOW_CONFIDENCE.0
            | Faults::SLIP_LATE.0;
        let control = Faults::IK_FAILED.0 | Faults::EYES_SINGULAR.0;
        match self {
            FaultMask::Gyro => gyro,
            FaultMask::Slip => slip,
            FaultMask::Any => !(gyro | slip | control | Faults::INFORMATION.0),
        }
    }
}

/// Runs of ticks flagged with a fault of `mask`: `[first flagged tick, first clear tick]`
/// each, and the number of flagged ticks. A tick flagged `recovering` (a pathway healthy
/// again, not yet trusted) belongs to the sensor whose fault preceded it.
pub fn faulty_stretches(t: &[f64], flags: &[u32], mask: FaultMask) -> (Vec<(f64, f64)>, usize) {
    let bits = mask.bits() & !Faults::RECOVERING.0;
    let ignore = Faults::RECOVERING.0 | Faults::INFORMATION.0;
    let mut faulty = Vec::new();
    let mut start: Option<f64> = None;
    let mut n = 0;
    let mut last_fault = 0u32;
    for (k, &f) in flags.iter().enumerate() {
        if f & !ignore != 0 {
            last_fault = f & !ignore;
        }
        let recovering = f & Faults::RECOVERING.0 != 0 && last_fault & bits != 0;
        let bad = f & bits != 0 || recovering;
        n += bad as usize;
        match (bad, start) {
            (true, None) => start = Some(t[k]),
            (false, Some(s)) => {
                faulty.push((s, t[k]));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(&e)) = (start, t.last()) {
        faulty.push((s, e));
    }
    (faulty, n)
}

/// Depth (m) of the run's fixation point (`parameters.scenario.fixation_point`) along the
/// optical axis at the configuration `q` (NaN if unknown).
fn fixation_depth(robot: &Robot, parameters: &serde_json::Value, q: Option<&Vec<f64>>) -> f64 {
    let fixation = parameters["scenario"]["fixation_point"]
        .as_array()
        .and_then(|a| {
            Some(Point3::new(
                a.first()?.as_f64()?,
                a.get(1)?.as_f64()?,
                a.get(2)?.as_f64()?,
            ))
        });
    match (fixation, q) {
        (Some(f), Some(q)) if q.len() == robot.nq() && q.iter().all(|x| x.is_finite()) => {
            let mut d = Data::new(&robot.model);
            match forward_kinematics(&robot.model, &mut d, q) {
                Ok(()) => d.link_pose[robot.camera_link].inverse_transform_point(&f).z,
                Err(_) => f64::NAN,
            }
        }
        _ => f64::NAN,
    }
}

/// The [`Recording`] of a run in memory (what [`read_recording`] reads back from its files).
pub fn recording_from_log(log: &RunLog, robot: &Robot) -> Recording {
    let t: Vec<f64> = log.ticks.iter().map(|r| r.t).collect();
    let flags: Vec<u32> = log.ticks.iter().map(|r| r.faults).collect();
    Recording {
        faulty: faulty_stretches(&t, &flags, FaultMask::Any).0,
        faulty_gyro: faulty_stretches(&t, &flags, FaultMask::Gyro).0,
        faulty_slip: faulty_stretches(&t, &flags, FaultMask::Slip).0,
        depth_m: fixation_depth(robot, &log.parameters, log.encoder_q.first()),
        encoder_t: t,
        encoder_q: log.encoder_q.clone(),
        gyro: log.gyro_samples.clone(),
        slip: log.slip_samples.clone(),
    }
}

/// The head configuration TOML (and the URDF to write beside it, for a built-in robot) of
/// `robot` loaded from `source` (a built-in name or a path) with `calibration`'s determined
/// parameters: `[calibration]` replaced, `camera.fx`/`camera.fy` scaled by the focal-length
/// factor from the focal lengths the recording was converted with, `urdf` pointing at the
/// URDF from `out_dir`.
pub fn calibrated_head(
    source: &str,
    robot: &Robot,
    calibration: &HeadCalibration,
    fx_recording: Option<f64>,
    fy_recording: Option<f64>,
    out_dir: &Path,
) -> Result<(String, Option<(PathBuf, String)>), String> {
    let (text, urdf): (String, Result<String, (PathBuf, String)>) =
        match gazestab_core::robot::builtin_files(source) {
            Some((toml, urdf)) => {
                let name = format!("{source}.urdf");
                (
                    toml.to_string(),
                    Err((out_dir.join(&name), urdf.to_string())),
                )
            }
            None => {
                let path = Path::new(source);
                let text = read(path)?;
                (
                    text,
                    Ok(path
                        .parent()
                        .unwrap_or(Path::new("."))
                        .display()
                        .to_string()),
                )
            }
        };
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| format!("{source}: {e}"))?;
    let mut extra_file = None;
    match urdf {
        Err((path, text)) => {
            table.insert(
                "urdf".into(),
                toml::Value::String(
                    path.file_name()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into(),
                ),
            );
            extra_file = Some((path, text));
        }
        Ok(dir) => {
            let rel = table
                .get("urdf")
                .and_then(|v| v.as_str())
                .unwrap_or_default()
                .to_string();
            let abs = std::fs::canonicalize(Path::new(&dir).join(&rel))
                .map_err(|e| format!("{source}: urdf {rel}: {e}"))?;
            table.insert(
                "urdf".into(),
                toml::Value::String(abs.display().to_string()),
            );
        }
    }
    let k = calibration.focal_length_factor;
    let fx = fx_recording.unwrap_or(robot.intrinsics.fx) * k;
    let fy = fy_recording.unwrap_or(robot.intrinsics.fy) * k;
    if let Some(toml::Value::Table(cam)) = table.get_mut("camera") {
        cam.remove("hfov_deg");
        cam.insert("fx".into(), toml::Value::Float(fx));
        cam.insert("fy".into(), toml::Value::Float(fy));
    }
    let mut cal = calibration.clone();
    cal.focal_length_factor = 1.0;
    let cal_table: toml::Table = toml::from_str(&cal.to_toml()).map_err(|e| e.to_string())?;
    table.insert("calibration".into(), toml::Value::Table(cal_table));
    let body = toml::to_string(&table).map_err(|e| e.to_string())?;
    let header = format!(
        "# Head configuration of '{}' calibrated by `gazestab calibrate` (from {source}).\n\
         # [calibration]: the sensors' errors it estimated (parameters it could not determine are\n\
         # nominal); camera.fx/fy: the focal length it estimated.\n",
        robot.name
    );
    Ok((header + &body, extra_file))
}

/// The sensor errors' truth of a simulated run: the scenario's `[miscalibration]` with the
/// gyro's own turn-on bias (drawn from the scenario's seed) added to the bias.
pub fn truth(robot: &Robot, scenario: &Scenario) -> Result<HeadCalibration, String> {
    let rate = scenario.sensors.gyro.rate_hz.unwrap_or(robot.imu_rate_hz);
    let gyro = Gyro::new(scenario.sensors.gyro, rate, WORLD_RATE_HZ, scenario.seed)
        .map_err(|(k, p)| format!("sensors.gyro.{k}: {p}"))?;
    let mut t = scenario.miscalibration.clone();
    t.gyro_bias += gyro.bias();
    Ok(t)
}

/// The scenario with the calibration motion (`duration_s` long) as its self-motion and
/// duration.
pub fn with_calibration_motion(
    robot: &Robot,
    scenario: &Scenario,
    duration_s: f64,
) -> Result<(Scenario, Motion), String> {
    let world = World::new(robot, scenario).map_err(|e| e.to_string())?;
    let motion = calibration_motion(robot, world.q(), duration_s).map_err(|e| e.to_string())?;
    let mut s = scenario.clone();
    s.self_motion = Some(SelfMotion {
        source: "<gazestab calibration-motion>".into(),
        motion: motion.clone(),
    });
    s.duration_s = motion.duration_s();
    Ok((s, motion))
}

/// Writes a run's files (`timeseries.csv`, `gyro.csv`, `slip.csv`, `summary.json`) to `dir`.
pub fn write_run(log: &RunLog, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))
    };
    write("timeseries.csv", log.to_csv())?;
    write("gyro.csv", log.gyro_csv())?;
    write("slip.csv", log.slip_csv())?;
    let json = serde_json::to_string_pretty(&log.summary_json()).map_err(|e| e.to_string())?;
    write("summary.json", json + "\n")
}

/// One run with the geometric camera.
pub fn run_geometric(
    world: &Robot,
    head: &Robot,
    scenario: &Scenario,
    method: Method,
) -> Result<RunLog, String> {
    experiment::run_with_controller_head(
        world,
        head,
        scenario,
        method,
        scenario.controller,
        GeometricCamera::new(world.intrinsics),
        |_, _| {},
    )
    .map_err(|e| e.to_string())
}

/// One row of [`miscalibration_cost`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CostRow {
    /// Which error (or "none", "all").
    pub error: String,
    /// Reafference index (deg/s) with that error alone.
    pub index_deg_s: f64,
}

/// The Reafference index of `scenario` with no sensor error, each error of its
/// `[miscalibration]` alone, and all together (geometric camera; the controller given the
/// nominal head).
pub fn miscalibration_cost(
    robot: &Robot,
    scenario: &Scenario,
    method: Method,
) -> Result<Vec<CostRow>, String> {
    let all = scenario.miscalibration.clone();
    let id = HeadCalibration::default();
    let mut cases: Vec<(String, HeadCalibration)> = vec![("none".into(), id.clone())];
    let mut add = |name: &str, c: HeadCalibration| {
        if c != id {
            cases.push((name.to_string(), c));
        }
    };
    add(
        "imu_rotation",
        HeadCalibration {
            imu_rotation: all.imu_rotation,
            ..id.clone()
        },
    );
    add(
        "gyro_bias",
        HeadCalibration {
            gyro_bias: all.gyro_bias,
            ..id.clone()
        },
    );
    add(
        "gyro_scale",
        HeadCalibration {
            gyro_scale: all.gyro_scale,
            ..id.clone()
        },
    );
    add(
        "gyro_time_offset",
        HeadCalibration {
            gyro_time_offset_s: all.gyro_time_offset_s,
            ..id.clone()
        },
    );
    add(
        "camera_time_offset",
        HeadCalibration {
            camera_time_offset_s: all.camera_time_offset_s,
            ..id.clone()
        },
    );
    add(
        "focal_length",
        HeadCalibration {
            focal_length_factor: all.focal_length_factor,
            ..id.clone()
        },
    );
    add(
        "camera_roll",
        HeadCalibration {
            camera_roll_rad: all.camera_roll_rad,
            ..id.clone()
        },
    );
    add(
        "encoder_offsets",
        HeadCalibration {
            encoder_offsets: all.encoder_offsets.clone(),
            ..id.clone()
        },
    );
    add("all", all.clone());
    let mut rows = Vec::new();
    for (name, c) in cases {
        let mut s = scenario.clone();
        s.miscalibration = c;
        let log = run_geometric(robot, robot, &s, method)?;
        rows.push(CostRow {
            error: name,
            index_deg_s: log.summary.stabilization_index_deg_s,
        });
    }
    Ok(rows)
}

/// One estimate against the truth.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Parameter.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Truth.
    pub truth: f64,
    /// Estimate (NaN if not determined).
    pub estimate: f64,
    /// Its 1σ.
    pub std: f64,
    /// Error |estimate − truth| (for the rotation: the angle between them).
    pub error: f64,
    /// The target for the error, if it sets one.
    pub target: Option<f64>,
    /// Determined by the calibration.
    pub determined: bool,
}

/// Each parameter of `c` against `truth`.
pub fn compare(c: &Calibration, truth: &HeadCalibration) -> Vec<Comparison> {
    let e = &c.calibration;
    let param = |n: &str| c.parameters.iter().find(|p| p.name == n);
    let mut rows = Vec::new();
    let mut row =
        |name: &str, unit: &str, t: f64, v: f64, err: Option<f64>, target: Option<f64>| {
            let p = param(name);
            let determined = p.is_some_and(|p| p.determined);
            rows.push(Comparison {
                name: name.into(),
                unit: unit.into(),
                truth: t,
                estimate: if determined { v } else { f64::NAN },
                std: p.map_or(f64::NAN, |p| p.estimate.std),
                error: if determined {
                    err.unwrap_or((v - t).abs())
                } else {
                    f64::NAN
                },
                target,
                determined,
            });
        };
    row(
        "imu_rotation_deg",
        "°",
        truth.imu_rotation.angle().to_degrees(),
        e.imu_rotation.angle().to_degrees(),
        Some(e.imu_rotation.angle_to(&truth.imu_rotation).to_degrees()),
        Some(0.5),
    );
    for i in 0..3 {
        row(
            &format!("gyro_bias[{i}]"),
            "rad/s",
            truth.gyro_bias[i],
            e.gyro_bias[i],
            None,
            None,
        );
    }
    for i in 0..3 {
        row(
            &format!("gyro_scale[{i}]"),
            "",
            truth.gyro_scale[i],
            e.gyro_scale[i],
            None,
            None,
        );
    }
    row(
        "gyro_time_offset_s",
        "s",
        truth.gyro_time_offset_s,
        e.gyro_time_offset_s,
        None,
        Some(0.002),
    );
    row(
        "camera_time_offset_s",
        "s",
        truth.camera_time_offset_s,
        e.camera_time_offset_s,
        None,
        Some(0.002),
    );
    let k = e.focal_length_factor;
    row(
        "focal_length_factor",
        "",
        truth.focal_length_factor,
        k,
        Some((k - truth.focal_length_factor).abs() / truth.focal_length_factor),
        Some(0.01),
    );
    row(
        "camera_roll_deg",
        "°",
        truth.camera_roll_rad.to_degrees(),
        e.camera_roll_rad.to_degrees(),
        None,
        None,
    );
    rows
}

/// The whole loop in simulation: what [`simulate`] did and measured.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The calibration.
    pub calibration: Calibration,
    /// Each estimate against the truth.
    pub comparisons: Vec<Comparison>,
    /// Reafference index (deg/s) with the true configuration (no sensor error).
    pub index_true: f64,
    /// …with the nominal (wrong) head configuration.
    pub index_wrong: f64,
    /// …with the calibrated head configuration.
    pub index_calibrated: f64,
    /// The calibrated head configuration written.
    pub head_path: PathBuf,
    /// The recording's directory.
    pub recording_dir: PathBuf,
}

/// Records the calibration motion (`motion_s` long, method None) on `scenario` with its
/// sensor errors, calibrates the recording (read back from `out/recording`), writes the
/// calibrated head to `out/head.toml` (and a built-in robot's URDF beside it), and reruns
/// `scenario` (`run_s` long, `method`) with the true configuration, the nominal one and
/// the calibrated one. `robot_source` is how `robot` was named (`--robot`).
pub fn simulate(
    robot_source: &str,
    robot: &Robot,
    scenario: &Scenario,
    motion_s: f64,
    run_s: f64,
    method: Method,
    out: &Path,
) -> Result<Simulated, String> {
    let (rec_scenario, motion) = with_calibration_motion(robot, scenario, motion_s)?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    let mp = out.join("calibration_motion.csv");
    std::fs::write(&mp, motion.to_csv())
        .map_err(|e| format!("{}: cannot write: {e}", mp.display()))?;
    let log = run_geometric(robot, robot, &rec_scenario, Method::None)?;
    let recording_dir = out.join("recording");
    write_run(&log, &recording_dir)?;
    let (rec, info) = read_recording(&recording_dir, robot)?;
    let calibration = calibrate(robot, &rec, &Options::default()).map_err(|e| e.to_string())?;
    let (toml, urdf) = calibrated_head(
        robot_source,
        robot,
        &calibration.calibration,
        info.fx_px,
        info.fy_px,
        out,
    )?;
    if let Some((p, text)) = urdf {
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    }
    let head_path = out.join("head.toml");
    std::fs::write(&head_path, toml)
        .map_err(|e| format!("{}: cannot write: {e}", head_path.display()))?;
    let head = Robot::load(&head_path.display().to_string()).map_err(|e| e.to_string())?;
    let truth = truth(robot, scenario)?;
    let comparisons = compare(&calibration, &truth);
    let mut run = scenario.clone();
    run.duration_s = run_s;
    let mut ideal = run.clone();
    ideal.miscalibration = HeadCalibration::default();
    let index = |l: RunLog| l.summary.stabilization_index_deg_s;
    Ok(Simulated {
        index_true: index(run_geometric(robot, robot, &ideal, method)?),
        index_wrong: index(run_geometric(robot, robot, &run, method)?),
        index_calibrated: index(run_geometric(robot, &head, &run, method)?),
        calibration,
        comparisons,
        head_path,
        recording_dir,
    })
}

/// Checks that `head` (a controller's head configuration) is the same kinematic robot as
/// `world` (the same movable joints, in the same order) and lists what else differs, one
/// line each (name, camera and IMU links, intrinsics, rates, roles, `[calibration]`).
pub fn head_differences(world: &Robot, head: &Robot) -> Result<Vec<String>, String> {
    let names = |r: &Robot| {
        (0..r.nq())
            .map(|i| r.joint_name(i).to_string())
            .collect::<Vec<_>>()
    };
    let (a, b) = (names(world), names(head));
    if a != b {
        let missing: Vec<&String> = a.iter().filter(|n| !b.contains(n)).collect();
        let extra: Vec<&String> = b.iter().filter(|n| !a.contains(n)).collect();
        return Err(format!(
            "the controller head '{}' is not the same kinematic robot as '{}': joints only in the world's: {missing:?}; only in the controller's: {extra:?}{}",
            head.name,
            world.name,
            if missing.is_empty() && extra.is_empty() { " (same joints, another order)" } else { "" }
        ));
    }
    let mut d = Vec::new();
    let mut diff = |what: &str, x: String, y: String| {
        if x != y {
            d.push(format!("{what}: world {x}, controller {y}"));
        }
    };
    diff("name", world.name.clone(), head.name.clone());
    let link = |r: &Robot, l: usize| r.model.links[l].name.clone();
    diff(
        "camera link",
        link(world, world.camera_link),
        link(head, head.camera_link),
    );
    diff(
        "IMU link",
        link(world, world.imu_link),
        link(head, head.imu_link),
    );
    let k = |r: &Robot| {
        format!(
            "fx {:.3} fy {:.3} cx {:.2} cy {:.2} px",
            r.intrinsics.fx, r.intrinsics.fy, r.intrinsics.cx, r.intrinsics.cy
        )
    };
    diff("intrinsics", k(world), k(head));
    diff(
        "camera rate",
        format!("{} Hz", world.camera_rate_hz),
        format!("{} Hz", head.camera_rate_hz),
    );
    diff(
        "IMU rate",
        format!("{} Hz", world.imu_rate_hz),
        format!("{} Hz", head.imu_rate_hz),
    );
    let roles = |r: &Robot| {
        r.joints
            .iter()
            .map(|j| j.role.as_str())
            .collect::<Vec<_>>()
            .join(",")
    };
    diff("joint roles", roles(world), roles(head));
    let ctl = |r: &Robot| {
        r.controlled
            .iter()
            .map(|&q| r.joint_name(q))
            .collect::<Vec<_>>()
            .join(",")
    };
    diff("controlled joints", ctl(world), ctl(head));
    let cal = |r: &Robot| {
        if r.calibration.is_identity() {
            "none".to_string()
        } else {
            r.calibration.to_toml().trim_end().replace('\n', "; ")
        }
    };
    diff("[calibration]", cal(world), cal(head));
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovering_belongs_to_the_sensor_whose_fault_preceded_it() {
        let t: Vec<f64> = (0..8).map(|k| k as f64).collect();
        let (s, r, g) = (
            Faults::SLIP_LOW_CONFIDENCE.0,
            Faults::RECOVERING.0,
            Faults::GYRO_SPIKE.0,
        );
        let flags = [0, s, r, 0, g, r, 0, Faults::ENCODER_JUMP.0];
        assert_eq!(
            faulty_stretches(&t, &flags, FaultMask::Slip).0,
            vec![(1.0, 3.0)]
        );
        assert_eq!(
            faulty_stretches(&t, &flags, FaultMask::Gyro).0,
            vec![(4.0, 6.0)]
        );
        assert_eq!(
            faulty_stretches(&t, &flags, FaultMask::Any).0,
            vec![(7.0, 7.0)]
        );
    }
}
