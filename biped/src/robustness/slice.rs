//! A basin slice computed in parts, each handed over as soon as it is done, so that a caller
//! (the web page) can draw the basin as it fills in, or stop it.

use super::basin_ranges;
use crate::walker::{Analysis, Walker};
use crate::{Error, Model};
use biped_runtime::robustness::{Basin, BasinCell, BasinConfig, Class, FixedPoint, basin_cells};
use biped_runtime::{Controller, Robot};
use std::ops::ControlFlow;

/// A slice: two entries of `[q; dq]`, their ranges (the defaults of [`basin_ranges`] when
/// `None`), the grid, how each start is walked, and how many cells make a part.
#[derive(Debug, Clone, Copy)]
pub struct SliceRequest {
    /// The entries of `[q; dq]` along the slice.
    pub axes: [usize; 2],
    /// Their ranges.
    pub ranges: Option<[(f64, f64); 2]>,
    /// Cells along each axis.
    pub grid: [usize; 2],
    /// How each start is walked and judged.
    pub config: BasinConfig,
    /// Cells per part (at least 1).
    pub part: usize,
}

/// What a slice in parts reports, in order.
#[derive(Debug)]
pub enum SlicePart<'a> {
    /// Before any cell: the ranges taken and the fixed point's values along the axes.
    Started {
        /// The ranges.
        ranges: [(f64, f64); 2],
        /// The fixed point's values along the axes.
        centre: (f64, f64),
    },
    /// The next cells, in row-major order.
    Cells(&'a [BasinCell]),
}

impl Model {
    /// The basin slice of `request` through `walker`'s fixed point, each part handed to
    /// `observe` when done. `Continue` with the whole slice, or `Break` when `observe` asked to
    /// stop.
    pub fn basin_in_parts(
        &self,
        parameters: &[f64],
        slope: f64,
        walker: Walker<'_>,
        request: &SliceRequest,
        observe: &mut dyn FnMut(SlicePart<'_>) -> ControlFlow<()>,
    ) -> Result<ControlFlow<(), Basin>, Error> {
        self.analyze_walker(parameters, slope, walker, &request.config.simulation, InParts { request, observe })?
    }
}

struct InParts<'a> {
    request: &'a SliceRequest,
    observe: &'a mut dyn FnMut(SlicePart<'_>) -> ControlFlow<()>,
}

impl Analysis for InParts<'_> {
    type Output = Result<ControlFlow<(), Basin>, Error>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let SliceRequest { axes, ranges, grid, config, part } = *self.request;
        let (centre, around) = basin_ranges(fixed, axes);
        let ranges = ranges.unwrap_or(around);
        // The slice's checks (axes, grid, ranges) before the first report.
        basin_cells(robot, controller, fixed, axes, ranges, grid, &[], &config)?;
        if (self.observe)(SlicePart::Started { ranges, centre }).is_break() {
            return Ok(ControlFlow::Break(()));
        }
        let total = grid[0] * grid[1];
        let mut cells = Vec::with_capacity(total);
        for start in (0..total).step_by(part.max(1)) {
            let units: Vec<usize> = (start..(start + part.max(1)).min(total)).collect();
            let done = basin_cells(robot, controller, fixed, axes, ranges, grid, &units, &config)?;
            if (self.observe)(SlicePart::Cells(&done)).is_break() {
                return Ok(ControlFlow::Break(()));
            }
            cells.extend(done);
        }
        let converged = cells.iter().filter(|c| c.verdict.class() == Class::Converged).count();
        Ok(ControlFlow::Continue(Basin { axes, fraction: converged as f64 / total as f64, cells }))
    }
}
