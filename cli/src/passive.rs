//! `biped passive`: the robot with its motors off walking down a slope: its passive gait, the
//! gait followed in the slope through its period doublings, and the bifurcation diagram.

use crate::numbers::{parse_assignment, parse_list};
use crate::progress::Progress;
use crate::report::{BranchCurve, Formats, bifurcation_figure, phase_portrait_figure, save_figure};
use anyhow::{Context, Result, bail};
use biped::Model;
use biped::gait_file::SensitivityRecord;
use biped_model::PassiveVisitor;
use biped_runtime::passive::{
    Branch, ContinuationConfig, DiagramColumn, DiagramConfig, PassiveConfig, StartSearch, bifurcation_diagram, continue_in_slope,
    find_start, passive_gait, slope_sensitivity, start_from_branches,
};
use biped_runtime::simulate::{SimConfig, simulate};
use biped_runtime::{OnSlope, Robot, ZeroTorque};
use nalgebra::{DVector, SVector};
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Arguments of `biped passive`.
#[derive(clap::Args)]
pub(crate) struct PassiveArgs {
    /// A built-in robot or a path to a model file (no [hzd] section needed; motors are off).
    #[arg(long, default_value = "compass_gait")]
    model: String,
    /// Ground slope (rad, positive downhill), within (0, 0.5]; the first slope of --sweep.
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// A start for Newton's method: a post-impact state `q..,dq..` (2N numbers) or a JSON file
    /// with `fixed_point: {q, dq}` (what this command writes). Without it, a start is found by
    /// walking from a mid-stride pose until the steps repeat.
    #[arg(long, allow_hyphen_values = true)]
    guess: Option<String>,
    /// Follow the period-1 gait over the slopes `START:END:STEP` (rad), and every gait of
    /// doubled period born on it.
    #[arg(long, value_parser = parse_slopes, allow_hyphen_values = true)]
    sweep: Option<SlopeSweep>,
    /// With --sweep: also the brute-force bifurcation diagram at this many slopes over the
    /// sweep's range (236 steps discarded, 64 recorded at each).
    #[arg(long)]
    diagram: Option<usize>,
    /// Follow branches up to this period (steps).
    #[arg(long, default_value_t = 8)]
    max_period: usize,
    /// Friction coefficient of the impacts' validity check.
    #[arg(long, default_value_t = biped_runtime::DEFAULT_FRICTION)]
    mu: f64,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// The folder to write into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    #[command(flatten)]
    format: Formats,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The slopes of `--sweep`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SlopeSweep(Vec<f64>);

/// `START:END:STEP` of slopes, increasing or decreasing, every one a valid slope.
fn parse_slopes(text: &str) -> Result<SlopeSweep, String> {
    let parts: Vec<f64> = text
        .split(':')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("`{p}` is not a number (expected START:END:STEP)")))
        .collect::<Result<_, _>>()?;
    let [start, end, step] = parts[..] else { return Err("expected START:END:STEP, as 0.01:0.09:0.001".into()) };
    if !(step > 0.0 && start.is_finite() && end.is_finite()) {
        return Err("the sweep needs a positive STEP".into());
    }
    let count = ((end - start).abs() / step + 1e-9).floor() as usize + 1;
    if count > 10_000 {
        return Err(format!("{count} slopes is too many"));
    }
    let direction = if end >= start { 1.0 } else { -1.0 };
    let slopes: Vec<f64> = (0..count).map(|k| ((start + direction * step * k as f64) * 1e12).round() / 1e12).collect();
    for s in &slopes {
        crate::numbers::parse_slope(&s.to_string())?;
    }
    Ok(SlopeSweep(slopes))
}

pub(crate) fn run(args: &PassiveArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    let slopes = match (&args.sweep, args.slope) {
        (Some(sweep), _) => sweep.0.clone(),
        (None, Some(slope)) => vec![slope],
        (None, None) => bail!("give --slope GAMMA (rad, positive downhill) or --sweep START:END:STEP"),
    };
    if slopes.iter().any(|s| *s <= 0.0) {
        bail!(
            "a passive walker needs a downhill slope (gamma > 0): on level or uphill ground it loses energy at every impact and gains none"
        );
    }
    if args.diagram.is_some() && args.sweep.is_none() {
        bail!("--diagram draws over the range of --sweep: give --sweep START:END:STEP too");
    }
    if let Some(count) = args.diagram {
        if !(2..=2000).contains(&count) {
            bail!("--diagram takes 2 to 2000 slopes, got {count}");
        }
    }
    if !(1..=64).contains(&args.max_period) {
        bail!("--max-period must lie in 1..=64");
    }
    if args.mu.is_nan() || args.mu <= 0.0 {
        bail!("--mu must be a positive friction coefficient");
    }
    let n = model.spec().coordinates.len();
    let guess = match &args.guess {
        None => None,
        Some(text) => Some(read_guess(text, n, &model.spec().coordinates)?),
    };
    let parameters = model.parameters(&args.params)?;
    let visitor =
        Passive { slopes, guess, diagram: args.diagram, max_period: args.max_period, mu: args.mu, dir: &args.out, formats: args.format };
    let report = model.visit_passive(&parameters, visitor)??;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let name = if args.sweep.is_some() { "continuation.json" } else { "passive.json" };
    std::fs::write(args.out.join(name), serde_json::to_string_pretty(&report.json)? + "\n")?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report.json)?)?;
    } else {
        write!(out, "{}", report.text)?;
        let files: Vec<&str> = std::iter::once(name).chain(report.files.iter().map(String::as_str)).collect();
        writeln!(out, "wrote {} into {}", files.join(", "), args.out.display())?;
    }
    Ok(())
}

/// `q..,dq..` or a JSON file with `fixed_point: {q, dq}`.
fn read_guess(text: &str, n: usize, coordinates: &[String]) -> Result<Vec<f64>> {
    let values = if Path::new(text).exists() {
        /// What `--guess FILE` needs of a file `biped passive` wrote.
        #[derive(serde::Deserialize)]
        struct GuessFile {
            fixed_point: FixedPoint,
        }
        #[derive(serde::Deserialize)]
        struct FixedPoint {
            q: Vec<f64>,
            dq: Vec<f64>,
        }
        let file: GuessFile = serde_json::from_str(&std::fs::read_to_string(text)?)
            .with_context(|| format!("{text} has no fixed_point {{ q, dq }} (write one with `biped passive --slope ...`)"))?;
        [file.fixed_point.q, file.fixed_point.dq].concat()
    } else {
        parse_list(text).map_err(|e| anyhow::anyhow!("--guess is neither a file nor a list of numbers: {e}"))?.0
    };
    if values.len() != 2 * n || values.iter().any(|v| !v.is_finite()) {
        bail!("--guess needs {} finite numbers (post-impact {} and their velocities), got {}", 2 * n, coordinates.join(", "), values.len());
    }
    Ok(values)
}

struct Passive<'a> {
    slopes: Vec<f64>,
    guess: Option<Vec<f64>>,
    diagram: Option<usize>,
    max_period: usize,
    mu: f64,
    dir: &'a Path,
    formats: Formats,
}

struct PassiveReport {
    json: Value,
    text: String,
    files: Vec<String>,
}

impl PassiveVisitor for Passive<'_> {
    type Output = Result<PassiveReport>;

    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Result<PassiveReport> {
        let mut config = PassiveConfig::default();
        config.simulation.friction = self.mu;
        let first = OnSlope::new(robot, self.slopes[0])?;
        let guess = match &self.guess {
            Some(x) => DVector::from_column_slice(x),
            None => find_start(robot, self.slopes[0], &StartSearch::default(), &config)?,
        };
        if self.slopes.len() == 1 {
            let gait = passive_gait(&first, &guess, 1, &config)?;
            let released = robot.total_mass() * robot.gravity() * self.slopes[0].sin() * gait.step_length();
            let mut json = biped::passive::gait_record(&gait);
            json["model"] = robot.name().into();
            json["slope"] = self.slopes[0].into();
            json["mass_g_sin_slope_step_length"] = released.into();
            let sensitivity = slope_sensitivity(robot, self.slopes[0], &gait, &config).transpose()?;
            if let Some(s) = &sensitivity {
                json["slope_sensitivity"] = serde_json::to_value(SensitivityRecord::from(s))?;
            }
            let text = format!(
                "passive gait of {} on slope {} rad: {}\nperiod {:.6} s, step {:.6} m, speed {:.6} m/s\nenergy lost per impact {:.6} J = potential released per step {:.6} J (M g L sin gamma = {:.6} J)\nfixed point q+ = {:?}, dq+ = {:?}\nPoincare eigenvalues (trivial zero included): {}\n",
                robot.name(),
                self.slopes[0],
                if gait.stable() {
                    format!("stable (largest |eigenvalue| {:.6})", gait.spectral_radius())
                } else {
                    format!("unstable (largest |eigenvalue| {:.6})", gait.spectral_radius())
                },
                gait.period(),
                gait.step_length(),
                gait.speed(),
                gait.energy_lost_per_step(),
                gait.potential_released_per_step(),
                released,
                gait.fixed_point().0.iter().copied().collect::<Vec<f64>>(),
                gait.fixed_point().1.iter().copied().collect::<Vec<f64>>(),
                gait.eigenvalues.iter().map(|(re, im)| format!("{re:.6}{im:+.6}i")).collect::<Vec<_>>().join(", ")
            );
            let text = match &sensitivity {
                Some(s) => {
                    text + &format!(
                        "per 0.01 rad more slope: speed {:+.5} m/s, step length {:+.5} m, step time {:+.5} s\n",
                        0.01 * s.speed,
                        0.01 * s.step_length,
                        0.01 * s.duration
                    )
                }
                None => text,
            };
            return Ok(PassiveReport { json, text, files: Vec::new() });
        }
        let clock = Instant::now();
        let mut progress = Progress::new("continuation");
        let continuation_config = ContinuationConfig { passive: config, max_period: self.max_period, ..ContinuationConfig::default() };
        let result = continue_in_slope(robot, &self.slopes, &guess, &continuation_config, &mut |slope, period| {
            progress.status(&format!("slope {slope:.5} rad, period {period}, {:.1} s", clock.elapsed().as_secs_f64()));
        })?;
        progress.finish();
        let continuation_s = clock.elapsed().as_secs_f64();
        let mut text = format!(
            "{:>9} {:>7} {:>10} {:>9} {:>9} {:>12} {:>7}\n",
            "slope", "period", "step time", "step", "speed", "max |eig|", "stable"
        );
        for branch in &result.branches {
            for p in &branch.points {
                text += &format!(
                    "{:>9.5} {:>7} {:>10.6} {:>9.6} {:>9.6} {:>12.6} {:>7}\n",
                    p.slope,
                    branch.period_steps,
                    p.gait.period() / branch.period_steps as f64,
                    p.gait.step_length(),
                    p.gait.speed(),
                    p.gait.spectral_radius(),
                    p.gait.stable()
                );
            }
            if let Some(why) = &branch.ended {
                text += &format!("period-{} branch ended: {why}\n", branch.period_steps);
            }
        }
        for b in &result.bifurcations {
            text += &format!(
                "{} of the period-{} gait at slope {:.6} rad (bracket [{:.6}, {:.6}]; eigenvalue {:.5}{:+.5}i)\n",
                b.kind.name().replace('_', " "),
                b.period_steps,
                b.slope,
                b.bracket.0,
                b.bracket.1,
                b.eigenvalue.0,
                b.eigenvalue.1
            );
        }
        for failed in &result.failed_switches {
            text += &format!("no switch at slope {:.6}: {failed}\n", failed.bifurcation_slope());
        }
        text += &format!("continuation took {continuation_s:.2} s\n");
        let mut json = json!({
            "model": robot.name(),
            "slopes": self.slopes,
            "branches": result.branches.iter().map(|b| json!({
                "period_steps": b.period_steps,
                "ended": b.ended,
                "points": b.points.iter().map(|p| { let mut g = biped::passive::gait_record(&p.gait); g["slope"] = p.slope.into(); g }).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "bifurcations": result.bifurcations.iter().map(|b| json!({
                "kind": b.kind.name(), "slope": b.slope, "bracket": [b.bracket.0, b.bracket.1],
                "period_steps": b.period_steps, "eigenvalue": [b.eigenvalue.0, b.eigenvalue.1],
            })).collect::<Vec<_>>(),
            "failed_switches": result.failed_switches.iter().map(|f| json!({ "slope": f.bifurcation_slope(), "reason": f.to_string() })).collect::<Vec<_>>(),
            "seconds": continuation_s,
        });
        let mut files = Vec::new();
        if let Some(count) = self.diagram {
            let (diagram_json, diagram_text, diagram_files) = self.diagram(robot, &result.branches, count, &config)?;
            json["diagram"] = diagram_json;
            text += &diagram_text;
            files = diagram_files;
        }
        Ok(PassiveReport { json, text, files })
    }
}

impl Passive<'_> {
    /// The brute-force diagram over the sweep's range, its figure, and phase portraits of a
    /// period-2 and of a chaotic gait.
    fn diagram<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        &self,
        robot: &R,
        branches: &[Branch<N>],
        count: usize,
        config: &PassiveConfig,
    ) -> Result<(Value, String, Vec<String>)> {
        let (lo, hi) = (self.slopes[0].min(self.slopes[self.slopes.len() - 1]), self.slopes[0].max(self.slopes[self.slopes.len() - 1]));
        let slopes: Vec<f64> = (0..count).map(|k| lo + (hi - lo) * k as f64 / (count - 1) as f64).collect();
        let Some(start) = start_from_branches(branches) else { bail!("no period-1 gait to start the diagram's walks from") };
        let mut diagram_config = DiagramConfig::default();
        diagram_config.simulation.friction = config.simulation.friction;
        let clock = Instant::now();
        let progress = Mutex::new(Progress::new("bifurcation diagram"));
        let columns = bifurcation_diagram(robot, &slopes, &start, &diagram_config, &|done, total| {
            if let Ok(mut p) = progress.lock() {
                p.count("slopes", done, total, clock.elapsed().as_secs_f64());
            }
        })?;
        if let Ok(mut p) = progress.lock() {
            p.finish();
        }
        let seconds = clock.elapsed().as_secs_f64();
        let steps_walked: usize =
            columns.iter().map(|c| c.step_periods.len()).sum::<usize>() + columns.len() * diagram_config.transient_steps;
        let points: Vec<(f64, f64, f64)> =
            columns.iter().flat_map(|c| c.step_periods.iter().zip(&c.inter_leg_angles).map(|(&t, &a)| (c.slope, t, a))).collect();
        let curves: Vec<BranchCurve> = branches
            .iter()
            .map(|b| BranchCurve {
                period_steps: b.period_steps,
                points: b
                    .points
                    .iter()
                    .map(|p| {
                        let mut periods: Vec<f64> = p.gait.steps.iter().map(|s| s.duration).collect();
                        let mut angles: Vec<f64> = p.gait.steps.iter().map(|s| s.inter_leg_angle).collect();
                        periods.sort_by(f64::total_cmp);
                        angles.sort_by(f64::total_cmp);
                        (p.slope, periods, angles, p.gait.stable())
                    })
                    .collect(),
            })
            .collect();
        std::fs::create_dir_all(self.dir)?;
        save_figure(self.dir, "bifurcation", &bifurcation_figure(&points, &curves)?, self.formats)?;
        let mut files = vec!["bifurcation.png".to_owned(), "bifurcation.json".to_owned()];
        let column_json = |c: &DiagramColumn| {
            json!({
                "slope": c.slope, "step_periods": c.step_periods, "inter_leg_angles": c.inter_leg_angles,
                "distinct_periods": c.distinct_periods(), "stopped": c.stopped.as_ref().map(biped::simulation::outcome_record),
            })
        };
        let diagram = json!({
            "slopes": slopes, "transient_steps": diagram_config.transient_steps, "recorded_steps": diagram_config.recorded_steps,
            "columns": columns.iter().map(column_json).collect::<Vec<_>>(), "seconds": seconds, "steps_walked": steps_walked,
        });
        std::fs::write(self.dir.join("bifurcation.json"), serde_json::to_string_pretty(&diagram)? + "\n")?;
        let mut text = format!(
            "bifurcation diagram: {count} slopes, {steps_walked} steps in {seconds:.2} s ({:.0} steps/s); {} slopes fell\n",
            steps_walked as f64 / seconds.max(1e-9),
            columns.iter().filter(|c| c.stopped.is_some()).count()
        );
        // A stable period-2 gait, and a chaotic one (the most distinct step periods, at least 16).
        let period_two = branches.iter().filter(|b| b.period_steps == 2).flat_map(|b| &b.points).find(|p| p.gait.stable());
        let names: Vec<String> = robot.coordinate_names().iter().map(|s| (*s).to_owned()).collect();
        if let Some(p) = period_two {
            let (q, dq) = p.gait.fixed_point();
            let pieces = portrait(robot, p.slope, &q, &dq, 0, 8)?;
            let title = format!("A period-2 passive gait at slope {:.4} rad", p.slope);
            save_figure(self.dir, "period2_phase", &phase_portrait_figure(&title, &names, &pieces)?, self.formats)?;
            files.push("period2_phase.png".into());
            text += &format!("period-2 phase portrait at slope {:.5} rad\n", p.slope);
        }
        let chaotic = columns.iter().filter(|c| c.stopped.is_none() && c.distinct_periods() >= 16).max_by_key(|c| c.distinct_periods());
        if let Some(c) = chaotic {
            let (q, dq) = start(c.slope);
            let pieces = portrait(robot, c.slope, &q, &dq, diagram_config.transient_steps, 40)?;
            let title =
                format!("A chaotic passive gait at slope {:.4} rad ({} distinct step periods in 64 steps)", c.slope, c.distinct_periods());
            save_figure(self.dir, "chaos_phase", &phase_portrait_figure(&title, &names, &pieces)?, self.formats)?;
            files.push("chaos_phase.png".into());
            text += &format!("chaotic phase portrait at slope {:.5} rad ({} distinct step periods)\n", c.slope, c.distinct_periods());
        }
        Ok((diagram, text, files))
    }
}

/// Per coordinate, its `(q, dq)` path, one piece per step.
type Portrait = Vec<Vec<Vec<(f64, f64)>>>;

/// Each coordinate's `(q, dq)` over `steps` steps after `skip` steps, one piece per step.
fn portrait<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    slope: f64,
    q: &SVector<f64, N>,
    dq: &SVector<f64, N>,
    skip: usize,
    steps: usize,
) -> Result<Portrait> {
    let sloped = OnSlope::new(robot, slope)?;
    let config = SimConfig { max_steps: skip + steps, duration: 1e4, ..SimConfig::walking() }.with_samples(2e-3, 2_000_000);
    let sim = simulate(&sloped, &ZeroTorque, q, dq, &config);
    let mut pieces = vec![Vec::new(); N];
    for slice in sim.samples.chunk_by(|a, b| a.step == b.step).filter(|s| s[0].step >= skip) {
        for (i, coordinate) in pieces.iter_mut().enumerate() {
            coordinate.push(slice.iter().map(|s| (s.q[i], s.dq[i])).collect());
        }
    }
    Ok(pieces)
}
