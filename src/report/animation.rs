//! Animated GIFs of the evaluation camera: None beside Reafference (the paper's video).

use crate::experiment::FrameRecorder;
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, Rgba, RgbaImage};
use std::path::Path;

/// Writes `left` and `right` side by side (a 4-px white gap), one frame per recorded frame,
/// at `fps` frames per second.
pub fn side_by_side_gif(
    path: &Path,
    left: &FrameRecorder,
    right: &FrameRecorder,
    fps: u32,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: cannot write GIF: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| err(&e))?;
    let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    enc.set_repeat(Repeat::Infinite).map_err(|e| err(&e))?;
    let gap = 4u32;
    for (a, b) in left.frames.iter().zip(&right.frames) {
        let (w, h) = (a.1 as u32, a.2 as u32);
        if (b.1 as u32, b.2 as u32) != (w, h) {
            return Err(err(&"frames of different sizes"));
        }
        let mut img = RgbaImage::from_pixel(2 * w + gap, h, Rgba([255, 255, 255, 255]));
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let (p, q) = (a.3[i], b.3[i]);
                img.put_pixel(x, y, Rgba([p, p, p, 255]));
                img.put_pixel(w + gap + x, y, Rgba([q, q, q, 255]));
            }
        }
        let frame = Frame::from_parts(img, 0, 0, Delay::from_numer_denom_ms(1000, fps.max(1)));
        enc.encode_frame(frame).map_err(|e| err(&e))?;
    }
    Ok(())
}
