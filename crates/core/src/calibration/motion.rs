//! A calibration self-motion: every neck joint the controllers drive and the eyes' tilt and
//! pan (the pan's followers with it) move as sums of sines with frequencies distinct across
//! all joints, so the least-squares fits can tell the axes apart, faded in and out with a
//! raised-cosine window so the motion starts and ends at rest, and scaled to stay within
//! each joint's position, velocity and acceleration limits (a fraction [`LIMIT_FRACTION`]
//! of them) around the start configuration.
//!
//! The trajectory file (CSV): a header `t_s,JOINT,…` (URDF joint names), then one row per
//! sample: time (s, from 0, increasing) and each joint's displacement (rad, or m) from its
//! position at the start of the run. Lines starting with `#` are comments.

use crate::robot::{Robot, Role};

/// Fraction of each limit the motion may use.
pub const LIMIT_FRACTION: f64 = 0.5;
/// Largest displacement (rad) from the start: keeps the TV in view.
pub const MAX_DISPLACEMENT_RAD: f64 = 0.25;
/// Largest velocity (rad/s) of any joint: keeps the slip measurable.
pub const MAX_VELOCITY_RAD_S: f64 = 1.0;
/// Sines per joint.
pub const COMPONENTS: usize = 3;
/// Sample rate (Hz) of the written trajectory.
pub const SAMPLE_RATE_HZ: f64 = 200.0;
/// The frequencies are multiples `m·BASE_FREQUENCY_HZ`, `m = 4, 5, …` distinct across
/// joints and sines (0.2 Hz upwards; 0.05 Hz = a period of 20 s).
pub const BASE_FREQUENCY_HZ: f64 = 0.05;
/// Fade-in and fade-out time (s).
pub const FADE_S: f64 = 1.5;

/// A multi-joint trajectory of displacements from the start configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Joint names (columns).
    pub joints: Vec<String>,
    /// Sample times (s), increasing from 0.
    pub times: Vec<f64>,
    /// `values[j][k]`: displacement of joint `j` at `times[k]`.
    pub values: Vec<Vec<f64>>,
}

/// Why a motion could not be made.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionError(pub String);

impl std::fmt::Display for MotionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MotionError {}

/// The joints a calibration motion moves: the controlled neck joints, the eye tilt, the eye
/// pan and its followers (`q` indices).
pub fn calibration_joints(robot: &Robot) -> Vec<usize> {
    (0..robot.nq())
        .filter(|&qi| {
            let j = &robot.joints[qi];
            matches!(
                j.role,
                Role::Neck | Role::EyeTilt | Role::EyePan | Role::EyePanFollower
            ) && (j.controlled || j.role != Role::Neck)
        })
        .collect()
}

/// The raised-cosine window: 0 at the ends, 1 in the middle, `fade` seconds each side.
fn window(t: f64, duration: f64, fade: f64) -> (f64, f64, f64) {
    let ramp = |x: f64| -> (f64, f64, f64) {
        if x >= fade {
            return (1.0, 0.0, 0.0);
        }
        let w = std::f64::consts::PI / fade;
        (
            0.5 - 0.5 * (w * x).cos(),
            0.5 * w * (w * x).sin(),
            0.5 * w * w * (w * x).cos(),
        )
    };
    if t < duration / 2.0 {
        ramp(t.max(0.0))
    } else {
        let (v, d, a) = ramp((duration - t).max(0.0));
        (v, -d, a)
    }
}

/// Makes the motion of [`calibration_joints`] for `duration_s` seconds around the start
/// configuration `q0` (`q` order). Followers copy the eye pan. Errors if a joint has no
/// room to move or the duration is too short for the fades.
pub fn calibration_motion(
    robot: &Robot,
    q0: &[f64],
    duration_s: f64,
) -> Result<Motion, MotionError> {
    if !(4.0 * FADE_S..=600.0).contains(&duration_s) {
        return Err(MotionError(format!(
            "duration {duration_s} s: a calibration motion lasts {} to 600 s",
            4.0 * FADE_S
        )));
    }
    if q0.len() != robot.nq() {
        return Err(MotionError(format!(
            "start configuration has {} entries, the robot {} joints",
            q0.len(),
            robot.nq()
        )));
    }
    let joints = calibration_joints(robot);
    let own: Vec<usize> = joints
        .iter()
        .copied()
        .filter(|&qi| robot.joints[qi].role != Role::EyePanFollower)
        .collect();
    let n = (duration_s * SAMPLE_RATE_HZ).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|k| k as f64 / SAMPLE_RATE_HZ).collect();
    let mut values = vec![vec![0.0; n]; robot.nq()];
    for (j, &qi) in own.iter().enumerate() {
        // Frequencies m/T Hz with m distinct across all joints: 0.2 Hz upwards.
        let harmonics: Vec<f64> = (0..COMPONENTS)
            .map(|c| (4 + j + own.len() * c) as f64 * BASE_FREQUENCY_HZ)
            .collect();
        let (lo, hi) = robot.model.q_limits(qi);
        let info = &robot.joints[qi];
        let room = (q0[qi] - lo).min(hi - q0[qi]);
        let max_d = (LIMIT_FRACTION * room).min(MAX_DISPLACEMENT_RAD);
        let max_v = (LIMIT_FRACTION * info.velocity_limit).min(MAX_VELOCITY_RAD_S);
        let max_a = LIMIT_FRACTION * info.acceleration_limit;
        if !(max_d > 1e-3 && max_v > 0.0 && max_a > 0.0) {
            return Err(MotionError(format!(
                "joint '{}' has no room to move around {:.4} (limits [{lo}, {hi}], velocity {}, acceleration {})",
                robot.joint_name(qi),
                q0[qi],
                info.velocity_limit,
                info.acceleration_limit
            )));
        }
        let mut x = vec![0.0; n];
        let (mut pk_d, mut pk_v, mut pk_a) = (0.0f64, 0.0f64, 0.0f64);
        let dense = 4 * n;
        for k in 0..dense {
            let t = k as f64 * duration_s / (dense - 1) as f64;
            let (mut s, mut sd, mut sdd) = (0.0, 0.0, 0.0);
            for (c, &f) in harmonics.iter().enumerate() {
                let w = std::f64::consts::TAU * f;
                let ph = 1.3 * j as f64 + 2.1 * c as f64;
                let a = 1.0 / w;
                s += a * (w * t + ph).sin();
                sd += a * w * (w * t + ph).cos();
                sdd -= a * w * w * (w * t + ph).sin();
            }
            let (wv, wd, wa) = window(t, duration_s, FADE_S);
            pk_d = pk_d.max((wv * s).abs());
            pk_v = pk_v.max((wv * sd + wd * s).abs());
            pk_a = pk_a.max((wv * sdd + 2.0 * wd * sd + wa * s).abs());
        }
        let gain = (max_d / pk_d).min(max_v / pk_v).min(max_a / pk_a);
        for (k, &t) in times.iter().enumerate() {
            let mut s = 0.0;
            for (c, &f) in harmonics.iter().enumerate() {
                let w = std::f64::consts::TAU * f;
                let ph = 1.3 * j as f64 + 2.1 * c as f64;
                s += (w * t + ph).sin() / w;
            }
            x[k] = gain * window(t, duration_s, FADE_S).0 * s;
        }
        values[qi] = x;
    }
    for &f in &robot.eye_pan_followers {
        values[f] = values[robot.eye_pan].clone();
    }
    Ok(Motion {
        joints: joints
            .iter()
            .map(|&qi| robot.joint_name(qi).to_string())
            .collect(),
        times,
        values: joints.iter().map(|&qi| values[qi].clone()).collect(),
    })
}

impl Motion {
    /// The trajectory file (see the module documentation).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "# gazestab calibration motion: displacement (rad or m) of each joint from its start position\n",
        );
        s.push_str("t_s");
        for j in &self.joints {
            s.push(',');
            s.push_str(j);
        }
        s.push('\n');
        for (k, t) in self.times.iter().enumerate() {
            s.push_str(&format!("{t:.4}"));
            for v in &self.values {
                s.push_str(&format!(",{:.7}", v[k]));
            }
            s.push('\n');
        }
        s
    }

    /// Reads a trajectory file; errors name the line (1-based) and the problem.
    pub fn from_csv(text: &str) -> Result<Motion, MotionError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((hl, header)) = lines.next() else {
            return Err(MotionError("no header line `t_s,JOINT,…`".into()));
        };
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        if cols.first() != Some(&"t_s") || cols.len() < 2 {
            return Err(MotionError(format!(
                "line {}: the header must be `t_s,JOINT,…` (got `{header}`)",
                hl + 1
            )));
        }
        let joints: Vec<String> = cols[1..].iter().map(|s| s.to_string()).collect();
        for (i, j) in joints.iter().enumerate() {
            if j.is_empty() || joints[..i].contains(j) {
                return Err(MotionError(format!(
                    "line {}: column {} ('{j}') is empty or repeated",
                    hl + 1,
                    i + 2
                )));
            }
        }
        let mut times = Vec::new();
        let mut values = vec![Vec::new(); joints.len()];
        for (ln, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != cols.len() {
                return Err(MotionError(format!(
                    "line {}: {} fields, the header has {}",
                    ln + 1,
                    fields.len(),
                    cols.len()
                )));
            }
            let mut row = Vec::with_capacity(fields.len());
            for (c, f) in fields.iter().enumerate() {
                let v: f64 = f.parse().map_err(|_| {
                    MotionError(format!(
                        "line {}: column {}: '{f}' is not a number",
                        ln + 1,
                        c + 1
                    ))
                })?;
                if !v.is_finite() {
                    return Err(MotionError(format!(
                        "line {}: column {}: {v} is not finite",
                        ln + 1,
                        c + 1
                    )));
                }
                row.push(v);
            }
            if times.last().is_some_and(|&t: &f64| row[0] <= t) || row[0] < 0.0 {
                return Err(MotionError(format!(
                    "line {}: time {} must be ≥ 0 and after the previous line's",
                    ln + 1,
                    row[0]
                )));
            }
            times.push(row[0]);
            for (j, v) in row[1..].iter().enumerate() {
                values[j].push(*v);
            }
        }
        if times.len() < 2 {
            return Err(MotionError("fewer than two samples".into()));
        }
        Ok(Motion {
            joints,
            times,
            values,
        })
    }

    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_moves_every_axis_within_limits_and_round_trips() {
        let robot = Robot::load("armar3").unwrap();
        let q0 = vec![0.0; robot.nq()];
        let m = calibration_motion(&robot, &q0, 20.0).unwrap();
        assert_eq!(m.joints.len(), calibration_joints(&robot).len());
        assert!(
            m.joints.iter().any(|j| j == "Neck_2_Roll") && m.joints.iter().any(|j| j == "Cameras")
        );
        let dt = 1.0 / SAMPLE_RATE_HZ;
        for (name, x) in m.joints.iter().zip(&m.values) {
            let qi = robot.model.q_index(name).unwrap();
            let info = &robot.joints[qi];
            let peak = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(
                peak > 0.02 && peak <= MAX_DISPLACEMENT_RAD + 1e-6,
                "{name}: {peak}"
            );
            let vmax = x
                .windows(2)
                .map(|w| ((w[1] - w[0]) / dt).abs())
                .fold(0.0, f64::max);
            assert!(
                vmax <= LIMIT_FRACTION * info.velocity_limit * 1.01 + 1e-9 && vmax > 0.05,
                "{name}: {vmax}"
            );
            let amax = x
                .windows(3)
                .map(|w| ((w[2] - 2.0 * w[1] + w[0]) / (dt * dt)).abs())
                .fold(0.0, f64::max);
            assert!(
                amax <= LIMIT_FRACTION * info.acceleration_limit * 1.05,
                "{name}: {amax}"
            );
            assert!(x[0].abs() < 1e-9 && x[x.len() - 1].abs() < 1e-6);
        }
        let back = Motion::from_csv(&m.to_csv()).unwrap();
        assert_eq!(back.joints, m.joints);
        assert!((back.duration_s() - 20.0).abs() < 1e-9);
    }

    #[test]
    fn bad_files_and_arguments_are_errors() {
        assert!(Motion::from_csv("x,a\n0,1\n1,2\n")
            .unwrap_err()
            .0
            .contains("header"));
        assert!(Motion::from_csv("t_s,a\n0,1\n0,2\n")
            .unwrap_err()
            .0
            .contains("line 3"));
        assert!(Motion::from_csv("t_s,a\n0,1\n1,x\n")
            .unwrap_err()
            .0
            .contains("not a number"));
        assert!(Motion::from_csv("t_s,a,a\n0,1,1\n")
            .unwrap_err()
            .0
            .contains("repeated"));
        let robot = Robot::load("armar3").unwrap();
        assert!(calibration_motion(&robot, &vec![0.0; robot.nq()], 1.0).is_err());
    }
}
