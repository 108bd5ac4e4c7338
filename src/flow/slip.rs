//! Retinal slip (placeholder, replaced below).
pub struct SlipConfig;
pub struct SlipEstimate;
pub struct SlipEstimator;
