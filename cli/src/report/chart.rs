//! Chart building blocks: a panel of line series, a log-scale panel, and the stick figure.

use super::style::{Area, Backend, GROUND, STANCE, SWING, UPPER, blend, font, padded_range, range_with_margin};
use anyhow::Result;
use biped::LimbPose;
use biped_codegen::mechanics::LimbRole;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// One named series, drawn as disjoint pieces (a trajectory breaks at every impact).
pub(crate) struct Line {
    /// Legend entry; empty for none.
    pub(crate) name: String,
    /// Colour.
    pub(crate) color: RGBColor,
    /// Stroke width (px).
    pub(crate) width: u32,
    /// Dashed instead of solid.
    pub(crate) dashed: bool,
    /// Marks at the points as well.
    pub(crate) marks: bool,
    /// The pieces.
    pub(crate) pieces: Vec<Vec<(f64, f64)>>,
}

impl Line {
    /// A solid line of width 2.
    pub(crate) fn solid(name: impl Into<String>, color: RGBColor, pieces: Vec<Vec<(f64, f64)>>) -> Self {
        Self { name: name.into(), color, width: 2, dashed: false, marks: false, pieces }
    }

    /// A cloud of dots, no path.
    pub(crate) fn dots(name: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self { width: 0, ..Self::solid(name, color, vec![points]) }
    }

    /// A dashed reference line of width 2.
    pub(crate) fn dashed(name: impl Into<String>, color: RGBColor, pieces: Vec<Vec<(f64, f64)>>) -> Self {
        Self { dashed: true, ..Self::solid(name, color, pieces) }
    }
}

/// A titled panel with labelled axes.
pub(crate) struct Panel {
    /// Title.
    pub(crate) title: String,
    /// Horizontal axis label, with units.
    pub(crate) x_label: String,
    /// Vertical axis label, with units.
    pub(crate) y_label: String,
    /// The series.
    pub(crate) lines: Vec<Line>,
    /// Where the legend goes.
    pub(crate) legend: SeriesLabelPosition,
}

type Chart<'a, 'b, Y> = ChartContext<'a, Backend<'b>, Cartesian2d<RangedCoordf64, Y>>;

fn points(lines: &[Line]) -> impl Iterator<Item = &(f64, f64)> {
    lines.iter().flat_map(|l| l.pieces.iter().flatten())
}

/// Draws the lines and the legend on a chart whose mesh is drawn.
fn draw_lines<'a, 'b: 'a, Y>(chart: &mut Chart<'a, 'b, Y>, lines: &[Line], legend: SeriesLabelPosition) -> Result<()>
where
    Y: Ranged<ValueType = f64>,
{
    for line in lines {
        if line.width == 0 {
            // A cloud of points (a bifurcation diagram): dots, no path.
            let dots = chart.draw_series(line.pieces.iter().flatten().map(|&p| Circle::new(p, 1, line.color.filled())))?;
            if !line.name.is_empty() {
                let color = line.color;
                dots.label(line.name.clone()).legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
            }
            continue;
        }
        let style = line.color.stroke_width(line.width);
        for (k, piece) in line.pieces.iter().enumerate() {
            // Thick lines through sub-pixel segments render ragged: keep a point every 2 px.
            let mut kept: Vec<(f64, f64)> = Vec::with_capacity(piece.len());
            let mut last: Option<(i32, i32)> = None;
            for (i, &p) in piece.iter().enumerate() {
                let px = chart.backend_coord(&p);
                let far = last.is_none_or(|l| (px.0 - l.0).abs() + (px.1 - l.1).abs() >= 2);
                if far || i + 1 == piece.len() {
                    kept.push(p);
                    last = Some(px);
                }
            }
            let drawn = if line.dashed {
                chart.draw_series(DashedLineSeries::new(kept.iter().copied(), 8, 5, style))?
            } else {
                chart.draw_series(LineSeries::new(kept.iter().copied(), style))?
            };
            if k == 0 && !line.name.is_empty() {
                let (color, gap) = (line.color, if line.dashed { 5 } else { 0 });
                drawn.label(line.name.clone()).legend(move |(x, y)| {
                    let stroke = color.stroke_width(3);
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (10 - gap / 2, 0)], stroke)
                        + PathElement::new(vec![(10 + gap, 0), (22, 0)], stroke)
                });
            }
            if line.marks {
                chart.draw_series(piece.iter().map(|&p| Circle::new(p, 3, line.color.filled())))?;
            }
        }
    }
    if lines.iter().any(|l| !l.name.is_empty()) {
        chart
            .configure_series_labels()
            .position(legend)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font(font(15))
            .draw()?;
    }
    Ok(())
}

/// A tick label: at most six significant decimals, no trailing zeros, no `-0`.
fn tidy(v: f64) -> String {
    let rounded = (v * 1e6).round() / 1e6 + 0.0;
    format!("{rounded}")
}

/// A chart on `area` with the panels' title, margin and room for tick labels.
fn titled<'a, 'b>(area: &'a Area<'b>, title: &str) -> ChartBuilder<'a, 'b, Backend<'b>> {
    let mut builder = ChartBuilder::on(area);
    builder.caption(title, font(20)).margin(12).x_label_area_size(46).y_label_area_size(72);
    builder
}

/// Draws a linear panel filling `area`.
pub(crate) fn draw_panel(area: &Area<'_>, panel: &Panel) -> Result<()> {
    // Time runs edge to edge; values get a margin.
    let x = range_with_margin(points(&panel.lines).map(|p| p.0), 0.0);
    let y = padded_range(points(&panel.lines).map(|p| p.1));
    let mut chart = titled(area, &panel.title).build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&|v| tidy(*v))
        .y_label_formatter(&|v| tidy(*v))
        .label_style(font(14))
        .axis_desc_style(font(16))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()?;
    draw_lines(&mut chart, &panel.lines, panel.legend.clone())
}

/// Draws a panel whose vertical axis is logarithmic (non-positive values are left out).
pub(crate) fn draw_log_panel(area: &Area<'_>, panel: &Panel) -> Result<()> {
    let x = padded_range(points(&panel.lines).map(|p| p.0));
    let positive: Vec<f64> = points(&panel.lines).map(|p| p.1).filter(|v| *v > 0.0 && v.is_finite()).collect();
    let lo = positive.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = positive.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() { (lo / 2.0, hi * 2.0) } else { (1e-3, 1.0) };
    let mut chart = titled(area, &panel.title).build_cartesian_2d(x, (lo..hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&|v| tidy(*v))
        .y_labels(5)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(font(14))
        .axis_desc_style(font(16))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()?;
    let kept: Vec<Line> = panel
        .lines
        .iter()
        .map(|l| Line {
            pieces: l.pieces.iter().map(|p| p.iter().copied().filter(|q| q.1 > 0.0).collect()).collect(),
            name: l.name.clone(),
            ..*l
        })
        .collect();
    draw_lines(&mut chart, &kept, panel.legend.clone())
}

/// A world-coordinate view of `area` with equal scales on both axes, showing `x` and at least
/// `y`, with the ground (the polyline `ground`, filled below) drawn.
pub(crate) fn world_view<'a, 'b>(
    area: &'a Area<'b>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    axes: bool,
    ground: &[(f64, f64)],
) -> Result<Chart<'a, 'b, RangedCoordf64>> {
    let (label_x, label_y) = if axes { (40, 56) } else { (0, 0) };
    let (w, h) = area.dim_in_pixel();
    let caption = if title.is_empty() { 0 } else { 34 };
    let (pw, ph) = (f64::from(w.saturating_sub(label_y + 24).max(1)), f64::from(h.saturating_sub(label_x + caption + 24).max(1)));
    // Grow whichever range is short of the pixel aspect ratio.
    let (mut x, mut y) = (x, y);
    let scale = ((x.end - x.start) / pw).max((y.end - y.start) / ph);
    let grow = |r: &mut std::ops::Range<f64>, size: f64| {
        let extra = scale * size - (r.end - r.start);
        r.start -= extra / 2.0;
        r.end += extra / 2.0;
    };
    grow(&mut x, pw);
    let extra = scale * ph - (y.end - y.start);
    y.end += extra; // keep the ground where it was asked to be
    let mut builder = ChartBuilder::on(area);
    builder.margin(12).x_label_area_size(label_x).y_label_area_size(label_y);
    if !title.is_empty() {
        builder.caption(title, font(20));
    }
    let mut chart = builder.build_cartesian_2d(x.clone(), y.clone())?;
    let below = y.start - (y.end - y.start);
    // Plotters clamps what lies outside the chart onto its edge: cut the ground to the view.
    let ground = clip_to(ground, &x);
    let mut fill: Vec<(f64, f64)> = ground.clone();
    if let (Some(&(x_first, _)), Some(&(x_last, _))) = (ground.first(), ground.last()) {
        fill.extend([(x_last, below), (x_first, below)]);
    }
    // The ground's tint, opaque (as it shows on white) and under the grid: an opaque fill is
    // copied, a translucent one blended pixel by pixel (once per animation frame).
    chart.draw_series(std::iter::once(Polygon::new(fill, blend(GROUND, WHITE, 0.82).filled())))?;
    if axes {
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .x_label_formatter(&|v| tidy(*v))
            .y_label_formatter(&|v| tidy(*v))
            .label_style(font(13))
            .axis_desc_style(font(15))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.06))
            .draw()?;
    }
    chart.draw_series(std::iter::once(PathElement::new(ground, GROUND.stroke_width(2))))?;
    Ok(chart)
}

/// The part of a polyline (with increasing `x`) inside `range`, cut where it crosses the ends.
fn clip_to(line: &[(f64, f64)], range: &std::ops::Range<f64>) -> Vec<(f64, f64)> {
    let at = |a: (f64, f64), b: (f64, f64), x: f64| {
        let t = if b.0 == a.0 { 0.0 } else { (x - a.0) / (b.0 - a.0) };
        (x, a.1 + t * (b.1 - a.1))
    };
    let mut out = Vec::new();
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b.0 < range.start || a.0 > range.end {
            continue;
        }
        let start = if a.0 < range.start { at(a, b, range.start) } else { a };
        let end = if b.0 > range.end { at(a, b, range.end) } else { b };
        if out.last() != Some(&start) {
            out.push(start);
        }
        out.push(end);
    }
    out
}

/// The colour of a body's role.
fn role_color(role: LimbRole) -> RGBColor {
    match role {
        LimbRole::Stance => STANCE,
        LimbRole::Swing => SWING,
        LimbRole::Upper => UPPER,
    }
}

/// Draws a stick figure, each point placed in the world by `at`, faded towards white by `fade`.
pub(crate) fn draw_pose(
    chart: &mut Chart<'_, '_, RangedCoordf64>,
    pose: &[LimbPose],
    at: &dyn Fn(&[f64; 2]) -> (f64, f64),
    fade: f64,
    width: u32,
) -> Result<()> {
    for limb in pose {
        let color = blend(role_color(limb.role), WHITE, fade);
        for end in &limb.ends {
            chart.draw_series(std::iter::once(PathElement::new(vec![at(&limb.joint), at(end)], color.stroke_width(width))))?;
        }
        for m in &limb.masses {
            chart.draw_series(std::iter::once(Circle::new(at(m), width + 2, color.filled())))?;
        }
    }
    Ok(())
}
