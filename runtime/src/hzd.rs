//! Hybrid zero dynamics (paper sections VII-IX; Westervelt et al. 2007, ch. 5-6): virtual
//! constraints as Bezier polynomials of a phase variable, the input-output linearizing
//! controller that enforces them, the two-dimensional zero dynamics they leave, and the
//! Poincare maps that prove a gait stable.

mod admissibility;
mod analysis;
mod bezier;
mod chebyshev;
mod controller;
pub mod design;
mod gain_search;
mod gait;
mod phase_solve;
pub mod poincare;
mod slope_sensitivity;
mod surface;
mod zero_dynamics;

pub use admissibility::{AdmissibilityError, check_admissible};
pub use analysis::{AnalysisError, GaitAnalysis, analyze_gait, analyze_gait_with};
pub use bezier::{BezierValues, MAX_DEGREE, pack_inputs};
pub use controller::{Gains, HzdController, HzdTerms};
pub use gain_search::{GainSearch, GainSearchError, stabilizing_gains, transverse_radius};
pub use gait::{Gait, GaitError, check_rows};
pub use slope_sensitivity::slope_sensitivity;
pub use surface::{SurfacePoint, impact_invariant_gait};
pub use zero_dynamics::{
    DEFAULT_NODES, OrbitMetrics, ZeroDynamics, ZeroDynamicsError, ZeroDynamicsNode, analyze_zero_dynamics, zero_dynamics_along,
};

use crate::linalg::constant_product;
use crate::{Real, Robot};
use nalgebra::{SMatrix, SVector};

/// A robot with a phase variable `theta = c q + theta0` and outputs `y = H0 q + y0`, one per
/// actuator, whose Lie derivatives the generated code provides.
pub trait VirtualConstraints<const N: usize, const M: usize, const NE: usize>: Robot<N, M, NE> {
    /// `H0`.
    fn output_matrix(&self) -> SMatrix<f64, M, N>;
    /// `y0`.
    fn output_offset(&self) -> SVector<f64, M>;
    /// `c`, as a row.
    fn phase_row(&self) -> SMatrix<f64, 1, N>;
    /// `theta0`.
    fn phase_offset(&self) -> f64;
    /// `dh/dq` of `h = H0 q + y0 - b(s)` given `b'(s)` and `1 / (theta- - theta+)`.
    fn output_jacobian<T: Real>(&self, q: &SVector<T, N>, db: &SVector<T, M>, inv_span: T) -> SMatrix<T, M, N>;
    /// `d/dq (dh/dq dq) dq` given `b'(s)`, `b''(s)` and `1 / (theta- - theta+)`.
    fn output_velocity_term<T: Real>(
        &self,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
        db: &SVector<T, M>,
        ddb: &SVector<T, M>,
        inv_span: T,
    ) -> SVector<T, M>;

    /// `theta(q)`.
    fn phase<T: Real>(&self, q: &SVector<T, N>) -> T {
        constant_product(&self.phase_row(), q)[0] + self.phase_offset()
    }

    /// `H0 q + y0`.
    fn outputs<T: Real>(&self, q: &SVector<T, N>) -> SVector<T, M> {
        let (outputs, offset) = (constant_product(&self.output_matrix(), q), self.output_offset());
        SVector::from_fn(|i, _| outputs[i] + offset[i])
    }
}

/// The index of the one coordinate no actuator acts on (a zero row of `B`), if there is one.
pub fn unactuated_coordinate<R, const N: usize, const M: usize, const NE: usize>(robot: &R, q: &SVector<f64, N>) -> Option<usize>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let b = robot.input_matrix(q);
    let zero_rows: Vec<usize> = (0..N).filter(|&i| b.row(i).iter().all(|x| *x == 0.0)).collect();
    (zero_rows.len() == 1 && N == M + 1).then(|| zero_rows[0])
}
