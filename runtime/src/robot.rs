//! The interface between generated models and the runtime.

use nalgebra::{SMatrix, SVector, Vector2};

/// `D`, `C dq` and `G` at one state: what the swing-phase flow needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsTerms<const N: usize> {
    /// The mass matrix `D(q)`.
    pub mass_matrix: SMatrix<f64, N, N>,
    /// The Coriolis and centrifugal term `C(q, dq) dq`.
    pub coriolis_times_dq: SVector<f64, N>,
    /// The gravity vector `G(q)`.
    pub gravity_vector: SVector<f64, N>,
}

/// A planar biped pinned at its stance foot: `N` coordinates, `M` actuators and the unpinned
/// (extended) model of dimension `NE = N + 2` used by the impact map.
///
/// Generated models implement it; the dimensions are const generics so that every runtime
/// quantity is a fixed-size nalgebra type and nothing allocates. A robot is immutable data,
/// shared across threads (`Sync`) by the gait design's derivatives.
pub trait Robot<const N: usize, const M: usize, const NE: usize>: Sync {
    /// The model's name.
    fn name(&self) -> &str;

    /// Coordinate names, in the order of `q`.
    fn coordinate_names(&self) -> Vec<&str>;

    /// The mass matrix `D(q)`, symmetric positive definite.
    fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N>;

    /// The Coriolis matrix `C(q, dq)` (Christoffel symbols of `D`).
    fn coriolis_matrix(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> SMatrix<f64, N, N>;

    /// The gravity vector `G(q) = dV/dq`.
    fn gravity_vector(&self, q: &SVector<f64, N>) -> SVector<f64, N>;

    /// The input matrix `B(q)`.
    fn input_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, M>;

    /// `D`, `C dq` and `G` together; generated models share their subexpressions.
    fn dynamics_terms(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> DynamicsTerms<N> {
        DynamicsTerms {
            mass_matrix: self.mass_matrix(q),
            coriolis_times_dq: self.coriolis_matrix(q, dq) * dq,
            gravity_vector: self.gravity_vector(q),
        }
    }

    /// Kinetic energy `K(q, dq)`.
    fn kinetic_energy(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> f64;

    /// Potential energy `V(q)`.
    fn potential_energy(&self, q: &SVector<f64, N>) -> f64;

    /// Swing-foot position relative to the stance foot.
    fn swing_foot(&self, q: &SVector<f64, N>) -> Vector2<f64>;

    /// `d p_swing / dq`.
    fn swing_foot_jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, 2, N>;

    /// Centre of mass relative to the stance foot.
    fn center_of_mass(&self, q: &SVector<f64, N>) -> Vector2<f64>;

    /// `d com / dq`.
    fn center_of_mass_jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, 2, N>;

    /// `d/dt (d com / dq) dq`, so that the centre-of-mass acceleration is `J_com ddq + bias`.
    fn center_of_mass_bias(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Vector2<f64>;

    /// Angular momentum about the stance foot.
    fn angular_momentum(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> f64;

    /// Total mass.
    fn total_mass(&self) -> f64;

    /// Magnitude of gravity, acting along `-y`.
    fn gravity(&self) -> f64;

    /// The hip (the point whose height decides a fall) relative to the stance foot.
    fn hip_position(&self, q: &SVector<f64, N>) -> Vector2<f64>;

    /// `De(q)`, the mass matrix of the unpinned model `q_e = [q; p_stance]`.
    fn extended_mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, NE, NE>;

    /// `E2(q) = d p_swing / d q_e`.
    fn extended_swing_foot_jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, 2, NE>;

    /// The relabeling `q+ = R q-` that swaps the legs at impact.
    fn relabel_matrix(&self) -> SMatrix<f64, N, N>;
}
