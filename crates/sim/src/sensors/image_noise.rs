//! Camera read noise on rendered frames (ours; `[sensors.camera] noise_std`, off by default).
//!
//! The renderer draws noise-free frames: a patch of uniform colour is exactly uniform. A real
//! sensor adds read and shot noise of about 0.5–2 grey levels (8-bit) at indoor exposures.
//! Without it, Farnebäck flow (ours and OpenCV's alike) is unstable wherever a uniform patch
//! is wider than its averaging window (`winsize` plus the polynomial's support): the local
//! normal equations are singular there and OpenCV's regularisation `1/(det + 10⁻³)` turns
//! rounding residue into flow of tens to thousands of pixels. The kitchen's chessboard squares
//! are ≈ 19 px wide at the default 1.957 m; with the TV at 1 m (≈ 37 px) a still robot's eq. 9
//! reads ≈ 190 deg/s. Noise of one or two grey levels gives those windows the texture a real
//! image has and brings that to 6.4 or 2.9 deg/s (1.5 with the geometric camera); smaller squares
//! (`[scene] chessboard_square_m`) cure it.
//!
//! Each pixel gets `round(p + σ·n)`, clamped to 0–255, with `n` standard normal: drawn from a
//! table of [`TABLE_SIZE`] normal quantiles, indexed by a seeded generator, 16 bits a pixel
//! (a frame of 640×480 costs ≈ 0.5 ms; the tails are cut at ±4.5σ). The generator is the
//! scenario's seed on its own stream, so runs are reproducible and the noise is independent
//! of the gyro's.

use gazestab_core::rng::Rng;

/// Entries of the normal-quantile table (a power of two, indexed by 16 random bits).
pub const TABLE_SIZE: usize = 1 << 16;

/// Largest `noise_std` accepted (grey levels): a quarter of the 8-bit range.
pub const MAX_NOISE_STD: f64 = 64.0;

/// The random stream of the image noise (see [`Rng::fork`]).
const STREAM: u64 = 0x1a6e;

/// Additive Gaussian noise for 8-bit frames.
#[derive(Debug, Clone)]
pub struct ImageNoise {
    std: f32,
    rng: Rng,
    table: Vec<f32>,
}

impl ImageNoise {
    /// Noise of `std` grey levels seeded by `seed`; `None` when `std` is 0 (or not a positive
    /// finite number: [`super::CameraParams::check`] rejects those first).
    pub fn new(std: f64, seed: u64) -> Option<ImageNoise> {
        if !(std.is_finite() && std > 0.0) {
            return None;
        }
        let table = (0..TABLE_SIZE)
            .map(|i| normal_quantile((i as f64 + 0.5) / TABLE_SIZE as f64) as f32)
            .collect();
        Some(ImageNoise {
            std: std.min(MAX_NOISE_STD) as f32,
            rng: Rng::fork(seed, STREAM),
            table,
        })
    }

    /// The standard deviation (grey levels).
    pub fn std(&self) -> f64 {
        f64::from(self.std)
    }

    /// Adds the noise to `frame` in place.
    pub fn apply(&mut self, frame: &mut [u8]) {
        let mut chunks = frame.chunks_exact_mut(4);
        for c in &mut chunks {
            let mut bits = self.rng.next_u64();
            for p in c {
                *p = self.noisy(*p, bits as u16);
                bits >>= 16;
            }
        }
        let mut bits = self.rng.next_u64();
        for p in chunks.into_remainder() {
            *p = self.noisy(*p, bits as u16);
            bits >>= 16;
        }
    }

    fn noisy(&self, p: u8, index: u16) -> u8 {
        let v = f32::from(p) + self.std * self.table[usize::from(index)];
        v.round().clamp(0.0, 255.0) as u8
    }
}

/// The standard normal quantile at `p` in (0, 1) (Acklam's rational approximation, relative
/// error below 1.2·10⁻⁹).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    const LOW: f64 = 0.02425;
    if p < LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_those_of_the_normal_distribution() {
        assert!(normal_quantile(0.5).abs() < 1e-12);
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((normal_quantile(0.001) + 3.090_232_306_167_813).abs() < 1e-8);
        assert!((normal_quantile(0.9) + normal_quantile(0.1)).abs() < 1e-12);
    }

    #[test]
    fn the_noise_has_its_standard_deviation_and_is_reproducible() {
        let frame = vec![128u8; 640 * 480 + 3]; // and a remainder of 3 pixels
        let mut a = frame.clone();
        let mut noise = ImageNoise::new(2.0, 7).unwrap();
        noise.apply(&mut a);
        let n = a.len() as f64;
        let mean = a.iter().map(|&p| f64::from(p)).sum::<f64>() / n;
        let var = a
            .iter()
            .map(|&p| (f64::from(p) - mean).powi(2))
            .sum::<f64>()
            / n;
        // Rounding adds 1/12 grey level² of variance.
        assert!((mean - 128.0).abs() < 0.01, "{mean}");
        assert!((var - (4.0 + 1.0 / 12.0)).abs() < 0.05, "{var}");
        assert!(a[a.len() - 3..].iter().any(|&p| p != 128));
        // The same seed gives the same frames; the next frame differs.
        let mut b = frame.clone();
        ImageNoise::new(2.0, 7).unwrap().apply(&mut b);
        assert_eq!(a, b);
        let mut c = frame.clone();
        noise.apply(&mut c);
        assert_ne!(a, c);
    }

    #[test]
    fn no_noise_is_none_and_the_range_is_clamped() {
        assert!(ImageNoise::new(0.0, 1).is_none());
        assert!(ImageNoise::new(f64::NAN, 1).is_none());
        let mut f = vec![0u8, 255, 0, 255, 0, 255];
        ImageNoise::new(30.0, 3).unwrap().apply(&mut f);
        assert_eq!(f.len(), 6); // clamped, never wrapped: no panic in debug either
    }
}
