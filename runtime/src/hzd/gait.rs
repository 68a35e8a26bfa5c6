//! A gait: the Bezier coefficients of the virtual constraints and the phase range of a step.

use super::bezier::{BezierValues, evaluate};
use crate::Real;
use nalgebra::SVector;

/// A gait of a robot with `M` outputs.
///
/// Coefficient layout: `alpha[k]` is the `k`-th Bezier coefficient of every output (a column of
/// the `M x (degree + 1)` matrix whose rows are outputs), so `alpha[0] = H0 q+ + y0` at the
/// start of a step and `alpha[degree] = H0 q- + y0` at its end.
///
/// Generic over the scalar so that gait design can carry derivatives with respect to its
/// decision variables through it.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait<const M: usize, T = f64> {
    /// Bezier coefficients, one column per coefficient.
    pub alpha: Vec<SVector<T, M>>,
    /// Phase at the start of a step (just after impact).
    pub theta_plus: T,
    /// Phase at the end of a step (just before impact).
    pub theta_minus: T,
}

/// Why a gait is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitError {
    /// Too few coefficients per output for what is asked of the gait.
    #[error("a gait needs a Bezier polynomial of degree at least {minimum_degree} (got {coefficients} coefficients per output)")]
    DegreeTooLow {
        /// Coefficients per output.
        coefficients: usize,
        /// The lowest degree that works here (1 for a gait, 2 for an impact-invariant one).
        minimum_degree: usize,
    },
    /// Rows of different lengths.
    #[error("row {row} of alpha has {len} coefficients but row 0 has {expected}")]
    UnequalRows {
        /// The first row that differs.
        row: usize,
        /// Its length.
        len: usize,
        /// Row 0's length.
        expected: usize,
    },
    /// More coefficients than the evaluator supports.
    #[error("Bezier degree above {} is not supported (got {coefficients} coefficients)", super::bezier::MAX_DEGREE)]
    DegreeTooHigh {
        /// Coefficients per output.
        coefficients: usize,
    },
    /// `theta+ = theta-`.
    #[error("theta_plus and theta_minus must differ (both {theta})")]
    EmptyPhaseRange {
        /// The common value.
        theta: f64,
    },
    /// A coefficient or phase bound is NaN or infinite.
    #[error("the gait holds a non-finite number")]
    NonFinite,
    /// `[H0; c]` is singular: the outputs and the phase do not determine `q`.
    #[error("the outputs and the phase do not determine the configuration")]
    SurfaceUndefined,
    /// The impact map failed at the end of the step.
    #[error("the impact map failed at the gait's pre-impact state: {0}")]
    ImpactMap(#[from] crate::ImpactError),
    /// The phase does not advance after the impact.
    #[error("the phase variable does not advance after the impact")]
    PhaseStalls,
    /// The coefficient matrix has the wrong number of rows.
    #[error("the robot has {outputs} outputs, so the coefficients need {outputs} rows (one per output), got {rows}")]
    WrongOutputCount {
        /// Rows given.
        rows: usize,
        /// Outputs of the robot.
        outputs: usize,
    },
}

/// Checks coefficient rows (one per output, all of one length, at least `minimum` long, every
/// number finite) and returns their length.
pub fn check_rows(rows: &[Vec<f64>], outputs: usize, minimum: usize, minimum_degree: usize) -> Result<usize, GaitError> {
    if rows.len() != outputs {
        return Err(GaitError::WrongOutputCount { rows: rows.len(), outputs });
    }
    let columns = rows.first().map_or(0, Vec::len);
    if let Some(row) = rows.iter().position(|r| r.len() != columns) {
        return Err(GaitError::UnequalRows { row, len: rows[row].len(), expected: columns });
    }
    if columns < minimum {
        return Err(GaitError::DegreeTooLow { coefficients: columns, minimum_degree });
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(GaitError::NonFinite);
    }
    Ok(columns)
}

impl<const M: usize> Gait<M> {
    /// A gait from rows (one per output, `degree + 1` coefficients each).
    pub fn from_rows(rows: &[Vec<f64>], theta_plus: f64, theta_minus: f64) -> Result<Self, GaitError> {
        let columns = check_rows(rows, M, 2, 1)?;
        let alpha = (0..columns).map(|k| SVector::from_fn(|i, _| rows[i][k])).collect();
        let gait = Self { alpha, theta_plus, theta_minus };
        gait.validate()?;
        Ok(gait)
    }

    /// The coefficients as rows, one per output.
    pub fn rows(&self) -> Vec<Vec<f64>> {
        (0..M).map(|i| self.alpha.iter().map(|c| c[i]).collect()).collect()
    }
}

impl<const M: usize, T: Real> Gait<M, T> {
    /// Checks degree, phase range and finiteness.
    pub fn validate(&self) -> Result<(), GaitError> {
        if self.alpha.len() < 2 {
            return Err(GaitError::DegreeTooLow { coefficients: self.alpha.len(), minimum_degree: 1 });
        }
        if self.alpha.len() > super::bezier::MAX_DEGREE + 1 {
            return Err(GaitError::DegreeTooHigh { coefficients: self.alpha.len() });
        }
        let (plus, minus) = (self.theta_plus.value(), self.theta_minus.value());
        if !(plus.is_finite() && minus.is_finite()) || self.alpha.iter().any(|c| c.iter().any(|x| !x.value().is_finite())) {
            return Err(GaitError::NonFinite);
        }
        if plus == minus {
            return Err(GaitError::EmptyPhaseRange { theta: plus });
        }
        Ok(())
    }

    /// The Bezier degree.
    pub fn degree(&self) -> usize {
        self.alpha.len() - 1
    }

    /// `theta- - theta+`.
    pub fn span(&self) -> T {
        self.theta_minus - self.theta_plus
    }

    /// `s = (theta - theta+) / (theta- - theta+)`, 0 at the start of a step and 1 at its end.
    pub fn phase_fraction(&self, theta: T) -> T {
        (theta - self.theta_plus) / self.span()
    }

    /// The phase at fraction `s` of the step.
    pub fn phase_at(&self, s: f64) -> T {
        self.theta_plus + self.span() * s
    }

    /// `b` alone at `s`.
    pub fn bezier_value(&self, s: T) -> SVector<T, M> {
        super::bezier::value(&self.alpha, s)
    }

    /// `b`, `b'` and `b''` at `s`.
    pub fn bezier(&self, s: T) -> BezierValues<M, T> {
        evaluate(&self.alpha, s)
    }
}
