//! Robustness analyses by work unit (a basin's cells, rough-ground walks), so that a caller can
//! compute any subset of a run, here or on another machine, and join the parts: each unit's
//! result depends on the unit alone.

use crate::design::{friction, gains, gait_file};
use crate::errors::{to_py, value_error};
use crate::robot::Robot;
use crate::simulate::walking_config;
use biped::walker::{Analysis, Walker};
use biped_runtime::robustness::{BasinConfig, Class, FixedPoint, PushConfig, PushLimit, Verdict, basin_cells, push_limits};
use biped_runtime::{Controller, Outcome, SimConfig};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The walker (a gait's JSON, or the passive robot) with its slope and gains.
struct Source {
    file: Option<biped::GaitFile>,
    slope: f64,
    gains: biped_runtime::hzd::Gains,
}

impl Source {
    fn new(robot: &Robot, gait: Option<&str>, slope: Option<f64>, gains: Option<(f64, f64)>) -> PyResult<Self> {
        let file = gait.map(|g| gait_file(robot, g)).transpose()?;
        let slope = match &file {
            Some(f) => f.slope_or(slope),
            None => slope.ok_or_else(|| value_error("the passive gait needs a slope (rad, positive downhill)"))?,
        };
        let gains = self::gains(gains, file.as_ref())?;
        Ok(Self { file, slope, gains })
    }

    fn run<A: Analysis>(&self, robot: &Robot, simulation: &SimConfig, analysis: A) -> Result<A::Output, biped::Error> {
        let walker = match &self.file {
            Some(gait) => Walker::Hzd { gait, gains: self.gains },
            None => Walker::Passive,
        };
        robot.model.analyze_walker(&robot.parameters, self.slope, walker, simulation, analysis)
    }
}

/// The cells `cells` (numbered row by row; every cell when `None`) of a `grid` slice of the
/// basin of attraction through the gait's fixed point, along entries `axes` of the post-impact
/// `[q; dq]` over `ranges` (the fixed point's value +- 20 %, at least +- 0.1, when `None`).
/// Each start walks until it is within `tolerance (1 + |x*|)` of the fixed point before impact
/// (converged), fails, or has walked `steps` steps (neither). Returns arrays `cell`, `i`, `j`,
/// `x`, `y`, `class` (0 converged, 1 failed, 2 neither), `steps` (to converge, or the step that
/// failed, 0-based), `distance` (for neither), `outcome` (how a failed start failed) and the
/// slice's `ranges` and `fixed_point`.
#[pyfunction]
#[pyo3(signature = (robot, axes, grid, gait = None, slope = None, gains = None, ranges = None, steps = 30, tolerance = 1e-3,
    cells = None, mu = biped_runtime::DEFAULT_FRICTION, torque_limit = None))]
pub(crate) fn basin<'py>(
    py: Python<'py>,
    robot: &Robot,
    axes: [usize; 2],
    grid: [usize; 2],
    gait: Option<&str>,
    slope: Option<f64>,
    gains: Option<(f64, f64)>,
    ranges: Option<[(f64, f64); 2]>,
    steps: usize,
    tolerance: f64,
    cells: Option<Vec<usize>>,
    mu: f64,
    torque_limit: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    if !(1..=10_000).contains(&steps) {
        return Err(value_error(format!("steps must lie in 1..=10000, got {steps}")));
    }
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(value_error(format!("tolerance must lie in (0, 1), got {tolerance}")));
    }
    friction(mu)?;
    let source = Source::new(robot, gait, slope, gains)?;
    let base = BasinConfig::default().simulation;
    let simulation = walking_config(base, base.integrator.rtol, mu, torque_limit)?;
    let config = BasinConfig { steps, tolerance, simulation };
    let units = cells.unwrap_or_else(|| (0..grid[0].min(4096) * grid[1].min(4096)).collect());
    let slice = Slice { axes, ranges, grid, units: &units, config };
    let computed = py.detach(|| source.run(robot, &simulation, slice)).map_err(to_py)?;
    let (ranges, centre, cells) = computed.map_err(|e| value_error(e.to_string()))?;
    let out = PyDict::new(py);
    let column = |f: &dyn Fn(&biped_runtime::robustness::BasinCell) -> f64| PyArray1::from_iter(py, cells.iter().map(f));
    out.set_item("cell", PyArray1::from_iter(py, cells.iter().map(|c| c.index.1 * grid[0] + c.index.0)))?;
    out.set_item("i", PyArray1::from_iter(py, cells.iter().map(|c| c.index.0)))?;
    out.set_item("j", PyArray1::from_iter(py, cells.iter().map(|c| c.index.1)))?;
    out.set_item("x", column(&|c| c.at.0))?;
    out.set_item("y", column(&|c| c.at.1))?;
    let class = |c: &biped_runtime::robustness::BasinCell| match c.verdict.class() {
        Class::Converged => 0_i8,
        Class::Failed => 1,
        Class::Neither => 2,
    };
    out.set_item("class", PyArray1::from_iter(py, cells.iter().map(class)))?;
    out.set_item(
        "steps",
        PyArray1::from_iter(
            py,
            cells.iter().map(|c| match &c.verdict {
                Verdict::Converged { steps } => *steps as i64,
                Verdict::Failed { step, .. } => *step as i64,
                Verdict::Neither { .. } => steps as i64,
            }),
        ),
    )?;
    out.set_item("distance", column(&|c| if let Verdict::Neither { distance } = &c.verdict { *distance } else { f64::NAN }))?;
    let outcomes: Vec<Option<&'static str>> =
        cells.iter().map(|c| if let Verdict::Failed { outcome, .. } = &c.verdict { Some(outcome.kind()) } else { None }).collect();
    out.set_item("outcome", outcomes)?;
    out.set_item("ranges", ranges.to_vec())?;
    out.set_item("fixed_point", centre)?;
    Ok(out)
}

struct Slice<'a> {
    axes: [usize; 2],
    ranges: Option<[(f64, f64); 2]>,
    grid: [usize; 2],
    units: &'a [usize],
    config: BasinConfig,
}

type SliceCells = ([(f64, f64); 2], (f64, f64), Vec<biped_runtime::robustness::BasinCell>);

impl Analysis for Slice<'_> {
    type Output = Result<SliceCells, biped_runtime::robustness::BasinError>;

    fn run<R: biped_runtime::Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let (centre, around) = biped::robustness::basin_ranges(fixed, self.axes);
        let ranges = self.ranges.unwrap_or(around);
        let cells = basin_cells(robot, controller, fixed, self.axes, ranges, self.grid, self.units, &self.config)?;
        Ok((ranges, centre, cells))
    }
}

/// Walks on seeded rough ground (step heights N(0, sigma^2)) from the gait's fixed point until
/// the first failure or `max_steps` steps, one per trial in `trials` (trial `k`'s terrain is
/// `trial_seed(seed, k)`'s, the same shape at every sigma). Returns arrays `trial`, `steps`
/// (completed before the failure), `fell`, and `outcome` (the failure's kind, else None).
#[pyfunction]
#[pyo3(signature = (robot, sigma, trials, gait = None, slope = None, gains = None, seed = 1, max_steps = 1000,
    mu = biped_runtime::DEFAULT_FRICTION, torque_limit = None))]
pub(crate) fn first_passages<'py>(
    py: Python<'py>,
    robot: &Robot,
    sigma: f64,
    trials: Vec<usize>,
    gait: Option<&str>,
    slope: Option<f64>,
    gains: Option<(f64, f64)>,
    seed: u64,
    max_steps: usize,
    mu: f64,
    torque_limit: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    if !(1..=1_000_000).contains(&max_steps) {
        return Err(value_error(format!("max_steps must lie in 1..=1000000, got {max_steps}")));
    }
    if !(0.0..=0.1).contains(&sigma) {
        return Err(value_error(format!("sigma must lie in [0, 0.1] m, got {sigma}")));
    }
    friction(mu)?;
    let source = Source::new(robot, gait, slope, gains)?;
    let base = BasinConfig::default().simulation;
    let simulation = walking_config(base, base.integrator.rtol, mu, torque_limit)?;
    let walks = Walks { sigma, trials: &trials, seed, max_steps, simulation };
    let walks = py.detach(|| source.run(robot, &simulation, walks)).map_err(to_py)?.map_err(|e| value_error(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("trial", PyArray1::from_iter(py, walks.iter().map(|w| w.trial)))?;
    out.set_item("steps", PyArray1::from_iter(py, walks.iter().map(|w| w.steps)))?;
    out.set_item("fell", PyArray1::from_iter(py, walks.iter().map(|w| w.failure.is_some())))?;
    out.set_item("outcome", walks.iter().map(|w| w.failure.as_ref().map(Outcome::kind)).collect::<Vec<_>>())?;
    Ok(out)
}

struct Walks<'a> {
    sigma: f64,
    trials: &'a [usize],
    seed: u64,
    max_steps: usize,
    simulation: SimConfig,
}

impl Analysis for Walks<'_> {
    type Output = Result<Vec<biped_runtime::robustness::FirstPassage>, biped_runtime::ground::TerrainError>;

    fn run<R: biped_runtime::Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        biped_runtime::robustness::first_passages(
            robot,
            controller,
            fixed,
            self.sigma,
            self.trials,
            self.seed,
            self.max_steps,
            &self.simulation,
        )
    }
}

/// The mean first passage time estimated from walks capped at `max_steps` (each its steps and
/// whether it fell): `trials`, `failures`, `mean_steps` with its 95 % `mean_interval`, and the
/// memoryless (constant failure rate) estimate `memoryless` with its exact 95 % interval.
#[pyfunction]
pub(crate) fn estimate_passage<'py>(py: Python<'py>, steps: Vec<usize>, fell: Vec<bool>, max_steps: usize) -> PyResult<Bound<'py, PyDict>> {
    if steps.len() != fell.len() {
        return Err(value_error(format!("steps ({}) and fell ({}) must have one entry per walk", steps.len(), fell.len())));
    }
    let walks: Vec<(usize, bool)> = steps.into_iter().zip(fell).collect();
    let e = biped_runtime::robustness::estimate_passage(&walks, max_steps);
    let out = PyDict::new(py);
    out.set_item("trials", e.trials)?;
    out.set_item("failures", e.failures)?;
    out.set_item("mean_steps", e.mean_steps)?;
    out.set_item("mean_interval", e.mean_interval)?;
    out.set_item("memoryless", e.memoryless)?;
    out.set_item("memoryless_interval", e.memoryless_interval)?;
    Ok(out)
}

/// The seed of trial `trial`'s terrain from a run's `seed`.
#[pyfunction]
pub(crate) fn trial_seed(seed: u64, trial: usize) -> u64 {
    biped_runtime::robustness::trial_seed(seed, trial)
}

/// The largest horizontal impulse survived at each of `phases` (fractions of the nominal step's
/// duration), forward and backward, applied at `point` (`"hip"`, `"com"`, `"torso"`); the robot
/// must converge back within `steps` steps. The work units: unit `2k` pushes forward at phase
/// `k`, `2k + 1` backward; `units` computes those (all when `None`). Returns arrays `unit`,
/// `phase`, `direction`, `survived` (N s), `failed_impulse` (NaN when every impulse up to the
/// maximum survived), `failed_kind` and `trials`, and `step_duration`, `max_impulse`,
/// `resolution`.
#[pyfunction]
#[pyo3(signature = (robot, phases, gait = None, slope = None, gains = None, point = "hip", steps = 20, tolerance = 1e-3,
    max_impulse = None, units = None, mu = biped_runtime::DEFAULT_FRICTION, torque_limit = None))]
pub(crate) fn push<'py>(
    py: Python<'py>,
    robot: &Robot,
    phases: Vec<f64>,
    gait: Option<&str>,
    slope: Option<f64>,
    gains: Option<(f64, f64)>,
    point: &str,
    steps: usize,
    tolerance: f64,
    max_impulse: Option<f64>,
    units: Option<Vec<usize>>,
    mu: f64,
    torque_limit: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    if phases.is_empty() || phases.len() > 1000 || phases.iter().any(|p| !(0.0..1.0).contains(p)) {
        return Err(value_error("phases must be 1 to 1000 fractions of the step in [0, 1)"));
    }
    if !((1..=10_000).contains(&steps) && tolerance > 0.0 && tolerance < 1.0) {
        return Err(value_error(format!("steps must lie in 1..=10000 and tolerance in (0, 1), got {steps} and {tolerance}")));
    }
    if let Some(max) = max_impulse
        && !(max > 0.0 && max.is_finite())
    {
        return Err(value_error(format!("max_impulse must be a positive number of N s, got {max}")));
    }
    friction(mu)?;
    let source = Source::new(robot, gait, slope, gains)?;
    let base = BasinConfig::default().simulation;
    let simulation = walking_config(base, base.integrator.rtol, mu, torque_limit)?;
    let at = biped::push_point::PushPoint::parse(point, &robot.model, &robot.parameters).map_err(to_py)?;
    let units = units.unwrap_or_else(|| (0..2 * phases.len()).collect());
    let search = Pushes { phases: &phases, at, recovery: BasinConfig { steps, tolerance, simulation }, max_impulse, units: &units };
    let (config, duration, limits) =
        py.detach(|| source.run(robot, &simulation, search)).map_err(to_py)?.map_err(|e| value_error(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("unit", PyArray1::from_iter(py, limits.iter().map(|(u, _)| *u)))?;
    out.set_item("phase", PyArray1::from_iter(py, limits.iter().map(|(_, l)| l.phase)))?;
    out.set_item("direction", PyArray1::from_iter(py, limits.iter().map(|(_, l)| l.direction)))?;
    out.set_item("survived", PyArray1::from_iter(py, limits.iter().map(|(_, l)| l.survived)))?;
    out.set_item("failed_impulse", PyArray1::from_iter(py, limits.iter().map(|(_, l)| l.failed.as_ref().map_or(f64::NAN, |f| f.0))))?;
    out.set_item("failed_kind", limits.iter().map(|(_, l)| l.failed.as_ref().map(|f| f.1.kind())).collect::<Vec<_>>())?;
    out.set_item("trials", PyArray1::from_iter(py, limits.iter().map(|(_, l)| l.trials)))?;
    out.set_item("step_duration", duration)?;
    out.set_item("max_impulse", config.max_impulse)?;
    out.set_item("resolution", config.resolution)?;
    Ok(out)
}

struct Pushes<'a> {
    phases: &'a [f64],
    at: biped::push_point::PushPoint,
    recovery: BasinConfig,
    max_impulse: Option<f64>,
    units: &'a [usize],
}

type PushLimits = (PushConfig, f64, Vec<(usize, PushLimit)>);

impl Analysis for Pushes<'_> {
    type Output = Result<PushLimits, biped_runtime::robustness::PushError>;

    fn run<R: biped_runtime::Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let (config, setup) = biped::robustness::push_search(robot, controller, fixed, self.phases, self.recovery, self.max_impulse)?;
        let jacobian = |q: &nalgebra::SVector<f64, N>| self.at.jacobian(robot, q);
        let units: Vec<usize> = self.units.iter().copied().filter(|u| u / 2 < self.phases.len()).collect();
        let limits = push_limits(robot, controller, fixed, &setup, &jacobian, &config, &units);
        Ok((config, setup.step_duration, units.into_iter().zip(limits).collect()))
    }
}
