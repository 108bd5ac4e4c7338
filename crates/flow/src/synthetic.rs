//! Synthetic frames for tests, examples and benchmarks of the flow: a smooth sinusoidal
//! texture that can be shifted by sub-pixel amounts, OpenCV-style 2× bilinear enlargement, and
//! the frame pair the flow benchmarks use.

use std::path::Path;

use super::GrayImage;

/// `128 + 80·(sin(a·u)·cos(b·v) + ½·sin(c·(u + 2v)))` rounded to 8 bits, with
/// `(u, v) = (x − dx, y − dy)`: the texture moved by `(dx, dy)` px (so the flow from the
/// unshifted image to this one is `(dx, dy)`). `freq` is `[a, b, c]` in rad/px.
pub fn sine_texture(width: usize, height: usize, dx: f64, dy: f64, freq: [f64; 3]) -> GrayImage {
    let [a, b, c] = freq;
    let data = (0..height)
        .flat_map(|y| {
            (0..width).map(move |x| {
                let (u, v) = (x as f64 - dx, y as f64 - dy);
                let s = (u * a).sin() * (v * b).cos() + 0.5 * ((u + 2.0 * v) * c).sin();
                (128.0 + 80.0 * s).round() as u8
            })
        })
        .collect();
    GrayImage {
        width,
        height,
        data,
    }
}

/// 2× enlargement by bilinear interpolation at OpenCV's sample positions (x + ½)/2 − ½,
/// edges clamped.
pub fn enlarge2(img: &GrayImage) -> GrayImage {
    let (w, h) = (img.width * 2, img.height * 2);
    let at = |x: i64, y: i64| {
        let x = x.clamp(0, img.width as i64 - 1) as usize;
        let y = y.clamp(0, img.height as i64 - 1) as usize;
        img.data[y * img.width + x] as f64
    };
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = ((x as f64 + 0.5) / 2.0 - 0.5, (y as f64 + 0.5) / 2.0 - 0.5);
            let (x0, y0) = (fx.floor(), fy.floor());
            let (ax, ay) = (fx - x0, fy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let v = (1.0 - ay) * ((1.0 - ax) * at(x0, y0) + ax * at(x0 + 1, y0))
                + ay * ((1.0 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
            data.push(v.round() as u8);
        }
    }
    GrayImage {
        width: w,
        height: h,
        data,
    }
}

/// The frame pair of the flow benchmarks at 320×240 (`large == false`) or 640×480: the
/// reference `trans` pair from `reference_dir` (`trans_320x240_f{0,1}.png`), enlarged 2× for
/// 640×480; a texture shifted by (1.7, −0.8) px when the reference data is absent.
pub fn benchmark_pair(reference_dir: &Path, large: bool) -> (GrayImage, GrayImage) {
    let load = |i: u32| GrayImage::load(reference_dir.join(format!("trans_320x240_f{i}.png")));
    let (a, b) = match (load(0), load(1)) {
        (Ok(a), Ok(b)) => (a, b),
        _ => {
            let f = [0.21, 0.17, 0.07];
            (
                sine_texture(320, 240, 0.0, 0.0, f),
                sine_texture(320, 240, 1.7, -0.8, f),
            )
        }
    };
    if large {
        (enlarge2(&a), enlarge2(&b))
    } else {
        (a, b)
    }
}

/// A deterministic pseudo-random sequence in [−1, 1) (a 64-bit LCG), for the kernels' tests.
/// A PNG file that claims `width × height` 8-bit gray pixels: signature, IHDR, one tiny
/// IDAT and IEND, with correct CRCs (a few dozen bytes whatever the size it claims).
pub fn png_claiming(width: u32, height: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let body: Vec<u8> = kind.iter().chain(data).copied().collect();
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = width.to_be_bytes().to_vec();
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]); // 8-bit gray, deflate, no filter, no interlace
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(b"IEND", &[]);
    out
}

#[cfg(test)]
pub(crate) fn noise(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// Whether two fields hold the same values bit for bit (NaN payloads and signed zeros
/// included), for the tests that compare builds and code paths.
#[cfg(test)]
pub(crate) fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enlargement_keeps_a_constant_and_doubles_the_size() {
        let img = GrayImage {
            width: 4,
            height: 3,
            data: vec![77; 12],
        };
        let big = enlarge2(&img);
        assert_eq!((big.width, big.height), (8, 6));
        assert!(big.data.iter().all(|&v| v == 77));
        let t = sine_texture(40, 30, 0.0, 0.0, [0.3, 0.2, 0.1]);
        assert_eq!(t.data.len(), 1200);
        assert!(t.data.iter().any(|&v| v < 100) && t.data.iter().any(|&v| v > 156));
    }
}
