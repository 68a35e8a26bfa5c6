//! A gait's analysis as `biped analyze` reports it (and `biped walk` under `analysis`): the zero
//! dynamics, the full-order map and how the gait moves with the slope.

use crate::error::Error;
use crate::gait_file::AnalysisRecord;
use crate::{GaitFile, Model};
use biped_model::RobotVisitor;
use biped_runtime::OnSlope;
use biped_runtime::hzd::poincare::PoincareConfig;
use biped_runtime::hzd::{Gains, Gait, GaitAnalysis, VirtualConstraints, analyze_gait_with, slope_sensitivity};

/// Analyzes `gait` under `gains` for `level` (the robot on level ground) walking on ground of
/// slope `slope`; the record's `slope_sensitivity` is filled when the full-order fixed point
/// exists (the slope is applied here so that its derivative can be taken).
pub fn analyze_on_slope<R, const N: usize, const M: usize, const NE: usize>(
    level: &R,
    gait: &Gait<M>,
    gains: Gains,
    slope: f64,
    poincare: &PoincareConfig,
) -> Result<(GaitAnalysis<N, M>, AnalysisRecord), Error>
where
    R: VirtualConstraints<N, M, NE>,
{
    let analysis = analyze_gait_with(&OnSlope::new(level, slope)?, gait, gains, poincare)?;
    let mut record = AnalysisRecord::new(level, &analysis, slope);
    if let Some(fixed) = &analysis.full_order {
        let sensitivity = slope_sensitivity(level, gait, gains, slope, (&fixed.q_minus, &fixed.dq_minus), &poincare.simulation)?;
        record.slope_sensitivity = Some((&sensitivity).into());
    }
    Ok((analysis, record))
}

/// `biped analyze`'s record of the gait `file` on `model` with `parameters` under `gains`, on
/// ground of slope `slope` (the robot is visited on level ground and the slope applied here).
pub fn analyze(
    model: &Model,
    parameters: &[f64],
    file: &GaitFile,
    gains: Gains,
    slope: f64,
    poincare: &PoincareConfig,
) -> Result<AnalysisRecord, Error> {
    model.require_hzd()?;
    file.check_model(model.name())?;
    model.visit(parameters, 0.0, Analyze { file, gains, slope, poincare })?
}

struct Analyze<'a> {
    file: &'a GaitFile,
    gains: Gains,
    slope: f64,
    poincare: &'a PoincareConfig,
}

impl RobotVisitor for Analyze<'_> {
    type Output = Result<AnalysisRecord, Error>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, level: &R) -> Self::Output {
        let (_, record) = analyze_on_slope(level, &self.file.gait::<M>()?, self.gains, self.slope, self.poincare)?;
        Ok(record)
    }
}
