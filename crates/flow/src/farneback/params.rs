//! The parameters of the flow (OpenCV's `calcOpticalFlowFarneback` arguments) and their
//! checks.

use crate::error::invalid;
use crate::poly_exp::PolyBasis;
use crate::FlowError;

/// The averaging window of the solve (OpenCV's `OPTFLOW_FARNEBACK_GAUSSIAN` flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Window {
    /// A winsize × winsize box (flags = 0).
    #[default]
    Box,
    /// A Gaussian of σ = 0.3·(winsize/2) over the same support (`OPTFLOW_FARNEBACK_GAUSSIAN`).
    Gaussian,
}

/// The parameters of `cv::calcOpticalFlowFarneback`, with the same names and meanings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FarnebackParams {
    /// Scale between pyramid levels, in (0, 1); 0.5 is the classical pyramid.
    pub pyr_scale: f64,
    /// Number of levels **besides** the full-resolution one (OpenCV's `levels`); fewer are used
    /// when a side would drop below 32 px.
    pub levels: u32,
    /// Averaging window size (px), ≥ 3; OpenCV uses 2·(winsize/2) + 1 taps and, for the box,
    /// normalises by winsize².
    pub winsize: u32,
    /// Iterations of the solve at every level, ≥ 1.
    pub iterations: u32,
    /// Half-width of the polynomial-expansion neighbourhood (5 → 11×11 taps), 1 ..= 15.
    pub poly_n: u32,
    /// σ of the expansion's Gaussian applicability; ≤ f32::EPSILON means 0.3·poly_n.
    pub poly_sigma: f64,
    /// Box or Gaussian averaging window.
    pub window: Window,
    /// Start from the flow already in the output field (`OPTFLOW_USE_INITIAL_FLOW`): it is
    /// area-resampled to the coarsest level and scaled; the field must match the frame size.
    pub use_initial_flow: bool,
}

impl FarnebackParams {
    /// The paper's parameters (Habra et al., §IV-A): pyr_scale 0.5, levels 3, winsize 15,
    /// iterations 3, poly_n 5, poly_sigma 1.2, box window, no initial flow.
    pub const PAPER: FarnebackParams = FarnebackParams {
        pyr_scale: 0.5,
        levels: 3,
        winsize: 15,
        iterations: 3,
        poly_n: 5,
        poly_sigma: 1.2,
        window: Window::Box,
        use_initial_flow: false,
    };

    /// Checks every parameter; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), FlowError> {
        if !(self.pyr_scale > 0.0 && self.pyr_scale < 1.0) {
            return Err(invalid(
                "pyr_scale",
                self.pyr_scale,
                "must be in (0, 1) (each level is pyr_scale times the previous)",
            ));
        }
        if self.levels > 64 {
            return Err(invalid("levels", self.levels, "must be at most 64"));
        }
        if !(3..=255).contains(&self.winsize) {
            return Err(invalid(
                "winsize",
                self.winsize,
                "must be in 3 ..= 255 (OpenCV's box filter needs a window of at least 3)",
            ));
        }
        if !(1..=1000).contains(&self.iterations) {
            return Err(invalid(
                "iterations",
                self.iterations,
                "must be in 1 ..= 1000",
            ));
        }
        if !(1..=15).contains(&self.poly_n) {
            return Err(invalid(
                "poly_n",
                self.poly_n,
                "must be in 1 ..= 15 (typically 5 or 7)",
            ));
        }
        if !self.poly_sigma.is_finite() {
            return Err(invalid("poly_sigma", self.poly_sigma, "must be finite"));
        }
        PolyBasis::new(self.poly_n as usize, self.poly_sigma).map(|_| ())
    }
}

impl Default for FarnebackParams {
    /// [`FarnebackParams::PAPER`].
    fn default() -> Self {
        FarnebackParams::PAPER
    }
}
