//! The interface between generated models and the runtime.

use crate::Real;
use nalgebra::{SMatrix, SVector, Vector2};

/// `D`, `C dq` and `G` at one state: what the swing-phase flow needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsTerms<const N: usize, T = f64> {
    /// The mass matrix `D(q)`.
    pub mass_matrix: SMatrix<T, N, N>,
    /// The Coriolis and centrifugal term `C(q, dq) dq`.
    pub coriolis_times_dq: SVector<T, N>,
    /// The gravity vector `G(q)`.
    pub gravity_vector: SVector<T, N>,
}

/// The kinematics the simulator checks at the end of every integration step, at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepKinematics<const N: usize, T = f64> {
    /// Swing-foot position relative to the stance foot.
    pub swing_foot: Vector2<T>,
    /// `d p_swing / dq`.
    pub swing_foot_jacobian: SMatrix<T, 2, N>,
    /// `d/dt (d p_swing / dq) dq`.
    pub swing_foot_bias: Vector2<T>,
    /// The hip (the point whose height decides a fall).
    pub hip: Vector2<T>,
    /// `d com / dq`.
    pub center_of_mass_jacobian: SMatrix<T, 2, N>,
    /// `d/dt (d com / dq) dq`.
    pub center_of_mass_bias: Vector2<T>,
}

/// A planar biped pinned at its stance foot: `N` coordinates, `M` actuators and the unpinned
/// (extended) model of dimension `NE = N + 2` used by the impact map.
///
/// Generated models implement it; the dimensions are const generics so that every runtime
/// quantity is a fixed-size nalgebra type and nothing allocates. A robot is immutable data,
/// shared across threads (`Sync`) by the gait design's derivatives. Every function of the
/// state is generic over the scalar: `f64`, or a [`crate::scalar::Jet`] that carries exact
/// derivatives through it.
pub trait Robot<const N: usize, const M: usize, const NE: usize>: Sync {
    /// `NE = N + 2`, checked when code that needs the extended model (the impact map) is
    /// compiled for a robot: a wrong `NE` is a compile error, not a wrong answer.
    const EXTENDED_DIMENSION: usize = {
        assert!(NE == N + 2, "NE must be N + 2: the extended model adds the stance foot's two coordinates");
        NE
    };

    /// The model's name.
    fn name(&self) -> &str;

    /// Coordinate names, in the order of `q`.
    fn coordinate_names(&self) -> Vec<&str>;

    /// The mass matrix `D(q)`, symmetric positive definite.
    fn mass_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, N, N>;

    /// The Coriolis matrix `C(q, dq)` (Christoffel symbols of `D`).
    fn coriolis_matrix<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> SMatrix<T, N, N>;

    /// The gravity vector `G(q) = dV/dq`.
    fn gravity_vector<T: Real>(&self, q: &SVector<T, N>) -> SVector<T, N>;

    /// The input matrix `B(q)`.
    fn input_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, N, M>;

    /// `B` when it is the same at every `q` (actuators at relative angles, as in most robots),
    /// which lets the HZD law solve for one acceleration instead of inverting its decoupling
    /// matrix; `None` (the default) when it varies or is not known to be constant.
    fn constant_input_matrix(&self) -> Option<SMatrix<f64, N, M>> {
        None
    }

    /// `D`, `C dq` and `G` together; generated models share their subexpressions.
    fn dynamics_terms<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> DynamicsTerms<N, T> {
        DynamicsTerms {
            mass_matrix: self.mass_matrix(q),
            coriolis_times_dq: self.coriolis_matrix(q, dq) * dq,
            gravity_vector: self.gravity_vector(q),
        }
    }

    /// `(D, C dq, G)` and `g M (d x_com / dq)^T`, the gradient of gravity's potential along the
    /// ground: what [`crate::ground::OnSlope`] combines into the flow's terms on a slope.
    /// Generated models compute both from one set of `sin`/`cos`.
    fn dynamics_terms_for_slope<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> (DynamicsTerms<N, T>, SVector<T, N>) {
        let along = self.center_of_mass_jacobian(q).row(0).transpose() * T::from(self.gravity() * self.total_mass());
        (self.dynamics_terms(q, dq), along)
    }

    /// Kinetic energy `K(q, dq)`.
    fn kinetic_energy<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> T;

    /// Potential energy `V(q)`.
    fn potential_energy<T: Real>(&self, q: &SVector<T, N>) -> T;

    /// Swing-foot position relative to the stance foot.
    fn swing_foot<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T>;

    /// `d p_swing / dq`.
    fn swing_foot_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, N>;

    /// `d/dt (d p_swing / dq) dq`, so that the swing foot's acceleration is `J_swing ddq + bias`.
    fn swing_foot_bias<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vector2<T>;

    /// Centre of mass relative to the stance foot.
    fn center_of_mass<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T>;

    /// `d com / dq`.
    fn center_of_mass_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, N>;

    /// `d/dt (d com / dq) dq`, so that the centre-of-mass acceleration is `J_com ddq + bias`.
    fn center_of_mass_bias<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vector2<T>;

    /// Angular momentum about the stance foot.
    fn angular_momentum<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> T;

    /// Total mass.
    fn total_mass(&self) -> f64;

    /// Magnitude of gravity.
    fn gravity(&self) -> f64;

    /// Gravity's acceleration in the ground frame (`x` along the ground, `y` normal to it):
    /// `[0, -g]` on level ground; [`crate::ground::OnSlope`] tilts it.
    fn gravity_in_ground_frame(&self) -> Vector2<f64> {
        Vector2::new(0.0, -self.gravity())
    }

    /// The hip (the point whose height decides a fall) relative to the stance foot.
    fn hip_position<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T>;

    /// The swing foot, the hip and the centre of mass's Jacobian and bias at one state: what
    /// the simulator checks after every integration step. Generated models compute them from
    /// one set of `sin`/`cos` (the separate functions would take four or five).
    fn step_kinematics<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> StepKinematics<N, T> {
        StepKinematics {
            swing_foot: self.swing_foot(q),
            swing_foot_jacobian: self.swing_foot_jacobian(q),
            swing_foot_bias: self.swing_foot_bias(q, dq),
            hip: self.hip_position(q),
            center_of_mass_jacobian: self.center_of_mass_jacobian(q),
            center_of_mass_bias: self.center_of_mass_bias(q, dq),
        }
    }

    /// `De(q)`, the mass matrix of the unpinned model `q_e = [q; p_stance]`.
    fn extended_mass_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, NE, NE>;

    /// `E2(q) = d p_swing / d q_e`.
    fn extended_swing_foot_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, NE>;

    /// The relabeling `q+ = R q-` that swaps the legs at impact.
    fn relabel_matrix(&self) -> SMatrix<f64, N, N>;
}
