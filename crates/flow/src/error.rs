//! The error type of the optical-flow module.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong in [`crate`]: bad images, bad parameters, bad files.
///
/// Every variant names the problem (and the file, where one is involved) so that the message
/// printed once at the top of a program is enough to act on.
#[derive(Debug)]
pub enum FlowError {
    /// An image is smaller than the algorithm's minimum side (32 px for Farnebäck).
    ImageTooSmall {
        /// Image width (px).
        width: usize,
        /// Image height (px).
        height: usize,
        /// Smallest accepted side (px).
        min_side: usize,
    },
    /// The two frames of a pair do not have the same size.
    SizeMismatch {
        /// Size of the first frame (width, height).
        prev: (usize, usize),
        /// Size of the second frame (width, height).
        next: (usize, usize),
    },
    /// A pixel buffer does not hold `stride × (height − 1) + width` values.
    BufferSize {
        /// What the buffer is (e.g. "gray image", "flow field").
        what: &'static str,
        /// Number of values needed.
        expected: usize,
        /// Number of values given.
        actual: usize,
    },
    /// A parameter is out of its valid range.
    InvalidParameter {
        /// Parameter name as the user knows it (e.g. `pyr_scale`).
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What is required instead.
        requirement: &'static str,
    },
    /// `use_initial_flow` is set but the given flow field does not match the frames.
    InitialFlowSize {
        /// Frame size (width, height).
        expected: (usize, usize),
        /// Size of the flow field given (width, height).
        found: (usize, usize),
    },
    /// Reading or writing a file failed at the operating-system level.
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A `.flo` file does not start with the Middlebury magic number 202021.25.
    FloBadMagic {
        /// The file.
        path: PathBuf,
        /// The first four bytes, read as a little-endian f32.
        found: f32,
    },
    /// A `.flo` file ends before its header or its data is complete.
    FloTruncated {
        /// The file.
        path: PathBuf,
        /// Bytes the header promises.
        expected_bytes: u64,
        /// Bytes present.
        found_bytes: u64,
    },
    /// A `.flo` header gives a width or height that is not positive or implausibly large.
    FloAbsurdSize {
        /// The file.
        path: PathBuf,
        /// Width in the header.
        width: i64,
        /// Height in the header.
        height: i64,
    },
    /// A `.flo` file has bytes after the flow data.
    FloTrailingData {
        /// The file.
        path: PathBuf,
        /// Number of extra bytes.
        extra_bytes: u64,
    },
    /// An image file holds more pixels than [`crate::MAX_IMAGE_PIXELS`] (checked from its
    /// header, before any pixel is decoded).
    ImageTooLarge {
        /// The file.
        path: PathBuf,
        /// Width in the file's header (px).
        width: u32,
        /// Height in the file's header (px).
        height: u32,
    },
    /// An image file could not be decoded.
    ImageDecode {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
}

impl fmt::Display for FlowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FlowError::ImageTooSmall {
                width,
                height,
                min_side,
            } => write!(
                f,
                "image is {width}×{height} px; optical flow needs at least {min_side}×{min_side} px"
            ),
            FlowError::SizeMismatch { prev, next } => write!(
                f,
                "frames differ in size: first is {}×{} px, second is {}×{} px",
                prev.0, prev.1, next.0, next.1
            ),
            FlowError::BufferSize {
                what,
                expected,
                actual,
            } => write!(
                f,
                "{what} buffer holds {actual} values but {expected} are needed"
            ),
            FlowError::InvalidParameter {
                name,
                value,
                requirement,
            } => write!(f, "invalid {name} = {value}: {requirement}"),
            FlowError::InitialFlowSize { expected, found } => write!(
                f,
                "initial flow is {}×{} but the frames are {}×{} (use_initial_flow needs the same size)",
                found.0, found.1, expected.0, expected.1
            ),
            FlowError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            FlowError::FloBadMagic { path, found } => write!(
                f,
                "{}: not a Middlebury .flo file (magic number is {found}, expected 202021.25)",
                path.display()
            ),
            FlowError::FloTruncated {
                path,
                expected_bytes,
                found_bytes,
            } => write!(
                f,
                "{}: truncated .flo file ({found_bytes} bytes, the header needs {expected_bytes})",
                path.display()
            ),
            FlowError::FloAbsurdSize {
                path,
                width,
                height,
            } => write!(
                f,
                "{}: .flo header gives an absurd size {width}×{height}",
                path.display()
            ),
            FlowError::FloTrailingData { path, extra_bytes } => write!(
                f,
                "{}: {extra_bytes} unexpected bytes after the .flo data",
                path.display()
            ),
            FlowError::ImageTooLarge {
                path,
                width,
                height,
            } => write!(
                f,
                "{}: image is {width}×{height} px ({:.1} Mpx); at most {} Mpx (e.g. {}×{}) are accepted",
                path.display(),
                *width as f64 * *height as f64 / 1e6,
                crate::MAX_IMAGE_PIXELS / 1_000_000,
                crate::MAX_IMAGE_SIDE,
                crate::MAX_IMAGE_PIXELS / crate::MAX_IMAGE_SIDE as u64,
            ),
            FlowError::ImageDecode { path, message } => {
                write!(f, "{}: cannot decode image: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for FlowError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            FlowError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Shorthand for an [`FlowError::InvalidParameter`].
pub(crate) fn invalid(
    name: &'static str,
    value: impl fmt::Display,
    requirement: &'static str,
) -> FlowError {
    FlowError::InvalidParameter {
        name,
        value: value.to_string(),
        requirement,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_and_the_problem() {
        let e = FlowError::FloBadMagic {
            path: "a/b.flo".into(),
            found: 1.0,
        };
        let s = e.to_string();
        assert!(s.contains("a/b.flo") && s.contains("magic"), "{s}");
        let e = invalid("pyr_scale", 1.5, "must be in (0, 1)");
        assert_eq!(e.to_string(), "invalid pyr_scale = 1.5: must be in (0, 1)");
    }
}
