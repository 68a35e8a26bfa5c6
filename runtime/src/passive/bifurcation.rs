//! The brute-force bifurcation diagram (Goswami, Thuilot and Espiau 1998, Fig. 7): at each
//! slope, walk long enough to forget the start, then record the steps on the attractor.

use super::Branch;
use crate::ground::{OnSlope, SlopeError};
use crate::simulate::{Outcome, SimConfig, simulate};
use crate::{Robot, ZeroTorque};
use nalgebra::SVector;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Settings of the diagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagramConfig {
    /// Steps walked and discarded at each slope.
    pub transient_steps: usize,
    /// Steps recorded after them.
    pub recorded_steps: usize,
    /// The simulation (its `max_steps` is set here).
    pub simulation: SimConfig,
}

impl Default for DiagramConfig {
    /// 236 transient and 64 recorded steps (300 in all) at `rtol = 1e-10`.
    fn default() -> Self {
        Self { transient_steps: 236, recorded_steps: 64, simulation: SimConfig { duration: 1e4, ..SimConfig::walking() } }
    }
}

/// Where the diagram's walk at a slope starts: the post-impact state of the period-1 gait
/// continued nearest that slope, its velocities nudged by a relative [`START_NUDGE`] so that an
/// unstable orbit departs towards the attractor. `None` without a period-1 point.
pub fn start_from_branches<const N: usize>(branches: &[Branch<N>]) -> Option<impl Fn(f64) -> (SVector<f64, N>, SVector<f64, N>) + Sync> {
    let period_one: Vec<(f64, SVector<f64, N>, SVector<f64, N>)> = branches
        .iter()
        .filter(|b| b.period_steps == 1)
        .flat_map(|b| {
            b.points.iter().map(|p| {
                let (q, dq) = p.gait.fixed_point();
                (p.slope, q, dq)
            })
        })
        .collect();
    let first = *period_one.first()?;
    Some(move |slope: f64| {
        let nearest = period_one.iter().min_by(|a, b| (a.0 - slope).abs().total_cmp(&(b.0 - slope).abs())).unwrap_or(&first);
        (nearest.1, nearest.2 * (1.0 + START_NUDGE))
    })
}

/// The relative nudge of a diagram walk's start velocities off the continued orbit.
pub const START_NUDGE: f64 = 1e-6;

/// The attractor's steps at one slope.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagramColumn {
    /// The slope (rad).
    pub slope: f64,
    /// Durations of the recorded steps (s).
    pub step_periods: Vec<f64>,
    /// Inter-leg angles at their impacts (rad).
    pub inter_leg_angles: Vec<f64>,
    /// How the walk ended when it stopped before every step was walked (a fall).
    pub stopped: Option<Outcome>,
}

impl DiagramColumn {
    /// How many different step periods the attractor visits (to `1e-6` relative): 1 for a
    /// period-1 gait, 2 for period 2, ..., many for a chaotic one; 0 when it fell.
    pub fn distinct_periods(&self) -> usize {
        let mut sorted = self.step_periods.clone();
        sorted.sort_by(f64::total_cmp);
        sorted.windows(2).filter(|w| w[1] - w[0] > 1e-6 * w[1].abs()).count() + usize::from(!sorted.is_empty())
    }
}

/// The diagram of `robot` (level; each slope is applied here) over `slopes`, each walk starting
/// from the post-impact state `start(slope)`. Slopes are independent and shared among the
/// cores; `progress(done, total)` is called as each finishes.
pub fn bifurcation_diagram<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    slopes: &[f64],
    start: &(dyn Fn(f64) -> (SVector<f64, N>, SVector<f64, N>) + Sync),
    config: &DiagramConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<DiagramColumn>, SlopeError>
where
    R: Robot<N, M, NE>,
{
    let sloped: Vec<OnSlope<'_, R>> = slopes.iter().map(|&s| OnSlope::new(robot, s)).collect::<Result<_, _>>()?;
    let done = AtomicUsize::new(0);
    let simulation = SimConfig { max_steps: config.transient_steps + config.recorded_steps, ..config.simulation };
    Ok(crate::parallel::map_indices(slopes.len(), |k| {
        let (q, dq) = start(slopes[k]);
        let sim = simulate(&sloped[k], &ZeroTorque, &q, &dq, &simulation);
        let recorded = sim.steps.iter().skip(config.transient_steps);
        let column = DiagramColumn {
            slope: slopes[k],
            step_periods: recorded.clone().map(|s| s.t_impact - s.t_start).collect(),
            inter_leg_angles: recorded.map(|s| inter_leg_angle(robot, &s.q_minus)).collect(),
            stopped: (!matches!(sim.outcome, Outcome::StepLimit { .. })).then_some(sim.outcome),
        };
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, slopes.len());
        column
    }))
}

/// The angle between the legs (rad): at the hip, from the stance foot to the swing foot.
pub fn inter_leg_angle<R, const N: usize, const M: usize, const NE: usize>(robot: &R, q: &SVector<f64, N>) -> f64
where
    R: Robot<N, M, NE> + ?Sized,
{
    let hip = robot.hip_position(q);
    let (to_stance, to_swing) = (-hip, robot.swing_foot(q) - hip);
    let cross = to_stance[0] * to_swing[1] - to_stance[1] * to_swing[0];
    cross.atan2(to_stance.dot(&to_swing)).abs()
}
