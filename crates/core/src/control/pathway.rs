//! One pathway per sensor (Fig. 4's inputs): the latest accepted sample, the faults detected
//! since the last step, and the pathway's health with hysteresis.
//!
//! Samples are checked when they arrive (`receive`); each step then asks every pathway for
//! its [`Reading`] (`check`): the sample fit for comparison, whether the pathway may drive
//! its block, and every fault it saw.

use super::config::ControllerConfig;
use super::faults::Faults;
use super::health::{FaultLog, Health, Pathway};
use super::samples::{EncoderSample, GyroSample, SlipSample};
use crate::robot::Robot;

/// What a pathway offers one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading<S> {
    /// The latest sample fit for use this step (fresh; for the encoders and the gyro, only
    /// while healthy).
    pub sample: Option<S>,
    /// The pathway may drive its block (after its recovery time).
    pub healthy: bool,
    /// Every fault detected since the last step, and `RECOVERING` while the pathway waits.
    pub faults: Faults,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The joint encoders: without them no block runs.
#[derive(Debug, Clone)]
pub struct EncoderPathway {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    valid: bool,
    detected: Faults,
    health: Health,
}

impl EncoderPathway {
    /// A pathway for `nq` joints, without a sample yet.
    pub fn new(nq: usize) -> EncoderPathway {
        EncoderPathway {
            t: f64::NEG_INFINITY,
            q: vec![0.0; nq],
            qd: vec![0.0; nq],
            valid: false,
            detected: Faults::NONE,
            health: Health::new(Pathway::Encoders),
        }
    }

    /// Stores `s` as the latest sample. Wrong lengths, non-finite values and backward time
    /// are held as faults (the sample is dropped); a jump beyond the joint's velocity limit
    /// is accepted (it may be the new truth) and held as `ENCODER_JUMP`.
    pub fn receive(&mut self, s: EncoderSample<'_>, robot: &Robot, config: &ControllerConfig) {
        if s.q.len() != self.q.len()
            || s.qd.len() != self.qd.len()
            || !finite(s.q)
            || !finite(s.qd)
            || !s.t.is_finite()
        {
            self.detected.insert(Faults::ENCODER_INVALID);
            return;
        }
        if s.t < self.t {
            self.detected.insert(Faults::TIME_BACKWARDS);
            return;
        }
        if self.valid {
            let dt = s.t - self.t;
            for (qi, info) in robot.joints.iter().enumerate() {
                let lim = info.velocity_limit;
                if info.role.is_known()
                    && lim.is_finite()
                    && (s.q[qi] - self.q[qi]).abs() > config.encoder_jump_factor * lim * dt + 0.01
                {
                    // Every block waits out the recovery time.
                    self.detected.insert(Faults::ENCODER_JUMP);
                }
            }
        }
        self.t = s.t;
        self.q.copy_from_slice(s.q);
        self.qd.copy_from_slice(s.qd);
        self.valid = true;
    }

    /// The gate at control time `t` (s): stale (older than `encoder_timeout`) or faulty
    /// encoders disable every block; transitions go to `log`.
    pub fn check(
        &mut self,
        t: f64,
        config: &ControllerConfig,
        log: &mut FaultLog,
    ) -> Reading<EncoderSample<'_>> {
        let mut faults = std::mem::take(&mut self.detected);
        let age = t - self.t;
        if !self.valid || !t.is_finite() || age.is_nan() || age > config.encoder_timeout {
            faults.insert(Faults::ENCODER_STALE);
        }
        let t_log = if t.is_finite() { t } else { self.t };
        let healthy = self.health.update(t_log, faults, log, config.recovery_time);
        if !healthy && faults.without(Faults::INFORMATION).is_empty() {
            faults.insert(Faults::RECOVERING);
        }
        Reading {
            sample: healthy.then_some(EncoderSample {
                t: self.t,
                q: &self.q,
                qd: &self.qd,
            }),
            healthy,
            faults,
        }
    }
}

/// The gyroscope: the VOR's input.
#[derive(Debug, Clone)]
pub struct GyroPathway {
    latest: Option<GyroSample>,
    last_raw: Option<GyroSample>,
    frozen_since: Option<f64>,
    detected: Faults,
    health: Health,
}

impl Default for GyroPathway {
    fn default() -> Self {
        GyroPathway {
            latest: None,
            last_raw: None,
            frozen_since: None,
            detected: Faults::NONE,
            health: Health::new(Pathway::Gyro),
        }
    }
}

impl GyroPathway {
    /// Stores `s` as the latest sample. Non-finite values, backward time and spikes (beyond
    /// `gyro_max_rate`, or a jump beyond `gyro_max_jump`) are held as faults and the sample
    /// dropped; identical consecutive readings start the frozen-gyro clock.
    pub fn receive(&mut self, s: GyroSample, config: &ControllerConfig) {
        if !(s.t.is_finite() && s.omega.iter().all(|x| x.is_finite())) {
            self.detected.insert(Faults::GYRO_INVALID);
            return;
        }
        if self.last_raw.is_some_and(|g| s.t < g.t) {
            self.detected.insert(Faults::TIME_BACKWARDS);
            return;
        }
        let previous = self.last_raw.replace(s);
        let spike = s.omega.amax() > config.gyro_max_rate
            || previous.is_some_and(|p| {
                s.t - p.t < 0.05 && (s.omega - p.omega).amax() > config.gyro_max_jump
            });
        if spike {
            self.detected.insert(Faults::GYRO_SPIKE);
            return;
        }
        // Identical readings: real MEMS output always carries noise.
        match (previous, self.frozen_since) {
            (Some(p), None) if p.omega == s.omega => self.frozen_since = Some(p.t),
            (Some(p), Some(_)) if p.omega == s.omega => {}
            _ => self.frozen_since = None,
        }
        self.latest = Some(s);
    }

    /// The reading at control time `t` (s): stale (older than `gyro_timeout`) or frozen
    /// (same value for longer than `gyro_frozen_time`) disables the VOR.
    pub fn check(
        &mut self,
        t: f64,
        config: &ControllerConfig,
        log: &mut FaultLog,
    ) -> Reading<GyroSample> {
        let mut faults = std::mem::take(&mut self.detected);
        match self.latest {
            Some(g) if t - g.t <= config.gyro_timeout => {
                if self
                    .frozen_since
                    .is_some_and(|f| g.t - f > config.gyro_frozen_time)
                {
                    faults.insert(Faults::GYRO_FROZEN);
                }
            }
            _ => faults.insert(Faults::GYRO_STALE),
        }
        let healthy = self.health.update(t, faults, log, config.recovery_time);
        if !healthy && faults.is_empty() {
            faults.insert(Faults::RECOVERING);
        }
        Reading {
            sample: self.latest.filter(|_| healthy),
            healthy,
            faults,
        }
    }
}

/// The retinal slip: the OKR's input.
#[derive(Debug, Clone)]
pub struct SlipPathway {
    latest: Option<SlipSample>,
    new: bool,
    detected: Faults,
    health: Health,
}

impl Default for SlipPathway {
    fn default() -> Self {
        SlipPathway {
            latest: None,
            new: false,
            detected: Faults::NONE,
            health: Health::new(Pathway::Slip),
        }
    }
}

impl SlipPathway {
    /// Stores `s` as the latest sample. Non-finite values, bad frame times and a second
    /// frame older than the latest's are held as faults and the sample dropped.
    pub fn receive(&mut self, s: SlipSample) {
        let ok = s.t_prev.is_finite()
            && s.t_next.is_finite()
            && s.t_next > s.t_prev
            && s.rate.is_finite()
            && s.window_mean.is_none_or(|m| m.is_finite())
            && s.confidence.is_finite();
        if !ok {
            self.detected.insert(Faults::SLIP_INVALID);
            return;
        }
        if self.latest.is_some_and(|p| s.t_next < p.t_next) {
            self.detected.insert(Faults::TIME_BACKWARDS);
            return;
        }
        self.latest = Some(s);
        self.new = true;
    }

    /// The reading at control time `t` (s) for a camera at `camera_rate_hz`: a new sample
    /// later than `slip_max_latency` is dropped, one older than `slip_timeout` is stale, low
    /// confidence disables the OKR; dropped frames are information. The fresh sample is
    /// offered even while the pathway is unhealthy (for the diagnostics).
    pub fn check(
        &mut self,
        t: f64,
        config: &ControllerConfig,
        camera_rate_hz: f64,
        log: &mut FaultLog,
    ) -> Reading<SlipSample> {
        let mut faults = std::mem::take(&mut self.detected);
        if let Some(s) = self.latest {
            if std::mem::take(&mut self.new) && t - s.t_next > config.slip_max_latency {
                faults.insert(Faults::SLIP_LATE);
                self.latest = None;
            }
        }
        let fresh = self.latest.filter(|s| t - s.t_next <= config.slip_timeout);
        match fresh {
            Some(s) => {
                if s.confidence < config.min_slip_confidence {
                    faults.insert(Faults::SLIP_LOW_CONFIDENCE);
                }
                if s.t_next - s.t_prev > 1.5 / camera_rate_hz {
                    faults.insert(Faults::FRAMES_DROPPED);
                }
            }
            None => faults.insert(Faults::SLIP_STALE),
        }
        let healthy = self.health.update(t, faults, log, config.recovery_time);
        if !healthy && faults.without(Faults::INFORMATION).is_empty() {
            faults.insert(Faults::RECOVERING);
        }
        Reading {
            sample: fresh,
            healthy,
            faults,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ImageRate;
    use nalgebra::Vector3;

    fn gyro(t: f64, w: f64) -> GyroSample {
        GyroSample {
            t,
            omega: Vector3::new(0.0, 0.0, w),
        }
    }

    #[test]
    fn encoders_gate_on_age_and_recover_after_their_jump() {
        let robot = Robot::load("armar3").unwrap();
        let config = ControllerConfig::default();
        let mut log = FaultLog::default();
        let mut never_fed = EncoderPathway::new(robot.nq());
        let r = never_fed.check(0.0, &config, &mut log);
        assert!(!r.healthy && r.sample.is_none() && r.faults == Faults::ENCODER_STALE);
        let mut p = EncoderPathway::new(robot.nq());
        let q = vec![0.0; robot.nq()];
        p.receive(
            EncoderSample {
                t: 0.0,
                q: &q,
                qd: &q,
            },
            &robot,
            &config,
        );
        let r = p.check(0.01, &config, &mut log);
        assert!(r.healthy && r.faults.is_empty() && r.sample.unwrap().t == 0.0);
        assert!(p.check(0.06, &config, &mut log).faults == Faults::ENCODER_STALE);
        let mut jumped = q.clone();
        jumped[robot.eye_pan] = 3.0;
        let t = 0.07;
        p.receive(
            EncoderSample {
                t,
                q: &jumped,
                qd: &q,
            },
            &robot,
            &config,
        );
        let r = p.check(t, &config, &mut log);
        assert!(!r.healthy && r.faults == Faults::ENCODER_JUMP);
        let r = p.check(t + 0.01, &config, &mut log);
        assert!(!r.healthy && r.faults == Faults::RECOVERING);
        p.receive(
            EncoderSample {
                t: 0.3,
                q: &jumped,
                qd: &q,
            },
            &robot,
            &config,
        );
        assert!(p.check(0.3, &config, &mut log).healthy);
    }

    #[test]
    fn gyro_offers_its_sample_only_while_healthy() {
        let config = ControllerConfig::default();
        let mut log = FaultLog::default();
        let mut p = GyroPathway::default();
        p.receive(gyro(0.0, 0.1), &config);
        let r = p.check(0.01, &config, &mut log);
        assert!(r.healthy && r.sample == Some(gyro(0.0, 0.1)));
        p.receive(gyro(0.01, 20.0), &config);
        let r = p.check(0.02, &config, &mut log);
        assert!(!r.healthy && r.sample.is_none() && r.faults == Faults::GYRO_SPIKE);
        let r = p.check(0.1, &config, &mut log);
        assert_eq!(r.faults, Faults::GYRO_STALE);
    }

    #[test]
    fn slip_is_offered_while_fresh_even_when_unhealthy() {
        let config = ControllerConfig::default();
        let mut log = FaultLog::default();
        let mut p = SlipPathway::default();
        let s = SlipSample {
            t_prev: 0.0,
            t_next: 0.033,
            rate: ImageRate::new(0.1, 0.0),
            confidence: 0.1,
            window_mean: None,
        };
        p.receive(s);
        let r = p.check(0.05, &config, 30.0, &mut log);
        assert!(!r.healthy && r.sample == Some(s) && r.faults == Faults::SLIP_LOW_CONFIDENCE);
        p.receive(SlipSample {
            t_prev: 0.033,
            t_next: 0.066,
            confidence: 0.9,
            ..s
        });
        let r = p.check(0.4, &config, 30.0, &mut log);
        assert!(r.sample.is_none() && r.faults == Faults::SLIP_LATE | Faults::SLIP_STALE);
    }
}
