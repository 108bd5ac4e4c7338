//! How the three mechanisms are combined (Section III, Fig. 4): the strategy is data, and
//! one code path in [`super::Controller`] serves all of them.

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
    /// implied by the gyro's exafference, so that VOR and OKR do not both answer an
    /// external rotation of the body.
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
    type Err = String;
    fn from_str(s: &str) -> Result<Method, String> {
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.as_str()).collect();
                format!("unknown method '{s}'; valid: {}", names.join(", "))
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
        let e = "reaff".parse::<Method>().unwrap_err();
        assert!(e.contains("reafference") && e.contains("none"));
    }
}
