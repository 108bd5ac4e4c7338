//! The stabilization index of the paper (Habra et al., eq. 9): how fast the image still moves
//! at the centre of the view, in deg/s — lower is better.
//!
//! For one frame pair: the RMS of the flow magnitude ‖(u, v)‖ over the **centred window of half
//! the width and height** — pixels x ∈ [⌊w/4⌋, ⌊w/4⌋ + ⌊w/2⌋), y ∈ [⌊h/4⌋, ⌊h/4⌋ + ⌊h/2⌋)
//! (integer division; for 320×240 that is x ∈ [80, 240), y ∈ [60, 180), 160×120 pixels) —
//! converted from px/frame to deg/s with the focal length f (px) and the frame rate (Hz):
//!
//! `index = (rms / f) · rate · 180/π`  (small-angle conversion).
//!
//! Why small-angle rather than `atan(rms/f)`: per-frame displacements are a few pixels against
//! focal lengths of hundreds, where `atan(x) = x (1 − x²/3 + …)` differs by less than 0.01 %
//! (10 px at f = 500 px: 1.3·10⁻⁴); and the conversion is then linear, so the index is exactly
//! the RMS of the per-pixel angular speeds, which `atan` of an RMS is not. (The angular size of
//! a pixel also shrinks away from the optical axis, by up to cos²θ ≈ 6 % at the window edge for
//! f ≈ w; like the paper, the index ignores this.)
//!
//! Over a run, the index is the mean of the per-frame values ([`StabilizationIndex`]).

use std::ops::Range;

use super::error::invalid;
use super::{FlowError, FlowField};

/// The centred window of half the width and height: (x range, y range); see the module docs.
pub fn central_window(width: usize, height: usize) -> (Range<usize>, Range<usize>) {
    let (x0, y0) = (width / 4, height / 4);
    (x0..x0 + width / 2, y0..y0 + height / 2)
}

/// RMS of ‖flow‖ over the centred window (px/frame); 0 for an empty window.
pub fn rms_central(flow: &FlowField) -> f64 {
    let (xs, ys) = central_window(flow.width(), flow.height());
    rms_over(flow, xs, ys)
}

/// RMS of ‖flow‖ over the whole field (px/frame), e.g. the flow of the centred window alone
/// (`Farneback::calc_window` with [`super::Region::central`]): the same sum, in the same order,
/// as [`rms_central`] of the whole frame's field; 0 for an empty field.
pub fn rms_whole(flow: &FlowField) -> f64 {
    rms_over(flow, 0..flow.width(), 0..flow.height())
}

fn rms_over(flow: &FlowField, xs: Range<usize>, ys: Range<usize>) -> f64 {
    let n = xs.len() * ys.len();
    if n == 0 {
        return 0.0;
    }
    let w = flow.width();
    let d = flow.data();
    let mut sum = 0.0f64;
    for y in ys {
        for p in d[2 * (y * w + xs.start)..2 * (y * w + xs.end)].chunks_exact(2) {
            let (u, v) = (p[0] as f64, p[1] as f64);
            sum += u * u + v * v;
        }
    }
    (sum / n as f64).sqrt()
}

fn check(focal_px: f64, frame_rate_hz: f64) -> Result<(), FlowError> {
    if !(focal_px.is_finite() && focal_px > 0.0) {
        return Err(invalid(
            "focal_px",
            focal_px,
            "must be a positive number of pixels",
        ));
    }
    if !(frame_rate_hz.is_finite() && frame_rate_hz > 0.0) {
        return Err(invalid("frame_rate_hz", frame_rate_hz, "must be positive"));
    }
    Ok(())
}

/// Eq. (9) for one frame pair: RMS of ‖flow‖ over the centred window, in deg/s.
pub fn stabilization_index(
    flow: &FlowField,
    focal_px: f64,
    frame_rate_hz: f64,
) -> Result<f64, FlowError> {
    check(focal_px, frame_rate_hz)?;
    Ok(px_to_deg_s(rms_central(flow), focal_px, frame_rate_hz))
}

/// Eq. (9) for one frame pair from the flow of the centred window alone (the field
/// `Farneback::calc_window` gives for [`super::Region::central`]), in deg/s.
pub fn stabilization_index_of_window(
    window_flow: &FlowField,
    focal_px: f64,
    frame_rate_hz: f64,
) -> Result<f64, FlowError> {
    check(focal_px, frame_rate_hz)?;
    Ok(px_to_deg_s(rms_whole(window_flow), focal_px, frame_rate_hz))
}

fn px_to_deg_s(px_per_frame: f64, focal_px: f64, frame_rate_hz: f64) -> f64 {
    (px_per_frame / focal_px * frame_rate_hz).to_degrees()
}

/// Running mean of eq. (9) over a run (deg/s).
#[derive(Clone, Debug)]
pub struct StabilizationIndex {
    focal_px: f64,
    frame_rate_hz: f64,
    sum: f64,
    count: u64,
}

impl StabilizationIndex {
    /// An empty accumulator for a camera of focal length `focal_px` running at `frame_rate_hz`.
    pub fn new(focal_px: f64, frame_rate_hz: f64) -> Result<Self, FlowError> {
        check(focal_px, frame_rate_hz)?;
        Ok(StabilizationIndex {
            focal_px,
            frame_rate_hz,
            sum: 0.0,
            count: 0,
        })
    }

    /// Adds one frame pair's flow; returns its index (deg/s).
    pub fn push(&mut self, flow: &FlowField) -> f64 {
        let v = px_to_deg_s(rms_central(flow), self.focal_px, self.frame_rate_hz);
        self.sum += v;
        self.count += 1;
        v
    }

    /// Number of frame pairs added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Mean index over the run (deg/s), `None` before the first frame pair.
    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum / self.count as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_is_the_central_half() {
        assert_eq!(central_window(320, 240), (80..240, 60..180));
        assert_eq!(central_window(5, 3), (1..3, 0..1));
    }

    #[test]
    fn uniform_flow_gives_its_speed() {
        let f = FlowField::from_data(8, 4, [3.0f32, 4.0].repeat(32)).unwrap();
        assert!((rms_central(&f) - 5.0).abs() < 1e-12);
        let idx = stabilization_index(&f, 500.0, 30.0).unwrap();
        assert!((idx - (5.0f64 / 500.0 * 30.0).to_degrees()).abs() < 1e-12);
        assert!(stabilization_index(&f, 0.0, 30.0).is_err());
        assert!(StabilizationIndex::new(500.0, f64::NAN).is_err());
    }

    #[test]
    fn only_the_window_counts_and_the_run_is_averaged() {
        let mut data = vec![100.0f32; 2 * 8 * 4];
        let (xs, ys) = central_window(8, 4);
        for y in ys {
            for x in xs.clone() {
                data[2 * (y * 8 + x)] = 1.0;
                data[2 * (y * 8 + x) + 1] = 0.0;
            }
        }
        let f = FlowField::from_data(8, 4, data).unwrap();
        assert!((rms_central(&f) - 1.0).abs() < 1e-12);
        let mut acc = StabilizationIndex::new(1.0, 1.0).unwrap();
        assert_eq!(acc.mean(), None);
        let a = acc.push(&f);
        let b = acc.push(&FlowField::new(8, 4));
        assert_eq!(b, 0.0);
        assert!((acc.mean().unwrap() - a / 2.0).abs() < 1e-12);
        assert_eq!(acc.count(), 2);
    }
}
