//! The height of each foothold: level ground, given step heights, or seeded rough ground.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The height `h_k` (m, along the ground's normal) at which the swing foot of step `k` lands,
/// relative to the stance foot of that step: positive is a step up, negative a step down.
/// Step `0` ends at the first impact. Only the landing height counts: the foot does not meet
/// the edge of a step on its way (as in Byl and Tedrake's rough-terrain walkers).
pub trait Terrain: Sync {
    /// `h_k` for step `k`.
    fn step_height(&self, step: usize) -> f64;
}

/// Level ground: `h_k = 0`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FlatGround;

impl Terrain for FlatGround {
    fn step_height(&self, _step: usize) -> f64 {
        0.0
    }
}

/// Why a terrain was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// A step height that is not a finite number.
    #[error("step height {index} is not a finite number ({value})")]
    NonFiniteHeight {
        /// Which step.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A negative or non-finite spread.
    #[error("the terrain's standard deviation must be a finite number >= 0, got {0}")]
    BadSigma(f64),
}

/// The heights of the first steps as listed; level ground after them.
#[derive(Debug, Clone, PartialEq)]
pub struct StepHeights(Vec<f64>);

impl StepHeights {
    /// The terrain with these step heights (m).
    pub fn new(heights: Vec<f64>) -> Result<Self, TerrainError> {
        match heights.iter().position(|h| !h.is_finite()) {
            Some(index) => Err(TerrainError::NonFiniteHeight { index, value: heights[index] }),
            None => Ok(Self(heights)),
        }
    }

    /// The listed heights.
    pub fn heights(&self) -> &[f64] {
        &self.0
    }
}

impl Terrain for StepHeights {
    fn step_height(&self, step: usize) -> f64 {
        self.0.get(step).copied().unwrap_or(0.0)
    }
}

/// Independent step heights `h_k ~ N(0, sigma^2)`, reproducible from the seed.
///
/// Each step's height comes from its own ChaCha8 stream (stream `k` of the seed), so `h_k`
/// does not depend on which steps were asked for before, in which order or on which thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoughGround {
    sigma: f64,
    seed: u64,
}

impl RoughGround {
    /// Heights with standard deviation `sigma` (m) from `seed`.
    pub fn new(sigma: f64, seed: u64) -> Result<Self, TerrainError> {
        if !(sigma >= 0.0 && sigma.is_finite()) {
            return Err(TerrainError::BadSigma(sigma));
        }
        Ok(Self { sigma, seed })
    }

    /// The standard deviation (m).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }
}

impl Terrain for RoughGround {
    fn step_height(&self, step: usize) -> f64 {
        if self.sigma == 0.0 {
            return 0.0;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(step as u64);
        // Draw through the stream so that its first word is not correlated across seeds.
        let _ = rng.next_u32();
        let z: f64 = StandardNormal.sample(&mut rng);
        self.sigma * z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rough_ground_is_reproducible_and_has_the_asked_spread() {
        let ground = RoughGround::new(0.01, 7).expect("valid");
        let heights: Vec<f64> = (0..4000).map(|k| ground.step_height(k)).collect();
        // The same step gives the same height whatever was asked before.
        assert_eq!(ground.step_height(1234), heights[1234]);
        let mean = heights.iter().sum::<f64>() / heights.len() as f64;
        let sd = (heights.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / (heights.len() - 1) as f64).sqrt();
        // Sampling error of the mean is sigma / sqrt(4000) = 1.6e-4; of the sd about 1.1e-4.
        assert!(mean.abs() < 8e-4, "mean {mean}");
        assert!((sd - 0.01).abs() < 6e-4, "sd {sd}");
        let other = RoughGround::new(0.01, 8).expect("valid");
        assert_ne!(other.step_height(0), heights[0]);
        assert!(RoughGround::new(-0.01, 1).is_err());
        assert!(StepHeights::new(vec![0.0, f64::NAN]).is_err());
        assert_eq!(StepHeights::new(vec![0.02]).expect("valid").step_height(5), 0.0);
    }
}
