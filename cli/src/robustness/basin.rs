//! `biped robustness basin`: a 2-D slice of the basin of attraction on the post-impact section.

use super::{Analysis, GaitSource, write_file};
use crate::progress::Progress;
use crate::report::basin_figure;
use crate::simulate::{outcome_json, state_index};
use anyhow::{Result, bail};
use biped_runtime::robustness::{Basin, BasinConfig, Class, FixedPoint, Verdict, basin_slice};
use biped_runtime::{Controller, Robot};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `biped robustness basin`.
#[derive(clap::Args)]
pub(crate) struct BasinArgs {
    #[command(flatten)]
    source: GaitSource,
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
    /// The folder to write `basin.png`, `basin.csv` and `basin.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print `basin.json` without its cells.
    #[arg(long)]
    json: bool,
}

/// The most steps a start may walk.
pub(crate) const MAX_STEPS: usize = 10_000;

pub(crate) fn run(args: &BasinArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    let coordinates = &resolved.model.spec().coordinates;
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
    let ranges = args.range.as_deref().map(parse_ranges).transpose()?;
    let mut config = BasinConfig { steps: args.steps, tolerance: args.tolerance, ..BasinConfig::default() };
    config.simulation.friction = args.source.mu;
    let clock = Instant::now();
    let report = args.source.run(&resolved, config.simulation, Slice { axes, ranges, grid, config })?;
    let (model, slope) = (resolved.model.name(), resolved.slope);
    let seconds = clock.elapsed().as_secs_f64();
    let labels = [first, second];
    let png = basin_figure(&report.basin, &report.ranges, grid, labels, report.centre, &format!("{model} on slope {slope} rad"))?;
    let write = |name: &str, bytes: &[u8]| write_file(&args.out, name, bytes);
    write("basin.png", &png)?;
    write("basin.csv", csv(&report.basin, labels).as_bytes())?;
    let mut summary = summary(&report, model, slope, labels, grid, &config, seconds);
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
            model, grid[0], grid[1], report.ranges[0].0, report.ranges[0].1, report.ranges[1].0, report.ranges[1].1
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

impl Analysis for Slice {
    type Output = Report;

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
