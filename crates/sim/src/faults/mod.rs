//! Sensor and transport faults injected between the simulated robot and the controller,
//! scheduled from the scenario's `[[fault]]` tables:
//!
//! ```toml
//! [[fault]]
//! kind = "imu_frozen"   # see FaultKind
//! start_s = 4.0
//! duration_s = 2.0
//! ```
//!
//! [`Faulty`] wraps any [`crate::backend::Backend`] and applies them to the samples it
//! yields; [`CameraFaults`] applies the camera faults to any stream of frames or their
//! products (slip samples, published images).

mod faulty;
mod injector;

pub use faulty::Faulty;
pub use injector::{CameraFaults, FaultInjector};

use serde::Deserialize;
use std::fmt;
use std::str::FromStr;

/// The faults a real head's sensors show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultKind {
    /// The IMU repeats its last reading (the iCub MEMS freeze).
    ImuFrozen,
    /// No IMU samples at all (cable, driver).
    ImuStale,
    /// Every other gyro sample is a ±50 rad/s spike.
    GyroSpikes,
    /// Gyro readings are NaN.
    GyroNan,
    /// Camera frames are lost: no slip samples.
    CameraDropped,
    /// Slip samples arrive 250 ms late (a stalled image pipeline).
    CameraLate,
    /// Slip samples come with confidence 0.05 (a blank or blurred view).
    SlipLowConfidence,
    /// One encoder sample in ten reads the eye pan 0.5 rad off.
    EncoderJump,
    /// Encoder timestamps jump 50 ms back every other sample.
    TimeBackwards,
}

impl FaultKind {
    /// Every kind, in the fault matrix's order.
    pub const ALL: [FaultKind; 9] = [
        FaultKind::ImuFrozen,
        FaultKind::ImuStale,
        FaultKind::GyroSpikes,
        FaultKind::GyroNan,
        FaultKind::CameraDropped,
        FaultKind::CameraLate,
        FaultKind::SlipLowConfidence,
        FaultKind::EncoderJump,
        FaultKind::TimeBackwards,
    ];

    /// The scenario-file name.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::ImuFrozen => "imu_frozen",
            FaultKind::ImuStale => "imu_stale",
            FaultKind::GyroSpikes => "gyro_spikes",
            FaultKind::GyroNan => "gyro_nan",
            FaultKind::CameraDropped => "camera_dropped",
            FaultKind::CameraLate => "camera_late",
            FaultKind::SlipLowConfidence => "slip_low_confidence",
            FaultKind::EncoderJump => "encoder_jump",
            FaultKind::TimeBackwards => "time_backwards",
        }
    }

    /// True for faults of the gyro pathway (VOR).
    pub fn is_gyro(self) -> bool {
        matches!(
            self,
            FaultKind::ImuFrozen | FaultKind::ImuStale | FaultKind::GyroSpikes | FaultKind::GyroNan
        )
    }

    /// True for faults of the slip pathway (OKR).
    pub fn is_slip(self) -> bool {
        matches!(
            self,
            FaultKind::CameraDropped | FaultKind::CameraLate | FaultKind::SlipLowConfidence
        )
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for FaultKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        FaultKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = FaultKind::ALL.iter().map(|k| k.as_str()).collect();
                format!("unknown fault kind '{s}'; valid: {}", names.join(", "))
            })
    }
}

/// A `[[fault]]` table as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultFile {
    /// Fault kind name.
    pub kind: String,
    /// Start (s).
    pub start_s: f64,
    /// Duration (s).
    pub duration_s: f64,
}

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledFault {
    /// What.
    pub kind: FaultKind,
    /// Start (s).
    pub start_s: f64,
    /// Duration (s).
    pub duration_s: f64,
}

impl ScheduledFault {
    /// Validates a `[[fault]]` table; the error is `(key, problem)`.
    pub fn from_file(f: &FaultFile) -> Result<ScheduledFault, (String, String)> {
        let kind = f.kind.parse().map_err(|e| ("kind".to_string(), e))?;
        for (k, v) in [("start_s", f.start_s), ("duration_s", f.duration_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    k.into(),
                    format!("{v} must be a finite number of seconds ≥ 0"),
                ));
            }
        }
        Ok(ScheduledFault {
            kind,
            start_s: f.start_s,
            duration_s: f.duration_s,
        })
    }

    /// True at time `t`.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start_s && t < self.start_s + self.duration_s
    }

    /// End (s).
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }
}
