//! Passive gaits followed in the slope: a secant predictor, Newton as the corrector, step
//! halving where the corrector fails or strays, bifurcations located by bisection, and the
//! switch to the doubled period at each period doubling.

use super::{PassiveConfig, PassiveError, PassiveGait, passive_gait};
use crate::Robot;
use crate::ground::OnSlope;
use nalgebra::{DMatrix, DVector};

/// Settings of the continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationConfig {
    /// The step map and Newton's method.
    pub passive: PassiveConfig,
    /// Branches of period up to this many steps are followed (1, 2, 4, 8 by default).
    pub max_period: usize,
    /// Bifurcation slopes are located to this width (rad).
    pub locate_tolerance: f64,
    /// A step of the slope grid is halved at most until it is this fraction of the grid step;
    /// then the branch ends.
    pub min_step_fraction: f64,
    /// The corrector may move the predicted state by at most this fraction of the predictor's
    /// own move (plus `1e-6`): farther means it found another branch, and the step is halved.
    pub max_correction: f64,
}

impl Default for ContinuationConfig {
    fn default() -> Self {
        Self {
            passive: PassiveConfig::default(),
            max_period: 8,
            locate_tolerance: 1e-5,
            min_step_fraction: 1.0 / 64.0,
            max_correction: 0.5,
        }
    }
}

/// How far (relative to `1 + |x|`) the first, secant-less step of a branch may move the state.
const FIRST_STEP_MOVE: f64 = 0.05;

/// A gait of the branch at one slope.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint<const N: usize> {
    /// The slope (rad).
    pub slope: f64,
    /// The gait there.
    pub gait: PassiveGait<N>,
}

/// A branch of gaits of one period, at the slopes of the grid it reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch<const N: usize> {
    /// Its period in steps.
    pub period_steps: usize,
    /// Its gaits, in the order of the sweep.
    pub points: Vec<BranchPoint<N>>,
    /// Why it stopped before the end of the range, if it did.
    pub ended: Option<String>,
}

/// How an orbit loses (or gains) stability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BifurcationKind {
    /// A real eigenvalue crosses -1: the gait of twice the period is born.
    PeriodDoubling,
    /// A real eigenvalue crosses +1.
    Fold,
    /// A complex pair crosses the unit circle.
    NeimarkSacker,
}

impl BifurcationKind {
    /// A short machine-readable name.
    pub fn name(self) -> &'static str {
        match self {
            Self::PeriodDoubling => "period_doubling",
            Self::Fold => "fold",
            Self::NeimarkSacker => "neimark_sacker",
        }
    }
}

/// Where an eigenvalue crossed the unit circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bifurcation {
    /// What crossed.
    pub kind: BifurcationKind,
    /// The slope, the middle of the final bracket (rad).
    pub slope: f64,
    /// The bracket `[stable side, unstable side]` it lies in.
    pub bracket: (f64, f64),
    /// The period of the branch it is on (steps).
    pub period_steps: usize,
    /// The crossing eigenvalue at the unstable end of the bracket.
    pub eigenvalue: (f64, f64),
}

/// Every branch followed, and the bifurcations found on them.
#[derive(Debug, Clone, PartialEq)]
pub struct Continuation<const N: usize> {
    /// The period-1 branch first, then each doubled branch as it was switched to.
    pub branches: Vec<Branch<N>>,
    /// The bifurcations, in the order found.
    pub bifurcations: Vec<Bifurcation>,
    /// Period doublings whose new branch could not be found, with the reason.
    pub failed_switches: Vec<FailedSwitch>,
}

/// A period doubling whose doubled branch was not found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FailedSwitch {
    /// The period-p gait just past the bifurcation was not found.
    #[error("the period-{period_steps} gait at slope {slope:.6} rad past the doubling: {error}")]
    Base {
        /// Where the doubling was located.
        bifurcation_slope: f64,
        /// The slope tried.
        slope: f64,
        /// Its period.
        period_steps: usize,
        /// Why.
        error: PassiveError,
    },
    /// Its Jacobian has no eigenvector near -1.
    #[error("the Jacobian at slope {slope:.6} rad has no eigenvector near -1")]
    NoEigenvector {
        /// Where the doubling was located.
        bifurcation_slope: f64,
        /// The slope tried.
        slope: f64,
    },
    /// No doubled orbit near the period-p gait, at any amplitude tried.
    #[error("no period-{} gait found at slope {slope:.6} rad near the period-{period_steps} gait: {last}", 2 * period_steps)]
    NoDoubledOrbit {
        /// Where the doubling was located.
        bifurcation_slope: f64,
        /// The slope tried.
        slope: f64,
        /// The period of the gait that doubled.
        period_steps: usize,
        /// The last Newton failure.
        last: PassiveError,
    },
}

impl FailedSwitch {
    /// The slope of the doubling it failed at.
    pub fn bifurcation_slope(&self) -> f64 {
        match self {
            Self::Base { bifurcation_slope, .. }
            | Self::NoEigenvector { bifurcation_slope, .. }
            | Self::NoDoubledOrbit { bifurcation_slope, .. } => *bifurcation_slope,
        }
    }
}

/// A branch still to follow: its period, first slope and gait, and the grid beyond it.
struct Pending<const N: usize> {
    period_steps: usize,
    start: BranchPoint<N>,
    grid: Vec<f64>,
}

/// Follows the period-1 passive gait of `robot` (on level ground; the slope is applied here)
/// over `slopes` (a monotone grid), starting from `guess` (a post-impact `[q; dq]` near the gait
/// at `slopes[0]`), and every period-doubled branch that bifurcates from it, up to
/// `config.max_period`. `progress` hears each slope reached and the branch's period.
pub fn continue_in_slope<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    slopes: &[f64],
    guess: &DVector<f64>,
    config: &ContinuationConfig,
    progress: &mut dyn FnMut(f64, usize),
) -> Result<Continuation<N>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    let Some(&first) = slopes.first() else {
        return Ok(Continuation { branches: Vec::new(), bifurcations: Vec::new(), failed_switches: Vec::new() });
    };
    let gait = solve(robot, first, guess, 1, &config.passive)?;
    let mut pending = vec![Pending { period_steps: 1, start: BranchPoint { slope: first, gait }, grid: slopes[1..].to_vec() }];
    let mut out = Continuation { branches: Vec::new(), bifurcations: Vec::new(), failed_switches: Vec::new() };
    while let Some(task) = pending.pop() {
        let (branch, found) = follow(robot, task, config, progress);
        for (bifurcation, unstable) in found {
            out.bifurcations.push(bifurcation);
            let doubled = 2 * bifurcation.period_steps;
            if bifurcation.kind != BifurcationKind::PeriodDoubling || doubled > config.max_period {
                continue;
            }
            match switch(robot, &bifurcation, &unstable, slopes, config) {
                Ok(next) => pending.push(next),
                Err(reason) => out.failed_switches.push(reason),
            }
        }
        out.branches.push(branch);
    }
    Ok(out)
}

fn solve<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    slope: f64,
    guess: &DVector<f64>,
    period_steps: usize,
    config: &PassiveConfig,
) -> Result<PassiveGait<N>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    let sloped = OnSlope::new(robot, slope)?;
    let gait = passive_gait(&sloped, guess, period_steps, config)?;
    if period_steps > 1 && !primitive(&gait) {
        return Err(PassiveError::NotConverged { residual: gait.residual, iterations: gait.iterations });
    }
    Ok(gait)
}

/// A period-`p` orbit that is not one of a shorter period run `p / k` times.
fn primitive<const N: usize>(gait: &PassiveGait<N>) -> bool {
    let x0 = gait.fixed_point_vector();
    gait.steps.iter().skip(1).all(|s| (super::state_vector(&s.q_plus, &s.dq_plus) - &x0).norm() > 1e-6)
}

/// Follows one branch over its grid; returns it with the bifurcations found on it, each with
/// the gait at the unstable end of its bracket.
fn follow<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    task: Pending<N>,
    config: &ContinuationConfig,
    progress: &mut dyn FnMut(f64, usize),
) -> (Branch<N>, Vec<(Bifurcation, BranchPoint<N>)>)
where
    R: Robot<N, M, NE>,
{
    let p = task.period_steps;
    let grid_step = task.grid.first().map_or(0.0, |s| (s - task.start.slope).abs());
    // Every converged point, intermediate ones too: the secant uses the last two.
    let mut trail: Vec<(f64, DVector<f64>)> = vec![(task.start.slope, task.start.gait.fixed_point_vector())];
    let mut branch = Branch { period_steps: p, points: vec![task.start], ended: None };
    let mut found = Vec::new();
    progress(branch.points[0].slope, p);
    'grid: for &target in &task.grid {
        loop {
            let (current, x_current) = trail.last().cloned().expect("the trail starts with the first point");
            // With no secant yet the predictor is the last point: take a short first step.
            let first_step = trail.len() == 1;
            let mut step = if first_step { (target - current) / 8.0 } else { target - current };
            let reached = loop {
                if step.abs() < config.min_step_fraction * grid_step.max(1e-12) {
                    break None;
                }
                let slope = current + step;
                let predicted = predict(&trail, slope);
                let allowed = if first_step {
                    FIRST_STEP_MOVE * (1.0 + x_current.norm())
                } else {
                    config.max_correction * (&predicted - &x_current).norm() + 1e-6
                };
                match solve(robot, slope, &predicted, p, &config.passive) {
                    Ok(gait) if (gait.fixed_point_vector() - &predicted).norm() <= allowed => {
                        break Some((slope, gait));
                    }
                    _ => step *= 0.5,
                }
            };
            let Some((slope, gait)) = reached else {
                branch.ended = Some(format!("the corrector failed near slope {current:.6} rad (no gait of period {p} continues there)"));
                break 'grid;
            };
            trail.push((slope, gait.fixed_point_vector()));
            if slope == target {
                let previous = branch.points.last().expect("the branch has its first point");
                let (was, now) = (previous.gait.spectral_radius() < 1.0, gait.spectral_radius() < 1.0);
                let point = BranchPoint { slope, gait };
                if was != now {
                    found.push(locate(robot, previous, &point, config));
                }
                progress(slope, p);
                branch.points.push(point);
                continue 'grid;
            }
        }
    }
    (branch, found)
}

/// The secant predictor through the last two points of the trail (the last point alone when
/// there is one).
fn predict(trail: &[(f64, DVector<f64>)], slope: f64) -> DVector<f64> {
    match trail {
        [.., (s0, x0), (s1, x1)] if s1 != s0 => x1 + (x1 - x0) * ((slope - s1) / (s1 - s0)),
        [.., (_, x1)] => x1.clone(),
        [] => DVector::zeros(0),
    }
}

/// Bisection on the slope between two gaits on either side of the unit circle.
fn locate<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    a: &BranchPoint<N>,
    b: &BranchPoint<N>,
    config: &ContinuationConfig,
) -> (Bifurcation, BranchPoint<N>)
where
    R: Robot<N, M, NE>,
{
    let p = a.gait.period_steps();
    let (mut stable, mut unstable) = if a.gait.stable() { (a.clone(), b.clone()) } else { (b.clone(), a.clone()) };
    while (unstable.slope - stable.slope).abs() > config.locate_tolerance {
        let slope = 0.5 * (stable.slope + unstable.slope);
        let guess = (stable.gait.fixed_point_vector() + unstable.gait.fixed_point_vector()) * 0.5;
        let Ok(gait) = solve(robot, slope, &guess, p, &config.passive) else { break };
        let point = BranchPoint { slope, gait };
        if point.gait.stable() {
            stable = point;
        } else {
            unstable = point;
        }
    }
    let eigenvalue = unstable.gait.eigenvalues.first().copied().unwrap_or((f64::NAN, 0.0));
    let kind = if eigenvalue.1.abs() > 1e-6 {
        BifurcationKind::NeimarkSacker
    } else if eigenvalue.0 < 0.0 {
        BifurcationKind::PeriodDoubling
    } else {
        BifurcationKind::Fold
    };
    let bifurcation = Bifurcation {
        kind,
        slope: 0.5 * (stable.slope + unstable.slope),
        bracket: (stable.slope, unstable.slope),
        period_steps: p,
        eigenvalue,
    };
    (bifurcation, unstable)
}

/// The branch of twice the period born at a period doubling: from the unstable gait just past
/// it, displaced along the eigenvector of the eigenvalue near -1 by a few amplitudes, Newton
/// on the doubled stride map; the new branch then follows the rest of the grid.
fn switch<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    bifurcation: &Bifurcation,
    unstable: &BranchPoint<N>,
    slopes: &[f64],
    config: &ContinuationConfig,
) -> Result<Pending<N>, FailedSwitch>
where
    R: Robot<N, M, NE>,
{
    let (stable_side, unstable_side) = bifurcation.bracket;
    let direction = (unstable_side - stable_side).signum();
    let grid: Vec<f64> = slopes.iter().copied().filter(|s| (s - unstable_side) * direction > 0.0).collect();
    // Start a little past the bracket: the doubled orbit's amplitude grows like the square
    // root of the distance, so it must be told apart from the period-p orbit.
    let offset = grid.first().map_or(10.0 * config.locate_tolerance, |s| 0.25 * (s - unstable_side).abs()).max(config.locate_tolerance);
    let slope = unstable_side + direction * offset;
    let p = bifurcation.period_steps;
    let bifurcation_slope = bifurcation.slope;
    let base = solve(robot, slope, &unstable.gait.fixed_point_vector(), p, &config.passive).map_err(|error| FailedSwitch::Base {
        bifurcation_slope,
        slope,
        period_steps: p,
        error,
    })?;
    let x = base.fixed_point_vector();
    let v = eigenvector_near(&base.jacobian, -1.0).ok_or(FailedSwitch::NoEigenvector { bifurcation_slope, slope })?;
    let scale = 1.0 + x.norm();
    let mut last = None;
    for amplitude in [1e-3, 3e-3, 1e-2, 3e-2, 1e-1] {
        for sign in [1.0, -1.0] {
            let guess = &x + &v * (sign * amplitude * scale);
            match solve(robot, slope, &guess, 2 * p, &config.passive) {
                Ok(gait) => return Ok(Pending { period_steps: 2 * p, start: BranchPoint { slope, gait }, grid }),
                Err(e) => last = Some(e),
            }
        }
    }
    let last = last.unwrap_or(PassiveError::NotConverged { residual: f64::NAN, iterations: 0 });
    Err(FailedSwitch::NoDoubledOrbit { bifurcation_slope, slope, period_steps: p, last })
}

/// The unit eigenvector of `a` whose eigenvalue is nearest `shift` (real), by inverse
/// iteration on `a - shift I`.
fn eigenvector_near(a: &DMatrix<f64>, shift: f64) -> Option<DVector<f64>> {
    let n = a.nrows();
    let lu = (a - DMatrix::identity(n, n) * shift).lu();
    let mut v = DVector::from_fn(n, |i, _| 1.0 + 0.1 * i as f64).normalize();
    for _ in 0..30 {
        let w = lu.solve(&v)?;
        let norm = w.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        v = w / norm;
    }
    Some(v)
}
