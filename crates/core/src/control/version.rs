//! The eyes' version: every follower eye tracks the stabilized eye's *angle* (plus the
//! vergence it had at the start), not only its velocity. Driven with the leader's velocity
//! alone, a follower whose range differs (mirrored limits: left [−0.52, 0.96], right
//! [−0.96, 0.52]) stops at its limit while the leader goes on, and the eyes stay apart for good;
//! tracking the angle brings the follower back as soon as the leader returns within its reach.
//!
//! The correction is added after the velocity limits have scaled the command vector and before
//! the position limits, so the stabilized eye's command — and with it the evaluation camera —
//! is exactly what it would be without it.

use crate::robot::Robot;

/// The gain of the follower's angle tracking (1/s): a 0.1 s time constant, fast against the
/// perturbations (0.125 Hz) and slow against the control period (10 ms).
pub const VERSION_GAIN: f64 = 10.0;

/// The followers' vergence offsets, captured from the first encoder sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Version {
    /// `q_follower − q_leader` at the start, one per follower of [`Robot::eye_pan_followers`].
    offsets: Vec<f64>,
    captured: bool,
}

impl Version {
    /// Offsets for `robot`'s followers, captured at the first [`Version::apply`].
    pub fn new(robot: &Robot) -> Version {
        Version {
            offsets: vec![0.0; robot.eye_pan_followers.len()],
            captured: false,
        }
    }

    /// Adds to each controlled follower's command (the leader's velocity) the angle tracking
    /// `VERSION_GAIN · (q_leader + offset − q_follower)`, within the follower's velocity limit.
    /// `q` are finite encoder positions (model order). Allocates nothing.
    pub fn apply(&mut self, robot: &Robot, q: &[f64], command: &mut [f64]) {
        let lead = q[robot.eye_pan];
        if !self.captured {
            for (o, &f) in self.offsets.iter_mut().zip(&robot.eye_pan_followers) {
                *o = q[f] - lead;
            }
            self.captured = true;
        }
        for (&o, &f) in self.offsets.iter().zip(&robot.eye_pan_followers) {
            if !robot.joints[f].controlled {
                continue;
            }
            let lim = robot.joints[f].velocity_limit;
            let v = command[f] + VERSION_GAIN * (lead + o - q[f]);
            command[f] = v.clamp(-lim, lim);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_follower_left_behind_catches_up_and_the_leader_is_untouched() {
        let robot = Robot::load("armar3").unwrap();
        let (pan, f) = (robot.eye_pan, robot.eye_pan_followers[0]);
        let mut q = vec![0.0; robot.nq()];
        q[pan] = 0.1;
        q[f] = 0.05; // vergence −0.05 at the start
        let mut v = Version::new(&robot);
        let mut cmd = vec![0.0; robot.nq()];
        cmd[pan] = 0.3;
        cmd[f] = 0.3;
        v.apply(&robot, &q, &mut cmd);
        assert_eq!((cmd[pan], cmd[f]), (0.3, 0.3));
        // The follower held 0.2 rad back (at a limit, say): it is driven to catch up.
        q[pan] = 0.5;
        q[f] = 0.25;
        v.apply(&robot, &q, &mut cmd);
        assert_eq!(cmd[pan], 0.3);
        assert!(
            (cmd[f] - (0.3 + VERSION_GAIN * 0.2)).abs() < 1e-12,
            "{}",
            cmd[f]
        );
        // Never beyond its velocity limit.
        q[f] = -3.0;
        v.apply(&robot, &q, &mut cmd);
        assert_eq!(cmd[f], robot.joints[f].velocity_limit);
    }
}
