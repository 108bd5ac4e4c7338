//! How the three mechanisms are combined (Section III, Fig. 4): the strategy is data, and
//! one code path in [`super::Controller`] serves all of them.

use super::comparison::Afferences;
use super::error::ControlError;
use super::rates::EyeRates;
use crate::robot::Robot;
use std::fmt;
use std::str::FromStr;

/// What a reflex is fed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReflexInput {
    /// The reflex is off.
    Off,
    /// The raw measurement (afference).
    Afference,
    /// Measurement minus the forward model's prediction (exafference).
    Exafference,
}

impl ReflexInput {
    /// The signal this input feeds the reflex from a modality's comparison; `None` when off.
    pub fn select<T: Copy>(self, signals: &Afferences<T>) -> Option<T> {
        match self {
            ReflexInput::Off => None,
            ReflexInput::Afference => Some(signals.afference),
            ReflexInput::Exafference => Some(signals.exafference),
        }
    }
}

/// A combination strategy: which blocks run, on what, and how their outputs are mixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Combination {
    /// Run the IK gaze controller (neck and eyes).
    pub ik: bool,
    /// Input of the VOR (eq. 1).
    pub vor: ReflexInput,
    /// Input of the OKR (eq. 2).
    pub okr: ReflexInput,
    /// Factor applied to the sum of the contributions (1/3 for `Mean`).
    pub scale: f64,
    /// Also subtract from the slip the image motion that the gyro's exafference explains
    /// (a fuller forward model, ours; see [`Method::ReafferenceFull`]).
    pub slip_prediction_uses_gyro: bool,
    /// Weigh each reflex's input by its estimated signal share, a Wiener-like gain in
    /// [0, 1] per component (ours, see [`super::reliability`] and
    /// [`Method::ReafferenceFull`]).
    pub weigh_reflex_inputs: bool,
    /// Run the online calibration ([`super::online_calibration`]) unless the configuration's
    /// `[calibration] online` says otherwise (ours: `reafference-full` only).
    pub calibrates_online: bool,
    /// Compare (and feed the OKR) the slip's window mean ([`super::SlipSample::window_mean`])
    /// rather than its robust centre estimate, where the source has one (ours:
    /// `reafference-full` only). The OKR then cancels the uniform image motion that leaves
    /// the least RMS flow over the window — eq. 9's objective — when the window holds more
    /// than one motion.
    pub slip_uses_window_mean: bool,
}

impl Combination {
    /// The command (model order, rad/s) from the contributions (Fig. 4's sum): the IK's joint
    /// velocities `ik`, plus the VOR's and OKR's eye rates on tilt and pan, the pan copied to
    /// its followers, all scaled by [`Combination::scale`]; joints not controlled get zero.
    /// `ik` and `command` have one entry per joint (`robot.nq()`).
    pub fn combine(
        &self,
        robot: &Robot,
        ik: &[f64],
        vor: EyeRates,
        okr: EyeRates,
        command: &mut [f64],
    ) {
        for (v, &x) in command.iter_mut().zip(ik) {
            *v = x;
        }
        command[robot.eye_tilt] += vor.tilt + okr.tilt;
        command[robot.eye_pan] += vor.pan + okr.pan;
        for &f in &robot.eye_pan_followers {
            command[f] = command[robot.eye_pan];
        }
        for (qi, v) in command.iter_mut().enumerate() {
            *v = if robot.joints[qi].controlled {
                *v * self.scale
            } else {
                0.0
            };
        }
    }
}

/// The named methods of the paper (Fig. 5–6), plus ours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// All head joints held.
    None,
    /// IK alone (eqs. 3–4).
    Ik,
    /// VOR alone (eq. 1).
    Vor,
    /// OKR alone (eq. 2).
    Okr,
    /// `q̇_IK + VOR(afference) + OKR(afference)`.
    Sum,
    /// `(q̇_IK + VOR(afference) + OKR(afference)) / 3`.
    Mean,
    /// `q̇_IK + VOR(exafference) + OKR(exafference)`: the paper's method (Fig. 4).
    Reafference,
    /// Ours: as `Reafference`, but the slip's prediction also includes the image motion
    /// implied by the gyro's exafference (averaged over the slip's two frames), so that VOR
    /// and OKR do not both answer an external rotation of the body; and each reflex's input
    /// is weighed by its estimated share of signal over noise ([`super::reliability`]); and
    /// the gyro's bias and the sensors' time offsets are tracked online
    /// ([`super::online_calibration`]) unless `[calibration] online = false`; and the slip it
    /// compares is the window's mean image motion where the source measures one
    /// ([`super::SlipSample::window_mean`]), the motion whose cancellation minimises eq. 9's
    /// RMS flow over the window, instead of the median, which follows the window's majority
    /// (a moving TV that fills more than half of it) and so moves the rest (the still wall).
    ReafferenceFull,
}

impl Method {
    /// The paper's seven methods, in the order of its figures.
    pub const PAPER: [Method; 7] = [
        Method::None,
        Method::Ik,
        Method::Vor,
        Method::Okr,
        Method::Sum,
        Method::Mean,
        Method::Reafference,
    ];

    /// Every method, the paper's first.
    pub const ALL: [Method; 8] = [
        Method::None,
        Method::Ik,
        Method::Vor,
        Method::Okr,
        Method::Sum,
        Method::Mean,
        Method::Reafference,
        Method::ReafferenceFull,
    ];

    /// The command-line name.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::None => "none",
            Method::Ik => "ik",
            Method::Vor => "vor",
            Method::Okr => "okr",
            Method::Sum => "sum",
            Method::Mean => "mean",
            Method::Reafference => "reafference",
            Method::ReafferenceFull => "reafference-full",
        }
    }

    /// The strategy as data.
    pub fn combination(self) -> Combination {
        use ReflexInput::{Afference as A, Exafference as E, Off};
        let c = |ik, vor, okr, scale| Combination {
            ik,
            vor,
            okr,
            scale,
            slip_prediction_uses_gyro: false,
            weigh_reflex_inputs: false,
            calibrates_online: false,
            slip_uses_window_mean: false,
        };
        match self {
            Method::None => c(false, Off, Off, 1.0),
            Method::Ik => c(true, Off, Off, 1.0),
            Method::Vor => c(false, A, Off, 1.0),
            Method::Okr => c(false, Off, A, 1.0),
            Method::Sum => c(true, A, A, 1.0),
            Method::Mean => c(true, A, A, 1.0 / 3.0),
            Method::Reafference => c(true, E, E, 1.0),
            Method::ReafferenceFull => Combination {
                slip_prediction_uses_gyro: true,
                weigh_reflex_inputs: true,
                calibrates_online: true,
                slip_uses_window_mean: true,
                ..c(true, E, E, 1.0)
            },
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Method {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Method, ControlError> {
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| ControlError::UnknownMethod {
                name: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_lists_valid() {
        for m in Method::ALL {
            assert_eq!(m.as_str().parse::<Method>().unwrap(), m);
        }
        let e = "reaff".parse::<Method>().unwrap_err().to_string();
        assert!(e.contains("reafference") && e.contains("none"));
    }

    #[test]
    fn combine_sums_the_contributions_on_the_eyes_and_scales() {
        let robot = Robot::load("armar3").unwrap();
        let ik: Vec<f64> = (0..robot.nq()).map(|i| 0.01 * (i + 1) as f64).collect();
        let vor = EyeRates {
            tilt: 0.1,
            pan: -0.2,
        };
        let okr = EyeRates {
            tilt: 0.03,
            pan: 0.04,
        };
        let mut cmd = vec![f64::NAN; robot.nq()];
        Method::Mean
            .combination()
            .combine(&robot, &ik, vor, okr, &mut cmd);
        let s = 1.0 / 3.0;
        let pan = (ik[robot.eye_pan] + (vor.pan + okr.pan)) * s;
        assert_eq!(
            cmd[robot.eye_tilt],
            (ik[robot.eye_tilt] + (vor.tilt + okr.tilt)) * s
        );
        assert_eq!(cmd[robot.eye_pan], pan);
        for (qi, j) in robot.joints.iter().enumerate() {
            if !j.controlled {
                assert_eq!(cmd[qi], 0.0);
            } else if robot.eye_pan_followers.contains(&qi) {
                assert_eq!(cmd[qi], pan);
            } else if qi != robot.eye_tilt && qi != robot.eye_pan {
                assert_eq!(cmd[qi], ik[qi] * s);
            }
        }
    }

    #[test]
    fn reflex_input_selects_the_signal() {
        let a = Afferences {
            afference: 1.0,
            reafference: 0.75,
            exafference: 0.25,
        };
        assert_eq!(ReflexInput::Off.select(&a), None);
        assert_eq!(ReflexInput::Afference.select(&a), Some(1.0));
        assert_eq!(ReflexInput::Exafference.select(&a), Some(0.25));
    }
}
