//! The virtual-constraint side of the model: the phase `theta = c q + theta0`, the outputs
//! `y = H0 q + y0`, and the pieces of their Lie derivatives with the Bezier values as inputs.

use super::{Matrix, Symbols, dot, numeric_linear_form};
use crate::spec::{RobotSpec, SpecError};
use crate::symbolic::{Poly, Pool, Symbol, SymbolKind};
use nalgebra::DMatrix;

/// The HZD quantities of a model with an `[hzd]` section.
#[derive(Debug, Clone)]
pub struct HzdMechanics {
    /// `H0`, one row per output.
    pub output_matrix: Vec<Vec<f64>>,
    /// `y0`, the outputs' constant offsets.
    pub output_offset: Vec<f64>,
    /// `c`, the phase's row.
    pub phase_row: Vec<f64>,
    /// `theta0`, the phase's constant offset.
    pub phase_offset: f64,
    /// Input symbols: `b'_i` for each output, then `b''_i`, then `1 / (theta- - theta+)`.
    pub inputs: Vec<Symbol>,
    /// `dh/dq = H0 - b'(s) ds/dq`, one row per output.
    pub output_jacobian: Matrix,
    /// `d/dq (dh/dq dq) dq`, the velocity term of `L_f^2 h`.
    pub output_velocity_term: Vec<Poly>,
}

/// Checks the `[hzd]` section and derives its quantities; `None` without one.
pub(super) fn derive(
    spec: &RobotSpec,
    pool: &mut Pool,
    symbols: &Symbols,
    phase: &Poly,
    outputs: &[Poly],
    actuators: usize,
) -> Result<HzdMechanics, SpecError> {
    let (phase_span, output_spans) = spec.spans.hzd.clone().unwrap_or_default();
    let n = symbols.q.len();
    if outputs.len() != actuators {
        return Err(spec.source.error(
            &output_spans.first().cloned().unwrap_or(phase_span.clone()),
            format!("[hzd] has {} outputs but the robot has {actuators} actuators: the decoupling matrix must be square", outputs.len()),
        ));
    }
    let linear = |pool: &Pool, p: &Poly, span: &std::ops::Range<usize>, what: &str| -> Result<(Vec<f64>, f64), SpecError> {
        let (row, offset) = numeric_linear_form(pool, p, &symbols.q)
            .ok_or_else(|| spec.source.error(span, format!("{what} must be linear in the coordinates with a numeric offset")))?;
        // A rank test would not end on an infinite coefficient.
        if !(offset.is_finite() && row.iter().all(|c| c.is_finite())) {
            return Err(spec.source.error(span, format!("{what} has a coefficient or offset that is not a finite number")));
        }
        Ok((row, offset))
    };
    let (phase_row, phase_offset) = linear(pool, phase, &phase_span, "the phase variable")?;
    let mut output_matrix = Vec::new();
    let mut output_offset = Vec::new();
    for (o, span) in outputs.iter().zip(&output_spans) {
        let (row, offset) = linear(pool, o, span, "an output")?;
        output_matrix.push(row);
        output_offset.push(offset);
    }
    let stacked = DMatrix::from_fn(n, n, |i, j| if i < actuators { output_matrix[i][j] } else { phase_row[j] });
    if outputs.len() + 1 != n || stacked.rank(1e-9) < n {
        return Err(spec.source.error(
            &phase_span,
            "the outputs and the phase together must determine q (one output per coordinate but one, and [H0; c] invertible)",
        ));
    }

    let m = outputs.len();
    let mut inputs = Vec::with_capacity(2 * m + 1);
    for i in 0..m {
        inputs.push(pool.symbol(format!("db{i}"), SymbolKind::Input));
    }
    for i in 0..m {
        inputs.push(pool.symbol(format!("ddb{i}"), SymbolKind::Input));
    }
    inputs.push(pool.symbol("inv_span", SymbolKind::Input));
    let inv_span = pool.var(inputs[2 * m]);
    let dq: Vec<Poly> = symbols.dq.iter().map(|&s| pool.var(s)).collect();
    let q = &symbols.q;

    // ds/dq = (d theta/dq) / (theta- - theta+).
    let phase_gradient: Vec<Poly> = q.iter().map(|&s| pool.diff(phase, s)).collect();
    let phase_rate = dot(pool, &phase_gradient, &dq);
    let phase_curvature = quadratic_form(pool, &phase_gradient, q, &dq);
    let mut output_jacobian = Vec::with_capacity(m);
    let mut output_velocity_term = Vec::with_capacity(m);
    for (i, y) in outputs.iter().enumerate() {
        let db = pool.var(inputs[i]);
        let ddb = pool.var(inputs[m + i]);
        let db_span = pool.mul(&db, &inv_span);
        let row: Vec<Poly> = q
            .iter()
            .zip(&phase_gradient)
            .map(|(&s, dtheta)| {
                let dy = pool.diff(y, s);
                let b = pool.mul(&db_span, dtheta);
                dy.sub(&b)
            })
            .collect();
        output_jacobian.push(row);
        // d/dq (dh/dq dq) dq = dq' y'' dq - b'' (ds/dq dq)^2 - b' dq' s'' dq.
        let y_gradient: Vec<Poly> = q.iter().map(|&s| pool.diff(y, s)).collect();
        let y_term = quadratic_form(pool, &y_gradient, q, &dq);
        let rate = pool.mul(&phase_rate, &inv_span);
        let rate2 = pool.mul(&rate, &rate);
        let b2 = pool.mul(&ddb, &rate2);
        let b1 = pool.mul(&db_span, &phase_curvature);
        output_velocity_term.push(y_term.sub(&b2).sub(&b1));
    }
    Ok(HzdMechanics { output_matrix, output_offset, phase_row, phase_offset, inputs, output_jacobian, output_velocity_term })
}

/// `dq' (d gradient / dq) dq` for a gradient `d f / dq`.
fn quadratic_form(pool: &mut Pool, gradient: &[Poly], q: &[Symbol], dq: &[Poly]) -> Poly {
    let rate = dot(pool, gradient, dq);
    let second: Vec<Poly> = q.iter().map(|&s| pool.diff(&rate, s)).collect();
    dot(pool, &second, dq)
}
