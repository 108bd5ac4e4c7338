//! A dense 2-D flow field.

use super::FlowError;

/// A dense flow field: for every pixel the displacement (u, v) in px/frame, with OpenCV's
/// convention `prev(y, x) ≈ next(y + v, x + u)` (u positive = the scene moved right, v positive =
/// it moved down).
///
/// Stored row-major and interleaved: pixel (x, y) is `data[2 (y·width + x)]` (u) and
/// `data[2 (y·width + x) + 1]` (v), exactly the layout of OpenCV's `CV_32FC2` and of the
/// Middlebury `.flo` body.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FlowField {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl FlowField {
    /// A zero field of the given size.
    pub fn new(width: usize, height: usize) -> Self {
        FlowField {
            width,
            height,
            data: vec![0.0; 2 * width * height],
        }
    }

    /// Wraps interleaved (u, v) data; its length must be `2 × width × height`.
    pub fn from_data(width: usize, height: usize, data: Vec<f32>) -> Result<Self, FlowError> {
        let expected = 2 * width * height;
        if data.len() != expected {
            return Err(FlowError::BufferSize {
                what: "flow field",
                expected,
                actual: data.len(),
            });
        }
        Ok(FlowField {
            width,
            height,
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

    /// Interleaved (u, v) values, row-major.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Mutable interleaved (u, v) values, row-major.
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// The flow (u, v) at pixel (x, y), or `None` outside the field.
    pub fn get(&self, x: usize, y: usize) -> Option<[f32; 2]> {
        (x < self.width && y < self.height).then(|| {
            let i = 2 * (y * self.width + x);
            [self.data[i], self.data[i + 1]]
        })
    }

    /// Changes the size, keeping the allocation when it is large enough; the contents are then
    /// unspecified (zero for new values).
    pub fn resize(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.data.resize(2 * width * height, 0.0);
    }

    /// Mean (u, v) over the whole field (px/frame); zero for an empty field.
    pub fn mean(&self) -> [f64; 2] {
        let n = (self.width * self.height).max(1) as f64;
        let (su, sv) = self
            .data
            .chunks_exact(2)
            .fold((0.0f64, 0.0f64), |(a, b), p| {
                (a + p[0] as f64, b + p[1] as f64)
            });
        [su / n, sv / n]
    }

    /// Gives back the interleaved data.
    pub fn into_data(self) -> Vec<f32> {
        self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_and_mean() {
        let f = FlowField::from_data(2, 1, vec![1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(f.get(1, 0), Some([3.0, 4.0]));
        assert_eq!(f.get(2, 0), None);
        assert_eq!(f.mean(), [2.0, 3.0]);
        assert!(FlowField::from_data(2, 2, vec![0.0; 3]).is_err());
    }
}
