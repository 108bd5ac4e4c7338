//! The last stage of a step, safety: no non-finite command, the velocity limits by scaling
//! the whole vector (so the gaze direction of the motion is kept), and no joint pushed past
//! its position limit within one control period.

use super::faults::Faults;
use super::version::Version;
use crate::robot::Robot;

/// What the limits did to a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limited {
    /// Factor by which the whole command was scaled to respect the velocity limits (1: none).
    pub saturation_scale: f64,
    /// `IK_FAILED` (a non-finite command was zeroed), `SATURATED`, `POSITION_LIMITED`.
    pub faults: Faults,
}

/// Limits `command` (model order, rad/s) in place for encoder positions `q`, with control
/// period `dt` (s). `command` and `q` have one entry per joint (`robot.nq()`).
///
/// Between the velocity and the position limits, the follower eyes' commands get the angle
/// tracking of `version` ([`Version::apply`]) unless the command was zeroed.
pub fn apply(
    robot: &Robot,
    q: &[f64],
    dt: f64,
    version: Option<&mut Version>,
    command: &mut [f64],
) -> Limited {
    let mut out = Limited {
        saturation_scale: 1.0,
        faults: Faults::NONE,
    };
    if !command.iter().all(|x| x.is_finite()) {
        command.fill(0.0);
        out.faults.insert(Faults::IK_FAILED);
    }
    let mut ratio: f64 = 1.0;
    for (qi, v) in command.iter().enumerate() {
        let lim = robot.joints[qi].velocity_limit;
        if v.abs() > lim {
            ratio = ratio.max(v.abs() / lim);
        }
    }
    if ratio > 1.0 {
        let s = 1.0 / ratio;
        command.iter_mut().for_each(|v| *v *= s);
        out.saturation_scale = s;
        out.faults.insert(Faults::SATURATED);
    }
    if let Some(v) = version.filter(|_| !out.faults.contains(Faults::IK_FAILED)) {
        v.apply(robot, q, command);
    }
    for (qi, v) in command.iter_mut().enumerate() {
        let (lo, hi) = robot.model.q_limits(qi);
        let q = q[qi];
        let max_v = ((hi - q) / dt).max(0.0);
        let min_v = ((lo - q) / dt).min(0.0);
        if *v > max_v || *v < min_v {
            *v = v.clamp(min_v, max_v);
            out.faults.insert(Faults::POSITION_LIMITED);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_is_zeroed_speeds_scaled_and_positions_kept_inside() {
        let robot = Robot::load("armar3").unwrap();
        let n = robot.nq();
        let mid: Vec<f64> = (0..n)
            .map(|qi| {
                let (lo, hi) = robot.model.q_limits(qi);
                if lo.is_finite() && hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    0.0
                }
            })
            .collect();
        let mut cmd = vec![0.0; n];
        cmd[0] = f64::NAN;
        let l = apply(&robot, &mid, 0.01, None, &mut cmd);
        assert!(cmd.iter().all(|&v| v == 0.0) && l.faults == Faults::IK_FAILED);

        // Twice the eye pan's velocity limit: everything halves.
        let pan = robot.eye_pan;
        let lim = robot.joints[pan].velocity_limit;
        let mut cmd = vec![0.0; n];
        cmd[pan] = 2.0 * lim;
        cmd[robot.eye_tilt] = 0.1 * lim;
        let l = apply(&robot, &mid, 0.01, None, &mut cmd);
        assert_eq!(l.saturation_scale, 0.5);
        assert_eq!(l.faults, Faults::SATURATED);
        assert_eq!(cmd[pan], lim);

        // At the upper limit, no further motion that way.
        let mut q = mid.clone();
        q[pan] = robot.model.q_limits(pan).1;
        let mut cmd = vec![0.0; n];
        cmd[pan] = 0.5 * lim;
        let l = apply(&robot, &q, 0.01, None, &mut cmd);
        assert_eq!(cmd[pan], 0.0);
        assert_eq!(
            (l.saturation_scale, l.faults),
            (1.0, Faults::POSITION_LIMITED)
        );
    }
}
