//! Gait design as a program uses it: design, choose the output gains that make the gait
//! stable in full order, then the gait file; a sweep over speeds, each design warm-started
//! from its neighbour's; and continuation, for a target the problem's guess does not reach.

use crate::gait_file::WaypointRecord;
use crate::{GaitFile, InitialGuess, Model, Problem};
use biped_model::RobotVisitor;
use biped_runtime::hzd::design::{DesignError, DesignStart, DesignedGait, GaitProblem, design_gait_observed};
use biped_runtime::hzd::poincare::PoincareConfig;
use biped_runtime::hzd::{
    AnalysisError, DEFAULT_NODES, GainSearch, GainSearchError, Gains, Gait, GaitAnalysis, VirtualConstraints, analyze_gait,
    analyze_zero_dynamics, stabilizing_gains,
};
use biped_runtime::optimize::{Observer, SqpConfig};
use biped_runtime::robustness::FixedPointError;

/// How the output gains of a designed gait are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GainChoice {
    /// These gains; the gait must be stable under them.
    Fixed(Gains),
    /// The first time constant of the search that puts every full-order eigenvalue within
    /// `1 - margin` ([`stabilizing_gains`]).
    Search(GainSearch),
}

impl Default for GainChoice {
    fn default() -> Self {
        Self::Search(GainSearch::default())
    }
}

/// A designed gait, its analysis and its gait file.
#[derive(Debug, Clone)]
pub struct Design<const N: usize, const M: usize> {
    /// What the optimizer found.
    pub designed: DesignedGait<M>,
    /// Its analysis under the gains chosen.
    pub analysis: GaitAnalysis<N, M>,
    /// The gait file (the keys `biped optimize` writes, the gains among them).
    pub file: GaitFile,
}

/// Why a design gave no stable, analyzed gait.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignFailure {
    /// The optimizer failed.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The designed gait could not be analyzed.
    #[error("the designed gait could not be analyzed: {0}")]
    Analysis(#[from] AnalysisError),
    /// The gait was designed, but no gains allowed make it stable in full order. `gait` is its
    /// file under the best gains found (or the fixed ones), for a user who wants it anyway.
    #[error("the gait was designed (J = {cost:.4} N^2 m s) but is not stable in full order: {error}", cost = gait.cost.unwrap_or(f64::NAN))]
    Unstable {
        /// Why no gains work.
        error: GainSearchError,
        /// The unstable gait's file.
        gait: Box<GaitFile>,
    },
}

impl DesignFailure {
    /// A failure continuation may mend: the optimizer's own (not converged, infeasible), or an
    /// optimum that cannot be analyzed (its full-order map falls: far from the problem's own
    /// gait, the design can converge to another family of gaits, which continuation avoids by
    /// following the problem's own).
    fn continuation_may_mend(&self) -> bool {
        matches!(
            self,
            Self::Design(DesignError::NotConverged { .. } | DesignError::Infeasible { .. } | DesignError::Evaluation(_))
                | Self::Analysis(_)
        )
    }
}

/// Designs the gait of `problem` from `start` on `robot` (on the slope it stands on, `slope`
/// recorded in the file), then chooses its gains by `gains`. `observe(stats, cost)` sees every
/// SQP iteration.
pub fn design<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    start: &DesignStart<M>,
    slope: f64,
    gains: &GainChoice,
    observe: &mut Observer<'_>,
) -> Result<Design<N, M>, DesignFailure>
where
    R: VirtualConstraints<N, M, NE>,
{
    let designed = design_gait_observed(robot, problem, start, &SqpConfig::default(), observe)?;
    let (analysis, unstable) = choose_gains(robot, &designed.gait, gains)?;
    let file = GaitFile::designed(robot, &designed, &analysis, slope);
    match unstable {
        None => Ok(Design { designed, analysis, file }),
        Some(error) => Err(DesignFailure::Unstable { error, gait: Box::new(file) }),
    }
}

/// The gait's analysis under the gains `choice` gives, with why it is not stable when no gains
/// work (the analysis then under the best gains tried, or the fixed ones).
pub fn choose_gains<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
    choice: &GainChoice,
) -> Result<(GaitAnalysis<N, M>, Option<GainSearchError>), AnalysisError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let fixed = |gains: Gains, error: Option<GainSearchError>| -> Result<_, AnalysisError> {
        let analysis = analyze_gait(robot, gait, gains)?;
        let error = error.or_else(|| {
            (!analysis.stable()).then(|| GainSearchError::FixedUnstable {
                kp: gains.kp,
                kd: gains.kd,
                radius: analysis.spectral_radius().unwrap_or(f64::NAN),
                delta_zero_sq: analysis.zero_dynamics.delta_zero_sq,
            })
        });
        Ok((analysis, error))
    };
    match choice {
        GainChoice::Fixed(gains) => fixed(*gains, None),
        GainChoice::Search(search) => match stabilizing_gains(robot, gait, search, &PoincareConfig::default()) {
            Ok(analysis) => Ok((analysis, None)),
            Err(GainSearchError::Analysis(e)) => Err(e),
            Err(error) => {
                let best = match &error {
                    GainSearchError::NoneStable { best_eps, .. } if best_eps.is_finite() => Gains::from_epsilon(*best_eps),
                    _ => Gains::default(),
                };
                fixed(best, Some(error))
            }
        },
    }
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
    gains: &GainChoice,
    observe: &mut Observer<'_>,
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
            Err(DesignFailure::Unstable { gait, .. }) => match (gait.gait::<M>(), gait.dtheta_minus) {
                (Ok(g), Some(rate)) => DesignStart::from_gait(&g, rate),
                _ => given,
            },
            Err(_) => given,
        });
        out[k] = Some(result);
    }
    out.into_iter().flatten().collect()
}

/// A speed and a slope to design at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// m/s.
    pub speed: f64,
    /// rad, positive downhill.
    pub slope: f64,
}

/// One design on the way to a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Where it designed.
    pub at: Target,
    /// Its SQP iterations.
    pub iterations: usize,
}

/// A design reached by continuation, or directly.
#[derive(Debug, Clone)]
pub struct Continued {
    /// The gait file at the target.
    pub file: GaitFile,
    /// The designs on the way, the target's last (one entry when the start reached it
    /// directly).
    pub path: Vec<Waypoint>,
    /// Why the direct design failed, when continuation was needed.
    pub direct_failure: Option<DesignFailure>,
    /// The optional limits were left out on the way and imposed at the target last.
    pub limits_last: bool,
}

impl Continued {
    /// One sentence on how the target was reached, when it took continuation.
    pub fn explanation(&self) -> Option<String> {
        let failure = self.direct_failure.as_ref()?;
        let first = self.path.first()?.at;
        let steps: Vec<String> = self.path.iter().skip(1).map(|w| format!("{:.4} m/s on {:+.4} rad", w.at.speed, w.at.slope)).collect();
        Some(format!(
            "continuation: the design from the start failed at the target ({failure}); so it started from the problem's own {:.4} m/s on {:+.4} rad, where the guess converges{}, and went on through {} ({} designs)",
            first.speed,
            first.slope,
            if self.limits_last { " without the optional limits (imposed last, at the target)" } else { "" },
            steps.join(", "),
            self.path.len()
        ))
    }
}

/// Halvings of the continuation step before giving up.
const MAX_HALVINGS: usize = 6;

/// Designs at `target` from `start` (the problem file's guess when `None`). When that fails
/// (the optimizer does not converge), designs from the guess at the problem's own speed and
/// slope instead, then steps toward the target along the straight line between them, each
/// design warm-started from the last, halving the step when one fails and doubling it after a
/// success (homotopy). A problem with optional limits (joint speeds, the foot's speed at
/// impact, a step length or period, a hip height) marches without them and imposes them last,
/// at the target, from the gait without them. The final design's gains are chosen by `gains`;
/// the others skip that.
pub fn design_toward(
    model: &Model,
    parameters: &[f64],
    problem: &Problem,
    start: Option<&InitialGuess>,
    target: Target,
    gains: &GainChoice,
    observe: &mut Observer<'_>,
) -> Result<Continued, crate::Error> {
    let guess = start.unwrap_or(&problem.initial);
    let relaxed = problem.problem.without_optional_limits();
    let limited = relaxed != problem.problem;
    // One design; `last` is the target's with every limit and its gains chosen.
    let at = |t: Target, from: &InitialGuess, last: bool, observe: &mut Observer<'_>| {
        let base = if last || !limited { &problem.problem } else { &relaxed };
        let problem = GaitProblem { speed: t.speed, ..base.clone() };
        let visitor = DesignAt { problem: &problem, start: from, slope: t.slope, gains: last.then_some(gains), observe };
        model.visit(parameters, t.slope, visitor)
    };
    let done = |reached: Reached, path: Vec<Waypoint>, direct_failure: Option<DesignFailure>| match reached.file {
        Some(mut file) => {
            if direct_failure.is_some() {
                let record = |w: &Waypoint| WaypointRecord { speed: w.at.speed, slope: w.at.slope, iterations: w.iterations };
                file.continuation = Some(path.iter().map(record).collect());
            }
            Ok(Continued { file, path, direct_failure, limits_last: limited })
        }
        None => unreachable!("the last design writes its file"),
    };
    let direct_failure = match at(target, guess, true, observe)? {
        Ok(reached) => {
            let path = vec![Waypoint { at: target, iterations: reached.iterations }];
            return done(reached, path, None);
        }
        Err(failure) if failure.continuation_may_mend() => failure,
        Err(failure) => return Err(failure.into()),
    };
    let anchor = Target { speed: problem.problem.speed, slope: problem.slope };
    let at_anchor = (anchor.speed - target.speed).abs() < 1e-12 && (anchor.slope - target.slope).abs() < 1e-12;
    if at_anchor && !limited {
        return Err(direct_failure.into());
    }
    let first = match at(anchor, &problem.initial, false, observe)? {
        Ok(reached) => reached,
        // Not even the problem's own speed designs from its guess: the first failure says more.
        Err(_) => return Err(direct_failure.into()),
    };
    let mut path = vec![Waypoint { at: anchor, iterations: first.iterations }];
    let mut from = first.next;
    let (mut reached_fraction, mut step) = (if at_anchor { 1.0 } else { 0.0_f64 }, 1.0_f64);
    let mut halvings = 0;
    while reached_fraction < 1.0 {
        let next = (reached_fraction + step).min(1.0);
        let point = Target {
            speed: anchor.speed + next * (target.speed - anchor.speed),
            slope: anchor.slope + next * (target.slope - anchor.slope),
        };
        let last = next >= 1.0 && !limited;
        match at(point, &from, last, observe)? {
            Ok(reached) => {
                path.push(Waypoint { at: point, iterations: reached.iterations });
                if last {
                    return done(reached, path, Some(direct_failure));
                }
                from = reached.next;
                reached_fraction = next;
                step *= 2.0;
            }
            Err(failure) if failure.continuation_may_mend() && halvings < MAX_HALVINGS => {
                step /= 2.0;
                halvings += 1;
            }
            Err(failure) => return Err(failure.into()),
        }
    }
    // At the target without the optional limits: now with them.
    let reached = at(target, &from, true, observe)??;
    path.push(Waypoint { at: target, iterations: reached.iterations });
    done(reached, path, Some(direct_failure))
}

/// What one design on the way hands on.
struct Reached {
    /// The start for the next design.
    next: InitialGuess,
    /// Its gait file, for the last design only.
    file: Option<GaitFile>,
    iterations: usize,
}

/// One design at a speed and slope; with `gains`, the final one (gains chosen, file written).
struct DesignAt<'a, 'o> {
    problem: &'a GaitProblem,
    start: &'a InitialGuess,
    slope: f64,
    gains: Option<&'a GainChoice>,
    observe: &'o mut Observer<'o>,
}

impl RobotVisitor for DesignAt<'_, '_> {
    type Output = Result<Reached, DesignFailure>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let start = self.start.start::<M>().map_err(DesignError::Start)?;
        let Some(gains) = self.gains else {
            let designed = design_gait_observed(robot, self.problem, &start, &SqpConfig::default(), self.observe)?;
            let next = InitialGuess::from_start(&DesignStart::from_gait(&designed.gait, designed.dtheta_minus));
            return Ok(Reached { next, file: None, iterations: designed.stats.iterations });
        };
        let d = design(robot, self.problem, &start, self.slope, gains, self.observe)?;
        let next = InitialGuess::from_start(&DesignStart::from_gait(&d.designed.gait, d.designed.dtheta_minus));
        Ok(Reached { next, iterations: d.designed.stats.iterations, file: Some(d.file) })
    }
}

/// The design start a gait file gives for `robot`: its Bezier columns 2 and up, `theta-`, and
/// its `dtheta_minus`, else the phase rate its own orbit ends with (a warm start from a gait
/// designed nearby).
pub fn gait_file_start<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    file: &GaitFile,
) -> Result<DesignStart<M>, crate::Error> {
    let orbit_rate = |gait: &Gait<M>| {
        let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).ok()?;
        zd.exists.then(|| (robot.phase_row() * zd.dq_minus)[0])
    };
    file.start::<M>(orbit_rate)?.ok_or_else(|| FixedPointError::NoOrbit.into())
}

impl InitialGuess {
    /// The guess of [`gait_file_start`] for `model` with `parameters` on slope `slope`.
    pub fn from_gait_file(model: &Model, parameters: &[f64], slope: f64, file: &GaitFile) -> Result<Self, crate::Error> {
        file.check_model(model.name())?;
        model.visit(parameters, slope, StartOf(file))?
    }
}

struct StartOf<'a>(&'a GaitFile);

impl RobotVisitor for StartOf<'_> {
    type Output = Result<InitialGuess, crate::Error>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        Ok(InitialGuess::from_start(&gait_file_start(robot, self.0)?))
    }
}
