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
) -> Result<Canvas> {
    let (dx, dy) = ((ranges[0].1 - ranges[0].0) / grid[0] as f64, (ranges[1].1 - ranges[1].0) / grid[1] as f64);
    let slowest = cells.iter().filter(|c| c.class == Class::Converged).map(|c| c.steps).max();
    let colour = |cell: &MapCell| match cell.class {
        Class::Converged => {
            // Light for the slowest, full green for one step.
            let t = slowest.map_or(0.0, |s| if s > 1 { (cell.steps - 1) as f64 / (s - 1) as f64 } else { 0.0 });
            let mix = |a: u8| (f64::from(a) + (230.0 - f64::from(a)) * 0.75 * t) as u8;
            RGBColor(mix(CONVERGED.0), mix(CONVERGED.1), mix(CONVERGED.2))
        }
        Class::Failed => FAILED,
        Class::Neither => NEITHER,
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
        chart.draw_series(runs(cells, ranges, [dx, dy], colour).into_iter().map(|(from, to, shade)| {
            Rectangle::new([(from.0 - 0.5 * dx, from.1 - 0.5 * dy), (to.0 + 0.5 * dx, to.1 + 0.5 * dy)], shade.filled())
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
    })
}

/// Neighbouring cells of one colour along a row: the first cell's centre, the last's, the colour.
type Run = ((f64, f64), (f64, f64), RGBColor);

/// The cells as runs: the same picture with far fewer shapes (a fine grid's SVG stays small, and
/// no seams show between the cells of a run).
fn runs(cells: &[MapCell], ranges: &[(f64, f64); 2], step: [f64; 2], colour: impl Fn(&MapCell) -> RGBColor) -> Vec<Run> {
    let index = |v: f64, k: usize| ((v - ranges[k].0) / step[k]).floor() as i64;
    let mut sorted: Vec<(i64, i64, &MapCell)> = cells.iter().map(|c| (index(c.at.1, 1), index(c.at.0, 0), c)).collect();
    sorted.sort_by_key(|&(row, column, _)| (row, column));
    let mut runs: Vec<Run> = Vec::new();
    let mut last: Option<(i64, i64)> = None;
    for (row, column, cell) in sorted {
        let shade = colour(cell);
        match runs.last_mut() {
            Some(run) if last == Some((row, column - 1)) && run.2 == shade => run.1 = cell.at,
            _ => runs.push((cell.at, cell.at, shade)),
        }
        last = Some((row, column));
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_join_neighbours_of_one_colour_along_a_row_and_cover_every_cell() {
        // A 4x2 grid over [0, 4] x [0, 2]: row 0 is C C F C, row 1 is N N N N.
        let class = |i: usize, j: usize| match (i, j) {
            (2, 0) => Class::Failed,
            (_, 0) => Class::Converged,
            _ => Class::Neither,
        };
        let mut cells: Vec<MapCell> = (0..2)
            .flat_map(|j| (0..4).map(move |i| MapCell { at: (i as f64 + 0.5, j as f64 + 0.5), class: class(i, j), steps: 1 }))
            .collect();
        // Their order in the result files is not the grid's.
        cells.reverse();
        let shade = |c: &MapCell| match c.class {
            Class::Converged => CONVERGED,
            Class::Failed => FAILED,
            Class::Neither => NEITHER,
        };
        let found = runs(&cells, &[(0.0, 4.0), (0.0, 2.0)], [1.0, 1.0], shade);
        let expected = [
            ((0.5, 0.5), (1.5, 0.5), CONVERGED),
            ((2.5, 0.5), (2.5, 0.5), FAILED),
            ((3.5, 0.5), (3.5, 0.5), CONVERGED),
            ((0.5, 1.5), (3.5, 1.5), NEITHER),
        ];
        assert_eq!(found, expected);
    }
}
