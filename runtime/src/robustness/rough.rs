//! Walking on rough ground until the first failure (the mean first passage time of Byl and
//! Tedrake 2009), and walking a plant whose parameters differ from the controller's model.

use super::FixedPoint;
use crate::ground::{RoughGround, Terrain, TerrainError};
use crate::simulate::{Outcome, SimConfig, simulate_on};
use crate::{Controller, Robot};
use nalgebra::SVector;

/// How one walk on rough ground ended.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstPassage {
    /// The trial (its terrain is the trial's seed, see [`trial_seed`]).
    pub trial: usize,
    /// Steps completed before the failure (or all of them).
    pub steps: usize,
    /// How the failing step ended; `None` when the walk reached the step limit.
    pub failure: Option<Outcome>,
}

impl FirstPassage {
    /// The steps walked and whether the walk then fell: what [`estimate_passage`] needs.
    pub fn walked(&self) -> (usize, bool) {
        (self.steps, self.failure.is_some())
    }
}

/// The seed of trial `trial`'s terrain from the run's `seed` (SplitMix64 of both). Every
/// sigma uses the same seeds, so trial `k`'s terrain has the same shape at every sigma, only
/// scaled (common random numbers: the curve against sigma is not blurred by terrain luck).
pub fn trial_seed(seed: u64, trial: usize) -> u64 {
    let mut z = seed ^ (trial as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Walks from `start` over `terrain` for up to `max_steps` steps.
pub fn walk_until_failure<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    start: &(SVector<f64, N>, SVector<f64, N>),
    terrain: &dyn Terrain,
    max_steps: usize,
    simulation: &SimConfig,
) -> (usize, Option<Outcome>)
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let config = SimConfig { max_steps, duration: f64::INFINITY, ..*simulation };
    let walk = simulate_on(robot, controller, &start.0, &start.1, &config, terrain);
    match walk.outcome {
        Outcome::StepLimit { steps } => (steps, None),
        other => (walk.steps.len(), Some(other)),
    }
}

/// `trials` walks of up to `max_steps` steps on rough ground of standard deviation `sigma`
/// (m) from the fixed point's post-impact state; terrain `k` from [`trial_seed`]`(seed, k)`.
/// Shared among the cores; deterministic.
#[allow(clippy::too_many_arguments)]
pub fn first_passages<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    sigma: f64,
    trials: &[usize],
    seed: u64,
    max_steps: usize,
    simulation: &SimConfig,
) -> Result<Vec<FirstPassage>, TerrainError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    RoughGround::new(sigma, 0)?;
    Ok(crate::parallel::map_indices(trials.len(), |k| {
        let trial = trials[k];
        let terrain = RoughGround::new(sigma, trial_seed(seed, trial)).expect("sigma checked above");
        let (steps, failure) = walk_until_failure(robot, controller, &fixed_point.post_impact, &terrain, max_steps, simulation);
        FirstPassage { trial, steps, failure }
    }))
}

/// The mean first passage time estimated from walks that stop at a step limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassageEstimate {
    /// Walks.
    pub trials: usize,
    /// Walks that failed before the limit.
    pub failures: usize,
    /// The mean of the steps walked, each capped at the limit: the mean first passage time
    /// when every walk fails, a lower bound of it otherwise; it tends to the limit as the
    /// ground gets smooth.
    pub mean_steps: f64,
    /// Its 95 % confidence interval (normal approximation, `mean +- 1.96 s / sqrt(n)`).
    pub mean_interval: (f64, f64),
    /// Assuming a constant chance of failure per step (a metastable walker, Byl and Tedrake):
    /// the steps walked over the failures, the maximum-likelihood MFPT even when most walks
    /// reach the limit; infinite when none failed.
    pub memoryless: f64,
    /// Its exact 95 % interval (Garwood's for the Poisson count of failures); the upper end is
    /// infinite when none failed.
    pub memoryless_interval: (f64, f64),
}

/// Estimates the MFPT from walks of at most `max_steps` steps, each given as the steps it
/// walked and whether it then fell.
pub fn estimate_passage(walks: &[(usize, bool)], max_steps: usize) -> PassageEstimate {
    let n = walks.len().max(1) as f64;
    let capped: Vec<f64> = walks.iter().map(|&(steps, _)| steps.min(max_steps) as f64).collect();
    let mean = capped.iter().sum::<f64>() / n;
    let variance = if walks.len() > 1 { capped.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    let half = 1.96 * (variance / n).sqrt();
    let failures = walks.iter().filter(|(_, fell)| *fell).count();
    // Steps at risk: a failing walk also took the step it failed in.
    let exposure: f64 = walks.iter().map(|&(steps, fell)| steps as f64 + if fell { 1.0 } else { 0.0 }).sum();
    let (low, high) = poisson_interval(failures, 0.05);
    PassageEstimate {
        trials: walks.len(),
        failures,
        mean_steps: mean,
        mean_interval: (mean - half, mean + half),
        memoryless: if failures == 0 { f64::INFINITY } else { exposure / failures as f64 },
        memoryless_interval: (exposure / high, if low > 0.0 { exposure / low } else { f64::INFINITY }),
    }
}

/// `P(X <= k)` for `X ~ Poisson(mu)`, summed in logarithms.
fn poisson_cdf(k: usize, mu: f64) -> f64 {
    if mu <= 0.0 {
        return 1.0;
    }
    let mut log_term = -mu;
    let mut sum = log_term.exp();
    for j in 1..=k {
        log_term += mu.ln() - (j as f64).ln();
        sum += log_term.exp();
    }
    sum.min(1.0)
}

/// Garwood's exact two-sided `1 - alpha` interval for a Poisson mean with `k` events.
fn poisson_interval(k: usize, alpha: f64) -> (f64, f64) {
    let solve = |target: &dyn Fn(f64) -> bool| {
        // The smallest mu with `target(mu)`, for a `target` false below some mu and true above.
        let (mut lo, mut hi) = (0.0, 10.0 + 2.0 * k as f64 + 10.0 * (k as f64).sqrt());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if target(mid) { hi = mid } else { lo = mid }
        }
        0.5 * (lo + hi)
    };
    let low = if k == 0 { 0.0 } else { solve(&|mu| 1.0 - poisson_cdf(k - 1, mu) >= alpha / 2.0) };
    let high = solve(&|mu| poisson_cdf(k, mu) <= alpha / 2.0);
    (low, high)
}

/// How a walk of a plant with other parameters than the controller's ended.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantTrial {
    /// The plant's index.
    pub trial: usize,
    /// Steps completed.
    pub steps: usize,
    /// How it failed; `None` when it walked every step asked for.
    pub failure: Option<Outcome>,
    /// Whether its last two steps ended within the tolerance of each other (it settled on a
    /// period-one gait of its own).
    pub settled: bool,
}

/// A controller seen only through its torques, so that the plant's own dynamics turn them
/// into accelerations (a controller that solves the dynamics would solve its own model's).
pub struct TorquesOnly<'a, C>(pub &'a C);

impl<C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize> Controller<N, M, NE> for TorquesOnly<'_, C> {
    fn torque(&self, t: f64, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Result<SVector<f64, M>, crate::ControlError> {
        self.0.torque(t, q, dq)
    }

    fn torque_on<T: crate::Real>(
        &self,
        t: f64,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
    ) -> Option<Result<SVector<T, M>, crate::ControlError>> {
        self.0.torque_on(t, q, dq)
    }
}

/// Draws trial `trial`'s parameters: each value with `vary[i]` multiplied by a factor uniform
/// in `[1 - spread, 1 + spread]`, from the ChaCha8 stream `trial` of `seed`.
pub fn draw_parameters(nominal: &[f64], vary: &[bool], spread: f64, seed: u64, trial: usize) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(trial as u64);
    nominal.iter().zip(vary).map(|(&v, &varied)| if varied { v * (1.0 + rng.random_range(-spread..=spread)) } else { v }).collect()
}

/// Walks every plant in `plants` (the same robot with other parameters) for `steps` steps
/// from the nominal fixed point under `controller`, which keeps the nominal model. Shared
/// among the cores; deterministic.
pub fn plant_trials<R, C, const N: usize, const M: usize, const NE: usize>(
    plants: &[R],
    controller: &C,
    fixed_point: &FixedPoint<N>,
    steps: usize,
    tolerance: f64,
    simulation: &SimConfig,
) -> Vec<PlantTrial>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let torques = TorquesOnly(controller);
    crate::parallel::map_indices(plants.len(), |trial| {
        let plant = &plants[trial];
        let config = SimConfig { max_steps: steps, duration: f64::INFINITY, ..*simulation };
        let (q, dq) = &fixed_point.post_impact;
        let walk = crate::simulate::simulate(plant, &torques, q, dq, &config);
        let settled = match walk.steps.as_slice() {
            [.., a, b] => {
                let scale = 1.0 + (b.q_minus.norm_squared() + b.dq_minus.norm_squared()).sqrt();
                crate::simulate::distance_to_fixed_point(&a.q_minus, &a.dq_minus, &b.q_minus, &b.dq_minus) < tolerance * scale
            }
            _ => false,
        };
        let failure = match walk.outcome {
            Outcome::StepLimit { .. } => None,
            other => Some(other),
        };
        PlantTrial { trial, steps: walk.steps.len(), failure, settled }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garwood_intervals_match_the_tables() {
        // Ulm (1990) / Garwood (1936): k = 0 -> (0, 3.689), k = 1 -> (0.0253, 5.572),
        // k = 10 -> (4.795, 18.39).
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() < tol;
        let (l, h) = poisson_interval(0, 0.05);
        assert!(l == 0.0 && close(h, 3.689, 1e-3), "{l} {h}");
        let (l, h) = poisson_interval(1, 0.05);
        assert!(close(l, 0.0253, 1e-4) && close(h, 5.572, 1e-3), "{l} {h}");
        let (l, h) = poisson_interval(10, 0.05);
        assert!(close(l, 4.795, 1e-3) && close(h, 18.39, 1e-2), "{l} {h}");
    }

    #[test]
    fn trial_seeds_differ_and_draws_stay_in_the_spread() {
        assert_ne!(trial_seed(1, 0), trial_seed(1, 1));
        assert_ne!(trial_seed(1, 0), trial_seed(2, 0));
        let nominal = [1.0, 10.0, 9.81];
        let draws: Vec<Vec<f64>> = (0..200).map(|k| draw_parameters(&nominal, &[true, true, false], 0.05, 3, k)).collect();
        assert!(draws.iter().all(|d| (0.95..=1.05).contains(&d[0]) && (9.5..=10.5).contains(&d[1]) && d[2] == 9.81));
        assert_eq!(draws[17], draw_parameters(&nominal, &[true, true, false], 0.05, 3, 17));
        let mean = draws.iter().map(|d| d[0]).sum::<f64>() / 200.0;
        // Uniform on +-5 %: sd 2.9 %, of the mean 0.2 %.
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
    }
}
