//! Controller parameters: gains, IK weights, timeouts. One set for every method.

use serde::Deserialize;

/// Every tunable of the controller, with the paper's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// VOR gain `k_vor` of eq. (1). Paper: 1.0.
    pub k_vor: f64,
    /// OKR gain `k_okr` of eq. (2). Paper: 0.8.
    pub k_okr: f64,
    /// IK feedback gain `K_p` of eq. (3) (1/s). Paper: 0 (pure stabilization); > 0 gives
    /// drift correction and voluntary gaze shifts.
    pub kp: f64,
    /// IK weight of the camera angular velocity (s/rad) in the redundancy cost (SPEC §2.4).
    pub w_camera: f64,
    /// IK weight of neck joint velocities (s/rad).
    pub w_neck: f64,
    /// IK weight of eye joint velocities (s/rad): small, so the light eyes do the fast work.
    pub w_eye: f64,
    /// IK weight of the virtual prismatic joint's velocity (s/m): small, so the fixation
    /// distance adapts freely.
    pub w_virtual: f64,
    /// Damping of the pseudo-inverse (m/s): regularises near-singular gaze geometry.
    pub damping: f64,
    /// Gain of the null-space joint-limit avoidance (rad/s per unit of normalised offset).
    pub k_joint_limits: f64,
    /// Control period (s) used for the position-limit check. Default 10 ms (100 Hz).
    pub dt: f64,
    /// Encoders older than this disable every pathway (s).
    pub encoder_timeout: f64,
    /// A gyro sample older than this disables the VOR (s). Default 40 ms, as iCub's
    /// iKinGazeCtrl.
    pub gyro_timeout: f64,
    /// A slip sample whose second frame is older than this disables the OKR (s). Frames come
    /// every 33 ms and reach us ≈ 60 ms late: 200 ms means several are missing.
    pub slip_timeout: f64,
    /// Slip with confidence below this is ignored.
    pub min_slip_confidence: f64,
    /// A slip sample arriving later than this after its second frame is ignored (s).
    /// Nominal: ≈ 30 ms (exposure end + processing).
    pub slip_max_latency: f64,
    /// A gyro repeating the same reading for longer than this is frozen (s). Real MEMS
    /// readings always carry noise; iCub users saw frozen IMUs for > 100 ms.
    pub gyro_frozen_time: f64,
    /// A gyro reading beyond this (rad/s) is a spike: a head does not turn at 10 rad/s.
    pub gyro_max_rate: f64,
    /// A change between consecutive gyro samples beyond this (rad/s) is a spike (3 rad/s in
    /// 10 ms is 300 rad/s², far beyond the head's acceleration limits).
    pub gyro_max_jump: f64,
    /// An encoder moving more than `encoder_jump_factor × velocity_limit × Δt + 0.01` rad in
    /// one sample has jumped.
    pub encoder_jump_factor: f64,
    /// A pathway healthy again is trusted only after this long (s): hysteresis.
    pub recovery_time: f64,
    /// Use the VOR pathway at all (false: as if the gyro had failed for good).
    pub vor_enabled: bool,
    /// Use the OKR pathway at all (false: as if the camera had failed for good).
    pub okr_enabled: bool,
    /// Initial distance to the fixation point along the line of sight (m), until a target
    /// is set.
    pub fixation_distance: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            k_vor: 1.0,
            k_okr: 0.8,
            kp: 0.0,
            w_camera: 1.0,
            w_neck: 0.3,
            w_eye: 0.05,
            w_virtual: 0.01,
            damping: 1e-3,
            k_joint_limits: 0.2,
            dt: 0.01,
            encoder_timeout: 0.05,
            gyro_timeout: 0.04,
            slip_timeout: 0.2,
            min_slip_confidence: 0.3,
            slip_max_latency: 0.15,
            gyro_frozen_time: 0.1,
            gyro_max_rate: 10.0,
            gyro_max_jump: 3.0,
            encoder_jump_factor: 3.0,
            recovery_time: 0.2,
            vor_enabled: true,
            okr_enabled: true,
            fixation_distance: 2.0,
        }
    }
}

impl ControllerConfig {
    /// Checks every value; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let nonneg = [
            ("k_vor", self.k_vor),
            ("k_okr", self.k_okr),
            ("kp", self.kp),
            ("w_camera", self.w_camera),
            ("damping", self.damping),
            ("k_joint_limits", self.k_joint_limits),
            ("min_slip_confidence", self.min_slip_confidence),
            ("recovery_time", self.recovery_time),
        ];
        for (k, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("controller.{k} = {v}: must be a finite number ≥ 0"));
            }
        }
        let positive = [
            ("w_neck", self.w_neck),
            ("w_eye", self.w_eye),
            ("w_virtual", self.w_virtual),
            ("dt", self.dt),
            ("encoder_timeout", self.encoder_timeout),
            ("gyro_timeout", self.gyro_timeout),
            ("slip_timeout", self.slip_timeout),
            ("fixation_distance", self.fixation_distance),
            ("slip_max_latency", self.slip_max_latency),
            ("gyro_frozen_time", self.gyro_frozen_time),
            ("gyro_max_rate", self.gyro_max_rate),
            ("gyro_max_jump", self.gyro_max_jump),
            ("encoder_jump_factor", self.encoder_jump_factor),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("controller.{k} = {v}: must be a finite number > 0"));
            }
        }
        Ok(())
    }
}
