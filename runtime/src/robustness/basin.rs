//! The basin of attraction: which post-impact starts walk back to a gait's fixed point.

use super::FixedPoint;
use crate::simulate::{HipFloor, Outcome, SimConfig, distance_to_fixed_point, simulate};
use crate::{Controller, Robot};
use nalgebra::SVector;

/// How one start ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Its pre-impact state came within the tolerance of the fixed point after `steps` steps.
    Converged {
        /// Steps walked.
        steps: usize,
    },
    /// Step `step` (0-based) ended without a valid impact: `outcome` says how (a fall with its
    /// reason, an invalid impact with its reason, a controller failure, a start inside the
    /// ground, ...). A start that fails in its first step costs only that part of a step.
    Failed {
        /// The step that failed.
        step: usize,
        /// How its simulation ended.
        outcome: Outcome,
    },
    /// Walked every step without converging: another attractor (a period-2 gait, say) or
    /// slower convergence than the steps allow.
    Neither {
        /// The last pre-impact distance to the fixed point.
        distance: f64,
    },
}

/// The three classes of a [`Verdict`], for maps and counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Class {
    /// Back to the gait.
    Converged,
    /// Failed (fell, invalid impact, ...).
    Failed,
    /// Neither.
    Neither,
}

impl Verdict {
    /// Its class.
    pub fn class(&self) -> Class {
        match self {
            Self::Converged { .. } => Class::Converged,
            Self::Failed { .. } => Class::Failed,
            Self::Neither { .. } => Class::Neither,
        }
    }
}

/// How starts are walked and judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BasinConfig {
    /// Steps walked at most.
    pub steps: usize,
    /// Converged when the pre-impact state `[q; dq]` is within `tolerance (1 + |x*|)` of the
    /// fixed point `x*`.
    pub tolerance: f64,
    /// The simulation of each step. Its `max_steps` is set to one per call, and its
    /// `hip_floor` is applied to the fixed point's post-impact hip height, so that every
    /// start is judged against the same floor.
    pub simulation: SimConfig,
}

impl Default for BasinConfig {
    /// 50 steps, tolerance 1e-3, `rtol = atol = 1e-8`, fallen below half the hip's height at
    /// the fixed point.
    fn default() -> Self {
        let mut simulation = SimConfig::walking();
        simulation.integrator.rtol = 1e-8;
        simulation.integrator.atol = 1e-8;
        Self { steps: 50, tolerance: 1e-3, simulation }
    }
}

/// One step's simulation, judged against the fixed point's hip height, so that every start is
/// held to the same floor.
pub fn step_config<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    fixed_point: &FixedPoint<N>,
    config: &BasinConfig,
) -> SimConfig
where
    R: Robot<N, M, NE>,
{
    let floor = config.simulation.hip_floor.height(robot.hip_position(&fixed_point.post_impact.0)[1]);
    SimConfig { max_steps: 1, hip_floor: HipFloor::Height(floor), ..config.simulation }
}

/// Walks the post-impact start `(q0, dq0)` step by step under `controller` until its
/// pre-impact state comes within the tolerance of the fixed point, it fails, or it runs out of
/// steps.
pub fn classify<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    q0: &SVector<f64, N>,
    dq0: &SVector<f64, N>,
    fixed_point: &FixedPoint<N>,
    config: &BasinConfig,
) -> Verdict
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let (q_star, dq_star) = &fixed_point.pre_impact;
    let simulation = step_config(robot, fixed_point, config);
    let tolerance = config.tolerance * (1.0 + (q_star.norm_squared() + dq_star.norm_squared()).sqrt());
    let (mut q, mut dq) = (*q0, *dq0);
    let mut distance = f64::INFINITY;
    for step in 0..config.steps {
        let sim = simulate(robot, controller, &q, &dq, &simulation);
        let (Outcome::StepLimit { .. }, Some(record)) = (&sim.outcome, sim.steps.first()) else {
            return Verdict::Failed { step, outcome: sim.outcome };
        };
        distance = distance_to_fixed_point(&record.q_minus, &record.dq_minus, q_star, dq_star);
        if distance < tolerance {
            return Verdict::Converged { steps: step + 1 };
        }
        (q, dq) = (record.q_plus, record.dq_plus);
    }
    Verdict::Neither { distance }
}

/// One start of a basin slice.
#[derive(Debug, Clone, PartialEq)]
pub struct BasinCell {
    /// Column (along the first axis) and row (along the second).
    pub index: (usize, usize),
    /// The start's values along the two axes.
    pub at: (f64, f64),
    /// How it ended.
    pub verdict: Verdict,
}

/// A 2-D slice of the post-impact section through the fixed point.
#[derive(Debug, Clone, PartialEq)]
pub struct Basin {
    /// The entries of `[q; dq]` along the slice's axes.
    pub axes: [usize; 2],
    /// Cells in row-major order (rows along the second axis).
    pub cells: Vec<BasinCell>,
    /// The fraction of cells that converged (the basin's area fraction of the slice).
    pub fraction: f64,
}

/// Why a slice cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BasinError {
    /// An axis past `[q; dq]`, or both axes the same.
    #[error("the axes must be two different entries of [q; dq] (0..{entries}), got {axes:?}")]
    Axes {
        /// The axes given.
        axes: [usize; 2],
        /// `2N`.
        entries: usize,
    },
    /// A grid without cells, or too many.
    #[error("the grid must have 1 to {MAX_CELLS} cells along each axis, got {grid:?}")]
    Grid {
        /// The grid given.
        grid: [usize; 2],
    },
    /// A cell number past the grid.
    #[error("cell {unit} is not in the grid of {cells} cells")]
    Unit {
        /// The number given.
        unit: usize,
        /// The grid's cells.
        cells: usize,
    },
    /// A range that is empty or not finite.
    #[error("range {range:?} of axis {axis} must be finite with its first end below its second")]
    Range {
        /// Which axis.
        axis: usize,
        /// The range given.
        range: (f64, f64),
    },
}

/// The most cells along one axis.
pub const MAX_CELLS: usize = 4096;

/// Classifies the starts at the centres of a `grid[0] x grid[1]` grid over `ranges` of two
/// `axes` of the post-impact state, the other entries those of the fixed point's post-impact
/// state. Cells are shared among the cores; the result does not depend on their number.
pub fn basin_slice<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    axes: [usize; 2],
    ranges: [(f64, f64); 2],
    grid: [usize; 2],
    config: &BasinConfig,
) -> Result<Basin, BasinError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let units: Vec<usize> = (0..grid[0] * grid[1]).collect();
    let cells = basin_cells(robot, controller, fixed_point, axes, ranges, grid, &units, config)?;
    let converged = cells.iter().filter(|c| c.verdict.class() == Class::Converged).count();
    Ok(Basin { axes, fraction: converged as f64 / cells.len() as f64, cells })
}

/// The cells numbered `units` (row-major: unit `i + grid[0] j` is column `i`, row `j`) of
/// [`basin_slice`]'s grid, in the order given: a slice computed in parts (shards, or a run
/// resumed) equals the whole, cell for cell.
#[allow(clippy::too_many_arguments)]
pub fn basin_cells<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    axes: [usize; 2],
    ranges: [(f64, f64); 2],
    grid: [usize; 2],
    units: &[usize],
    config: &BasinConfig,
) -> Result<Vec<BasinCell>, BasinError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    if axes[0] == axes[1] || axes.iter().any(|&a| a >= 2 * N) {
        return Err(BasinError::Axes { axes, entries: 2 * N });
    }
    if grid.iter().any(|&g| g == 0 || g > MAX_CELLS) {
        return Err(BasinError::Grid { grid });
    }
    for (axis, &(lo, hi)) in ranges.iter().enumerate() {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(BasinError::Range { axis, range: (lo, hi) });
        }
    }
    if let Some(&unit) = units.iter().find(|&&u| u >= grid[0] * grid[1]) {
        return Err(BasinError::Unit { unit, cells: grid[0] * grid[1] });
    }
    let centre = |axis: usize, k: usize| {
        let (lo, hi) = ranges[axis];
        lo + (hi - lo) * (k as f64 + 0.5) / grid[axis] as f64
    };
    let (q_star, dq_star) = &fixed_point.post_impact;
    Ok(crate::parallel::map_indices(units.len(), |k| {
        let n = units[k];
        let (i, j) = (n % grid[0], n / grid[0]);
        let (x, y) = (centre(0, i), centre(1, j));
        let entry = |k: usize| {
            if k == axes[0] {
                x
            } else if k == axes[1] {
                y
            } else if k < N {
                q_star[k]
            } else {
                dq_star[k - N]
            }
        };
        let q = SVector::<f64, N>::from_fn(|k, _| entry(k));
        let dq = SVector::<f64, N>::from_fn(|k, _| entry(N + k));
        BasinCell { index: (i, j), at: (x, y), verdict: classify(robot, controller, &q, &dq, fixed_point, config) }
    }))
}
