//! `biped robustness basin`: a 2-D slice of the basin of attraction on the post-impact section,
//! computed cell by cell into a result file that can be split, resumed and merged.

use super::units::{Computed, JoinedUnits, RunSplit, compute_units, report_shard};
use super::{Analysis, GaitSource, write_json};
use crate::report::{Formats, MapCell, basin_figure, save_figure};
use anyhow::{Context, Result, bail};
use biped::robustness::{cell_record, class_name};
use biped_runtime::robustness::{BasinConfig, Class, FixedPoint, Verdict, basin_cells};
use biped_runtime::{Controller, Robot};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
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
    /// The cells are the work units, numbered row by row.
    #[command(flatten)]
    split: RunSplit,
    /// The folder to write `basin.cells.jsonl` (every cell, as it is computed), `basin.png`
    /// (and `.svg`), `basin.csv` and `basin.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The figure's formats.
    #[command(flatten)]
    format: Formats,
    /// Print the summary (`basin.json`) as JSON.
    #[arg(long)]
    json: bool,
}

/// The result file of a basin's cells.
pub(crate) const CELLS_FILE: &str = "basin.cells.jsonl";

/// The most steps a start may walk.
pub(crate) const MAX_STEPS: usize = 10_000;

pub(crate) fn run(args: &BasinArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    let names: Vec<&str> = args.axes.split(',').map(str::trim).collect();
    let [first, second] = names[..] else { bail!("--axes needs two names, as dq1,q1; got `{}`", args.axes) };
    let axes = [resolved.model.state_entry(first)?, resolved.model.state_entry(second)?];
    let grid = parse_grid(&args.grid)?;
    super::check_walk(args.steps, args.tolerance)?;
    let ranges = args.range.as_deref().map(parse_ranges).transpose()?;
    let mut config = BasinConfig { steps: args.steps, tolerance: args.tolerance, ..BasinConfig::default() };
    config.simulation = args.source.simulation(config.simulation);
    let mut header = args.source.header(&resolved, "basin")?;
    header["axes"] = json!([first, second]);
    header["grid"] = json!(grid);
    header["steps"] = args.steps.into();
    header["tolerance"] = args.tolerance.into();
    let slice = Slice { axes, ranges, grid, config, header, split: args.split, path: args.out.join(CELLS_FILE) };
    let clock = Instant::now();
    let computed = args.source.run(&resolved, config.simulation, slice)?;
    let seconds = clock.elapsed().as_secs_f64();
    let rate = computed.1 as f64 / seconds.max(1e-9);
    let (units, steps) = computed;
    let extra = json!({
        "cells": units.units,
        "resumed_cells": units.resumed,
        "steps_walked": steps,
        "seconds": seconds,
        "steps_per_second": rate,
        "steps_per_second_per_core": rate / super::cores(),
    });
    if report_shard(args.split, units, &args.out.join(CELLS_FILE), args.json, extra, out)? {
        return Ok(());
    }
    let mut summary = finish(&[args.out.join(CELLS_FILE)], &args.out, args.format)?;
    summary["resumed_cells"] = units.resumed.into();
    summary["seconds"] = seconds.into();
    summary["steps_per_second"] = rate.into();
    summary["steps_per_second_per_core"] = (rate / super::cores()).into();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        print_summary(&summary, out)?;
        writeln!(
            out,
            "{steps} steps in {seconds:.2} s ({rate:.0} steps/s, {:.0} per core); wrote it into {}",
            rate / super::cores(),
            args.out.display()
        )?;
    }
    Ok(())
}

pub(crate) fn print_summary(summary: &Value, out: &mut dyn Write) -> Result<()> {
    let range = |k: usize, e: usize| summary["ranges"][k][e].as_f64().unwrap_or(f64::NAN);
    let counts = &summary["counts"];
    writeln!(
        out,
        "basin of attraction of {} on slope {} rad: {}x{} starts over {} in [{:.4}, {:.4}] and {} in [{:.4}, {:.4}]",
        summary["model"].as_str().unwrap_or("?"),
        summary["slope"],
        summary["grid"][0],
        summary["grid"][1],
        summary["axes"][0].as_str().unwrap_or("?"),
        range(0, 0),
        range(0, 1),
        summary["axes"][1].as_str().unwrap_or("?"),
        range(1, 0),
        range(1, 1)
    )?;
    writeln!(
        out,
        "{:.1} % converge ({} converged, {} failed, {} neither); failures: {}",
        100.0 * summary["fraction"].as_f64().unwrap_or(f64::NAN),
        counts["converged"],
        counts["failed"],
        counts["neither"],
        summary["failures"]
    )?;
    Ok(())
}

/// Reads a whole run's cells from `files`, writes them joined into `out` (unless they are
/// that file already), with the heat map, the CSV and the summary; returns the summary.
pub(crate) fn finish(files: &[PathBuf], out: &Path, formats: Formats) -> Result<Value> {
    let (header, mut units) = JoinedUnits::open(files, out, CELLS_FILE, "basin")?;
    let create = |name: &str| -> Result<std::io::BufWriter<std::fs::File>> {
        let path = out.join(name);
        Ok(std::io::BufWriter::new(std::fs::File::create(&path).with_context(|| format!("writing {}", path.display()))?))
    };
    // The CSV and the map's cells grow as the units stream past; nothing else.
    let mut csv = create("basin.csv")?;
    let mut cells = Vec::new();
    let mut counts: BTreeMap<&str, usize> = [("converged", 0), ("failed", 0), ("neither", 0)].into_iter().collect();
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    let mut walked = 0usize;
    let number = |v: &Value| v.as_f64().context("a cell without its number");
    let label = |k: usize| header["axes"][k].as_str().unwrap_or("?").to_owned();
    let labels = [label(0), label(1)];
    let limit = header["steps"].as_u64().unwrap_or(0) as usize;
    writeln!(csv, "i,j,{},{},class,steps,outcome", labels[0], labels[1])?;
    while let Some(unit) = units.next_unit()? {
        let (class, steps, outcome) = match unit["class"].as_str() {
            Some("converged") => (Class::Converged, unit["steps"].as_u64().unwrap_or(0) as usize, ""),
            Some("failed") => {
                (Class::Failed, unit["failed_in_step"].as_u64().unwrap_or(0) as usize + 1, unit["outcome"]["kind"].as_str().unwrap_or(""))
            }
            Some("neither") => (Class::Neither, limit, ""),
            _ => bail!("unit {} has no class", unit["unit"]),
        };
        *counts.entry(class_name(class)).or_default() += 1;
        if class == Class::Failed {
            *failures.entry(outcome.to_owned()).or_default() += 1;
        }
        walked += steps;
        let at = (number(&unit["x"])?, number(&unit["y"])?);
        let shown = if class == Class::Neither { String::new() } else { steps.to_string() };
        writeln!(csv, "{},{},{},{},{},{shown},{outcome}", unit["i"], unit["j"], at.0, at.1, class_name(class))?;
        cells.push(MapCell { at, class, steps });
    }
    csv.flush()?;
    units.close()?;
    let grid = [header["grid"][0].as_u64().unwrap_or(1) as usize, header["grid"][1].as_u64().unwrap_or(1) as usize];
    let ranges = [
        (number(&header["ranges"][0][0])?, number(&header["ranges"][0][1])?),
        (number(&header["ranges"][1][0])?, number(&header["ranges"][1][1])?),
    ];
    let centre = (number(&header["fixed_point"][0])?, number(&header["fixed_point"][1])?);
    let fraction = counts["converged"] as f64 / cells.len().max(1) as f64;
    let title = format!("{} on slope {} rad", header["model"].as_str().unwrap_or("?"), header["slope"]);
    let figure = basin_figure(&cells, fraction, &ranges, grid, [&labels[0], &labels[1]], centre, &title)?;
    let mut files = vec![CELLS_FILE.to_owned()];
    files.extend(save_figure(out, "basin", &figure, formats)?);
    files.extend(["basin.csv".to_owned(), "basin.json".to_owned()]);
    let summary = json!({
        "model": header["model"],
        "slope": header["slope"],
        "axes": header["axes"],
        "ranges": header["ranges"],
        "grid": header["grid"],
        "fixed_point": header["fixed_point"],
        "steps": header["steps"],
        "tolerance": header["tolerance"],
        "fraction": fraction,
        "counts": counts,
        "failures": failures,
        "failure_rule": "a step that does not end in a valid impact fails: the hip below half its height at the fixed point, the stance foot's normal force lost, an impact outside the friction cone or pulling the foot down or without lift-off, a start inside the ground, a controller or integrator failure, a motor asked for more than the torque limit (when one is given)",
        "steps_walked": walked,
        "files": files,
    });
    write_json(out, "basin.json", &summary)?;
    Ok(summary)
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
/// grid, walking, and where its cells go.
struct Slice {
    axes: [usize; 2],
    ranges: Option<[(f64, f64); 2]>,
    grid: [usize; 2],
    config: BasinConfig,
    /// The result file's header, without the ranges and fixed point (added once known).
    header: Value,
    split: RunSplit,
    path: PathBuf,
}

impl Analysis for Slice {
    /// The cells computed, and the steps they walked.
    type Output = Result<(Computed, usize)>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let (centre, around) = biped::robustness::basin_ranges(fixed, self.axes);
        let ranges = self.ranges.unwrap_or(around);
        let mut header = self.header;
        header["ranges"] = json!([[ranges[0].0, ranges[0].1], [ranges[1].0, ranges[1].1]]);
        header["fixed_point"] = json!([centre.0, centre.1]);
        let total = self.grid[0] * self.grid[1];
        let mut steps = 0;
        let computed = compute_units(&self.path, &header, self.split, total, ("basin of attraction", "cells"), |units| {
            let cells = basin_cells(robot, controller, fixed, self.axes, ranges, self.grid, units, &self.config)?;
            steps += cells.iter().map(|c| steps_walked(&c.verdict, self.config.steps)).sum::<usize>();
            Ok(cells.iter().map(cell_record).collect())
        })?;
        Ok((computed, steps))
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
