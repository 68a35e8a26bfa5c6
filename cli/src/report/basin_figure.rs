//! The basin of attraction as a heat map: converged starts in green (darker the sooner they
//! converge), failed ones in red, the rest in amber; the fixed point marked.

use super::figures::WIDTH;
use super::style::{Canvas, font};
use anyhow::Result;
use biped_runtime::robustness::Class;
use plotters::prelude::*;

const CONVERGED: RGBColor = RGBColor(26, 150, 65);
const FAILED: RGBColor = RGBColor(215, 48, 39);
const NEITHER: RGBColor = RGBColor(253, 174, 97);

/// One cell as the map shows it.
pub(crate) struct MapCell {
    /// Its centre.
    pub(crate) at: (f64, f64),
    /// Its class.
    pub(crate) class: Class,
    /// Steps to converge, for a converged start.
    pub(crate) steps: usize,
}

/// The slice of `grid` cells over `ranges`, axes named `labels`, the fixed point at `centre`.
pub(crate) fn basin_figure(
    cells: &[MapCell],
    fraction: f64,
    ranges: &[(f64, f64); 2],
    grid: [usize; 2],
    labels: [&str; 2],
    centre: (f64, f64),
    title: &str,
) -> Result<Vec<u8>> {
    let (dx, dy) = ((ranges[0].1 - ranges[0].0) / grid[0] as f64, (ranges[1].1 - ranges[1].0) / grid[1] as f64);
    let slowest = cells.iter().filter(|c| c.class == Class::Converged).map(|c| c.steps).max();
    let converged = |steps: usize| {
        // Light for the slowest, full green for one step.
        let t = slowest.map_or(0.0, |s| if s > 1 { (steps - 1) as f64 / (s - 1) as f64 } else { 0.0 });
        let mix = |a: u8| (f64::from(a) + (230.0 - f64::from(a)) * 0.75 * t) as u8;
        RGBColor(mix(CONVERGED.0), mix(CONVERGED.1), mix(CONVERGED.2))
    };
    Canvas::draw(WIDTH, 760, |area| {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("Basin of attraction: {title} ({:.1} % converge)", 100.0 * fraction), font(22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(ranges[0].0..ranges[0].1, ranges[1].0..ranges[1].1)?;
        chart
            .configure_mesh()
            .x_desc(format!("{} after impact", labels[0]))
            .y_desc(format!("{} after impact", labels[1]))
            .label_style(font(14))
            .axis_desc_style(font(16))
            .disable_mesh()
            .draw()?;
        chart.draw_series(cells.iter().map(|c| {
            let colour = match c.class {
                Class::Converged => converged(c.steps),
                Class::Failed => FAILED,
                Class::Neither => NEITHER,
            };
            let (x, y) = c.at;
            Rectangle::new([(x - 0.5 * dx, y - 0.5 * dy), (x + 0.5 * dx, y + 0.5 * dy)], colour.filled())
        }))?;
        // The legend's entries: empty series that only lend their swatches.
        for (label, colour) in
            [("converged (darker: sooner)", CONVERGED), ("failed", FAILED), ("neither: walked every step, not converged", NEITHER)]
        {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()));
        }
        chart
            .draw_series(std::iter::once(Cross::new(centre, 9, BLACK.stroke_width(3))))?
            .label("the gait's fixed point")
            .legend(|(x, y)| Cross::new((x + 7, y), 6, BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(font(14))
            .draw()?;
        Ok(())
    })?
    .png()
}
