//! The input-output linearizing controller that drives the outputs to zero (paper eqs.
//! 46-48): `u = u* + v`, `u* = -(L_g L_f h)^-1 L_f^2 h`, `v = -(L_g L_f h)^-1 (KD L_f h + KP h)`.

use super::bezier::PowerForm;
use super::phase_solve::PhaseSolve;
use super::surface::stacked;
use super::{Gait, VirtualConstraints};
use crate::DynamicsTerms;
use crate::Real;
use crate::controller::{Actuation, ControlError, Controller};
use crate::dynamics::DynamicsError;
use crate::linalg::{SpdSolver, constant_product, inverse, product, product_by_constant};
use nalgebra::{SMatrix, SVector};

/// PD gains of the output dynamics `y'' = -KD y' - KP y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Proportional gain (1/s^2).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
}

impl Gains {
    /// `KP = 1/eps^2`, `KD = 2/eps`: a critically damped output error with time constant `eps`.
    pub fn from_epsilon(eps: f64) -> Self {
        Self { kp: 1.0 / (eps * eps), kd: 2.0 / eps }
    }
}

impl Default for Gains {
    /// `eps = 0.1 s`: outputs settle well within one step of a walking gait.
    fn default() -> Self {
        Self::from_epsilon(0.1)
    }
}

/// Every intermediate of the control law at one state (of any scalar: jets give the closed
/// loop's exact derivatives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HzdTerms<const N: usize, const M: usize, T = f64> {
    /// `s`, the normalized phase.
    pub s: T,
    /// `h(q)`.
    pub h: SVector<T, M>,
    /// `dh/dq`.
    pub dh_dq: SMatrix<T, M, N>,
    /// `L_f h = dh/dq dq`.
    pub lfh: SVector<T, M>,
    /// The decoupling matrix `L_g L_f h = dh/dq D^-1 B`.
    pub lglfh: SMatrix<T, M, M>,
    /// `L_f^2 h`.
    pub lf2h: SVector<T, M>,
    /// `u*`, the torque that keeps the outputs' acceleration zero.
    pub u_star: SVector<T, M>,
    /// `v`, the PD correction.
    pub v: SVector<T, M>,
    /// `u = u* + v`.
    pub u: SVector<T, M>,
    /// The accelerations `ddq = D^-1 (B u - C dq - G)` that `u` produces.
    pub ddq: SVector<T, N>,
    /// 1-norm condition number of the decoupling matrix.
    pub condition: f64,
}

/// The HZD controller of one gait.
#[derive(Debug, Clone)]
pub struct HzdController<'a, R, const N: usize, const M: usize, const NE: usize> {
    robot: &'a R,
    gait: &'a Gait<M>,
    /// The gait's curve in powers of `s`, evaluated at every call.
    curve: PowerForm<M>,
    gains: Gains,
    max_condition: f64,
    /// The law solved for the phase's acceleration, for robots with a constant `B` and one
    /// degree of underactuation: what the simulations' `f64` evaluations take.
    phase_solve: Option<PhaseSolve<N, M>>,
}

impl<'a, R, const N: usize, const M: usize, const NE: usize> HzdController<'a, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    /// The controller of `gait` with `gains`. A decoupling matrix with a condition number
    /// above `1e10` is refused as singular. Its `f64` torques and accelerations (the
    /// simulations' evaluations) solve for the phase's acceleration where they can
    /// ([`Self::solves_for_the_phase`]); the states that solve declines (near that
    /// singularity, or on a very steep gait) reach the full law and its test.
    pub fn new(robot: &'a R, gait: &'a Gait<M>, gains: Gains) -> Self {
        let phase_solve =
            robot.constant_input_matrix().and_then(|b| PhaseSolve::new(&stacked(&robot.output_matrix(), &robot.phase_row()), &b));
        Self { robot, gait, curve: PowerForm::new(&gait.alpha), gains, max_condition: 1e10, phase_solve }
    }

    /// The gait.
    pub fn gait(&self) -> &Gait<M> {
        self.gait
    }

    /// The gains.
    pub fn gains(&self) -> Gains {
        self.gains
    }

    /// Whether the `f64` torques and accelerations solve the law for the phase's acceleration alone
    /// (the robot has a constant `B` and one degree of underactuation) rather than through the
    /// decoupling matrix's inverse. Both give the same `u` and `ddq`, to rounding.
    pub fn solves_for_the_phase(&self) -> bool {
        self.phase_solve.is_some()
    }

    /// Every term of the control law at `(q, dq)`, for states of any scalar (`f64`, or jets for
    /// the exact derivatives of the closed loop).
    pub fn terms<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Result<HzdTerms<N, M, T>, ControlError> {
        self.combine(self.ingredients(q, dq), q, dq).map(|(terms, _)| terms)
    }

    /// `(u, ddq)` at `(q, dq)`. On jets the values are the `f64` law's, and the derivatives
    /// come from differentiating the two linear equations that `u` and `ddq` solve,
    /// `D ddq - B u = -(C dq + G)` and `J ddq = -(w + KD J dq + KP h)` (`J = dh/dq`, `w` the
    /// outputs' velocity term), through the values' solves: the decoupling matrix, its
    /// inverse and the mass matrix's factors are `f64`, where on jets they carry every
    /// intermediate's derivatives (most of a closed-loop evaluation on jets).
    fn actuation<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Result<(SVector<T, M>, SVector<T, N>), ControlError> {
        if T::DIRECTIONS == 0 {
            return self.terms(q, dq).map(|terms| (terms.u, terms.ddq));
        }
        let jets = self.ingredients(q, dq);
        let dq_value = dq.map(|x| x.value());
        let (q_value, plain) = (q.map(|x| x.value()), jets.values());
        let plain_mass = plain.dynamics.mass_matrix;
        let (values, solves) = self.combine(plain, &q_value, &dq_value)?;
        // Factored again rather than kept: a factorization handed out of the law costs the f64
        // law a copy of it at every evaluation, more than this one does.
        let mass = SpdSolver::new(&plain_mass).ok_or_else(|| DynamicsError::SingularMassMatrix { q: q_value.iter().copied().collect() })?;
        let (u, ddq) = (values.u, values.ddq);
        let Gains { kp, kd } = self.gains;
        // The equations differentiated: their residuals' values (about zero, and `KD J dq`
        // counted twice in the second) are not used, only their derivatives.
        let flow = &jets.dynamics;
        let first = product_by_constant(&jets.input_matrix, &u)
            - product_by_constant(&flow.mass_matrix, &ddq)
            - flow.coriolis_times_dq
            - flow.gravity_vector;
        let lfh = product_by_constant(&jets.dh_dq, &dq_value) + constant_product(&values.dh_dq, dq);
        let second = SVector::<T, M>::from_fn(|i, _| -(jets.velocity_term[i] + lfh[i] * kd + jets.h[i] * kp))
            - product_by_constant(&jets.dh_dq, &ddq);
        // D ddq' = first + B u', J ddq' = second: u' from the decoupling matrix, then ddq'.
        let free = mass.solve_carrying(&first);
        let du = constant_product(&solves.inverse, &(second - constant_product(&values.dh_dq, &free)));
        let dddq = free + constant_product(&solves.d_inv_b, &du);
        Ok((du.zip_map(&u, |d, v| d.with_value(v)), dddq.zip_map(&ddq, |d, v| d.with_value(v))))
    }

    /// `(u, ddq)` at `(q, dq)` as [`Self::terms`] gives them: by the phase solve where it
    /// applies and is well conditioned (on RABBIT an evaluation then takes a quarter less
    /// time), else by the full law, whose errors are the law's. The controller's `f64`
    /// torques come from here too, so that a plant that solves its own dynamics (a model
    /// error) and the recorded samples see the flow's torques. Always inlined: with two
    /// callers LLVM can keep it out of line, a call and copies on every evaluation. A
    /// declined state computes the ingredients again in the full law; handing them over
    /// made the function too large to inline.
    #[inline(always)]
    fn actuation_f64(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Result<(SVector<f64, M>, SVector<f64, N>), ControlError> {
        if let Some(phase_solve) = &self.phase_solve {
            let Ingredients { h, dh_dq, velocity_term, dynamics, db_dtheta, .. } = self.ingredients(q, dq);
            let Gains { kp, kd } = self.gains;
            let lfh = product(&dh_dq, dq);
            let target = SVector::from_fn(|i, _| -(velocity_term[i] + lfh[i] * kd + h[i] * kp));
            let bias = -dynamics.coriolis_times_dq - dynamics.gravity_vector;
            if let Some(actuation) = phase_solve.solve(&dynamics.mass_matrix, &bias, &target, &db_dtheta) {
                return Ok(actuation);
            }
        }
        self.terms(q, dq).map(|terms| (terms.u, terms.ddq))
    }

    /// The gait's and the flow's terms at `(q, dq)` that the law combines.
    #[inline(always)]
    fn ingredients<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Ingredients<N, M, T> {
        let robot = self.robot;
        let gait = self.gait;
        // As `Gait::phase_fraction`, on any scalar.
        let s = (robot.phase(q) - gait.theta_plus) / gait.span();
        let b = self.curve.evaluate(s);
        let inv_span = T::from(1.0 / gait.span());
        Ingredients {
            db_dtheta: b.first * inv_span,
            s,
            h: robot.outputs(q) - b.value,
            dh_dq: robot.output_jacobian(q, &b.first, inv_span),
            velocity_term: robot.output_velocity_term(q, dq, &b.first, &b.second, inv_span),
            dynamics: robot.dynamics_terms(q, dq),
            input_matrix: robot.input_matrix(q),
        }
    }

    /// The law from its ingredients at `(q, dq)`, with the solves it made.
    #[inline(always)]
    fn combine<T: Real>(
        &self,
        ingredients: Ingredients<N, M, T>,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
    ) -> Result<(HzdTerms<N, M, T>, Solves<N, M, T>), ControlError> {
        let Ingredients { s, h, dh_dq, velocity_term, dynamics: terms, input_matrix, .. } = ingredients;
        let values = |v: &SVector<T, N>| -> Vec<f64> { v.iter().map(|x| x.value()).collect() };
        let mass = SpdSolver::new(&terms.mass_matrix).ok_or_else(|| DynamicsError::SingularMassMatrix { q: values(q) })?;
        let d_inv_b = mass.solve(&input_matrix);
        let d_inv_f = mass.solve(&(-terms.coriolis_times_dq - terms.gravity_vector));
        let lfh = product(&dh_dq, dq);
        let lglfh = product(&dh_dq, &d_inv_b);
        let lf2h = product(&dh_dq, &d_inv_f) + velocity_term;
        let singular = |condition: f64| ControlError::SingularDecoupling { condition, q: values(q), dq: values(dq) };
        let inverse = inverse(&lglfh).ok_or_else(|| singular(f64::INFINITY))?;
        let condition = norm1(&lglfh) * norm1(&inverse);
        if !condition.is_finite() || condition > self.max_condition {
            return Err(singular(condition));
        }
        let u_star = -product(&inverse, &lf2h);
        let Gains { kp, kd } = self.gains;
        let v = -product(&inverse, &SVector::from_fn(|i, _| lfh[i] * kd + h[i] * kp));
        let u = u_star + v;
        if !u.iter().all(|x| x.value().is_finite()) {
            return Err(ControlError::NonFinite { q: values(q) });
        }
        let ddq = product(&d_inv_b, &u) + d_inv_f;
        let terms = HzdTerms { s, h, dh_dq, lfh, lglfh, lf2h, u_star, v, u, ddq, condition };
        Ok((terms, Solves { d_inv_b, inverse }))
    }
}

/// What the control law combines at one state.
#[derive(Clone, Copy)]
struct Ingredients<const N: usize, const M: usize, T> {
    s: T,
    h: SVector<T, M>,
    dh_dq: SMatrix<T, M, N>,
    /// `w` of `d/dt (J dq) = J ddq + w`.
    velocity_term: SVector<T, M>,
    dynamics: DynamicsTerms<N, T>,
    input_matrix: SMatrix<T, N, M>,
    /// `db/dtheta = b'(s) / span`: `dh/dq = H0 - (db/dtheta) c`.
    db_dtheta: SVector<T, M>,
}

impl<const N: usize, const M: usize, T: Real> Ingredients<N, M, T> {
    fn values(&self) -> Ingredients<N, M, f64> {
        let flow = &self.dynamics;
        Ingredients {
            s: self.s.value(),
            h: self.h.map(|x| x.value()),
            dh_dq: self.dh_dq.map(|x| x.value()),
            velocity_term: self.velocity_term.map(|x| x.value()),
            dynamics: DynamicsTerms {
                mass_matrix: flow.mass_matrix.map(|x| x.value()),
                coriolis_times_dq: flow.coriolis_times_dq.map(|x| x.value()),
                gravity_vector: flow.gravity_vector.map(|x| x.value()),
            },
            input_matrix: self.input_matrix.map(|x| x.value()),
            db_dtheta: self.db_dtheta.map(|x| x.value()),
        }
    }
}

/// The solves the law made, kept to differentiate it.
struct Solves<const N: usize, const M: usize, T> {
    d_inv_b: SMatrix<T, N, M>,
    /// `(L_g L_f h)^-1`.
    inverse: SMatrix<T, M, M>,
}

/// The 1-norm of the values of `m` (a jet's derivatives do not count).
fn norm1<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> f64 {
    (0..C).map(|j| m.column(j).iter().map(|x| x.value().abs()).sum::<f64>()).fold(0.0, f64::max)
}

impl<R, const N: usize, const M: usize, const NE: usize> Controller<N, M, NE> for HzdController<'_, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    fn torque(&self, _t: f64, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Result<SVector<f64, M>, ControlError> {
        self.actuation_f64(q, dq).map(|(u, _)| u)
    }

    fn torque_and_acceleration(&self, _t: f64, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Option<Result<Actuation<N, M>, ControlError>> {
        Some(self.actuation_f64(q, dq))
    }

    fn torque_on<T: Real>(&self, _t: f64, q: &SVector<T, N>, dq: &SVector<T, N>) -> Option<Result<SVector<T, M>, ControlError>> {
        Some(self.actuation(q, dq).map(|(u, _)| u))
    }

    fn torque_and_acceleration_on<T: Real>(
        &self,
        _t: f64,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
    ) -> Option<Result<Actuation<N, M, T>, ControlError>> {
        Some(self.actuation(q, dq))
    }
}
