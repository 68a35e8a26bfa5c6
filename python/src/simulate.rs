//! Simulation: one run as numpy arrays, and many runs at once on every core.

use crate::arrays::{matrix, rows_of};
use crate::design::{gains, gait_file};
use crate::errors::{to_py, value_error};
use crate::robot::Robot;
use biped::simulation::{Control, Request, outcome_record};
use biped::walker::{Analysis, Walker};
use biped_runtime::robustness::FixedPoint;
use biped_runtime::simulate::{Change, Perturbation, simulate_on};
use biped_runtime::{Controller, FlatGround, RoughGround, SimConfig, StepHeights, Terrain};
use nalgebra::SVector;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Largest step height accepted (m), as on the command line.
const MAX_STEP_HEIGHT: f64 = 0.5;

/// The terrain: `None` for level ground, a list of step heights (m, level after), or a dict
/// `{"sigma": m, "seed": n}` for seeded rough ground.
pub(crate) enum TerrainChoice {
    Flat,
    Steps(StepHeights),
    Rough(RoughGround),
}

impl TerrainChoice {
    pub(crate) fn from_py(value: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let Some(value) = value else { return Ok(Self::Flat) };
        if let Ok(dict) = value.cast::<PyDict>() {
            let sigma: f64 = dict.get_item("sigma")?.ok_or_else(|| value_error("rough terrain needs \"sigma\" (m)"))?.extract()?;
            let seed: u64 = dict.get_item("seed")?.map(|s| s.extract()).transpose()?.unwrap_or(0);
            if sigma > MAX_STEP_HEIGHT / 5.0 {
                return Err(value_error(format!(
                    "sigma {sigma} m is more than the {} m rough ground biped accepts",
                    MAX_STEP_HEIGHT / 5.0
                )));
            }
            return RoughGround::new(sigma, seed).map(Self::Rough).map_err(|e| value_error(e.to_string()));
        }
        let heights: Vec<f64> =
            value.extract().map_err(|_| value_error("terrain is None, a list of step heights (m) or {\"sigma\": m, \"seed\": n}"))?;
        if let Some((k, h)) = heights.iter().enumerate().find(|(_, h)| h.abs() > MAX_STEP_HEIGHT) {
            return Err(value_error(format!("step height {k} is {h} m; biped accepts steps up to {MAX_STEP_HEIGHT} m up or down")));
        }
        StepHeights::new(heights).map(Self::Steps).map_err(|e| value_error(e.to_string()))
    }

    pub(crate) fn terrain(&self) -> &dyn Terrain {
        match self {
            Self::Flat => &FlatGround,
            Self::Steps(steps) => steps,
            Self::Rough(rough) => rough,
        }
    }
}

/// Walking settings checked: integrator tolerance, friction, torque limit.
pub(crate) fn walking_config(base: SimConfig, rtol: f64, mu: f64, torque_limit: Option<f64>) -> PyResult<SimConfig> {
    if !(rtol > 0.0 && rtol < 1.0) {
        return Err(value_error(format!("rtol must lie in (0, 1), got {rtol}")));
    }
    if mu.is_nan() || mu < 0.0 {
        return Err(value_error(format!("mu must be a non-negative friction coefficient, got {mu}")));
    }
    if let Some(limit) = torque_limit
        && !(limit > 0.0 && limit.is_finite())
    {
        return Err(value_error(format!("torque_limit must be a positive number of N m, got {limit}")));
    }
    let mut config = SimConfig { friction: mu, torque_limit, ..base };
    config.integrator.rtol = rtol;
    config.integrator.atol = rtol;
    Ok(config)
}

/// Simulates the robot: a gait's closed loop (its file's JSON) from its periodic orbit or from
/// `(q, dq)`, perturbed by `perturb` (`(index into [q; dq], relative, value)`: relative
/// multiplies by `1 + value`), or, without a gait, the passive robot from `(q, dq)`. Returns a
/// dict: the samples every `sample_interval` s as arrays `t`, `q`, `dq`, `u`, `ground_force`,
/// `step`; and `steps`, `outcome`, `energy_start`, `energy_end`, `t_end`, `rhs_evaluations`
/// under the keys of `biped simulate --json`.
#[pyfunction]
#[pyo3(signature = (robot, gait = None, q = None, dq = None, steps = 100, duration = None, perturb = Vec::new(), gains = None,
    slope = None, rtol = 1e-10, mu = biped_runtime::DEFAULT_FRICTION, sample_interval = 1e-3, terrain = None, no_impacts = false,
    torque_limit = None))]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    robot: &Robot,
    gait: Option<&str>,
    q: Option<&Bound<'py, PyAny>>,
    dq: Option<&Bound<'py, PyAny>>,
    steps: usize,
    duration: Option<f64>,
    perturb: Vec<(usize, bool, f64)>,
    gains: Option<(f64, f64)>,
    slope: Option<f64>,
    rtol: f64,
    mu: f64,
    sample_interval: f64,
    terrain: Option<&Bound<'py, PyAny>>,
    no_impacts: bool,
    torque_limit: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let file = gait.map(|g| gait_file(robot, g)).transpose()?;
    let duration = duration.unwrap_or(if file.is_some() { 60.0 } else { 10.0 });
    if !(duration > 0.0 && duration.is_finite()) {
        return Err(value_error(format!("duration must be a positive number of seconds, got {duration}")));
    }
    if !(sample_interval > 0.0 && sample_interval.is_finite()) {
        return Err(value_error(format!("sample_interval must be positive, got {sample_interval}")));
    }
    let start = match q {
        Some(q) => {
            let q = robot.state("q", q)?;
            let dq = match dq {
                Some(dq) => robot.state("dq", dq)?,
                None => vec![0.0; q.len()],
            };
            Some((q, dq))
        }
        None if file.is_none() => return Err(value_error("the passive robot needs a start state: q (and dq)")),
        None => None,
    };
    let entries = 2 * robot.model.spec().coordinates.len();
    let perturbation = perturb
        .into_iter()
        .map(|(index, relative, value)| {
            if index >= entries || !value.is_finite() {
                return Err(value_error(format!("perturbation of entry {index} by {value}: [q; dq] has {entries} entries")));
            }
            Ok(Perturbation { index, change: if relative { Change::Relative(value) } else { Change::Offset(value) } })
        })
        .collect::<PyResult<Vec<_>>>()?;
    if file.is_none() && !perturbation.is_empty() {
        return Err(value_error("perturb needs a gait (the passive robot starts where q and dq say)"));
    }
    let base = if no_impacts { SimConfig::flow_only(duration) } else { SimConfig { duration, max_steps: steps, ..SimConfig::walking() } };
    let samples = ((duration / sample_interval).ceil() as usize + 2).min(10_000_000);
    let config = walking_config(base, rtol, mu, torque_limit)?.with_samples(sample_interval, samples);
    let slope = match &file {
        Some(f) => f.slope_or(slope),
        None => slope.unwrap_or(0.0),
    };
    let gains = self::gains(gains, file.as_ref())?;
    let control = file.map(|file| Control { file, gains, perturbation });
    let terrain = TerrainChoice::from_py(terrain)?;
    let (model, parameters) = robot.snapshot();
    let trajectory = py
        .detach(move || {
            biped::simulation::simulate(&model, &parameters, slope, Request { start, control, config, terrain: terrain.terrain() })
        })
        .map_err(to_py)?;
    let out = PyDict::new(py);
    let s = trajectory.samples;
    out.set_item("model", &trajectory.model)?;
    out.set_item("slope", slope)?;
    out.set_item("coordinates", &trajectory.coordinates)?;
    out.set_item("t", PyArray1::from_vec(py, s.t))?;
    out.set_item("q", rows_of(py, s.q, s.coordinates)?)?;
    out.set_item("dq", rows_of(py, s.dq, s.coordinates)?)?;
    out.set_item("u", rows_of(py, s.u, s.actuators)?)?;
    out.set_item("ground_force", rows_of(py, s.ground_force, 2)?)?;
    out.set_item("step", PyArray1::from_vec(py, s.step))?;
    let list = PyList::empty(py);
    for step in &trajectory.steps {
        let d = PyDict::new(py);
        d.set_item("t_start", step.t_start)?;
        d.set_item("t_impact", step.t_impact)?;
        d.set_item("x_minus", PyArray1::from_slice(py, &step.x_minus))?;
        d.set_item("x_plus", PyArray1::from_slice(py, &step.x_plus))?;
        d.set_item("F2", PyArray1::from_slice(py, &step.impulse))?;
        d.set_item("step_length", step.step_length)?;
        d.set_item("step_height", step.step_height)?;
        d.set_item("distance_to_fixed_point", step.distance_to_fixed_point)?;
        list.append(d)?;
    }
    out.set_item("steps", list)?;
    out.set_item("outcome", outcome_record(&trajectory.outcome).to_string())?;
    out.set_item("energy_start", trajectory.energy.0)?;
    out.set_item("energy_end", trajectory.energy.1)?;
    out.set_item("t_end", trajectory.t_end)?;
    out.set_item("rhs_evaluations", trajectory.evaluations)?;
    out.set_item("start_q", PyArray1::from_vec(py, trajectory.start.0))?;
    out.set_item("start_dq", PyArray1::from_vec(py, trajectory.start.1))?;
    Ok(out)
}

/// Walks `steps` steps from each row of `starts` (post-impact `[q; dq]`, one row per walk) under
/// the gait's controller (the passive robot on `slope` without a gait), every walk on its own
/// core in turn, without the GIL. Returns `steps_walked` (per walk), `final_state` (the state
/// after the last impact, a row per walk), `pre_impact` (the last step's `[q-; dq-]`, NaN when
/// none), `outcome` (each walk's `{kind, t, message}` as JSON) and `rhs_evaluations`.
#[pyfunction]
#[pyo3(signature = (robot, starts, gait = None, steps = 1, gains = None, slope = None, rtol = 1e-10,
    mu = biped_runtime::DEFAULT_FRICTION, torque_limit = None))]
pub(crate) fn walk_many<'py>(
    py: Python<'py>,
    robot: &Robot,
    starts: &Bound<'py, PyAny>,
    gait: Option<&str>,
    steps: usize,
    gains: Option<(f64, f64)>,
    slope: Option<f64>,
    rtol: f64,
    mu: f64,
    torque_limit: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let starts = matrix(starts, "starts")?;
    let n = robot.model.spec().coordinates.len();
    if starts.ncols() != 2 * n {
        return Err(value_error(format!(
            "starts needs {} columns ([q; dq] of {}), got {}",
            2 * n,
            robot.model.spec().coordinates.join(", "),
            starts.ncols()
        )));
    }
    if let Some(bad) = starts.iter().position(|v| !v.is_finite()) {
        return Err(value_error(format!("starts holds a non-finite value in row {}", bad / (2 * n))));
    }
    if !(1..=1_000_000).contains(&steps) {
        return Err(value_error(format!("steps must lie in 1..=1000000, got {steps}")));
    }
    let file = gait.map(|g| gait_file(robot, g)).transpose()?;
    let slope = match &file {
        Some(f) => f.slope_or(slope),
        None => slope.ok_or_else(|| value_error("the passive robot walks on a slope: give slope (rad, positive downhill)"))?,
    };
    let gains = self::gains(gains, file.as_ref())?;
    let config = walking_config(SimConfig { max_steps: steps, duration: f64::INFINITY, ..SimConfig::walking() }, rtol, mu, torque_limit)?;
    let rows: Vec<Vec<f64>> = starts.rows().into_iter().map(|r| r.to_vec()).collect();
    let (model, parameters) = robot.snapshot();
    let (walks, seconds) = py
        .detach(move || {
            let walker = match &file {
                Some(gait) => Walker::Hzd { gait, gains },
                None => Walker::Passive,
            };
            model.analyze_walker(&parameters, slope, walker, &config, Many { starts: &rows, config })
        })
        .map_err(to_py)?;
    let out = PyDict::new(py);
    out.set_item("steps_walked", PyArray1::from_vec(py, walks.iter().map(|w| w.steps).collect::<Vec<usize>>()))?;
    out.set_item(
        "final_state",
        PyArray2::from_vec2(py, &walks.iter().map(|w| w.final_state.clone()).collect::<Vec<_>>())
            .map_err(|e| value_error(e.to_string()))?,
    )?;
    out.set_item(
        "pre_impact",
        PyArray2::from_vec2(py, &walks.iter().map(|w| w.pre_impact.clone()).collect::<Vec<_>>()).map_err(|e| value_error(e.to_string()))?,
    )?;
    out.set_item("outcome", walks.iter().map(|w| w.outcome.clone()).collect::<Vec<String>>())?;
    out.set_item("rhs_evaluations", walks.iter().map(|w| w.evaluations).sum::<usize>())?;
    out.set_item("seconds_walking", seconds)?;
    Ok(out)
}

struct Many<'a> {
    starts: &'a [Vec<f64>],
    config: SimConfig,
}

struct Walked {
    steps: usize,
    final_state: Vec<f64>,
    pre_impact: Vec<f64>,
    outcome: String,
    evaluations: usize,
}

impl Analysis for Many<'_> {
    /// The walks, and the seconds they took (the batch's cost in Rust alone, for benchmarks).
    type Output = (Vec<Walked>, f64);

    fn run<R: biped_runtime::Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        _: &FixedPoint<N>,
    ) -> Self::Output {
        let clock = std::time::Instant::now();
        let walks = biped_runtime::parallel::map_indices(self.starts.len(), |k| {
            let x = &self.starts[k];
            let (q, dq) = (SVector::<f64, N>::from_column_slice(&x[..N]), SVector::<f64, N>::from_column_slice(&x[N..]));
            let sim = simulate_on(robot, controller, &q, &dq, &self.config, &FlatGround);
            let pre_impact =
                sim.steps.last().map_or(vec![f64::NAN; 2 * N], |s| s.q_minus.iter().chain(s.dq_minus.iter()).copied().collect());
            Walked {
                steps: sim.steps.len(),
                final_state: sim.final_state.iter().copied().collect(),
                pre_impact,
                outcome: outcome_record(&sim.outcome).to_string(),
                evaluations: sim.stats.evaluations,
            }
        });
        (walks, clock.elapsed().as_secs_f64())
    }
}

/// Walks a plant per row of `parameters` (the model's parameters in `robot.parameters`' order)
/// under the controller of `robot` as it is (its parameters the controller's model), from the
/// gait's fixed point, `steps` steps each; the plants shared among the cores without the GIL.
/// Returns `steps` (completed), `walked` (every step), `settled` (the last two steps within
/// `tolerance` of each other) and `outcome` (how a plant failed, as JSON, else None).
#[pyfunction]
#[pyo3(signature = (robot, gait, parameters, steps = 20, tolerance = 1e-3, gains = None, slope = None,
    mu = biped_runtime::DEFAULT_FRICTION, torque_limit = None))]
pub(crate) fn walk_plants<'py>(
    py: Python<'py>,
    robot: &Robot,
    gait: &str,
    parameters: &Bound<'py, PyAny>,
    steps: usize,
    tolerance: f64,
    gains: Option<(f64, f64)>,
    slope: Option<f64>,
    mu: f64,
    torque_limit: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let sets = matrix(parameters, "parameters")?;
    let count = robot.parameters.len();
    if sets.ncols() != count {
        return Err(value_error(format!("parameters needs {count} columns (one per parameter), got {}", sets.ncols())));
    }
    if !((1..=1_000_000).contains(&steps) && tolerance > 0.0 && tolerance < 1.0) {
        return Err(value_error(format!("steps must lie in 1..=1000000 and tolerance in (0, 1), got {steps} and {tolerance}")));
    }
    let file = gait_file(robot, gait)?;
    let slope = file.slope_or(slope);
    let gains = self::gains(gains, Some(&file))?;
    let base = biped_runtime::robustness::BasinConfig::default().simulation;
    let simulation = walking_config(base, base.integrator.rtol, mu, torque_limit)?;
    let plants: Vec<Vec<f64>> = sets.rows().into_iter().map(|r| r.to_vec()).collect();
    let (model, nominal) = robot.snapshot();
    let walk = biped::walker::PlantWalk { steps, tolerance, simulation };
    let trials = py.detach(move || model.walk_plants(&nominal, &plants, slope, &file, gains, &walk)).map_err(to_py)?;
    let out = PyDict::new(py);
    out.set_item("steps", PyArray1::from_iter(py, trials.iter().map(|t| t.steps)))?;
    out.set_item("walked", PyArray1::from_iter(py, trials.iter().map(|t| t.failure.is_none())))?;
    out.set_item("settled", PyArray1::from_iter(py, trials.iter().map(|t| t.settled)))?;
    out.set_item("outcome", trials.iter().map(|t| t.failure.as_ref().map(|o| outcome_record(o).to_string())).collect::<Vec<_>>())?;
    Ok(out)
}
