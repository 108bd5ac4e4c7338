//! The faults applied to samples: gyro and encoder readings one by one, and the camera
//! pathway's frames (or what is computed from them) as a stream.

use super::{FaultKind, ScheduledFault};
use gazestab_core::control::{GyroSample, SlipSample};
use std::collections::VecDeque;

/// True if a fault of `kind` in `faults` is active at time `t`.
fn active(faults: &[ScheduledFault], kind: FaultKind, t: f64) -> bool {
    faults.iter().any(|f| f.kind == kind && f.active(t))
}

/// The camera pathway's faults applied to a stream of items (slip samples, images): dropped
/// ([`FaultKind::CameraDropped`]), held 250 ms ([`FaultKind::CameraLate`]) or degraded
/// ([`FaultKind::SlipLowConfidence`], by a caller-supplied function).
#[derive(Debug, Clone)]
pub struct CameraFaults<T> {
    late: VecDeque<(f64, T)>,
}

impl<T> Default for CameraFaults<T> {
    fn default() -> Self {
        CameraFaults {
            late: VecDeque::new(),
        }
    }
}

impl<T> CameraFaults<T> {
    /// No item held.
    pub fn new() -> CameraFaults<T> {
        CameraFaults::default()
    }

    /// The items delivered at time `t` under `faults`: `incoming` in (each degraded by
    /// `degrade` in a low-confidence window), what is delivered now (late ones included)
    /// appended to `out`.
    pub fn pass(
        &mut self,
        faults: &[ScheduledFault],
        t: f64,
        incoming: impl Iterator<Item = T>,
        out: &mut Vec<T>,
        mut degrade: impl FnMut(&mut T),
    ) {
        for mut s in incoming {
            if active(faults, FaultKind::CameraDropped, t) {
                continue;
            }
            if active(faults, FaultKind::SlipLowConfidence, t) {
                degrade(&mut s);
            }
            if active(faults, FaultKind::CameraLate, t) {
                self.late.push_back((t + 0.25, s));
            } else {
                out.push(s);
            }
        }
        while self.late.front().is_some_and(|(due, _)| *due <= t + 1e-9) {
            if let Some((_, s)) = self.late.pop_front() {
                out.push(s);
            }
        }
    }
}

/// Applies the scheduled faults to the samples flowing to the controller.
#[derive(Debug, Clone, Default)]
pub struct FaultInjector {
    faults: Vec<ScheduledFault>,
    last_gyro: Option<GyroSample>,
    slip: CameraFaults<SlipSample>,
    gyro_count: u64,
    encoder_count: u64,
}

impl FaultInjector {
    /// An injector for `faults`.
    pub fn new(faults: &[ScheduledFault]) -> FaultInjector {
        FaultInjector {
            faults: faults.to_vec(),
            ..FaultInjector::default()
        }
    }

    /// The faults it applies.
    pub fn faults(&self) -> &[ScheduledFault] {
        &self.faults
    }

    fn active(&self, kind: FaultKind, t: f64) -> bool {
        active(&self.faults, kind, t)
    }

    /// The gyro sample the controller receives at control time `t`, if any.
    pub fn gyro(&mut self, t: f64, mut g: GyroSample) -> Option<GyroSample> {
        self.gyro_count += 1;
        if self.active(FaultKind::ImuStale, t) {
            return None;
        }
        if self.active(FaultKind::ImuFrozen, t) {
            if let Some(last) = self.last_gyro {
                g.omega = last.omega;
            }
        }
        if self.active(FaultKind::GyroNan, t) {
            g.omega.x = f64::NAN;
        }
        if self.active(FaultKind::GyroSpikes, t) && self.gyro_count.is_multiple_of(2) {
            g.omega.z += if self.gyro_count.is_multiple_of(4) {
                50.0
            } else {
                -50.0
            };
        }
        self.last_gyro = Some(g);
        Some(g)
    }

    /// Slip samples the controller receives at control time `t`: `incoming` in, what is
    /// delivered now appended to `out` (see [`CameraFaults`]; low confidence is 0.05).
    pub fn slip(
        &mut self,
        t: f64,
        incoming: impl Iterator<Item = SlipSample>,
        out: &mut Vec<SlipSample>,
    ) {
        self.slip
            .pass(&self.faults, t, incoming, out, |s| s.confidence = 0.05);
    }

    /// Corrupts an encoder reading in place (`t` is its time stamp, `eye_pan` the joint
    /// glitched by jumps).
    pub fn encoders(&mut self, t: &mut f64, q: &mut [f64], eye_pan: usize) {
        self.encoder_count += 1;
        let now = *t;
        if self.active(FaultKind::EncoderJump, now) && self.encoder_count.is_multiple_of(10) {
            if let Some(x) = q.get_mut(eye_pan) {
                *x += 0.5;
            }
        }
        if self.active(FaultKind::TimeBackwards, now) && self.encoder_count.is_multiple_of(2) {
            *t -= 0.05;
        }
    }
}
