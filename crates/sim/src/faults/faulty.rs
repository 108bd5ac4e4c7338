//! Fault injection as a backend: any [`Backend`] whose samples pass a [`FaultInjector`]
//! on their way to the controller.

use super::{FaultInjector, ScheduledFault};
use crate::backend::{Backend, BackendError, Simulated};
use gazestab_core::control::{EncoderSample, GyroSample, SlipSample};
use nalgebra::Point3;

/// `B` with the scenario's faults applied to what it yields: each encoder sample once, when
/// it is taken (at construction and after every command), and the gyro and slip samples as
/// they are drained, at the control time of the drain. Commands pass through unchanged.
///
/// Drained once per control tick — as the closed loop does — the controller sees exactly
/// what an in-loop injection would give it.
#[derive(Debug, Clone)]
pub struct Faulty<B: Backend> {
    inner: B,
    injector: FaultInjector,
    eye_pan: usize,
    enc_t: f64,
    enc_q: Vec<f64>,
    enc_qd: Vec<f64>,
    gyro: Vec<GyroSample>,
    slip: Vec<SlipSample>,
}

impl<B: Backend> Faulty<B> {
    /// `inner` under `faults`; `eye_pan` is the joint an encoder jump glitches.
    pub fn new(inner: B, faults: &[ScheduledFault], eye_pan: usize) -> Faulty<B> {
        let nq = inner.nq();
        let mut faulty = Faulty {
            inner,
            injector: FaultInjector::new(faults),
            eye_pan,
            enc_t: 0.0,
            enc_q: vec![0.0; nq],
            enc_qd: vec![0.0; nq],
            gyro: Vec::with_capacity(16),
            slip: Vec::with_capacity(16),
        };
        faulty.take_encoders();
        faulty
    }

    /// The faults applied.
    pub fn faults(&self) -> &[ScheduledFault] {
        self.injector.faults()
    }

    /// Copies the inner backend's encoder sample and applies the encoder faults to it.
    fn take_encoders(&mut self) {
        let enc = self.inner.encoders();
        self.enc_t = enc.t;
        self.enc_q.copy_from_slice(enc.q);
        self.enc_qd.copy_from_slice(enc.qd);
        self.injector
            .encoders(&mut self.enc_t, &mut self.enc_q, self.eye_pan);
    }
}

impl<B: Backend> Backend for Faulty<B> {
    fn nq(&self) -> usize {
        self.inner.nq()
    }

    fn time(&self) -> f64 {
        self.inner.time()
    }

    fn control_period_s(&self) -> f64 {
        self.inner.control_period_s()
    }

    fn encoders(&self) -> EncoderSample<'_> {
        EncoderSample {
            t: self.enc_t,
            q: &self.enc_q,
            qd: &self.enc_qd,
        }
    }

    fn drain_gyro(&mut self, out: &mut Vec<GyroSample>) {
        let t = self.inner.time();
        self.inner.drain_gyro(&mut self.gyro);
        for g in self.gyro.drain(..) {
            out.extend(self.injector.gyro(t, g));
        }
    }

    fn drain_slip(&mut self, out: &mut Vec<SlipSample>) {
        let t = self.inner.time();
        self.inner.drain_slip(&mut self.slip);
        self.injector.slip(t, self.slip.drain(..), out);
    }

    fn command(&mut self, velocities: &[f64]) -> Result<(), BackendError> {
        self.inner.command(velocities)?;
        self.take_encoders();
        Ok(())
    }

    fn is_finished(&self) -> bool {
        self.inner.is_finished()
    }
}

impl<B: Simulated> Simulated for Faulty<B> {
    type Source = B::Source;

    fn true_q(&self) -> &[f64] {
        self.inner.true_q()
    }

    fn gaze_target(&self) -> Point3<f64> {
        self.inner.gaze_target()
    }

    fn source(&self) -> &B::Source {
        self.inner.source()
    }

    fn source_mut(&mut self) -> &mut B::Source {
        self.inner.source_mut()
    }
}
