//! 8-bit gray images: a borrowed view for the algorithms, an owned image, and PNG loading with
//! OpenCV's colour-to-gray conversion.

use std::path::Path;

use super::FlowError;

/// A borrowed 8-bit gray image: `height` rows of `width` pixels, row `y` starting at
/// `data[y * stride]`.
#[derive(Clone, Copy, Debug)]
pub struct GrayView<'a> {
    width: usize,
    height: usize,
    stride: usize,
    data: &'a [u8],
}

impl<'a> GrayView<'a> {
    /// A view of a tightly packed image (`stride == width`).
    pub fn new(width: usize, height: usize, data: &'a [u8]) -> Result<Self, FlowError> {
        Self::with_stride(width, height, width, data)
    }

    /// A view whose rows are `stride ≥ width` values apart (e.g. a crop of a larger image).
    pub fn with_stride(
        width: usize,
        height: usize,
        stride: usize,
        data: &'a [u8],
    ) -> Result<Self, FlowError> {
        if stride < width {
            return Err(super::error::invalid(
                "stride",
                stride,
                "must be at least the image width",
            ));
        }
        let expected = if height == 0 {
            0
        } else {
            stride * (height - 1) + width
        };
        if data.len() < expected {
            return Err(FlowError::BufferSize {
                what: "gray image",
                expected,
                actual: data.len(),
            });
        }
        Ok(GrayView {
            width,
            height,
            stride,
            data,
        })
    }

    /// Width (px).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (px).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Row `y` (`width` pixels). Panics if `y >= height` (an internal-use accessor).
    pub fn row(&self, y: usize) -> &'a [u8] {
        &self.data[y * self.stride..y * self.stride + self.width]
    }

    /// Pixel at (x, y), or `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<u8> {
        (x < self.width && y < self.height).then(|| self.data[y * self.stride + x])
    }
}

/// An owned, tightly packed 8-bit gray image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GrayImage {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// `width × height` pixels, row-major.
    pub data: Vec<u8>,
}

/// The most pixels an image file may hold to be loaded (about 4096 × 4096; a 4K UHD frame has
/// 8.3 million). Farnebäck's pyramids and matrices need about a hundred bytes a pixel.
pub const MAX_IMAGE_PIXELS: u64 = 16_777_216;

/// The longest side an image file may have to be loaded (px).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

impl GrayImage {
    /// A borrowed view of the whole image.
    pub fn view(&self) -> GrayView<'_> {
        GrayView {
            width: self.width,
            height: self.height,
            stride: self.width,
            data: &self.data,
        }
    }

    /// Decodes an image file (PNG, or GIF's first frame) and converts it to 8-bit gray the way
    /// `cv2.imread` + `cv2.cvtColor(…, COLOR_BGR2GRAY)` does (see [`rgb_to_gray`]); 16-bit
    /// samples are reduced to 8 bits by dropping the low byte, as `imread` does.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, FlowError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| FlowError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let decode_error = |e: image::ImageError| FlowError::ImageDecode {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let reader = || {
            image::ImageReader::new(std::io::Cursor::new(&bytes[..]))
                .with_guessed_format()
                .map_err(|e| decode_error(e.into()))
        };
        // The header's size first: a small file can claim a huge image.
        let (width, height) = reader()?.into_dimensions().map_err(decode_error)?;
        if width as u64 * height as u64 > MAX_IMAGE_PIXELS || width.max(height) > MAX_IMAGE_SIDE {
            return Err(FlowError::ImageTooLarge {
                path: path.to_path_buf(),
                width,
                height,
            });
        }
        let img = reader()?.decode().map_err(decode_error)?;
        Ok(Self::from_dynamic(&img))
    }

    /// Converts any decoded image to gray (see [`GrayImage::load`]).
    pub fn from_dynamic(img: &image::DynamicImage) -> Self {
        use image::DynamicImage as D;
        let (width, height) = (img.width() as usize, img.height() as usize);
        let data = match img {
            D::ImageLuma8(b) => b.as_raw().clone(),
            D::ImageLumaA8(b) => b.as_raw().chunks_exact(2).map(|p| p[0]).collect(),
            D::ImageRgb8(b) => b
                .as_raw()
                .chunks_exact(3)
                .map(|p| rgb_to_gray(p[0], p[1], p[2]))
                .collect(),
            D::ImageRgba8(b) => b
                .as_raw()
                .chunks_exact(4)
                .map(|p| rgb_to_gray(p[0], p[1], p[2]))
                .collect(),
            D::ImageLuma16(b) => b.as_raw().iter().map(|&v| (v >> 8) as u8).collect(),
            D::ImageLumaA16(b) => b
                .as_raw()
                .chunks_exact(2)
                .map(|p| (p[0] >> 8) as u8)
                .collect(),
            D::ImageRgb16(b) => b
                .as_raw()
                .chunks_exact(3)
                .map(|p| rgb_to_gray((p[0] >> 8) as u8, (p[1] >> 8) as u8, (p[2] >> 8) as u8))
                .collect(),
            D::ImageRgba16(b) => b
                .as_raw()
                .chunks_exact(4)
                .map(|p| rgb_to_gray((p[0] >> 8) as u8, (p[1] >> 8) as u8, (p[2] >> 8) as u8))
                .collect(),
            other => other
                .to_rgb8()
                .as_raw()
                .chunks_exact(3)
                .map(|p| rgb_to_gray(p[0], p[1], p[2]))
                .collect(),
        };
        GrayImage {
            width,
            height,
            data,
        }
    }
}

/// OpenCV's 8-bit RGB → gray: Y = 0.299 R + 0.587 G + 0.114 B in 15-bit fixed point
/// (coefficients 9798, 19235, 3735, which sum to 2¹⁵), rounded half up:
/// `(9798 R + 19235 G + 3735 B + 2¹⁴) >> 15`.
///
/// Bit-exact with `cv2.cvtColor` of OpenCV 5.1 (checked on 10⁶ random colours; the older
/// 14-bit coefficients 4899/9617/1868 differ in 0.26 % of them).
pub fn rgb_to_gray(r: u8, g: u8, b: u8) -> u8 {
    const R2Y: u32 = 9798;
    const G2Y: u32 = 19235;
    const B2Y: u32 = 3735;
    ((r as u32 * R2Y + g as u32 * G2Y + b as u32 * B2Y + (1 << 14)) >> 15) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_images_are_refused_from_their_header() {
        let dir = std::env::temp_dir().join(format!("gazestab-gray-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (w, h) in [(20_000, 20_000), (16_385, 2), (5000, 4000)] {
            let path = dir.join(format!("claims_{w}x{h}.png"));
            std::fs::write(&path, crate::synthetic::png_claiming(w, h)).unwrap();
            match GrayImage::load(&path) {
                Err(FlowError::ImageTooLarge { width, height, .. }) => {
                    assert_eq!((width, height), (w, h))
                }
                other => panic!("{w}×{h}: {other:?}"),
            }
            let message = GrayImage::load(&path).unwrap_err().to_string();
            assert!(message.contains(&format!("{w}×{h}")), "{message}");
        }
        // Within the limits, the same tiny file reaches the decoder, which finds its data short.
        let path = dir.join("claims_64x64.png");
        std::fs::write(&path, crate::synthetic::png_claiming(64, 64)).unwrap();
        assert!(matches!(
            GrayImage::load(&path),
            Err(FlowError::ImageDecode { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn gray_weights_match_opencv() {
        // Values printed by cv2.cvtColor(np.uint8([[[b, g, r]]]), cv2.COLOR_BGR2GRAY), OpenCV 5.1.
        assert_eq!(rgb_to_gray(255, 255, 255), 255);
        assert_eq!(rgb_to_gray(0, 0, 0), 0);
        assert_eq!(rgb_to_gray(255, 0, 0), 76);
        assert_eq!(rgb_to_gray(0, 255, 0), 150);
        assert_eq!(rgb_to_gray(0, 0, 255), 29);
        assert_eq!(rgb_to_gray(10, 200, 30), 124);
        assert_eq!(rgb_to_gray(123, 45, 67), 71);
        // Colours where the 14-bit formula is off by one.
        assert_eq!(rgb_to_gray(138, 167, 72), 148);
        assert_eq!(rgb_to_gray(48, 17, 212), 48);
        assert_eq!(rgb_to_gray(125, 233, 161), 193);
        assert_eq!(rgb_to_gray(6, 254, 58), 158);
    }

    #[test]
    fn view_checks_buffer() {
        let buf = [0u8; 10];
        assert!(GrayView::new(5, 2, &buf).is_ok());
        assert!(matches!(
            GrayView::new(5, 3, &buf),
            Err(FlowError::BufferSize { .. })
        ));
        assert!(GrayView::with_stride(4, 2, 3, &buf).is_err());
        let v = GrayView::with_stride(2, 2, 5, &buf).unwrap();
        assert_eq!(v.row(1).len(), 2);
        assert_eq!(v.get(2, 0), None);
    }

    #[test]
    fn load_reports_missing_file_by_name() {
        let e = GrayImage::load("/nonexistent/x.png").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.png"));
    }
}
