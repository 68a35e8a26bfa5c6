//! A robot on a uniform slope: gravity tilted in the ground frame.

use crate::hzd::VirtualConstraints;
use crate::{DynamicsTerms, Real, Robot, StepKinematics};
use nalgebra::{SMatrix, SVector, Vector2};

/// Slopes steeper than this (rad, either way) are refused: about 29 degrees, far past any
/// walking gait, and where a point foot's friction cone (`mu = 0.7` is 35 degrees) no longer
/// holds a standing robot.
pub const MAX_SLOPE: f64 = 0.5;

/// Why a slope was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SlopeError {
    /// Not a finite number.
    #[error("the slope must be a finite number of radians, got {0}")]
    NonFinite(f64),
    /// Steeper than [`MAX_SLOPE`].
    #[error("the slope {0} rad is steeper than the {MAX_SLOPE} rad biped accepts (positive is downhill)")]
    TooSteep(f64),
}

/// `robot` on ground of slope `gamma` (positive downhill), seen in the ground frame.
///
/// With `V0 = g sum m y` the model's potential energy on level ground and `x_com` its centre of
/// mass along the ground, the potential on the slope is `V = cos(gamma) V0 - sin(gamma) g M x_com`,
/// and `G = dV/dq = cos(gamma) G0 - sin(gamma) g M (d x_com / dq)^T`. Everything else is the
/// robot's own. At `gamma = 0` every method is the robot's, bit for bit. Plant, controller, zero
/// dynamics and gait design all take the same wrapped robot, so they cannot disagree on the slope.
#[derive(Debug, Clone, Copy)]
pub struct OnSlope<'a, R: ?Sized> {
    robot: &'a R,
    slope: f64,
    sin: f64,
    cos: f64,
    /// The jet direction that carries `d/d gamma`, for [`OnSlope::differentiated`].
    lane: Option<usize>,
}

/// `gamma` if it is a slope biped accepts: finite, and `|gamma| <= MAX_SLOPE`.
pub fn check_slope(gamma: f64) -> Result<f64, SlopeError> {
    if !gamma.is_finite() {
        return Err(SlopeError::NonFinite(gamma));
    }
    if gamma.abs() > MAX_SLOPE {
        return Err(SlopeError::TooSteep(gamma));
    }
    Ok(gamma)
}

impl<'a, R: ?Sized> OnSlope<'a, R> {
    /// `robot` on a slope of `gamma` rad (positive downhill), `|gamma| <= MAX_SLOPE`.
    pub fn new(robot: &'a R, gamma: f64) -> Result<Self, SlopeError> {
        let gamma = check_slope(gamma)?;
        let (sin, cos) = if gamma == 0.0 { (0.0, 1.0) } else { gamma.sin_cos() };
        Ok(Self { robot, slope: gamma, sin, cos, lane: None })
    }

    /// `robot` on a slope of `gamma` rad whose jets carry the derivative with respect to
    /// `gamma` in direction `lane` ([`crate::variational::model_derivative`] uses lane 0). Its
    /// values are [`OnSlope::new`]'s, bit for bit.
    pub fn differentiated(robot: &'a R, gamma: f64, lane: usize) -> Result<Self, SlopeError> {
        Ok(Self { lane: Some(lane), ..Self::new(robot, gamma)? })
    }

    /// The slope (rad, positive downhill).
    pub fn slope(&self) -> f64 {
        self.slope
    }

    /// The robot on level ground.
    pub fn level(&self) -> &'a R {
        self.robot
    }
}

impl<R: ?Sized> OnSlope<'_, R> {
    /// Level ground, with no derivative in the slope asked for: every method is the robot's.
    fn level_alone(&self) -> bool {
        self.sin == 0.0 && self.lane.is_none()
    }

    /// `(sin gamma, cos gamma)`, carrying their derivatives when the slope is differentiated.
    #[inline]
    fn sin_cos<T: Real>(&self) -> (T, T) {
        match self.lane {
            None => (T::from(self.sin), T::from(self.cos)),
            Some(lane) => (T::with_derivative(self.sin, self.cos, lane), T::with_derivative(self.cos, -self.sin, lane)),
        }
    }

    /// The flow's terms on the slope: `G = cos(gamma) G0 - sin(gamma) g M (d x_com / dq)^T`.
    #[inline]
    fn terms<T: Real, const N: usize, const M: usize, const NE: usize>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> DynamicsTerms<N, T>
    where
        R: Robot<N, M, NE>,
    {
        if self.level_alone() {
            return self.robot.dynamics_terms(q, dq);
        }
        let (terms, along) = self.robot.dynamics_terms_for_slope(q, dq);
        let (sin, cos) = self.sin_cos::<T>();
        DynamicsTerms { gravity_vector: terms.gravity_vector * cos - along * sin, ..terms }
    }
}

impl<R, const N: usize, const M: usize, const NE: usize> Robot<N, M, NE> for OnSlope<'_, R>
where
    R: Robot<N, M, NE> + ?Sized,
{
    fn name(&self) -> &str {
        self.robot.name()
    }
    fn coordinate_names(&self) -> Vec<&str> {
        self.robot.coordinate_names()
    }
    #[inline]
    fn mass_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, N, N> {
        self.robot.mass_matrix(q)
    }
    fn constant_input_matrix(&self) -> Option<SMatrix<f64, N, M>> {
        self.robot.constant_input_matrix()
    }
    #[inline]
    fn coriolis_matrix<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> SMatrix<T, N, N> {
        self.robot.coriolis_matrix(q, dq)
    }
    #[inline]
    fn gravity_vector<T: Real>(&self, q: &SVector<T, N>) -> SVector<T, N> {
        if self.level_alone() {
            return self.robot.gravity_vector(q);
        }
        // The same arithmetic as the flow's terms, so that the two agree to the last bit.
        self.terms::<T, N, M, NE>(q, &SVector::zeros()).gravity_vector
    }
    #[inline]
    fn input_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, N, M> {
        self.robot.input_matrix(q)
    }
    #[inline]
    fn dynamics_terms<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> DynamicsTerms<N, T> {
        self.terms::<T, N, M, NE>(q, dq)
    }
    fn kinetic_energy<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> T {
        self.robot.kinetic_energy(q, dq)
    }
    fn potential_energy<T: Real>(&self, q: &SVector<T, N>) -> T {
        let level = self.robot.potential_energy(q);
        if self.level_alone() {
            return level;
        }
        let along = self.robot.center_of_mass(q)[0];
        let (sin, cos) = self.sin_cos::<T>();
        level * cos - along * (sin * self.robot.gravity() * self.robot.total_mass())
    }
    fn swing_foot<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T> {
        self.robot.swing_foot(q)
    }
    fn swing_foot_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, N> {
        self.robot.swing_foot_jacobian(q)
    }
    fn swing_foot_bias<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vector2<T> {
        self.robot.swing_foot_bias(q, dq)
    }
    fn step_kinematics<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> StepKinematics<N, T> {
        self.robot.step_kinematics(q, dq)
    }
    fn center_of_mass<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T> {
        self.robot.center_of_mass(q)
    }
    fn center_of_mass_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, N> {
        self.robot.center_of_mass_jacobian(q)
    }
    fn center_of_mass_bias<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vector2<T> {
        self.robot.center_of_mass_bias(q, dq)
    }
    fn angular_momentum<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> T {
        self.robot.angular_momentum(q, dq)
    }
    fn total_mass(&self) -> f64 {
        self.robot.total_mass()
    }
    fn gravity(&self) -> f64 {
        self.robot.gravity()
    }
    fn gravity_in_ground_frame(&self) -> Vector2<f64> {
        if self.sin == 0.0 {
            return self.robot.gravity_in_ground_frame();
        }
        Vector2::new(self.sin, -self.cos) * self.robot.gravity()
    }
    fn hip_position<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T> {
        self.robot.hip_position(q)
    }
    fn extended_mass_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, NE, NE> {
        self.robot.extended_mass_matrix(q)
    }
    fn extended_swing_foot_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, NE> {
        self.robot.extended_swing_foot_jacobian(q)
    }
    fn relabel_matrix(&self) -> SMatrix<f64, N, N> {
        self.robot.relabel_matrix()
    }
}

impl<R, const N: usize, const M: usize, const NE: usize> VirtualConstraints<N, M, NE> for OnSlope<'_, R>
where
    R: VirtualConstraints<N, M, NE> + ?Sized,
{
    fn output_matrix(&self) -> SMatrix<f64, M, N> {
        self.robot.output_matrix()
    }
    fn output_offset(&self) -> SVector<f64, M> {
        self.robot.output_offset()
    }
    fn phase_row(&self) -> SMatrix<f64, 1, N> {
        self.robot.phase_row()
    }
    fn phase_offset(&self) -> f64 {
        self.robot.phase_offset()
    }
    #[inline]
    fn output_jacobian<T: Real>(&self, q: &SVector<T, N>, db: &SVector<T, M>, inv_span: T) -> SMatrix<T, M, N> {
        self.robot.output_jacobian(q, db, inv_span)
    }
    #[inline]
    fn output_velocity_term<T: Real>(
        &self,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
        db: &SVector<T, M>,
        ddb: &SVector<T, M>,
        inv_span: T,
    ) -> SVector<T, M> {
        self.robot.output_velocity_term(q, dq, db, ddb, inv_span)
    }
}
