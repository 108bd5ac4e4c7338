//! Controller parameters: gains, IK weights, timeouts. One set for every method.

use super::error::ControlError;
use super::gaze_ik::GazeIkParams;
use super::online_calibration::CalibrationConfig;
use serde::Deserialize;

/// Every tunable of the controller, with the paper's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// VOR gain `k_vor` of eq. (1). Paper: 1.0.
    pub k_vor: f64,
    /// OKR gain `k_okr` of eq. (2). Paper: 0.8.
    pub k_okr: f64,
    /// The IK's gains and weights (eqs. 3–4); in a `[controller]` table their keys (`kp`,
    /// `w_camera`, `w_neck`, `w_eye`, `w_virtual`, `damping`, `k_joint_limits`) sit beside
    /// the others.
    #[serde(flatten)]
    pub ik: GazeIkParams,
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
    /// `reafference-full` only (ours): averaging time (s) of the online estimates of each
    /// reflex input's noise variance and mean square, from which its Wiener-like weight is
    /// computed ([`super::reliability`]). It must span many samples (30 slips, 100 gyro
    /// readings at 1 s) and stay short against the motions to follow (periods of 8–15 s in
    /// the paper's scenarios). Default 1 s, for every robot and scenario.
    pub reliability_time: f64,
    /// Online calibration of the gyro's bias and the sensors' time offsets (ours; the
    /// `[calibration]` table, in a scenario's or `node.toml`'s `[controller]` table
    /// `[controller.calibration]`; see [`super::online_calibration`]).
    pub calibration: CalibrationConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            k_vor: 1.0,
            k_okr: 0.8,
            ik: GazeIkParams::default(),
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
            reliability_time: 1.0,
            calibration: CalibrationConfig::default(),
        }
    }
}

impl ControllerConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), ControlError> {
        let nonneg = [
            ("k_vor", self.k_vor),
            ("k_okr", self.k_okr),
            ("kp", self.ik.kp),
            ("w_camera", self.ik.w_camera),
            ("damping", self.ik.damping),
            ("k_joint_limits", self.ik.k_joint_limits),
            ("min_slip_confidence", self.min_slip_confidence),
            ("recovery_time", self.recovery_time),
        ];
        for (k, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ControlError::InvalidParameter {
                    key: k,
                    value: v,
                    requirement: "a finite number ≥ 0",
                });
            }
        }
        let positive = [
            ("w_neck", self.ik.w_neck),
            ("w_eye", self.ik.w_eye),
            ("w_virtual", self.ik.w_virtual),
            ("dt", self.dt),
            ("encoder_timeout", self.encoder_timeout),
            ("gyro_timeout", self.gyro_timeout),
            ("slip_timeout", self.slip_timeout),
            ("fixation_distance", self.fixation_distance),
            ("reliability_time", self.reliability_time),
            ("slip_max_latency", self.slip_max_latency),
            ("gyro_frozen_time", self.gyro_frozen_time),
            ("gyro_max_rate", self.gyro_max_rate),
            ("gyro_max_jump", self.gyro_max_jump),
            ("encoder_jump_factor", self.encoder_jump_factor),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidParameter {
                    key: k,
                    value: v,
                    requirement: "a finite number > 0",
                });
            }
        }
        self.calibration.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key of a `[controller]` table, the IK's included, stays a flat key.
    #[test]
    fn every_flat_toml_key_is_read_and_unknown_keys_are_rejected() {
        let text = "k_vor = 1.5\nk_okr = 0.5\nkp = 4\nw_camera = 2.0\nw_neck = 0.4\n\
                    w_eye = 0.06\nw_virtual = 0.02\ndamping = 0.002\nk_joint_limits = 0.3\n\
                    dt = 0.005\nencoder_timeout = 0.06\ngyro_timeout = 0.05\n\
                    slip_timeout = 0.3\nmin_slip_confidence = 0.4\nslip_max_latency = 0.2\n\
                    gyro_frozen_time = 0.2\ngyro_max_rate = 11.0\ngyro_max_jump = 4.0\n\
                    encoder_jump_factor = 5.0\nrecovery_time = 0.3\nvor_enabled = false\n\
                    okr_enabled = false\nfixation_distance = 3.0\n\
                    reliability_time = 2.0\n\
                    [calibration]\nonline = true\naveraging_time = 5.0\nmax_gyro_bias = 0.01\n\
                    gyro_bias_rate = 2e-3\nmax_time_offset = 0.05\ntime_offset_rate = 0.02\n\
                    quiet_threshold = 2.0\napply_time_offsets = true\n\
                    mismatch_threshold = 3.0\n";
        let c: ControllerConfig = toml::from_str(text).unwrap();
        let want = ControllerConfig {
            k_vor: 1.5,
            k_okr: 0.5,
            ik: GazeIkParams {
                kp: 4.0,
                w_camera: 2.0,
                w_neck: 0.4,
                w_eye: 0.06,
                w_virtual: 0.02,
                damping: 0.002,
                k_joint_limits: 0.3,
            },
            dt: 0.005,
            encoder_timeout: 0.06,
            gyro_timeout: 0.05,
            slip_timeout: 0.3,
            min_slip_confidence: 0.4,
            slip_max_latency: 0.2,
            gyro_frozen_time: 0.2,
            gyro_max_rate: 11.0,
            gyro_max_jump: 4.0,
            encoder_jump_factor: 5.0,
            recovery_time: 0.3,
            vor_enabled: false,
            okr_enabled: false,
            fixation_distance: 3.0,
            reliability_time: 2.0,
            calibration: CalibrationConfig {
                online: Some(true),
                averaging_time: 5.0,
                max_gyro_bias: 0.01,
                gyro_bias_rate: 2e-3,
                max_time_offset: 0.05,
                time_offset_rate: 0.02,
                quiet_threshold: 2.0,
                apply_time_offsets: true,
                mismatch_threshold: 3.0,
            },
        };
        assert_eq!(c, want);
        // Missing keys keep the paper's values, inside the IK's parameters too.
        let c: ControllerConfig = toml::from_str("kp = 4.0").unwrap();
        assert_eq!(
            c,
            ControllerConfig {
                ik: GazeIkParams {
                    kp: 4.0,
                    ..GazeIkParams::default()
                },
                ..ControllerConfig::default()
            }
        );
        let e = toml::from_str::<ControllerConfig>("kpp = 4.0").unwrap_err();
        assert!(e.to_string().contains("unknown field") && e.to_string().contains("kpp"));
        let e = toml::from_str::<ControllerConfig>("[calibration]\nonlne = true").unwrap_err();
        assert!(e.to_string().contains("unknown field") && e.to_string().contains("onlne"));
        let e = toml::from_str::<ControllerConfig>("kpp = 4.0").unwrap_err();
        assert!(e.to_string().contains("unknown field") && e.to_string().contains("kpp"));
        // Serialized flat, in the same key order as before.
        let t = toml::to_string(&ControllerConfig::default()).unwrap();
        let keys: Vec<&str> = t.lines().filter_map(|l| l.split(" = ").next()).collect();
        assert_eq!(&keys[..4], ["k_vor", "k_okr", "kp", "w_camera"]);
        assert_eq!(
            toml::from_str::<ControllerConfig>(&t).unwrap(),
            ControllerConfig::default()
        );
        let on = ControllerConfig {
            calibration: CalibrationConfig {
                online: Some(false),
                ..CalibrationConfig::default()
            },
            ..ControllerConfig::default()
        };
        let t = toml::to_string(&on).unwrap();
        assert_eq!(toml::from_str::<ControllerConfig>(&t).unwrap(), on);
    }

    #[test]
    fn validate_names_the_key() {
        let c = ControllerConfig {
            ik: GazeIkParams {
                w_eye: 0.0,
                ..GazeIkParams::default()
            },
            ..ControllerConfig::default()
        };
        assert_eq!(
            c.validate().unwrap_err(),
            ControlError::InvalidParameter {
                key: "w_eye",
                value: 0.0,
                requirement: "a finite number > 0"
            }
        );
    }
}
