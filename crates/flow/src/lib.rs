//! Dense optical flow and the quantities built on it: Farnebäck's algorithm matching OpenCV
//! ([`Farneback`]), Middlebury `.flo` files ([`read_flo`], [`write_flo`]), gray images from PNG
//! ([`GrayImage`]), the retinal slip the OKR needs ([`SlipEstimator`]) and the paper's
//! stabilization index (eq. 9, [`stabilization_index`], [`StabilizationIndex`]).
//!
//! Conventions: flow is in px/frame with OpenCV's sign, `prev(y, x) ≈ next(y + v, x + u)`:
//! u > 0 means the scene moved right in the image, v > 0 that it moved down.

mod bands;
mod error;
mod farneback;
mod field;
mod flo;
mod gray;
mod index;
mod matrices;
mod poly_exp;
mod pyramid;
mod region;
pub(crate) mod simd;
mod slip;
mod solver;
pub mod synthetic;
mod team;
mod window;

pub use error::FlowError;
pub use farneback::{Farneback, FarnebackParams, Window};
pub use field::FlowField;
pub use flo::{encode_flo, parse_flo, read_flo, write_flo, FLO_MAGIC, FLO_MAX_SIDE};
pub use gray::{rgb_to_gray, GrayImage, GrayView, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
pub use index::{
    central_window, rms_central, rms_whole, stabilization_index, stabilization_index_of_window,
    StabilizationIndex,
};
pub use region::Region;
pub use simd::level_name as simd_level;
pub use slip::{SlipConfig, SlipEstimate, SlipEstimator};
