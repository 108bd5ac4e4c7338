//! Debug helpers: write images as PNG files.

use std::path::Path;

use super::RenderError;

/// Writes an 8-bit gray, row-major `width × height` image as a PNG file.
///
/// # Errors
/// [`RenderError::BufferSize`] if `gray.len() != width × height`,
/// [`RenderError::Image`] if encoding or writing fails.
pub fn save_gray_png(
    path: &Path,
    width: usize,
    height: usize,
    gray: &[u8],
) -> Result<(), RenderError> {
    if gray.len() != width * height {
        return Err(RenderError::BufferSize {
            expected: width * height,
            got: gray.len(),
        });
    }
    let (w, h) = (
        u32::try_from(width).map_err(|_| RenderError::Image("width too large".into()))?,
        u32::try_from(height).map_err(|_| RenderError::Image("height too large".into()))?,
    );
    image::save_buffer(path, gray, w, h, image::ExtendedColorType::L8)
        .map_err(|e| RenderError::Image(e.to_string()))
}

/// Writes a flow field (interleaved `(u, v)`, px) as a gray PNG of its
/// magnitude, `scale` gray levels per pixel of flow; invalid pixels
/// (`valid[i] == 0`) are black.
///
/// # Errors
/// As [`save_gray_png`].
pub fn save_flow_magnitude_png(
    path: &Path,
    width: usize,
    height: usize,
    flow: &[f32],
    valid: &[u8],
    scale: f32,
) -> Result<(), RenderError> {
    if flow.len() != 2 * width * height || valid.len() != width * height {
        return Err(RenderError::BufferSize {
            expected: 2 * width * height,
            got: flow.len(),
        });
    }
    let img: Vec<u8> = flow
        .chunks_exact(2)
        .zip(valid)
        .map(|(f, &ok)| {
            if ok == 0 {
                0
            } else {
                (f[0].hypot(f[1]) * scale).clamp(1.0, 255.0) as u8
            }
        })
        .collect();
    save_gray_png(path, width, height, &img)
}
