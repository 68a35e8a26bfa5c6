//! The passive robot's gait on a slope as a record: the keys `biped passive --json` prints.

use crate::{Error, Model};
use biped_model::PassiveVisitor;
use biped_runtime::passive::{PassiveConfig, PassiveGait, StartSearch, find_start, passive_gait};
use biped_runtime::{OnSlope, Robot};
use nalgebra::DVector;
use serde_json::{Value, json};

/// The period-one passive gait of `model` with `parameters` on ground of slope `slope`, by
/// Newton from `guess` (a post-impact `[q; dq]`), else from a start found by walking; the
/// impacts' friction check uses `mu`. The record of [`gait_record`] with `model` and `slope`.
pub fn find(model: &Model, parameters: &[f64], slope: f64, guess: Option<&[f64]>, mu: f64) -> Result<Value, Error> {
    if let Some(guess) = guess {
        let n = model.spec().coordinates.len();
        model.check_state("guess q", &guess[..n.min(guess.len())])?;
        model.check_state("guess dq", &guess[n.min(guess.len())..])?;
    }
    model.visit_passive(parameters, Find { slope, guess, mu })?
}

struct Find<'a> {
    slope: f64,
    guess: Option<&'a [f64]>,
    mu: f64,
}

impl PassiveVisitor for Find<'_> {
    type Output = Result<Value, Error>;

    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let mut config = PassiveConfig::default();
        config.simulation.friction = self.mu;
        let sloped = OnSlope::new(robot, self.slope)?;
        let guess = match self.guess {
            Some(x) => DVector::from_column_slice(x),
            None => find_start(robot, self.slope, &StartSearch::default(), &config)?,
        };
        let gait = passive_gait(&sloped, &guess, 1, &config)?;
        let mut record = gait_record(&gait);
        record["model"] = robot.name().into();
        record["slope"] = self.slope.into();
        Ok(record)
    }
}

fn list(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    v.into_iter().collect()
}

fn eigenvalues_json(eigenvalues: &[(f64, f64)]) -> Value {
    eigenvalues.iter().map(|&(re, im)| json!([re, im])).collect()
}

/// The keys of one passive gait (`biped passive --json`).
pub fn gait_record<const N: usize>(gait: &PassiveGait<N>) -> Value {
    let (q, dq) = gait.fixed_point();
    json!({
        "period_steps": gait.period_steps(),
        "fixed_point": { "q": list(q.iter().copied()), "dq": list(dq.iter().copied()) },
        "period": gait.period(),
        "step_length": gait.step_length(),
        "speed": gait.speed(),
        "energy_lost_per_step": gait.energy_lost_per_step(),
        "potential_released_per_step": gait.potential_released_per_step(),
        "poincare_eigenvalues": eigenvalues_json(&gait.eigenvalues),
        "trivial_eigenvalue": "included: the map is over the whole post-impact state [q; dq], and a shift along the orbit leaves the next post-impact state unchanged, so one eigenvalue is zero to rounding",
        "spectral_radius": gait.spectral_radius(),
        "stable": gait.stable(),
        "residual": gait.residual,
        "newton_iterations": gait.iterations,
        "steps": gait.steps.iter().map(|s| json!({
            "q_plus": list(s.q_plus.iter().copied()), "dq_plus": list(s.dq_plus.iter().copied()), "duration": s.duration,
            "step_length": s.step_length, "impact_loss": s.impact_loss, "inter_leg_angle": s.inter_leg_angle,
        })).collect::<Vec<_>>(),
    })
}
