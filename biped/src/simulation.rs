//! A simulation as a program asks for it: the passive robot from a state, or a gait's closed
//! loop from its periodic orbit (perturbed, or from a given state), over a terrain; the result
//! in plain vectors whatever the robot's size.

use crate::{Error, GaitFile, Model};
use biped_model::RobotVisitor;
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, VirtualConstraints, analyze_zero_dynamics};
use biped_runtime::robustness::FixedPointError;
use biped_runtime::simulate::{Perturbation, Sample, distance_to_fixed_point, energy, perturb, simulate_on, split};
use biped_runtime::{Outcome, Robot, SimConfig, Simulation, Terrain, ZeroTorque, impact_map};
use nalgebra::SVector;

/// The HZD closed loop: a gait, its controller's gains, and how its start is perturbed.
#[derive(Debug, Clone)]
pub struct Control {
    /// The gait.
    pub file: GaitFile,
    /// The output gains.
    pub gains: Gains,
    /// Changes to the start (the fixed point, or the given state).
    pub perturbation: Vec<Perturbation>,
}

/// What to simulate.
pub struct Request<'a> {
    /// The start `(q, dq)`; with a gait, its fixed point's post-impact state when `None`.
    pub start: Option<(Vec<f64>, Vec<f64>)>,
    /// The gait's closed loop; the passive robot when `None`.
    pub control: Option<Control>,
    /// Integrator, limits, samples.
    pub config: SimConfig,
    /// The step heights.
    pub terrain: &'a dyn Terrain,
}

/// One completed step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// When its swing phase began (s).
    pub t_start: f64,
    /// When the swing foot struck (s).
    pub t_impact: f64,
    /// `[q; dq]` just before impact.
    pub x_minus: Vec<f64>,
    /// `[q; dq]` just after impact and the leg swap.
    pub x_plus: Vec<f64>,
    /// The ground's impulse on the swing foot `[tangential, normal]` (N s).
    pub impulse: [f64; 2],
    /// Along the ground, stance foot to swing foot at impact (m).
    pub step_length: f64,
    /// The landing's height above the stance foot (m).
    pub step_height: f64,
    /// With a gait: the pre-impact state's distance to the gait's.
    pub distance_to_fixed_point: Option<f64>,
}

/// Dense samples as columns: `q`, `dq`, `u` and the ground force row by row, one row per sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Samples {
    /// Coordinates per row.
    pub coordinates: usize,
    /// Motors per row.
    pub actuators: usize,
    /// Time (s).
    pub t: Vec<f64>,
    /// Coordinates, `t.len() x coordinates`, row-major.
    pub q: Vec<f64>,
    /// Velocities, like `q`.
    pub dq: Vec<f64>,
    /// Torques, `t.len() x actuators`.
    pub u: Vec<f64>,
    /// The ground force on the stance foot `[tangential, normal]` (N), `t.len() x 2`.
    pub ground_force: Vec<f64>,
    /// The step each sample belongs to (0 before the first impact).
    pub step: Vec<usize>,
}

impl<const N: usize, const M: usize> From<&[Sample<N, M>]> for Samples {
    fn from(samples: &[Sample<N, M>]) -> Self {
        let mut out = Self { coordinates: N, actuators: M, ..Self::default() };
        for s in samples {
            out.t.push(s.t);
            out.q.extend(s.q.iter());
            out.dq.extend(s.dq.iter());
            out.u.extend(s.u.iter());
            out.ground_force.extend(s.ground_force.iter());
            out.step.push(s.step);
        }
        out
    }
}

impl Samples {
    /// As CSV with a header row: `t, q..., dq..., u..., F_t, F_n, step` (`names` the coordinates).
    pub fn csv(&self, names: &[&str]) -> String {
        let mut csv = String::from("t");
        for n in names {
            csv += &format!(",{n}");
        }
        for n in names {
            csv += &format!(",d{n}");
        }
        for i in 0..self.actuators {
            csv += &format!(",u{}", i + 1);
        }
        csv += ",F_t,F_n,step\n";
        let (n, m) = (self.coordinates, self.actuators);
        for (k, t) in self.t.iter().enumerate() {
            let row: Vec<String> = std::iter::once(t)
                .chain(&self.q[k * n..(k + 1) * n])
                .chain(&self.dq[k * n..(k + 1) * n])
                .chain(&self.u[k * m..(k + 1) * m])
                .chain(&self.ground_force[2 * k..2 * k + 2])
                .map(f64::to_string)
                .collect();
            csv += &format!("{},{}\n", row.join(","), self.step[k]);
        }
        csv
    }
}

/// A finished simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The robot.
    pub model: String,
    /// Its coordinates' names.
    pub coordinates: Vec<String>,
    /// The state it started from (after any perturbation).
    pub start: (Vec<f64>, Vec<f64>),
    /// Every completed step.
    pub steps: Vec<Step>,
    /// How it ended.
    pub outcome: Outcome,
    /// Energy at the start and at the end (J).
    pub energy: (f64, f64),
    /// Time reached (s).
    pub t_end: f64,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Dense samples, when the configuration asked for them.
    pub samples: Samples,
}

/// Runs `request` on `model` with `parameters` on ground of slope `slope`.
///
/// A gait without a periodic orbit to start from is an error; a robot that falls is not (it is
/// the trajectory's `outcome`).
pub fn simulate(model: &Model, parameters: &[f64], slope: f64, request: Request<'_>) -> Result<Trajectory, Error> {
    if let Some((q, dq)) = &request.start {
        model.check_state("q", q)?;
        model.check_state("dq", dq)?;
    }
    if request.control.is_some() {
        model.require_hzd()?;
    } else if request.start.is_none() {
        return Err(Error::MissingStart);
    }
    if let Some(control) = &request.control {
        control.file.check_model(model.name())?;
    }
    model.visit(parameters, slope, Run(request))?
}

struct Run<'a>(Request<'a>);

impl RobotVisitor for Run<'_> {
    type Output = Result<Trajectory, Error>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let Request { start, control, config, terrain } = self.0;
        let given = start.map(|(q, dq)| (SVector::<f64, N>::from_column_slice(&q), SVector::<f64, N>::from_column_slice(&dq)));
        let (q0, dq0, sim, fixed_point) = match (&control, given) {
            (None, Some((q0, dq0))) => (q0, dq0, simulate_on(robot, &ZeroTorque, &q0, &dq0, &config, terrain), None),
            (None, None) => return Err(Error::MissingStart),
            (Some(control), given) => {
                let gait = control.file.gait::<M>()?;
                let zd = analyze_zero_dynamics(robot, &gait, DEFAULT_NODES).map_err(FixedPointError::from)?;
                if !zd.exists {
                    return Err(FixedPointError::NoOrbit.into());
                }
                let (q0, dq0) = match given {
                    Some(start) => start,
                    None => {
                        let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY).map_err(FixedPointError::from)?;
                        (impact.q_plus, impact.dq_plus)
                    }
                };
                let (q0, dq0) = perturb(&q0, &dq0, &control.perturbation);
                let controller = HzdController::new(robot, &gait, control.gains);
                let sim = simulate_on(robot, &controller, &q0, &dq0, &config, terrain);
                (q0, dq0, sim, Some((zd.q_minus, zd.dq_minus)))
            }
        };
        Ok(Trajectory::of(robot, (&q0, &dq0), sim, fixed_point.as_ref()))
    }
}

impl Trajectory {
    /// The trajectory of `sim`, a simulation of `robot` from `(q0, dq0)`; with the pre-impact
    /// fixed point `fixed_point`, each step's distance to it.
    pub fn of<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        robot: &R,
        (q0, dq0): (&SVector<f64, N>, &SVector<f64, N>),
        sim: Simulation<N, M>,
        fixed_point: Option<&(SVector<f64, N>, SVector<f64, N>)>,
    ) -> Self {
        let (q1, dq1) = split(&sim.final_state);
        let concat = |a: &SVector<f64, N>, b: &SVector<f64, N>| a.iter().chain(b.iter()).copied().collect::<Vec<f64>>();
        let steps = sim
            .steps
            .iter()
            .map(|s| Step {
                t_start: s.t_start,
                t_impact: s.t_impact,
                x_minus: concat(&s.q_minus, &s.dq_minus),
                x_plus: concat(&s.q_plus, &s.dq_plus),
                impulse: [s.impulse[0], s.impulse[1]],
                step_length: s.step_length,
                step_height: s.step_height,
                distance_to_fixed_point: fixed_point.map(|(q, dq)| distance_to_fixed_point(&s.q_minus, &s.dq_minus, q, dq)),
            })
            .collect();
        Trajectory {
            model: robot.name().to_owned(),
            coordinates: robot.coordinate_names().iter().map(|c| (*c).to_owned()).collect(),
            start: (q0.iter().copied().collect(), dq0.iter().copied().collect()),
            steps,
            energy: (energy(robot, q0, dq0), energy(robot, &q1, &dq1)),
            outcome: sim.outcome,
            t_end: sim.t_end,
            evaluations: sim.stats.evaluations,
            samples: Samples::from(&sim.samples[..]),
        }
    }
}

/// One step as `biped simulate --json` gives it.
#[derive(serde::Serialize)]
#[allow(non_snake_case)]
struct StepRecord<'a> {
    t_start: f64,
    t_impact: f64,
    x_minus: &'a [f64],
    x_plus: &'a [f64],
    F2: [f64; 2],
    step_length: f64,
    step_height: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    distance_to_fixed_point: Option<f64>,
}

impl Trajectory {
    /// The record `biped simulate --json` prints (the command adds the slope and terrain):
    /// `model`, `steps` (each with `F2`, the impact impulse), `outcome`, `energy_start`,
    /// `energy_end`, `t_end`, `rhs_evaluations`.
    pub fn record(&self) -> serde_json::Value {
        let steps: Vec<StepRecord<'_>> = self
            .steps
            .iter()
            .map(|s| StepRecord {
                t_start: s.t_start,
                t_impact: s.t_impact,
                x_minus: &s.x_minus,
                x_plus: &s.x_plus,
                F2: s.impulse,
                step_length: s.step_length,
                step_height: s.step_height,
                distance_to_fixed_point: s.distance_to_fixed_point,
            })
            .collect();
        serde_json::json!({
            "model": self.model,
            "steps": steps,
            "outcome": outcome_record(&self.outcome),
            "energy_start": self.energy.0,
            "energy_end": self.energy.1,
            "t_end": self.t_end,
            "rhs_evaluations": self.evaluations,
        })
    }
}

/// An outcome as the command line's `--json` gives it: `{kind, t, message}` (`t` when it
/// happened, `null` for a step limit).
pub fn outcome_record(outcome: &Outcome) -> serde_json::Value {
    let t = match outcome {
        Outcome::StartsInsideGround { .. } => Some(0.0),
        other => other.time(),
    };
    serde_json::json!({ "kind": outcome.kind(), "t": t, "message": outcome.to_string() })
}
