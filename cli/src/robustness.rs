//! `biped robustness`: how large a disturbance a gait survives. `basin`: a 2-D slice of the
//! basin of attraction on the post-impact section, for an HZD gait or a passive one.

use crate::gains_arg::GainArgs;
use crate::numbers::{parse_assignment, parse_slope};
use crate::progress::Progress;
use crate::report::basin_figure;
use crate::simulate::{outcome_json, state_index};
use anyhow::{Context, Result, bail};
use biped::{GaitFile, Model};
use biped_model::{PassiveVisitor, RobotVisitor};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, VirtualConstraints, analyze_zero_dynamics};
use biped_runtime::passive::{PassiveConfig, StartSearch, find_start, passive_gait};
use biped_runtime::robustness::{Basin, BasinConfig, Class, FixedPoint, Verdict, basin_slice};
use biped_runtime::{Controller, OnSlope, Robot, SimConfig, ZeroTorque, impact_map, simulate};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `biped robustness`.
#[derive(clap::Args)]
pub(crate) struct RobustnessArgs {
    #[command(subcommand)]
    command: RobustnessCommand,
}

#[derive(clap::Subcommand)]
enum RobustnessCommand {
    /// A 2-D slice of the basin of attraction through the gait's fixed point: every start
    /// walked until it converges, fails or runs out of steps; a heat map, CSV and JSON.
    Basin(BasinArgs),
}

/// Arguments of `biped robustness basin`.
#[derive(clap::Args)]
struct BasinArgs {
    /// A built-in robot or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// The HZD gait whose basin to map.
    #[arg(long, conflicts_with = "passive")]
    gait: Option<PathBuf>,
    /// Map the passive gait on --slope instead (motors off).
    #[arg(long)]
    passive: bool,
    /// Ground slope (rad, positive downhill); the gait file's by default, else 0.
    #[arg(long, value_parser = parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// The two entries of the post-impact state along the slice's axes, as `dq1,q1`.
    #[arg(long, default_value = "dq1,q1")]
    axes: String,
    /// The ranges of the two axes, `lo:hi,lo:hi` (rad, rad/s); by default the fixed point's
    /// value +- 20 % (at least +- 0.1).
    #[arg(long, allow_hyphen_values = true)]
    range: Option<String>,
    /// Cells along the two axes, as `50x50`.
    #[arg(long, default_value = "50x50")]
    grid: String,
    /// Steps walked from each start at most.
    #[arg(long, default_value_t = 30)]
    steps: usize,
    /// Converged within this fraction of `1 + |x*|` of the fixed point.
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    #[command(flatten)]
    gains: GainArgs,
    /// Friction coefficient of the impacts' validity check.
    #[arg(long, default_value_t = biped_runtime::DEFAULT_FRICTION)]
    mu: f64,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// The folder to write `basin.png`, `basin.csv` and `basin.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print `basin.json` without its cells.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &RobustnessArgs, out: &mut dyn Write) -> Result<()> {
    match &args.command {
        RobustnessCommand::Basin(basin) => run_basin(basin, out),
    }
}

/// The most steps a start may walk.
const MAX_STEPS: usize = 10_000;

fn run_basin(args: &BasinArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    let coordinates = &model.spec().coordinates;
    let names: Vec<&str> = args.axes.split(',').map(str::trim).collect();
    let [first, second] = names[..] else { bail!("--axes needs two names, as dq1,q1; got `{}`", args.axes) };
    let axes = [state_index(first, coordinates)?, state_index(second, coordinates)?];
    let grid = parse_grid(&args.grid)?;
    if !(1..=MAX_STEPS).contains(&args.steps) {
        bail!("--steps must lie in 1..={MAX_STEPS}, got {}", args.steps);
    }
    if !(args.tolerance > 0.0 && args.tolerance < 1.0) {
        bail!("--tolerance must lie in (0, 1), got {}", args.tolerance);
    }
    if !(args.mu > 0.0 && args.mu.is_finite()) {
        bail!("--mu must be a positive friction coefficient, got {}", args.mu);
    }
    let ranges = args.range.as_deref().map(parse_ranges).transpose()?;
    let parameters = model.parameters(&args.params)?;
    let mut config = BasinConfig { steps: args.steps, tolerance: args.tolerance, ..BasinConfig::default() };
    config.simulation.friction = args.mu;
    let slice = Slice { axes, ranges, grid, config };
    let clock = Instant::now();
    let (report, slope) = match &args.gait {
        Some(path) => {
            model.require_hzd()?;
            let file = GaitFile::read(path)?;
            file.check_model(model.name())?;
            let slope = file.slope_or(args.slope);
            (model.visit(&parameters, slope, Hzd { file: &file, gains: args.gains.gains()?, slice })??, slope)
        }
        None if args.passive => {
            let slope = args.slope.context("--passive needs --slope (a downhill slope, rad)")?;
            (model.visit_passive(&parameters, Passive { slope, slice })??, slope)
        }
        None => bail!("give --gait FILE for an HZD gait, or --passive --slope S for the passive one"),
    };
    let seconds = clock.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let labels = [first, second];
    let png = basin_figure(&report.basin, &report.ranges, grid, labels, report.centre, &format!("{} on slope {slope} rad", model.name()))?;
    let write = |name: &str, bytes: &[u8]| {
        let path = args.out.join(name);
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };
    write("basin.png", &png)?;
    write("basin.csv", csv(&report.basin, labels).as_bytes())?;
    let mut summary = summary(&report, model.name(), slope, labels, grid, &config, seconds);
    let mut with_cells = summary.clone();
    with_cells["cells"] = report.basin.cells.iter().map(|c| cell_json(&c.verdict, c.index, c.at)).collect();
    write("basin.json", (serde_json::to_string_pretty(&with_cells)? + "\n").as_bytes())?;
    summary["files"] = json!(["basin.png", "basin.csv", "basin.json"]);
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        let counts = &summary["counts"];
        writeln!(
            out,
            "basin of attraction of {} on slope {slope} rad: {}x{} starts over {first} in [{:.4}, {:.4}] and {second} in [{:.4}, {:.4}]",
            model.name(),
            grid[0],
            grid[1],
            report.ranges[0].0,
            report.ranges[0].1,
            report.ranges[1].0,
            report.ranges[1].1
        )?;
        writeln!(
            out,
            "{:.1} % converge ({} converged, {} failed, {} neither); failures: {}",
            100.0 * report.basin.fraction,
            counts["converged"],
            counts["failed"],
            counts["neither"],
            summary["failures"]
        )?;
        writeln!(
            out,
            "{} steps in {seconds:.2} s ({:.0} steps/s); wrote basin.png, basin.csv and basin.json into {}",
            summary["steps_walked"],
            summary["steps_per_second"].as_f64().unwrap_or(f64::NAN),
            args.out.display()
        )?;
    }
    Ok(())
}

/// `NxM`, each within 1..=4096.
fn parse_grid(text: &str) -> Result<[usize; 2]> {
    let parts: Vec<&str> = text.split('x').collect();
    let cells = |p: &str| p.trim().parse::<usize>().ok().filter(|n| (1..=biped_runtime::robustness::MAX_CELLS).contains(n));
    match parts[..] {
        [a, b] => match (cells(a), cells(b)) {
            (Some(a), Some(b)) => Ok([a, b]),
            _ => bail!("--grid needs 1 to {} cells along each axis, as 50x50; got `{text}`", biped_runtime::robustness::MAX_CELLS),
        },
        _ => bail!("--grid needs two counts, as 50x50; got `{text}`"),
    }
}

/// `lo:hi,lo:hi`.
fn parse_ranges(text: &str) -> Result<[(f64, f64); 2]> {
    let range = |part: &str| -> Option<(f64, f64)> {
        let (lo, hi) = part.split_once(':')?;
        let (lo, hi) = (lo.trim().parse::<f64>().ok()?, hi.trim().parse::<f64>().ok()?);
        (lo.is_finite() && hi.is_finite() && lo < hi).then_some((lo, hi))
    };
    let parts: Vec<&str> = text.split(',').collect();
    match parts[..] {
        [a, b] => match (range(a), range(b)) {
            (Some(a), Some(b)) => Ok([a, b]),
            _ => bail!("--range needs two finite ranges with lo < hi, as -2:-0.5,-0.4:-0.2; got `{text}`"),
        },
        _ => bail!("--range needs two ranges, as -2:-0.5,-0.4:-0.2; got `{text}`"),
    }
}

/// What the slice is: its axes, ranges (the default around the fixed point when `None`),
/// grid and walking.
#[derive(Clone, Copy)]
struct Slice {
    axes: [usize; 2],
    ranges: Option<[(f64, f64); 2]>,
    grid: [usize; 2],
    config: BasinConfig,
}

/// A computed slice, robot-independent.
struct Report {
    basin: Basin,
    ranges: [(f64, f64); 2],
    /// The fixed point's values on the two axes.
    centre: (f64, f64),
}

impl Slice {
    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Result<Report> {
        let (q, dq) = &fixed.post_impact;
        let value = |k: usize| if k < N { q[k] } else { dq[k - N] };
        let centre = (value(self.axes[0]), value(self.axes[1]));
        let around = |v: f64| {
            let half = (0.2 * v.abs()).max(0.1);
            (v - half, v + half)
        };
        let ranges = self.ranges.unwrap_or([around(centre.0), around(centre.1)]);
        let mut progress = Progress::new("basin of attraction");
        progress.status(&format!("{} starts", self.grid[0] * self.grid[1]));
        let basin = basin_slice(robot, controller, fixed, self.axes, ranges, self.grid, &self.config)?;
        progress.finish();
        Ok(Report { basin, ranges, centre })
    }
}

struct Hzd<'a> {
    file: &'a GaitFile,
    gains: Gains,
    slice: Slice,
}

impl RobotVisitor for Hzd<'_> {
    type Output = Result<Report>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let gait = self.file.gait::<M>()?;
        let zd = analyze_zero_dynamics(robot, &gait, DEFAULT_NODES)?;
        if !zd.exists {
            bail!("the gait has no periodic orbit (zeta does not stay positive along the step): it has no basin");
        }
        let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY)?;
        let fixed = FixedPoint { post_impact: (impact.q_plus, impact.dq_plus), pre_impact: (zd.q_minus, zd.dq_minus) };
        let controller = HzdController::new(robot, &gait, self.gains);
        self.slice.run(robot, &controller, &fixed)
    }
}

struct Passive {
    slope: f64,
    slice: Slice,
}

impl PassiveVisitor for Passive {
    type Output = Result<Report>;

    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let config = PassiveConfig::default();
        let sloped = OnSlope::new(robot, self.slope)?;
        let start = find_start(robot, self.slope, &StartSearch::default(), &config)?;
        let gait = passive_gait(&sloped, &start, 1, &config)?;
        let (q, dq) = gait.fixed_point();
        let step = simulate(&sloped, &ZeroTorque, &q, &dq, &SimConfig { max_steps: 1, ..self.slice.config.simulation });
        let Some(record) = step.steps.first() else { bail!("the passive gait's step does not end in an impact: {}", step.outcome) };
        let fixed = FixedPoint { post_impact: (q, dq), pre_impact: (record.q_minus, record.dq_minus) };
        self.slice.run(&sloped, &ZeroTorque, &fixed)
    }
}

/// The class's name in files.
fn class_name(class: Class) -> &'static str {
    match class {
        Class::Converged => "converged",
        Class::Failed => "failed",
        Class::Neither => "neither",
    }
}

/// The steps a start walked (a failed one counts the step it failed in).
fn steps_walked(verdict: &Verdict, limit: usize) -> usize {
    match verdict {
        Verdict::Converged { steps } => *steps,
        Verdict::Failed { step, .. } => step + 1,
        Verdict::Neither { .. } => limit,
    }
}

fn cell_json(verdict: &Verdict, (i, j): (usize, usize), (x, y): (f64, f64)) -> Value {
    let mut cell = json!({ "i": i, "j": j, "x": x, "y": y, "class": class_name(verdict.class()) });
    match verdict {
        Verdict::Converged { steps } => cell["steps"] = (*steps).into(),
        Verdict::Failed { step, outcome } => {
            cell["failed_in_step"] = (*step).into();
            cell["outcome"] = outcome_json(outcome);
        }
        Verdict::Neither { distance } => cell["distance"] = (*distance).into(),
    }
    cell
}

fn csv(basin: &Basin, labels: [&str; 2]) -> String {
    let mut text = format!("i,j,{},{},class,steps,outcome\n", labels[0], labels[1]);
    for c in &basin.cells {
        let (steps, outcome) = match &c.verdict {
            Verdict::Converged { steps } => (steps.to_string(), String::new()),
            Verdict::Failed { step, outcome } => ((step + 1).to_string(), outcome.kind().to_owned()),
            Verdict::Neither { .. } => (String::new(), String::new()),
        };
        text += &format!("{},{},{},{},{},{steps},{outcome}\n", c.index.0, c.index.1, c.at.0, c.at.1, class_name(c.verdict.class()));
    }
    text
}

fn summary(report: &Report, model: &str, slope: f64, labels: [&str; 2], grid: [usize; 2], config: &BasinConfig, seconds: f64) -> Value {
    let basin = &report.basin;
    let count = |class: Class| basin.cells.iter().filter(|c| c.verdict.class() == class).count();
    let mut failures: BTreeMap<&str, usize> = BTreeMap::new();
    for c in &basin.cells {
        if let Verdict::Failed { outcome, .. } = &c.verdict {
            *failures.entry(outcome.kind()).or_default() += 1;
        }
    }
    let steps: usize = basin.cells.iter().map(|c| steps_walked(&c.verdict, config.steps)).sum();
    json!({
        "model": model,
        "slope": slope,
        "axes": labels,
        "ranges": [[report.ranges[0].0, report.ranges[0].1], [report.ranges[1].0, report.ranges[1].1]],
        "grid": grid,
        "fixed_point": [report.centre.0, report.centre.1],
        "steps": config.steps,
        "tolerance": config.tolerance,
        "fraction": basin.fraction,
        "counts": { "converged": count(Class::Converged), "failed": count(Class::Failed), "neither": count(Class::Neither) },
        "failures": failures,
        "failure_rule": "a step that does not end in a valid impact fails: the hip below half its height at the fixed point, the stance foot's normal force lost, an impact outside the friction cone or pulling the foot down or without lift-off, a start inside the ground, a controller or integrator failure",
        "steps_walked": steps,
        "seconds": seconds,
        "steps_per_second": steps as f64 / seconds.max(1e-9),
    })
}
