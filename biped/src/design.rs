//! Gait design as a program uses it: design, then analyze under the output gains, then the
//! gait file; and a sweep over speeds, each design warm-started from its neighbour's.

use crate::GaitFile;
use biped_runtime::hzd::design::{DesignError, DesignStart, DesignedGait, GaitProblem, design_gait_observed};
use biped_runtime::hzd::{AnalysisError, Gains, GaitAnalysis, VirtualConstraints, analyze_gait};
use biped_runtime::optimize::{SqpConfig, SqpStats};

/// A designed gait, its analysis and its gait file.
#[derive(Debug, Clone)]
pub struct Design<const N: usize, const M: usize> {
    /// What the optimizer found.
    pub designed: DesignedGait<M>,
    /// Its analysis under the gains asked for.
    pub analysis: GaitAnalysis<N, M>,
    /// The gait file (the keys `biped optimize` writes).
    pub file: GaitFile,
}

/// Why a design gave no analyzed gait.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignFailure {
    /// The optimizer failed.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The designed gait could not be analyzed.
    #[error("the designed gait could not be analyzed: {0}")]
    Analysis(#[from] AnalysisError),
}

/// Designs the gait of `problem` from `start` on `robot` (on the slope it stands on, `slope`
/// recorded in the file), then analyzes it under `gains`. `observe(stats, cost)` sees every
/// SQP iteration.
pub fn design<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    start: &DesignStart<M>,
    slope: f64,
    gains: Gains,
    observe: &mut dyn FnMut(&SqpStats, f64),
) -> Result<Design<N, M>, DesignFailure>
where
    R: VirtualConstraints<N, M, NE>,
{
    let designed = design_gait_observed(robot, problem, start, &SqpConfig::default(), observe)?;
    let analysis = analyze_gait(robot, &designed.gait, gains)?;
    let file = GaitFile::designed(robot, &designed, &analysis, slope);
    Ok(Design { designed, analysis, file })
}

/// The order in which to visit `values`: the one nearest `anchor` first, then outwards, each
/// with the index of the neighbour it starts from.
pub fn marching_order(values: &[f64], anchor: f64) -> Vec<(usize, Option<usize>)> {
    let first = nearest(values, anchor);
    let mut order = vec![(first, None)];
    order.extend((first + 1..values.len()).map(|k| (k, Some(k - 1))));
    order.extend((0..first).rev().map(|k| (k, Some(k + 1))));
    order
}

/// The index of the value nearest `target` (0 for an empty list).
pub fn nearest(values: &[f64], target: f64) -> usize {
    (0..values.len()).min_by(|&a, &b| (values[a] - target).abs().total_cmp(&(values[b] - target).abs())).unwrap_or(0)
}

/// Designs at every speed of `speeds`, starting from `start` at the speed nearest the
/// problem's and marching outwards, each speed warm-started from the nearest gait designed
/// before it on its side (or from `start` when there is none).
pub fn design_speeds<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    start: &DesignStart<M>,
    speeds: &[f64],
    slope: f64,
    gains: Gains,
    observe: &mut dyn FnMut(&SqpStats, f64),
) -> Vec<Result<Design<N, M>, DesignFailure>>
where
    R: VirtualConstraints<N, M, NE>,
{
    let mut out: Vec<Option<Result<Design<N, M>, DesignFailure>>> = (0..speeds.len()).map(|_| None).collect();
    // The start each speed hands on: its own gait, or the one it was given when it failed.
    let mut hand_on: Vec<Option<DesignStart<M>>> = vec![None; speeds.len()];
    for (k, neighbour) in marching_order(speeds, problem.speed) {
        let given = neighbour.and_then(|n| hand_on[n].clone()).unwrap_or_else(|| start.clone());
        let problem = GaitProblem { speed: speeds[k], ..problem.clone() };
        let result = design(robot, &problem, &given, slope, gains, observe);
        hand_on[k] = Some(match &result {
            Ok(d) => DesignStart::from_gait(&d.designed.gait, d.designed.dtheta_minus),
            Err(_) => given,
        });
        out[k] = Some(result);
    }
    out.into_iter().flatten().collect()
}
