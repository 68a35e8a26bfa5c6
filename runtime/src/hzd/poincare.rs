//! The full-order Poincare map on the section just before impact: its fixed point by Newton's
//! method and the eigenvalues of its Jacobian (exact from the variational equations, or central
//! differences as a cross-check; faer for the spectrum).

use crate::Robot;
use crate::controller::Controller;
use crate::impact::{Impact, impact_map};
use crate::simulate::{Outcome, SimConfig, simulate};
use crate::variational::{DerivativeError, impact_jacobian, start_derivatives};
use nalgebra::{DMatrix, DVector, SVector};

/// How a step map's Jacobian is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JacobianMethod {
    /// From the variational equations ([`crate::variational`]): exact to the integrator's
    /// tolerance, at the cost of about two simulations.
    Exact,
    /// Central differences, the step relative to each coordinate's `1 + |x_j|`: `2N + 1`
    /// simulations, and the differences' error (about `1e-8` at `1e-5`). The cross-check.
    CentralDifferences(f64),
}

impl JacobianMethod {
    /// `"exact"` or `"central_differences"`, as reports name it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::CentralDifferences(_) => "central_differences",
        }
    }
}

/// Settings of the fixed-point search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoincareConfig {
    /// The simulation of one step (its tolerances set the map's accuracy).
    pub simulation: SimConfig,
    /// How the Jacobian is found.
    pub jacobian: JacobianMethod,
    /// Newton stops when `|P(x) - x|` is below this.
    pub tolerance: f64,
    /// At most this many Newton iterations.
    pub max_iterations: usize,
}

impl Default for PoincareConfig {
    /// `rtol = 1e-12`, the exact Jacobian.
    fn default() -> Self {
        let mut simulation = SimConfig { max_steps: 1, duration: 10.0, ..SimConfig::walking() };
        simulation.integrator.rtol = 1e-12;
        simulation.integrator.atol = 1e-12;
        Self { simulation, jacobian: JacobianMethod::Exact, tolerance: 1e-10, max_iterations: 20 }
    }
}

/// The fixed point and spectrum of the step map.
#[derive(Debug, Clone, PartialEq)]
pub struct FullOrderPoincare<const N: usize> {
    /// Pre-impact configuration of the periodic orbit.
    pub q_minus: SVector<f64, N>,
    /// Pre-impact velocity of the periodic orbit.
    pub dq_minus: SVector<f64, N>,
    /// `|P(x*) - x*|` at the end.
    pub residual: f64,
    /// `|P(x) - x|` at every Newton iterate, the start first.
    pub residuals: Vec<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Step period of the orbit (s).
    pub period: f64,
    /// Eigenvalues of `dP/dx` at the fixed point as `(re, im)`, largest modulus first.
    pub eigenvalues: Vec<(f64, f64)>,
    /// How `dP/dx` was found.
    pub jacobian: JacobianMethod,
}

impl<const N: usize> FullOrderPoincare<N> {
    /// The largest eigenvalue modulus: below one means exponentially stable.
    pub fn spectral_radius(&self) -> f64 {
        self.eigenvalues.first().map_or(0.0, |&(re, im)| re.hypot(im))
    }
}

/// Why the fixed point was not found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoincareError {
    /// A step did not end in an impact.
    #[error("a step of the map did not end in an impact: {0}")]
    Step(Outcome),
    /// The impact map failed.
    #[error("impact map failed: {0}")]
    Impact(#[from] crate::ImpactError),
    /// The impact at the end of a step is not physically possible (with the simulation's
    /// friction coefficient): the map has no valid image there.
    #[error("the impact at the end of a step is not physically possible at t = {t} s: {reason}")]
    InvalidImpact {
        /// When, from the start of the step.
        t: f64,
        /// Why.
        reason: crate::InvalidImpact,
    },
    /// Newton's method did not converge.
    #[error("Newton's method stopped at residual {residual:e} after {iterations} iterations")]
    NotConverged {
        /// The last residual.
        residual: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// The eigenvalue solver failed.
    #[error("the eigenvalue problem failed")]
    Eigenvalues,
    /// The step's exact derivatives could not be found.
    #[error("the step map's exact Jacobian: {0}")]
    Derivatives(DerivativeError),
}

impl From<DerivativeError> for PoincareError {
    fn from(error: DerivativeError) -> Self {
        match error {
            DerivativeError::Step(Outcome::InvalidImpact { t, reason }) => Self::InvalidImpact { t, reason },
            DerivativeError::Step(outcome) => Self::Step(outcome),
            DerivativeError::Impact(error) => Self::Impact(error),
            other => Self::Derivatives(other),
        }
    }
}

/// `(q-, dq-)`.
type PreImpact<const N: usize> = (SVector<f64, N>, SVector<f64, N>);

/// `(q-, dq-)` of `x = [q-; dq-]` and the impact there (its validity is the next step's
/// business: the map is defined off the ground too).
fn impact_at<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    x: &DVector<f64>,
) -> Result<(PreImpact<N>, Impact<N>), PoincareError>
where
    R: Robot<N, M, NE>,
{
    let q = SVector::<f64, N>::from_fn(|i, _| x[i]);
    let dq = SVector::<f64, N>::from_fn(|i, _| x[N + i]);
    let impact = impact_map(robot, &q, &dq, f64::INFINITY)?;
    Ok(((q, dq), impact))
}

/// `P(x-)`: impact, then one closed-loop swing phase to the next impact. Returns the next
/// pre-impact state as one vector `[q; dq]` and the step's duration.
pub fn step_map<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    x: &DVector<f64>,
    config: &SimConfig,
) -> Result<(DVector<f64>, f64), PoincareError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let (_, impact) = impact_at(robot, x)?;
    let config = SimConfig { max_steps: 1, ..*config };
    let sim = simulate(robot, controller, &impact.q_plus, &impact.dq_plus, &config);
    match (sim.steps.first(), &sim.outcome) {
        (Some(step), Outcome::StepLimit { .. }) => {
            let next = DVector::from_iterator(2 * N, step.q_minus.iter().chain(step.dq_minus.iter()).copied());
            Ok((next, step.t_impact - step.t_start))
        }
        (_, &Outcome::InvalidImpact { t, reason }) => Err(PoincareError::InvalidImpact { t, reason }),
        _ => Err(PoincareError::Step(sim.outcome)),
    }
}

/// `P(x-)` with its exact Jacobian `dP/dx-`: the impact map's Jacobian, then the swing
/// phase's from the variational equations ([`crate::variational`]).
pub fn step_map_with_jacobian<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    x: &DVector<f64>,
    config: &SimConfig,
) -> Result<(DVector<f64>, f64, DMatrix<f64>), PoincareError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let ((q, dq), impact) = impact_at(robot, x)?;
    let step = start_derivatives(robot, controller, (&impact.q_plus, &impact.dq_plus), config)?;
    let jacobian = step.pre_impact.columns(0, 2 * N) * impact_jacobian(robot, &q, &dq)?;
    let record = &step.record;
    let next = DVector::from_iterator(2 * N, record.q_minus.iter().chain(record.dq_minus.iter()).copied());
    Ok((next, record.t_impact - record.t_start, jacobian))
}

/// Finds the fixed point of the step map from `(q0, dq0)` and the eigenvalues of its Jacobian.
pub fn full_order_poincare<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    q0: &SVector<f64, N>,
    dq0: &SVector<f64, N>,
    config: &PoincareConfig,
) -> Result<FullOrderPoincare<N>, PoincareError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let evaluate = |x: &DVector<f64>| match config.jacobian {
        JacobianMethod::Exact => step_map_with_jacobian(robot, controller, x, &config.simulation),
        JacobianMethod::CentralDifferences(step) => {
            let map = |x: &DVector<f64>| step_map(robot, controller, x, &config.simulation);
            let (image, period) = map(x)?;
            Ok((image, period, jacobian(&map, x, step)?))
        }
    };
    let mut x = DVector::from_iterator(2 * N, q0.iter().chain(dq0.iter()).copied());
    let mut residuals = Vec::new();
    loop {
        let (image, period, jacobian) = evaluate(&x)?;
        let residual = (&image - &x).norm();
        residuals.push(residual);
        let iterations = residuals.len() - 1;
        if residual <= config.tolerance {
            let eigenvalues = eigenvalues(&jacobian).ok_or(PoincareError::Eigenvalues)?;
            return Ok(FullOrderPoincare {
                q_minus: SVector::from_fn(|i, _| x[i]),
                dq_minus: SVector::from_fn(|i, _| x[N + i]),
                residual,
                residuals,
                iterations,
                period,
                eigenvalues,
                jacobian: config.jacobian,
            });
        }
        if iterations >= config.max_iterations || !residual.is_finite() {
            return Err(PoincareError::NotConverged { residual, iterations });
        }
        let shifted = jacobian - DMatrix::identity(2 * N, 2 * N);
        x += shifted.lu().solve(&(&x - &image)).ok_or(PoincareError::NotConverged { residual, iterations })?;
    }
}

/// The eigenvalues of a square matrix as `(re, im)`, largest modulus first (faer's dense
/// eigensolver); `None` when it fails.
pub(crate) fn eigenvalues(matrix: &DMatrix<f64>) -> Option<Vec<(f64, f64)>> {
    let n = matrix.nrows();
    let dense = faer::Mat::<f64>::from_fn(n, n, |i, j| matrix[(i, j)]);
    let mut eigenvalues: Vec<(f64, f64)> = dense.eigenvalues().ok()?.iter().map(|z| (z.re, z.im)).collect();
    eigenvalues.sort_by(|a, b| b.0.hypot(b.1).total_cmp(&a.0.hypot(a.1)));
    Some(eigenvalues)
}

/// Central differences of the map, one column per state component, the columns shared among
/// the cores; `step` is relative to `1 + |x_j|`.
pub(crate) fn jacobian<E: Send>(
    map: &(impl Fn(&DVector<f64>) -> Result<(DVector<f64>, f64), E> + Sync),
    x: &DVector<f64>,
    step: f64,
) -> Result<DMatrix<f64>, E> {
    let n = x.len();
    let column = |j: usize| -> Result<DVector<f64>, E> {
        let h = step * (1.0 + x[j].abs());
        let mut plus = x.clone();
        plus[j] += h;
        let mut minus = x.clone();
        minus[j] -= h;
        Ok((map(&plus)?.0 - map(&minus)?.0) / (2.0 * h))
    };
    let mut jacobian = DMatrix::zeros(n, n);
    for (j, c) in crate::parallel::map_indices(n, column).into_iter().enumerate() {
        jacobian.set_column(j, &c?);
    }
    Ok(jacobian)
}
