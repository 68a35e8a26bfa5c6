//! Figures of `biped robustness`: the survivable push against phase, the mean first passage
//! time against the roughness of the ground.

use super::chart::{Line, Panel, draw_log_panel, draw_panel};
use super::figures::WIDTH;
use super::style::{Canvas, series};
use anyhow::Result;
use plotters::prelude::*;

/// One push search's result for the figure.
pub(crate) struct PushPoint {
    pub(crate) phase: f64,
    /// `+1` forward, `-1` backward.
    pub(crate) direction: f64,
    pub(crate) survived: f64,
    /// The ground could not hold the stance foot (it slipped or lifted off).
    pub(crate) foot_lost: bool,
}

/// The largest impulse survived, forward and backward, against the phase of the push; phases
/// where the ground cannot hold the stance foot through any impulse marked apart.
pub(crate) fn push_figure(points: &[PushPoint], title: &str) -> Result<Canvas> {
    let curve =
        |direction: f64| -> Vec<(f64, f64)> { points.iter().filter(|p| p.direction == direction).map(|p| (p.phase, p.survived)).collect() };
    let lost: Vec<(f64, f64)> = points.iter().filter(|p| p.foot_lost).map(|p| (p.phase, p.survived)).collect();
    let marked = |name: &str, color, points| Line { marks: true, ..Line::solid(name, color, vec![points]) };
    let mut lines = vec![marked("forward push", series(0), curve(1.0)), marked("backward push", series(1), curve(-1.0))];
    if !lost.is_empty() {
        lines.push(markers("the stance foot slips or lifts off whatever the impulse", RGBColor(90, 90, 90), lost));
    }
    let panel = Panel {
        title: format!("Largest horizontal impulse survived: {title}"),
        x_label: "phase of the step at the push (fraction of its duration)".into(),
        y_label: "impulse (N s)".into(),
        lines,
        legend: SeriesLabelPosition::UpperRight,
    };
    Canvas::draw(WIDTH, 700, |area| draw_panel(area, &panel))
}

/// One sigma's estimate for the figure: the capped mean with its interval, and the
/// memoryless estimate with its interval (infinite ends left out).
pub(crate) struct PassagePoint {
    pub(crate) sigma: f64,
    pub(crate) mean: (f64, f64, f64),
    pub(crate) memoryless: (f64, f64, f64),
}

/// The mean first passage time (steps) against sigma, on a log scale, with 95 % intervals.
pub(crate) fn mfpt_figure(points: &[PassagePoint], max_steps: usize, title: &str) -> Result<Canvas> {
    let whiskers = |f: fn(&PassagePoint) -> (f64, f64, f64)| -> Vec<Vec<(f64, f64)>> {
        points
            .iter()
            .map(|p| (p.sigma, f(p)))
            .filter(|(_, v)| v.1.is_finite() && v.2.is_finite())
            .map(|(s, v)| vec![(s, v.1.max(1e-9)), (s, v.2)])
            .collect()
    };
    let centres = |f: fn(&PassagePoint) -> (f64, f64, f64)| -> Vec<(f64, f64)> {
        points.iter().map(|p| (p.sigma, f(p).0)).filter(|(_, v)| v.is_finite()).collect()
    };
    let limit = vec![points.iter().map(|p| (p.sigma, max_steps as f64)).collect()];
    let panel = Panel {
        title: format!("Mean first passage time on rough ground: {title}"),
        x_label: "sigma of the step heights (m)".into(),
        y_label: "steps to the first fall".into(),
        lines: vec![
            Line { marks: true, ..Line::solid("mean of walks capped at the limit", series(0), vec![centres(|p| p.mean)]) },
            Line::solid("", series(0), whiskers(|p| p.mean)),
            Line { marks: true, ..Line::dashed("memoryless estimate (steps / falls)", series(1), vec![centres(|p| p.memoryless)]) },
            Line::solid("", series(1), whiskers(|p| p.memoryless)),
            markers(
                "memoryless: lower 95 % bound where no walk fell",
                series(1),
                points.iter().filter(|p| !p.memoryless.2.is_finite()).map(|p| (p.sigma, p.memoryless.1)).collect(),
            ),
            Line::dashed("step limit of each walk", RGBColor(120, 120, 120), limit),
        ],
        legend: SeriesLabelPosition::UpperRight,
    };
    Canvas::draw(WIDTH, 700, |area| draw_log_panel(area, &panel))
}

/// Marks at `points`, unconnected.
fn markers(name: &str, color: RGBColor, points: Vec<(f64, f64)>) -> Line {
    Line { marks: true, width: 3, ..Line::solid(name, color, points.into_iter().map(|p| vec![p]).collect()) }
}
