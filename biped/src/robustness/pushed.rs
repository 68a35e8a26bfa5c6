//! One push, walked and recorded: the nominal step up to the push, the impulse, and the steps
//! after it, with the verdict of `biped robustness push` (the same trial, the same rule).

use super::push_search;
use crate::push_point::PushPoint;
use crate::simulation::Trajectory;
use crate::walker::{Analysis, Walker};
use crate::{Error, Model};
use biped_runtime::robustness::{BasinConfig, FixedPoint, PushVerdict, apply_impulse, horizontal, push_trial, step_config};
use biped_runtime::simulate::{Simulation, simulate, split};
use biped_runtime::{Controller, Robot, SimConfig};
use nalgebra::SVector;

/// A push: a horizontal impulse at a point of the robot, at a phase of the nominal step.
#[derive(Debug)]
pub struct Push {
    /// The fraction of the nominal step's duration at which it acts, in [0, 1).
    pub phase: f64,
    /// The impulse (N s) along the world's horizontal; positive is forward (the direction of
    /// walking).
    pub impulse: f64,
    /// Where it acts.
    pub point: PushPoint,
}

/// A push walked.
#[derive(Debug, Clone)]
pub struct PushedWalk {
    /// How it ended, by the rule of the push search (recovered within `recovery.steps` steps,
    /// or how it failed).
    pub verdict: PushVerdict,
    /// The nominal step's duration (s).
    pub step_duration: f64,
    /// When the impulse acts (s after the fixed point's post-impact state).
    pub t_push: f64,
    /// The change of the joint velocities by the impulse; `None` when the ground could not
    /// hold the stance foot (the walk then stops at the push).
    pub velocity_change: Option<Vec<f64>>,
    /// The walk from the fixed point: the nominal step up to `t_push`, then the pushed walk
    /// (until it fails, or two steps past its recovery), sampled as `sample_interval` asks.
    pub trajectory: Trajectory,
}

impl Model {
    /// Walks `walker` from its fixed point on ground of slope `slope`, pushes it with `push`
    /// and walks on; `recovery` is how the verdict is reached (as for the push search), and
    /// samples are taken every `sample_interval` seconds (none when `None`).
    pub fn push_walk(
        &self,
        parameters: &[f64],
        slope: f64,
        walker: Walker<'_>,
        push: &Push,
        recovery: &BasinConfig,
        sample_interval: Option<f64>,
    ) -> Result<PushedWalk, Error> {
        self.analyze_walker(parameters, slope, walker, &recovery.simulation, Pushing { push, recovery, sample_interval })?
    }
}

struct Pushing<'a> {
    push: &'a Push,
    recovery: &'a BasinConfig,
    sample_interval: Option<f64>,
}

/// The most samples a pushed walk keeps.
const MAX_SAMPLES: usize = 100_000;

impl Analysis for Pushing<'_> {
    type Output = Result<PushedWalk, Error>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let (config, setup) = push_search(robot, controller, fixed, &[self.push.phase], *self.recovery, None)?;
        let mut step = step_config(robot, fixed, self.recovery);
        if let Some(interval) = self.sample_interval {
            step = step.with_samples(interval, MAX_SAMPLES);
        }
        let t_push = self.push.phase * setup.step_duration;
        let (q0, dq0) = &fixed.post_impact;
        // The nominal step up to the push, recorded; its end is the state pushed.
        let before = (t_push > 0.0).then(|| simulate(robot, controller, q0, dq0, &SimConfig { duration: t_push, ..step }));
        let (q, dq) = before.as_ref().map_or((*q0, *dq0), |b| split(&b.final_state));
        let jacobian = |q: &SVector<f64, N>| self.push.point.jacobian(robot, q);
        let impulse = horizontal(&robot.gravity_in_ground_frame()) * self.push.impulse;
        let verdict = push_trial(robot, controller, fixed, &(q, dq), &jacobian, &impulse, &config);
        let pushed = apply_impulse(robot, &q, &dq, &jacobian(&q), &impulse, step.friction).ok();
        let after = pushed.map(|dq_pushed| {
            let steps = match verdict {
                PushVerdict::Recovered { steps } => steps + 2,
                _ => self.recovery.steps,
            };
            simulate(robot, controller, &q, &dq_pushed, &SimConfig { max_steps: 1 + steps, ..step })
        });
        let walk = joined(before, after, t_push, (q, dq));
        let fixed_point = Some(&fixed.pre_impact);
        Ok(PushedWalk {
            verdict,
            step_duration: setup.step_duration,
            t_push,
            velocity_change: pushed.map(|v| (v - dq).iter().copied().collect()),
            trajectory: Trajectory::of(robot, (q0, dq0), walk, fixed_point),
        })
    }
}

/// `after` (started at `t_push`) appended to `before`; with neither, the state `at` alone.
fn joined<const N: usize, const M: usize>(
    before: Option<Simulation<N, M>>,
    after: Option<Simulation<N, M>>,
    t_push: f64,
    at: (SVector<f64, N>, SVector<f64, N>),
) -> Simulation<N, M> {
    let Some(mut after) = after else {
        return before.unwrap_or_else(|| Simulation {
            samples: Vec::new(),
            steps: Vec::new(),
            outcome: biped_runtime::Outcome::TimeLimit { t: 0.0 },
            t_end: 0.0,
            final_state: biped_runtime::simulate::state(&at.0, &at.1),
            stats: Default::default(),
        });
    };
    for sample in &mut after.samples {
        sample.t += t_push;
    }
    for record in &mut after.steps {
        record.t_start += t_push;
        record.t_impact += t_push;
    }
    if let Some(mut before) = before {
        // The pushed step goes on from the nominal one: its start is the push, not a new step.
        if let Some(first) = after.steps.first_mut() {
            first.t_start = 0.0;
        }
        before.samples.append(&mut after.samples);
        after.samples = before.samples;
        after.stats.evaluations += before.stats.evaluations;
        after.stats.accepted += before.stats.accepted;
        after.stats.rejected += before.stats.rejected;
    }
    Simulation { outcome: after.outcome.delayed(t_push), t_end: after.t_end + t_push, ..after }
}
