//! The figures of `biped passive`: the bifurcation diagram with the continued branches over
//! it, and phase portraits of a gait.

use super::chart::{Line, Panel, draw_panel};
use super::figures::WIDTH;
use super::style::{Canvas, series};
use anyhow::Result;
use plotters::prelude::*;

/// One gait of a branch: `(slope, sorted step periods, sorted inter-leg angles, stable)`.
pub(crate) type BranchPoint = (f64, Vec<f64>, Vec<f64>, bool);

/// One continued branch, as the figures need it: per slope, the orbit's step periods and
/// inter-leg angles (sorted, one per step of the period) and whether it is stable there.
pub(crate) struct BranchCurve {
    /// The period in steps.
    pub(crate) period_steps: usize,
    /// Its gaits.
    pub(crate) points: Vec<BranchPoint>,
}

/// The brute-force diagram's points: `(slope, step period, inter-leg angle)`.
pub(crate) type DiagramPoint = (f64, f64, f64);

/// Goswami et al.'s diagram: each slope's attractor (its recorded steps' periods and inter-leg
/// angles) as dots, the continued branches over it, solid where stable and dashed where not.
pub(crate) fn bifurcation_figure(points: &[DiagramPoint], branches: &[BranchCurve]) -> Result<Canvas> {
    let panel = |title: &str, y_label: &str, value: fn(&DiagramPoint) -> f64, pick: fn(&BranchPoint) -> &Vec<f64>| {
        let mut lines =
            vec![Line::dots("attractor (64 steps per slope)", RGBColor(40, 40, 40), points.iter().map(|p| (p.0, value(p))).collect())];
        for (b, branch) in branches.iter().enumerate() {
            let color = series(b + 1);
            for sheet in 0..branch.period_steps {
                // Runs of equal stability, each drawn solid (stable) or dashed (unstable).
                let mut runs: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
                for point in &branch.points {
                    let Some(&y) = pick(point).get(sheet) else { continue };
                    match runs.last_mut() {
                        Some((stable, run)) if *stable == point.3 => run.push((point.0, y)),
                        _ => {
                            // Runs share their end points so the curve has no gaps.
                            let joint = runs.last().and_then(|(_, r)| r.last().copied());
                            runs.push((point.3, joint.into_iter().chain([(point.0, y)]).collect()));
                        }
                    }
                }
                for (k, (stable, run)) in runs.into_iter().enumerate() {
                    let name = if sheet == 0 && k < 2 {
                        format!("period {} ({})", branch.period_steps, if stable { "stable" } else { "unstable" })
                    } else {
                        String::new()
                    };
                    let line = if stable { Line::solid(name, color, vec![run]) } else { Line::dashed(name, color, vec![run]) };
                    lines.push(line);
                }
            }
        }
        Panel { title: title.into(), x_label: "slope (rad)".into(), y_label: y_label.into(), lines, legend: SeriesLabelPosition::UpperLeft }
    };
    let periods = panel("Step period on the attractor against the slope", "step period (s)", |p| p.1, |p| &p.1);
    let angles = panel("Inter-leg angle at impact against the slope", "inter-leg angle (rad)", |p| p.2, |p| &p.2);
    Canvas::draw(WIDTH, 1100, |area| {
        let halves = area.split_evenly((2, 1));
        draw_panel(&halves[0], &periods)?;
        draw_panel(&halves[1], &angles)
    })
}

/// A phase portrait: each coordinate's velocity against its angle, one piece per step.
pub(crate) fn phase_portrait_figure(title: &str, coordinates: &[String], pieces: &[Vec<Vec<(f64, f64)>>]) -> Result<Canvas> {
    let lines = coordinates
        .iter()
        .zip(pieces)
        .enumerate()
        .map(|(i, (name, p))| Line { width: 1, ..Line::solid(format!("{name} against d{name}"), series(i), p.clone()) })
        .collect();
    let panel = Panel {
        title: title.into(),
        x_label: "angle (rad)".into(),
        y_label: "angular velocity (rad/s)".into(),
        lines,
        legend: SeriesLabelPosition::UpperRight,
    };
    Canvas::draw(WIDTH, 700, |area| draw_panel(area, &panel))
}
