//! Seeded Gaussian sensor noise without a crate: the SplitMix64 generator of Steele, Lea and
//! Flood (*Fast splittable pseudorandom number generators*, OOPSLA 2014; the seeding generator
//! of xoshiro) gives 64-bit words, the top 53 bits of a word give a uniform number in (0, 1],
//! and the Box-Muller transform turns two uniforms into two independent standard normals (the
//! second is kept for the next draw). The same seed gives the same sequence on every platform.

/// Golden-ratio increment of SplitMix64.
const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// A seeded source of standard normal numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianNoise {
    state: u64,
    spare: Option<f64>,
}

impl GaussianNoise {
    /// A generator whose sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    /// The next 64-bit word of SplitMix64.
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniform number in (0, 1] (never 0, so that its logarithm is finite).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// The next standard normal number (mean 0, standard deviation 1).
    pub fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let radius = (-2.0 * self.uniform().ln()).sqrt();
        let angle = std::f64::consts::TAU * self.uniform();
        self.spare = Some(radius * angle.sin());
        radius * angle.cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // First outputs of the reference C implementation for seed 1234567.
        let mut g = GaussianNoise::new(1234567);
        assert_eq!(g.next_u64(), 6457827717110365317);
        assert_eq!(g.next_u64(), 3203168211198807973);
        assert_eq!(g.next_u64(), 9817491932198370423);
    }

    #[test]
    fn normals_have_zero_mean_and_unit_variance() {
        let mut g = GaussianNoise::new(42);
        let n = 200_000;
        let (mut sum, mut sum2, mut beyond_3) = (0.0, 0.0, 0);
        for _ in 0..n {
            let z = g.standard_normal();
            sum += z;
            sum2 += z * z;
            beyond_3 += usize::from(z.abs() > 3.0);
        }
        let mean = sum / n as f64;
        let var = sum2 / n as f64 - mean * mean;
        // Standard error of the mean 1/sqrt(n) = 0.0022; of the variance sqrt(2/n) = 0.0032.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "variance {var}");
        // P(|z| > 3) = 0.0027 for a normal: 540 expected.
        assert!((400..700).contains(&beyond_3), "{beyond_3} beyond 3 sigma");
    }
}
