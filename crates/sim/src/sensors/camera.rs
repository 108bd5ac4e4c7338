//! Camera timing and the retinal-slip pipeline (SPEC §4).
//!
//! The simulator does not render and does not compute optical flow here. The camera is a
//! [`CameraClock`] producing *capture requests*: the instants at which the world's camera
//! pose must be rendered (one per frame, or several sub-frame instants spread over the
//! exposure for motion blur). A caller-supplied [`SlipSource`] receives each request with the
//! world's [`CameraView`] at that instant (the renderer draws it), is told when a frame is
//! complete, and returns the slip between the previous frame and this one (Farnebäck at the
//! image centre). The [`SlipPipeline`] then holds the result until its delivery time —
//! end of the second frame's exposure plus the processing latency — and releases it as a
//! [`SlipSample`].
//!
//! Frame `k` is exposed over `[k·T, k·T + exposure]` (`T = 1/rate`); its timestamp is the
//! mid-exposure instant `k·T + exposure/2`; its `n` sub-frame instants are the centres of `n`
//! equal slices of the exposure. With the defaults (30 Hz, 8 ms, 25 ms processing) a slip
//! between frames `k−1` and `k` arrives 33.3 + 4 + 25 ≈ 62 ms after frame `k−1`'s timestamp
//! and ≈ 29 ms after frame `k`'s — SPEC §4's 50–70 ms "from the first frame".

use super::{non_negative, positive};
use crate::world::CameraView;
use gazestab_core::control::{ImageRate, SlipSample};
use nalgebra::Vector3;
use serde::Deserialize;
use std::collections::VecDeque;

/// Default exposure (s): 8 ms, a typical auto-exposure time of an indoor-lit 30 Hz
/// FireWire/USB camera such as ARMAR-III's Point Grey Dragonflies.
pub const DEFAULT_EXPOSURE_S: f64 = 0.008;

/// Default image-processing latency (s): 25 ms from the end of the exposure to the slip
/// reaching the OKR — image read-out/transfer (~10 ms) plus the dense flow on a 640×480 frame
/// (~15 ms), SPEC §4.
pub const DEFAULT_PROCESSING_LATENCY_S: f64 = 0.025;

/// Largest number of sub-frames per exposure.
pub const MAX_SUBFRAMES: u32 = 64;

/// `[sensors.camera]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraParams {
    /// Frame rate (Hz); `None` = the robot's `camera.rate_hz` (30 Hz for ARMAR-III).
    pub rate_hz: Option<f64>,
    /// Exposure time (s), ≥ 0 and shorter than the frame interval; default
    /// [`DEFAULT_EXPOSURE_S`].
    pub exposure_s: f64,
    /// Sub-frame instants rendered per exposure, 1 ..= [`MAX_SUBFRAMES`]; 1 = no motion blur
    /// (default). More than 1 needs a positive exposure.
    pub subframes: u32,
    /// Delay (s) from the end of the second frame's exposure to the slip's delivery; default
    /// [`DEFAULT_PROCESSING_LATENCY_S`].
    pub processing_latency_s: f64,
    /// Read noise added to every rendered frame (grey levels, 8-bit; 0 to
    /// [`super::image_noise::MAX_NOISE_STD`]); default 0: the renderer's frames as drawn, as
    /// in every published result here. About 1 is a real sensor's; it matters where uniform
    /// patches are wider than the flow's window (a near chessboard, see
    /// [`super::image_noise`]). The geometric camera has no pixels and ignores it.
    pub noise_std: f64,
}

impl Default for CameraParams {
    fn default() -> Self {
        CameraParams {
            rate_hz: None,
            exposure_s: DEFAULT_EXPOSURE_S,
            subframes: 1,
            processing_latency_s: DEFAULT_PROCESSING_LATENCY_S,
            noise_std: 0.0,
        }
    }
}

impl CameraParams {
    /// The first impossible value on its own, as `(key, problem)` (see also
    /// [`CameraClock::new`], which checks the exposure against the frame interval).
    pub fn check(&self) -> Result<(), (String, String)> {
        if let Some(r) = self.rate_hz {
            positive("rate_hz", r, "Hz")?;
        }
        non_negative("exposure_s", self.exposure_s, "s")?;
        non_negative("processing_latency_s", self.processing_latency_s, "s")?;
        non_negative("noise_std", self.noise_std, "grey levels")?;
        if self.noise_std > super::image_noise::MAX_NOISE_STD {
            return Err((
                "noise_std".into(),
                format!(
                    "{} grey levels is more than {} (a quarter of the 8-bit range)",
                    self.noise_std,
                    super::image_noise::MAX_NOISE_STD
                ),
            ));
        }
        if !(1..=MAX_SUBFRAMES).contains(&self.subframes) {
            return Err((
                "subframes".into(),
                format!("{} must be 1 to {MAX_SUBFRAMES}", self.subframes),
            ));
        }
        if self.subframes > 1 && self.exposure_s == 0.0 {
            return Err((
                "subframes".into(),
                format!(
                    "{} sub-frames need a positive exposure_s (motion blur spreads them over the exposure)",
                    self.subframes
                ),
            ));
        }
        Ok(())
    }
}

/// An instant at which the camera must be rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureRequest {
    /// Frame index, from 0.
    pub frame: u64,
    /// Sub-frame index within the exposure, `0 .. subframes`.
    pub subframe: u32,
    /// Sub-frames in this exposure.
    pub subframes: u32,
    /// Render instant (s).
    pub t: f64,
    /// The frame's timestamp (mid-exposure, s).
    pub frame_t: f64,
}

/// A completed frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameInfo {
    /// Frame index, from 0.
    pub frame: u64,
    /// Timestamp: mid-exposure (s).
    pub t: f64,
    /// Start of the exposure (s).
    pub exposure_start: f64,
    /// End of the exposure (s).
    pub exposure_end: f64,
}

/// The camera's frame clock: yields capture requests in time order.
#[derive(Debug, Clone)]
pub struct CameraClock {
    period: f64,
    exposure: f64,
    subframes: u32,
    frame: u64,
    subframe: u32,
}

impl CameraClock {
    /// A clock at `rate_hz` with the exposure and sub-frames of `params`. Errors name the
    /// parameter.
    pub fn new(rate_hz: f64, params: &CameraParams) -> Result<CameraClock, (String, String)> {
        params.check()?;
        positive("rate_hz", rate_hz, "Hz")?;
        let period = 1.0 / rate_hz;
        if params.exposure_s >= period {
            return Err((
                "exposure_s".into(),
                format!(
                    "{} s is not shorter than the frame interval {period:.6} s",
                    params.exposure_s
                ),
            ));
        }
        Ok(CameraClock {
            period,
            exposure: params.exposure_s,
            subframes: params.subframes,
            frame: 0,
            subframe: 0,
        })
    }

    /// Frame interval (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Timing of frame `k`.
    pub fn frame_info(&self, k: u64) -> FrameInfo {
        let start = k as f64 * self.period;
        FrameInfo {
            frame: k,
            t: start + 0.5 * self.exposure,
            exposure_start: start,
            exposure_end: start + self.exposure,
        }
    }

    /// The next capture request, not yet consumed.
    pub fn peek(&self) -> CaptureRequest {
        let info = self.frame_info(self.frame);
        let slice = self.exposure / self.subframes as f64;
        CaptureRequest {
            frame: self.frame,
            subframe: self.subframe,
            subframes: self.subframes,
            t: info.exposure_start + (self.subframe as f64 + 0.5) * slice,
            frame_t: info.t,
        }
    }

    /// Consumes the request [`CameraClock::peek`] returned; if it was its frame's last
    /// sub-frame, returns the completed frame.
    pub fn advance(&mut self) -> Option<FrameInfo> {
        self.subframe += 1;
        if self.subframe < self.subframes {
            return None;
        }
        let done = self.frame_info(self.frame);
        self.subframe = 0;
        self.frame += 1;
        Some(done)
    }
}

/// A slip estimate for two consecutive frames, as a [`SlipSource`] returns it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipEstimate {
    /// Scene velocity at the image centre (rad/s), as in [`SlipSample::rate`].
    pub rate: ImageRate,
    /// Trust, 0 to 1.
    pub confidence: f64,
    /// The window's mean image motion (rad/s), as in [`SlipSample::window_mean`]; `None` when
    /// the source measures the centre only.
    pub window_mean: Option<ImageRate>,
}

/// What turns camera views into retinal slip: the renderer plus the optical flow, supplied
/// by the caller.
pub trait SlipSource {
    /// Renders (or records) the world seen at one capture instant.
    fn capture(&mut self, request: &CaptureRequest, view: &CameraView);
    /// Frame `frame` is complete (all its sub-frames captured). Returns the slip between the
    /// previous frame and this one, or `None` (first frame, or no estimate).
    fn frame_complete(&mut self, frame: &FrameInfo) -> Option<SlipEstimate>;
    /// Adds read noise of `std` grey levels (seeded by `seed`) to every frame it draws
    /// (`[sensors.camera] noise_std`; the backends call it once, before the first capture).
    /// Sources without pixels ignore it (the default).
    fn set_image_noise(&mut self, std: f64, seed: u64) {
        let _ = (std, seed);
    }
    /// Draws the TV picture's chessboard with squares `square_m` wide (`[scene]
    /// chessboard_square_m`; the backends call it once, before the first capture). Sources
    /// that draw no chessboard ignore it (the default).
    fn set_chessboard_square(&mut self, square_m: f64) {
        let _ = square_m;
    }
}

impl<S: SlipSource + ?Sized> SlipSource for &mut S {
    fn capture(&mut self, request: &CaptureRequest, view: &CameraView) {
        (**self).capture(request, view)
    }
    fn frame_complete(&mut self, frame: &FrameInfo) -> Option<SlipEstimate> {
        (**self).frame_complete(frame)
    }
    fn set_image_noise(&mut self, std: f64, seed: u64) {
        (**self).set_image_noise(std, seed)
    }
    fn set_chessboard_square(&mut self, square_m: f64) {
        (**self).set_chessboard_square(square_m)
    }
}

impl<S: SlipSource + ?Sized> SlipSource for Box<S> {
    fn capture(&mut self, request: &CaptureRequest, view: &CameraView) {
        (**self).capture(request, view)
    }
    fn frame_complete(&mut self, frame: &FrameInfo) -> Option<SlipEstimate> {
        (**self).frame_complete(frame)
    }
    fn set_image_noise(&mut self, std: f64, seed: u64) {
        (**self).set_image_noise(std, seed)
    }
    fn set_chessboard_square(&mut self, square_m: f64) {
        (**self).set_chessboard_square(square_m)
    }
}

/// No camera: never produces slip.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoSlip;

impl SlipSource for NoSlip {
    fn capture(&mut self, _: &CaptureRequest, _: &CameraView) {}
    fn frame_complete(&mut self, _: &FrameInfo) -> Option<SlipEstimate> {
        None
    }
}

/// The capture of a frame nearest its timestamp: of the views captured for one frame, keeps
/// the one whose time is closest to the frame's (the earliest on a tie).
#[derive(Debug, Clone, Copy, Default)]
pub struct NearestView {
    best: Option<CameraView>,
}

impl NearestView {
    /// No view yet.
    pub fn new() -> NearestView {
        NearestView::default()
    }

    /// Offers the view captured for `request`: kept if nearer the frame's time than the one
    /// kept so far.
    pub fn offer(&mut self, request: &CaptureRequest, view: &CameraView) {
        let better = match &self.best {
            Some(c) => (view.t - request.frame_t).abs() < (c.t - request.frame_t).abs(),
            None => true,
        };
        if better {
            self.best = Some(*view);
        }
    }

    /// The view kept for the frame, if any, leaving none for the next frame.
    pub fn take(&mut self) -> Option<CameraView> {
        self.best.take()
    }
}

/// Renderer-free, exact slip of the TV content at the image centre: the chessboard point on
/// the optical axis at the previous frame, moved with the chessboard, projected into the
/// next frame; `rate = (x/z, y/z) / Δt` in normalised image coordinates per second (= pixel
/// flow / focal length × frame rate, SPEC §2.2). It uses the sub-frame instant nearest each
/// frame's timestamp (exact without blur) and treats the TV plane as unbounded. A reference
/// for tests and for controller runs without rendering; it has none of the flow's errors.
#[derive(Debug, Clone, Default)]
pub struct GeometricSlip {
    current: NearestView,
    previous: Option<CameraView>,
}

impl GeometricSlip {
    /// A source with no frame yet.
    pub fn new() -> GeometricSlip {
        GeometricSlip::default()
    }

    /// The image-centre slip (rad/s) between two views, or `None` if the optical axis misses
    /// the TV plane, the point is behind the second camera, or the views are not in time
    /// order.
    pub fn centre_slip(prev: &CameraView, next: &CameraView) -> Option<[f64; 2]> {
        let dt = next.t - prev.t;
        if dt.is_nan() || dt <= 0.0 {
            return None;
        }
        let tv = &prev.tv;
        let origin = prev.world_from_camera.translation.vector;
        let axis = prev.world_from_camera.rotation * Vector3::z();
        let denom = axis.dot(&tv.normal);
        if denom >= -1e-12 {
            return None;
        }
        let s = (tv.centre.coords - origin).dot(&tv.normal) / denom;
        if s <= 0.0 {
            return None;
        }
        let on_axis = origin + axis * s;
        let d_right = next.target_offset_m[0] - prev.target_offset_m[0];
        let d_up = next.target_offset_m[1] - prev.target_offset_m[1];
        let moved = on_axis + tv.right * d_right + tv.up * d_up;
        let p = next
            .world_from_camera
            .inverse_transform_vector(&(moved - next.world_from_camera.translation.vector));
        if p.z <= 1e-9 {
            return None;
        }
        Some([p.x / p.z / dt, p.y / p.z / dt])
    }
}

impl SlipSource for GeometricSlip {
    fn capture(&mut self, request: &CaptureRequest, view: &CameraView) {
        self.current.offer(request, view);
    }

    fn frame_complete(&mut self, _: &FrameInfo) -> Option<SlipEstimate> {
        let next = self.current.take()?;
        let out = self
            .previous
            .as_ref()
            .and_then(|prev| GeometricSlip::centre_slip(prev, &next))
            .map(|rate| SlipEstimate {
                rate: rate.into(),
                confidence: 1.0,
                window_mean: None,
            });
        self.previous = Some(next);
        out
    }
}

/// Holds slip samples until their delivery time.
#[derive(Debug, Clone)]
pub struct SlipPipeline {
    latency: f64,
    previous_frame_t: Option<f64>,
    pending: VecDeque<(f64, SlipSample)>,
    dropped: u64,
    miscalibration: Option<crate::miscalibration::Miscalibration>,
}

impl SlipPipeline {
    /// A pipeline delivering each slip `processing_latency_s` after the end of its second
    /// frame's exposure; sized so that it never allocates at `frame_period` (s).
    pub fn new(processing_latency_s: f64, exposure_s: f64, frame_period: f64) -> SlipPipeline {
        let in_flight = ((processing_latency_s + exposure_s) / frame_period).ceil();
        let capacity = if in_flight.is_finite() {
            in_flight.clamp(0.0, 1e6) as usize + 4
        } else {
            4
        };
        SlipPipeline {
            latency: processing_latency_s,
            previous_frame_t: None,
            pending: VecDeque::with_capacity(capacity),
            dropped: 0,
            miscalibration: None,
        }
    }

    /// Miscalibration: each slip's rate scaled and rotated, its frame times shifted by the
    /// camera's time offset and, for a positive offset, delivered that much later
    /// ([`crate::miscalibration`]).
    pub fn set_miscalibration(&mut self, m: crate::miscalibration::Miscalibration) {
        let extra = (m.errors.camera_time_offset_s.max(0.0) * 60.0).ceil() as usize;
        self.pending.reserve(extra.min(1000));
        self.miscalibration = Some(m);
    }

    /// Records that `frame` completed with `estimate` (from the [`SlipSource`]). The first
    /// frame has no predecessor and yields nothing; an estimate with a non-finite rate is
    /// dropped (and counted), its confidence is clamped to [0, 1] (NaN → 0).
    pub fn frame_done(&mut self, frame: &FrameInfo, estimate: Option<SlipEstimate>) {
        let previous = self.previous_frame_t.replace(frame.t);
        let (Some(t_prev), Some(est)) = (previous, estimate) else {
            return;
        };
        if !est.rate.is_finite() {
            self.dropped += 1;
            return;
        }
        let confidence = if est.confidence.is_nan() {
            0.0
        } else {
            est.confidence.clamp(0.0, 1.0)
        };
        let mut sample = SlipSample {
            t_prev,
            t_next: frame.t,
            rate: est.rate,
            confidence,
            window_mean: est.window_mean.filter(|m| m.is_finite()),
        };
        let mut due = frame.exposure_end + self.latency;
        if let Some(m) = &self.miscalibration {
            sample.rate = m.slip_rate(sample.rate);
            sample.window_mean = sample.window_mean.map(|w| m.slip_rate(w));
            sample = m.slip_stamps(sample);
            due += m.errors.camera_time_offset_s.max(0.0);
        }
        self.pending.push_back((due, sample));
    }

    /// Appends to `out` every sample whose delivery time is ≤ `t`, oldest first.
    pub fn drain_due(&mut self, t: f64, out: &mut Vec<SlipSample>) {
        while let Some(&(due, sample)) = self.pending.front() {
            if due > t + 1e-9 {
                break;
            }
            out.push(sample);
            self.pending.pop_front();
        }
    }

    /// Estimates dropped for a non-finite rate.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_spreads_subframes_over_the_exposure() {
        let p = CameraParams {
            exposure_s: 0.008,
            subframes: 4,
            ..CameraParams::default()
        };
        let mut c = CameraClock::new(30.0, &p).unwrap();
        let mut ts = Vec::new();
        let mut done = Vec::new();
        for _ in 0..8 {
            ts.push(c.peek().t);
            if let Some(f) = c.advance() {
                done.push(f);
            }
        }
        let expected = [0.001, 0.003, 0.005, 0.007];
        for (t, e) in ts.iter().zip(expected) {
            assert!((t - e).abs() < 1e-12);
        }
        assert!((ts[4] - (1.0 / 30.0 + 0.001)).abs() < 1e-12);
        assert_eq!(done.len(), 2);
        assert!((done[1].t - (1.0 / 30.0 + 0.004)).abs() < 1e-12);
        let bad = CameraParams {
            exposure_s: 0.04,
            ..CameraParams::default()
        };
        assert_eq!(CameraClock::new(30.0, &bad).unwrap_err().0, "exposure_s");
    }

    #[test]
    fn pipeline_releases_at_delivery_time() {
        let mut p = SlipPipeline::new(0.025, 0.008, 1.0 / 30.0);
        let clock = CameraClock::new(30.0, &CameraParams::default()).unwrap();
        let est = Some(SlipEstimate {
            rate: ImageRate::new(0.1, -0.2),
            confidence: 2.0,
            window_mean: None,
        });
        p.frame_done(&clock.frame_info(0), est);
        p.frame_done(&clock.frame_info(1), est);
        let mut out = Vec::new();
        let due = 1.0 / 30.0 + 0.008 + 0.025;
        p.drain_due(due - 0.001, &mut out);
        assert!(out.is_empty());
        p.drain_due(due, &mut out);
        assert_eq!(out.len(), 1);
        assert!((out[0].t_prev - 0.004).abs() < 1e-12);
        assert!((out[0].t_next - (1.0 / 30.0 + 0.004)).abs() < 1e-12);
        assert_eq!(out[0].confidence, 1.0);
        // Total latency from the first frame is within SPEC §4's 50–70 ms.
        let latency = due - out[0].t_prev;
        assert!((0.05..=0.07).contains(&latency), "{latency}");
        p.frame_done(
            &clock.frame_info(2),
            Some(SlipEstimate {
                rate: ImageRate::new(f64::NAN, 0.0),
                confidence: 1.0,
                window_mean: None,
            }),
        );
        assert_eq!(p.dropped(), 1);
    }
}
