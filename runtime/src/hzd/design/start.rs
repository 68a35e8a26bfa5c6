//! Where a gait design starts: the free Bezier columns, `theta-` and the pre-impact phase
//! rate. Columns 0 and 1 and `theta+` follow from impact invariance, so a start has none.

use crate::hzd::{Gait, GaitError, check_rows};
use nalgebra::SVector;

/// The decision variables of a design's first iterate.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignStart<const M: usize> {
    /// Bezier columns `2..=degree` (`columns[0]` is column 2), one value per output.
    pub columns: Vec<SVector<f64, M>>,
    /// `theta-`, the phase at the end of the step.
    pub theta_minus: f64,
    /// `dtheta-`, the phase rate just before impact (1/s).
    pub dtheta_minus: f64,
}

impl<const M: usize> DesignStart<M> {
    /// From rows (one per output) of columns `2..=degree`.
    pub fn from_rows(rows: &[Vec<f64>], theta_minus: f64, dtheta_minus: f64) -> Result<Self, GaitError> {
        let count = check_rows(rows, M, 1, 2)?;
        let start = Self { columns: (0..count).map(|k| SVector::from_fn(|i, _| rows[i][k])).collect(), theta_minus, dtheta_minus };
        start.validate()?;
        Ok(start)
    }

    /// From a gait (its columns 2 and up and `theta-`) and its pre-impact phase rate: a warm
    /// start from a neighbouring design.
    pub fn from_gait(gait: &Gait<M>, dtheta_minus: f64) -> Self {
        Self { columns: gait.alpha.iter().skip(2).copied().collect(), theta_minus: gait.theta_minus, dtheta_minus }
    }

    /// The Bezier degree of the gaits it leads to.
    pub fn degree(&self) -> usize {
        self.columns.len() + 1
    }

    /// At least one free column, no more than the Bezier evaluator supports, every number finite.
    pub fn validate(&self) -> Result<(), GaitError> {
        if self.columns.is_empty() {
            return Err(GaitError::DegreeTooLow { coefficients: 2, minimum_degree: 2 });
        }
        if self.degree() > crate::hzd::MAX_DEGREE {
            return Err(GaitError::DegreeTooHigh { coefficients: self.degree() + 1 });
        }
        let numbers = self.columns.iter().flat_map(|c| c.iter()).chain([&self.theta_minus, &self.dtheta_minus]);
        if numbers.into_iter().any(|x| !x.is_finite()) {
            return Err(GaitError::NonFinite);
        }
        Ok(())
    }
}
