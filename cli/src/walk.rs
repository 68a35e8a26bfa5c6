//! `biped walk`: design the optimal gait, prove it stable, simulate it from a perturbed start,
//! print a summary and write the figures, the animation and a page that shows them.

use crate::exit::Failure;
use crate::gains_arg::GainArgs;
use crate::limits_arg::LimitArgs;
use crate::numbers::parse_assignment;
use crate::optimize::{design_target, load_problem};
use crate::report::{Record, Skeleton, write_figures};
use crate::simulate::parse_perturbation;
use anyhow::{Context, Result, bail};
use biped::analysis::analyze_on_slope;
use biped::design::Target;
use biped::gait_file::AnalysisRecord;
use biped::simulation::outcome_record as outcome_json;
use biped::{GaitFile, Model};
use biped_model::RobotVisitor;
use biped_runtime::hzd::poincare::PoincareConfig;
use biped_runtime::hzd::{Gains, HzdController, VirtualConstraints};
use biped_runtime::simulate::{Perturbation, observed_contraction, peaks, perturb, simulate_on};
use biped_runtime::{OnSlope, Robot, SimConfig, impact_map};
use serde::Serialize;
use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `biped walk`.
#[derive(clap::Args)]
pub(crate) struct WalkArgs {
    /// A built-in robot or a path to a model file.
    #[arg(long, default_value = "three_link")]
    pub(crate) model: String,
    /// Average walking speed of the designed gait (m/s); the problem file's by default.
    #[arg(long)]
    pub(crate) speed: Option<f64>,
    /// The design problem; the model's built-in one (`model/problems/`) by default.
    #[arg(long, conflicts_with = "gait")]
    pub(crate) problem: Option<PathBuf>,
    /// Walk this gait file instead of designing one.
    #[arg(long)]
    pub(crate) gait: Option<PathBuf>,
    /// Start the design from this gait file (its columns 2 and up, theta_minus, dtheta_minus)
    /// instead of the problem file's guess.
    #[arg(long, conflicts_with = "gait")]
    pub(crate) init: Option<PathBuf>,
    /// Walk and draw a gait that is not stable in full order (exit 0 when the walk itself
    /// finishes); without it such a gait stops the run with exit code 3.
    #[arg(long)]
    pub(crate) allow_unstable: bool,
    /// Steps to simulate.
    #[arg(long, default_value_t = 20)]
    pub(crate) steps: usize,
    /// Perturbation of the post-impact start, as `dq1=+10%` (the default: the first velocity
    /// up 10 %).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) perturb: Option<String>,
    #[command(flatten)]
    pub(crate) gains: GainArgs,
    #[command(flatten)]
    pub(crate) limits: LimitArgs,
    /// Friction coefficient (design and impact checks); the problem file's, else 0.7.
    #[arg(long)]
    pub(crate) mu: Option<f64>,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    pub(crate) params: Vec<(String, f64)>,
    /// Ground slope (rad; positive = downhill in the walking direction), within +-0.5; the
    /// gait file's or the problem file's slope by default, else 0.
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    pub(crate) slope: Option<f64>,
    /// Step heights: a list `0.01,-0.02,...` (m, level after it) or `random:sigma=0.01,seed=7`.
    #[arg(long, value_parser = crate::terrain_arg::parse_terrain, allow_hyphen_values = true)]
    pub(crate) terrain: Option<crate::terrain_arg::TerrainArg>,
    /// The folder to write into.
    #[arg(long, default_value = "out")]
    pub(crate) out: PathBuf,
    /// Also measure the gait's robustness (a basin slice, pushes at the hip, walks on rough
    /// ground, as `biped robustness` computes them, into `robustness/`) and show the figures on
    /// the page.
    #[arg(long)]
    pub(crate) robustness: bool,
    #[command(flatten)]
    pub(crate) format: crate::report::Formats,
    /// Print summary.json instead of the table.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn run(args: &WalkArgs, out: &mut dyn Write) -> Result<()> {
    let clock = Instant::now();
    let model = Model::resolve(&args.model)?;
    model.require_hzd()?;
    if !(1..=MAX_STEPS).contains(&args.steps) {
        bail!("--steps must lie in 1..={MAX_STEPS}, got {}", args.steps);
    }
    let perturbation = match &args.perturb {
        Some(text) => parse_perturbation(text, &model)?,
        None => parse_perturbation(&format!("d{}=+10%", model.spec().coordinates[0]), &model)?,
    };
    let parameters = model.parameters(&args.params)?;
    let clock_design = Instant::now();
    let (gait_file, friction, slope, notes) = match &args.gait {
        Some(path) => {
            let file = GaitFile::read(path)?;
            file.check_model(model.name())?;
            let friction = args.mu.unwrap_or(biped_runtime::DEFAULT_FRICTION);
            if !(friction > 0.0 && friction.is_finite()) {
                bail!("--mu must be a positive friction coefficient");
            }
            let slope = file.slope_or(args.slope);
            (file, friction, slope, Vec::new())
        }
        None => {
            let (mut problem, speed) = load_problem(&model, args.problem.as_ref(), args.speed, None, args.mu)?;
            args.limits.apply(&mut problem, &model.spec().coordinates)?;
            let init = args.init.as_ref().map(GaitFile::read).transpose()?;
            if let Some(file) = &init {
                file.check_model(model.name())?;
            }
            let slope = args.slope.unwrap_or(problem.slope);
            let target = Target { speed, slope };
            let choice = args.gains.choice(problem.gains)?;
            let designed = design_target(&model, &parameters, &problem, init.as_ref(), target, &choice, args.allow_unstable)?;
            (designed.file, problem.problem.friction, slope, designed.notes)
        }
    };
    let design_s = clock_design.elapsed().as_secs_f64();
    let terrain = args.terrain.clone().unwrap_or_default();
    let gains = args.gains.gains_for(&gait_file)?;
    let visitor = Walk { gait_file, gains, perturbation, steps: args.steps, friction, slope, terrain: &terrain };
    // Visited on level ground: the walk puts the robot on its slope (the analysis takes the
    // slope's derivative).
    let mut run = model.visit(&parameters, 0.0, visitor)??;
    run.timings.design = design_s;
    if !run.analysis.stable && !args.allow_unstable {
        return Err(Failure::Unstable(format!(
            "the gait is not stable, so it was not walked: {} (pass --allow-unstable to walk and draw it anyway, or other gains: --eps)",
            run.analysis.verdict
        ))
        .into());
    }
    run.record.slope = slope;
    run.terrain = terrain.describe();
    let skeleton = Skeleton::new(&model, &parameters)?;
    run.record.actuators = model.spec().actuators.iter().map(|a| a.name.clone()).collect();
    // The gait's verdict, and whether the perturbed run bore it out.
    let mut verdict = run.analysis.verdict.clone();
    let walk_failure = (run.record.steps.len() < args.steps).then(|| {
        format!(
            "the walk failed: the perturbed run stopped after {} of {} steps: {}",
            run.record.steps.len(),
            args.steps,
            run.outcome_message
        )
    });
    if let Some(failure) = &walk_failure {
        verdict += &format!("; but {failure}");
    }
    let mut summary = Summary::new(&run, &skeleton, verdict.clone());
    let mut table = summary.table();
    let title = format!("biped walk: {} at {:.3} m/s", run.record.model, run.analysis.speed.unwrap_or(f64::NAN));

    let dir = &args.out;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let write =
        |name: &str, text: &str| std::fs::write(dir.join(name), text).with_context(|| format!("writing {}", dir.join(name).display()));
    write("gait.json", &(run.gait_file.to_json() + "\n"))?;
    write("trajectory.csv", &run.csv)?;
    let clock_robustness = Instant::now();
    let (robustness, extra) = match args.robustness {
        false => (None, Vec::new()),
        true => {
            let gains = run.gains;
            let mut walk = vec!["--model".to_owned(), args.model.clone(), "--gait".to_owned()];
            walk.push(dir.join("gait.json").to_string_lossy().into_owned());
            for (flag, value) in [("--slope", slope), ("--kp", gains.kp), ("--kd", gains.kd), ("--mu", friction)] {
                walk.extend([flag.to_owned(), value.to_string()]);
            }
            for (name, value) in &args.params {
                walk.extend(["--param".to_owned(), format!("{name}={value}")]);
            }
            let (summaries, figures) = crate::robustness::walk_report(&walk, &dir.join("robustness"), args.format)?;
            table.extend(robustness_rows(&summaries));
            (Some(summaries), figures)
        }
    };
    let robustness_s = clock_robustness.elapsed().as_secs_f64();
    let written = write_figures(dir, &run.record, &skeleton, (&title, &verdict, &table), &extra, args.format)?;
    let mut files = vec!["gait.json".to_owned(), "trajectory.csv".to_owned(), "summary.json".to_owned()];
    files.extend(extra.iter().flat_map(|f| args.format.files(&f.file)));
    files.extend(written.files.iter().cloned());
    summary.files = files.clone();
    let timings = TimingsSummary {
        design: run.timings.design,
        analysis: run.timings.analysis,
        simulation: run.timings.simulation,
        figures: written.figures_s,
        animation: written.animation_s,
        page_and_files: written.page_s,
        robustness: args.robustness.then_some(robustness_s),
        total: clock.elapsed().as_secs_f64(),
    };
    let line = timing_line(&timings);
    summary.timings_s = Some(timings);
    summary.robustness = robustness;
    write("summary.json", &(serde_json::to_string_pretty(&summary)? + "\n"))?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        writeln!(out, "{title}")?;
        for note in &notes {
            writeln!(out, "{note}")?;
        }
        let width = table.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        for (name, value) in &table {
            writeln!(out, "  {name:<width$}  {value}")?;
        }
        writeln!(out, "{verdict}")?;
        writeln!(out, "wrote {} files into {}: {}", files.len(), dir.display(), files.join(", "))?;
        writeln!(out, "{line}")?;
        writeln!(out, "open {} to see them all", Path::new(dir).join("index.html").display())?;
    }
    match walk_failure {
        Some(failure) => Err(Failure::WalkFailed(failure).into()),
        None => Ok(()),
    }
}

/// The most steps one walk simulates.
const MAX_STEPS: usize = 1000;
/// The most trajectory samples one walk keeps.
const MAX_SAMPLES: usize = 2_000_000;

struct Walk<'a> {
    gait_file: GaitFile,
    gains: Gains,
    perturbation: Vec<Perturbation>,
    steps: usize,
    friction: f64,
    slope: f64,
    terrain: &'a crate::terrain_arg::TerrainArg,
}

/// Seconds per stage.
#[derive(Debug, Clone, Copy, Default)]
struct Timings {
    design: f64,
    analysis: f64,
    simulation: f64,
}

/// The robot-independent results of the run.
struct WalkRun {
    gait_file: GaitFile,
    gains: Gains,
    analysis: AnalysisRecord,
    record: Record,
    csv: String,
    outcome: Value,
    outcome_message: String,
    sim_peak_torque: Vec<f64>,
    sim_peak_friction: f64,
    timings: Timings,
    /// The terrain walked, as `--terrain` described it.
    terrain: Value,
}

impl RobotVisitor for Walk<'_> {
    type Output = Result<WalkRun>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, level: &R) -> Result<WalkRun> {
        let mut timings = Timings::default();
        let gait = self.gait_file.gait::<M>()?;
        let clock = Instant::now();
        let (analyzed, analysis) = analyze_on_slope(level, &gait, self.gains, self.slope, &PoincareConfig::default())?;
        let sloped = OnSlope::new(level, self.slope)?;
        let robot = &sloped;
        timings.analysis = clock.elapsed().as_secs_f64();
        let zd = &analyzed.zero_dynamics;
        if !zd.exists {
            bail!("the gait cannot walk: {}", analysis.verdict);
        }
        let clock = Instant::now();
        let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY)?;
        let (q0, dq0) = perturb(&impact.q_plus, &impact.dq_plus, &self.perturbation);
        let period = zd.period.unwrap_or(1.0);
        let duration = 3.0 * period * self.steps as f64 + 1.0;
        // Samples every millisecond, fewer for very long runs (they are for drawing).
        let interval = (duration / MAX_SAMPLES as f64).max(1e-3);
        let config = SimConfig { duration, max_steps: self.steps, friction: self.friction, ..SimConfig::walking() }
            .with_samples(interval, (duration / interval) as usize + 2);
        let controller = HzdController::new(robot, &gait, self.gains);
        let sim = simulate_on(robot, &controller, &q0, &dq0, &config, self.terrain.terrain());
        let record = Record::from_simulation(robot, &gait, zd, &sim, self.friction);
        let csv = biped::simulation::Samples::from(&sim.samples[..]).csv(&robot.coordinate_names());
        let peaks = peaks(&sim.samples);
        timings.simulation = clock.elapsed().as_secs_f64();
        Ok(WalkRun {
            gait_file: self.gait_file,
            gains: self.gains,
            analysis,
            record,
            csv,
            outcome: outcome_json(&sim.outcome),
            outcome_message: sim.outcome.to_string(),
            sim_peak_torque: peaks.torque.iter().copied().collect(),
            sim_peak_friction: peaks.friction_ratio,
            timings,
            terrain: Value::Null,
        })
    }
}

/// `summary.json`: the design's key numbers, the analysis and what the simulation showed.
#[derive(Serialize)]
struct Summary<'a> {
    model: &'a str,
    slope: f64,
    terrain: &'a Value,
    speed: Option<f64>,
    step_length: f64,
    period: Option<f64>,
    cost: Option<f64>,
    peak_torque: &'a Option<Vec<f64>>,
    actuators: &'a [String],
    torso_lean_range: Option<[f64; 2]>,
    peak_friction_ratio: Option<f64>,
    min_normal_force: Option<f64>,
    impact_impulse: &'a Option<Vec<f64>>,
    delta_zero_sq: f64,
    poincare_eigenvalues: &'a Option<Vec<[f64; 2]>>,
    spectral_radius: Option<f64>,
    stable: bool,
    hzd_stable: bool,
    verdict: &'a str,
    walk_verdict: String,
    analysis: &'a AnalysisRecord,
    gait: &'a GaitFile,
    simulation: SimulationSummary<'a>,
    files: Vec<String>,
    timings_s: Option<TimingsSummary>,
    /// With `--robustness`: the summaries of `biped robustness basin`, `push` and `mfpt`.
    #[serde(skip_serializing_if = "Option::is_none")]
    robustness: Option<Value>,
}

/// What the perturbed run showed.
#[derive(Serialize)]
struct SimulationSummary<'a> {
    steps: usize,
    t_end: Option<f64>,
    outcome: &'a Value,
    distance_to_fixed_point: Vec<f64>,
    observed_contraction_per_step: Option<f64>,
    peak_torque: &'a [f64],
    peak_friction_ratio: f64,
}

/// Seconds per stage, the figures' included.
#[derive(Serialize)]
struct TimingsSummary {
    design: f64,
    analysis: f64,
    simulation: f64,
    figures: f64,
    animation: f64,
    page_and_files: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    robustness: Option<f64>,
    total: f64,
}

impl<'a> Summary<'a> {
    fn new(run: &'a WalkRun, skeleton: &Skeleton, walk_verdict: String) -> Self {
        let a = &run.analysis;
        let record = &run.record;
        let leans: Vec<f64> = record.hzd.iter().flat_map(|h| h.orbit.q.iter()).filter_map(|q| skeleton.torso_lean(q)).collect();
        let torso_lean_range = (!leans.is_empty())
            .then(|| [leans.iter().copied().fold(f64::INFINITY, f64::min), leans.iter().copied().fold(f64::NEG_INFINITY, f64::max)]);
        let distances: Vec<f64> = record.steps.iter().filter_map(|s| s.distance).collect();
        Self {
            model: &record.model,
            slope: record.slope,
            terrain: &run.terrain,
            speed: a.speed,
            step_length: a.step_length,
            period: a.period,
            cost: a.cost,
            peak_torque: &a.peak_torque,
            actuators: &record.actuators,
            torso_lean_range,
            peak_friction_ratio: a.max_friction_ratio,
            min_normal_force: a.min_normal_force,
            impact_impulse: &a.impact_impulse,
            delta_zero_sq: a.delta_zero_sq,
            poincare_eigenvalues: &a.poincare_eigenvalues,
            spectral_radius: a.spectral_radius,
            stable: a.stable,
            hzd_stable: a.hzd_stable,
            verdict: &a.verdict,
            walk_verdict,
            analysis: a,
            gait: &run.gait_file,
            simulation: SimulationSummary {
                steps: record.steps.len(),
                t_end: record.rows.last().map(|r| r.t),
                outcome: &run.outcome,
                observed_contraction_per_step: observed_contraction(&distances),
                distance_to_fixed_point: distances,
                peak_torque: &run.sim_peak_torque,
                peak_friction_ratio: run.sim_peak_friction,
            },
            files: Vec::new(),
            timings_s: None,
            robustness: None,
        }
    }

    /// The summary table's rows.
    fn table(&self) -> Vec<(String, String)> {
        let number = |v: Option<f64>, digits: usize, unit: &str| v.map_or("-".to_owned(), |x| format!("{x:.digits$}{unit}"));
        let list = |v: Option<&[f64]>, digits: usize| match v {
            Some(items) => items.iter().map(|x| format!("{x:.digits$}")).collect::<Vec<_>>().join(", "),
            None => "-".to_owned(),
        };
        let eigenvalues = match self.poincare_eigenvalues {
            Some(items) => items
                .iter()
                .map(|&[re, im]| if im == 0.0 { format!("{re:.4}") } else { format!("{re:.4}{im:+.4}i") })
                .collect::<Vec<_>>()
                .join(", "),
            None => "-".to_owned(),
        };
        let sim = &self.simulation;
        let kind = sim.outcome["kind"].as_str().unwrap_or("-");
        // Rows that do not apply to the robot (a torso lean without a torso) are left out.
        let torso = self.torso_lean_range.map(|r| ("torso lean range".to_owned(), format!("{} rad", list(Some(&r[..]), 4))));
        let mut rows = vec![
            ("speed".into(), number(self.speed, 4, " m/s")),
            ("step length".into(), number(Some(self.step_length), 4, " m")),
            ("period".into(), number(self.period, 4, " s")),
            ("cost J".into(), number(self.cost, 3, " N^2 m s")),
            (format!("peak torque ({})", self.actuators.join(", ")), format!("{} N m", list(self.peak_torque.as_deref(), 2))),
            ("peak friction ratio".into(), number(self.peak_friction_ratio, 4, "")),
            ("min normal force".into(), number(self.min_normal_force, 2, " N")),
            ("impact impulse".into(), format!("{} N s", list(self.impact_impulse.as_deref(), 3))),
            ("delta_zero^2".into(), number(Some(self.delta_zero_sq), 6, "")),
            ("full-order eigenvalues".into(), eigenvalues),
            (
                "simulated steps".into(),
                format!(
                    "{} ({kind}); contraction per step {} (delta_zero^2 predicts {})",
                    sim.steps,
                    number(sim.observed_contraction_per_step, 4, ""),
                    number(Some(self.delta_zero_sq), 4, "")
                ),
            ),
        ];
        if let Some(row) = torso {
            rows.insert(5, row);
        }
        rows
    }
}

/// The summary table's rows of `--robustness`.
fn robustness_rows(summaries: &Value) -> Vec<(String, String)> {
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let (basin, push) = (&summaries["basin"], &summaries["push"]);
    let mut rows = vec![
        ("basin of attraction (slice)".to_owned(), format!("{:.1} % of the starts converge", 100.0 * number(&basin["fraction"]))),
        (
            "weakest push survived (hip)".to_owned(),
            format!(
                "{:.2} N s forward, {:.2} N s backward",
                number(&push["weakest_forward"]["impulse"]),
                number(&push["weakest_backward"]["impulse"])
            ),
        ),
    ];
    for row in summaries["mfpt"]["estimates"].as_array().into_iter().flatten() {
        let sigma = number(&row["sigma"]);
        rows.push((
            format!("MFPT at sigma = {} mm", 1e3 * sigma),
            format!("{:.1} steps ({} falls)", number(&row["mfpt"]), row["failures"]),
        ));
    }
    rows
}

fn timing_line(t: &TimingsSummary) -> String {
    let ms = |s: f64| format!("{:.0} ms", 1e3 * s);
    format!(
        "time: design {}, analysis {}, simulation {}, {}figures {} and animation {} (side by side), page and files {}; total {}",
        ms(t.design),
        ms(t.analysis),
        ms(t.simulation),
        t.robustness.map_or(String::new(), |r| format!("robustness {}, ", ms(r))),
        ms(t.figures),
        ms(t.animation),
        ms(t.page_and_files),
        ms(t.total)
    )
}
