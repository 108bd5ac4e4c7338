//! What can go wrong when a controller is set up: each error names the key, robot or name
//! at fault.

use std::fmt;

/// An error of the control module.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlError {
    /// A [`super::ControllerConfig`] value out of its range.
    InvalidParameter {
        /// The key, as in a scenario's `[controller]` table (e.g. `k_vor`).
        key: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be, e.g. `a finite number ≥ 0`.
        requirement: &'static str,
    },
    /// The robot has more controlled joints moving the camera than the IK supports.
    TooManyIkJoints {
        /// The robot's name.
        robot: String,
        /// Its IK joints.
        joints: usize,
        /// The most supported ([`super::gaze_ik::MAX_IK`] − 1).
        max: usize,
    },
    /// A method name that is not one of [`super::Method::ALL`].
    UnknownMethod {
        /// The name given.
        name: String,
    },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::InvalidParameter {
                key,
                value,
                requirement,
            } => write!(f, "controller.{key} = {value}: must be {requirement}"),
            ControlError::TooManyIkJoints { robot, joints, max } => write!(
                f,
                "the IK supports at most {max} controlled joints moving the camera, robot \
                 '{robot}' has {joints}"
            ),
            ControlError::UnknownMethod { name } => {
                write!(f, "unknown method '{name}'; valid: ")?;
                for (i, m) in super::Method::ALL.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    f.write_str(m.as_str())?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for ControlError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_key_robot_or_name() {
        let e = ControlError::InvalidParameter {
            key: "k_vor",
            value: -2.0,
            requirement: "a finite number ≥ 0",
        };
        assert_eq!(
            e.to_string(),
            "controller.k_vor = -2: must be a finite number ≥ 0"
        );
        let e = ControlError::TooManyIkJoints {
            robot: "octopus".into(),
            joints: 14,
            max: 11,
        };
        assert_eq!(
            e.to_string(),
            "the IK supports at most 11 controlled joints moving the camera, robot 'octopus' has 14"
        );
        let e = ControlError::UnknownMethod {
            name: "reaff".into(),
        };
        assert_eq!(
            e.to_string(),
            "unknown method 'reaff'; valid: none, ik, vor, okr, sum, mean, reafference, \
             reafference-full"
        );
    }
}
