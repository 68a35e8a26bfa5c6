//! The hybrid zero dynamics of a gait and its restricted Poincare map, in closed form up to
//! quadrature in the phase (Westervelt et al. 2007, sec. 5.5).
//!
//! With `sigma` the momentum of the unactuated coordinate (the angular momentum about the
//! stance foot), `I(theta) = D_u(q(theta)) q'(theta)` and `zeta = sigma^2 / 2`, the swing phase
//! obeys `d zeta / d theta = -I(theta) G_u(q(theta))`, so `zeta(theta) = zeta+ - V(theta)`
//! with `V(theta) = int_{theta+}^{theta} I G_u`. The impact maps `zeta- -> delta^2 zeta-` with
//! `delta = I(theta+) (c w) / I(theta-)`, `w` the post-impact velocity of `q'(theta-)`.

use super::chebyshev::{cumulative, integral, points};
use super::surface::{Surface, SurfacePoint};
use super::{Gait, VirtualConstraints, unactuated_coordinate};
use crate::Real;
use crate::impact::{ImpactError, impact_map};
use crate::linalg::constant_product;
use crate::simulate::ground_force;
use nalgebra::{SMatrix, SVector, Vector2};

/// The zero dynamics at one phase node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroDynamicsNode<const N: usize, const M: usize, T = f64> {
    /// Phase.
    pub theta: T,
    /// Configuration `q(theta)`.
    pub q: SVector<T, N>,
    /// Velocity on the orbit, `q'(theta) theta'` (NaN where `zeta <= 0`).
    pub dq: SVector<T, N>,
    /// Ground reaction on the stance foot `[tangential, normal]` on the orbit (N).
    pub ground_force: Vector2<T>,
    /// `zeta = sigma^2 / 2` on the periodic orbit (or from `zeta- = 0` when there is none).
    pub zeta: T,
    /// Phase rate on the orbit (NaN where `zeta <= 0`).
    pub dtheta: T,
    /// Torque `u*` that holds the robot on the surface there (NaN where `zeta <= 0`).
    pub u: SVector<T, M>,
}

/// Everything the zero dynamics say about a gait (generic over the scalar, for gait design's
/// derivatives).
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroDynamics<const N: usize, const M: usize, T = f64> {
    /// `delta_zero^2`, the eigenvalue of the restricted Poincare map.
    pub delta_zero_sq: T,
    /// `zeta*`, the fixed point of `rho(zeta-) = delta^2 zeta- - V(theta-)`.
    pub zeta_star: T,
    /// `V(theta-)`.
    pub v_zero_minus: T,
    /// `max V` over the step.
    pub v_zero_max: T,
    /// A periodic orbit exists: `zeta* > 0` and `delta^2 zeta* > max V`, so `zeta > 0` all along.
    pub exists: bool,
    /// It exists and `0 < delta^2 < 1`: exponentially stable.
    pub stable: bool,
    /// Index of the unactuated coordinate.
    pub unactuated: usize,
    /// Step period (s), when the orbit exists.
    pub period: Option<T>,
    /// Step length (m): the swing foot's `x` at `theta-`.
    pub step_length: T,
    /// Average speed (m/s), when the orbit exists.
    pub speed: Option<T>,
    /// `J = (1 / step length) int ||u||^2 dt` over one step, when the orbit exists.
    pub cost: Option<T>,
    /// Pre-impact configuration `q(theta-)`.
    pub q_minus: SVector<T, N>,
    /// Pre-impact velocity on the orbit (NaN when there is none).
    pub dq_minus: SVector<T, N>,
    /// The phase nodes the quadrature used, from `theta+` to `theta-`.
    pub nodes: Vec<ZeroDynamicsNode<N, M, T>>,
}

/// Physical margins of the periodic orbit, over the quadrature nodes of the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitMetrics<const M: usize> {
    /// Largest `|u_i|` per actuator (N m).
    pub peak_torque: SVector<f64, M>,
    /// Smallest normal force on the stance foot (N).
    pub min_normal_force: f64,
    /// Largest `|F_t| / F_n` on the stance foot.
    pub max_friction_ratio: f64,
    /// The impact impulse on the swing foot `[tangential, normal]` (N s).
    pub impact_impulse: Vector2<f64>,
    /// Vertical velocity of the swing foot just before impact (m/s; negative: coming down).
    pub touchdown_velocity: f64,
    /// Vertical velocity of the new swing foot just after impact (m/s; positive: lifting off).
    pub lift_off_velocity: f64,
}

impl<const N: usize, const M: usize> ZeroDynamics<N, M> {
    /// The orbit's physical margins; `None` when there is no orbit.
    pub fn metrics<R, const NE: usize>(&self, robot: &R) -> Option<OrbitMetrics<M>>
    where
        R: VirtualConstraints<N, M, NE>,
    {
        if !self.exists {
            return None;
        }
        let mut peak_torque = SVector::<f64, M>::zeros();
        let (mut min_normal_force, mut max_friction_ratio) = (f64::INFINITY, 0.0_f64);
        for node in &self.nodes {
            peak_torque = peak_torque.zip_map(&node.u, |a, b| a.max(b.abs()));
            min_normal_force = min_normal_force.min(node.ground_force[1]);
            max_friction_ratio = max_friction_ratio.max(node.ground_force[0].abs() / node.ground_force[1]);
        }
        let impact = impact_map(robot, &self.q_minus, &self.dq_minus, f64::INFINITY).ok()?;
        let touchdown_velocity = (robot.swing_foot_jacobian(&self.q_minus) * self.dq_minus)[1];
        let lift_off_velocity = (robot.swing_foot_jacobian(&impact.q_plus) * impact.dq_plus)[1];
        Some(OrbitMetrics {
            peak_torque,
            min_normal_force,
            max_friction_ratio,
            impact_impulse: impact.impulse,
            touchdown_velocity,
            lift_off_velocity,
        })
    }
}

/// Why the zero dynamics could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ZeroDynamicsError {
    /// HZD needs exactly one unactuated coordinate.
    #[error("the robot needs exactly one unactuated coordinate (a zero row of B) for HZD")]
    NotOneUnactuatedCoordinate,
    /// `[H0; c]` is singular.
    #[error("the outputs and the phase do not determine the configuration")]
    SurfaceUndefined,
    /// The impact map failed at `q(theta-)`.
    #[error(transparent)]
    Impact(#[from] ImpactError),
    /// No torque holds the robot on the surface: `[B, -D q']` is singular there.
    #[error("no torque keeps the robot on the surface at theta = {theta} (the motors cannot move the outputs)")]
    SingularDecoupling {
        /// The phase.
        theta: f64,
    },
}

/// Number of Chebyshev intervals of the phase quadrature.
pub const DEFAULT_NODES: usize = 48;

/// Computes the zero dynamics of `gait` with `intervals` Chebyshev intervals in the phase,
/// along its periodic orbit.
pub fn analyze_zero_dynamics<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
    intervals: usize,
) -> Result<ZeroDynamics<N, M>, ZeroDynamicsError>
where
    R: VirtualConstraints<N, M, NE>,
{
    zero_dynamics_along(robot, gait, intervals, None)
}

/// As [`analyze_zero_dynamics`], but the nodes, period, cost and speed follow the step that
/// ends with `zeta- = zeta_minus` (and so starts with `delta^2 zeta-`) instead of the periodic
/// orbit: what gait design needs, where periodicity is a constraint rather than a given.
/// `exists` then says whether `zeta` stays positive along that step.
pub fn zero_dynamics_along<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M, T>,
    intervals: usize,
    zeta_minus: Option<T>,
) -> Result<ZeroDynamics<N, M, T>, ZeroDynamicsError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let surface = Surface::new(robot, gait).ok_or(ZeroDynamicsError::SurfaceUndefined)?;
    let (theta_plus, theta_minus) = (gait.theta_plus, gait.theta_minus);
    let surface_points: Vec<_> = points(0.0, 1.0, intervals).into_iter().map(|s| surface.at(gait.phase_at(s))).collect();
    let start = &surface_points[0];
    let u_index = unactuated_coordinate(robot, &start.q.map(T::value)).ok_or(ZeroDynamicsError::NotOneUnactuatedCoordinate)?;
    // I(theta) and the integrand I G_u.
    let inertia: Vec<T> = surface_points.iter().map(|p| (robot.mass_matrix(&p.q) * p.dq_dtheta)[u_index]).collect();
    let integrand: Vec<T> = surface_points.iter().zip(&inertia).map(|(p, i)| *i * robot.gravity_vector(&p.q)[u_index]).collect();
    let v_zero = cumulative(&integrand, theta_plus, theta_minus);
    let v_zero_minus = v_zero[intervals];
    let v_zero_max = v_zero.iter().copied().fold(v_zero[0], |a, b| if b.value() > a.value() { b } else { a });

    let end = &surface_points[intervals];
    let impact = impact_map(robot, &end.q, &end.dq_dtheta, f64::INFINITY)?;
    let phase_rate = constant_product(&robot.phase_row(), &impact.dq_plus)[0];
    let delta = inertia[0] * phase_rate / inertia[intervals];
    let delta_zero_sq = delta * delta;
    let zeta_star = -v_zero_minus / (-delta_zero_sq + 1.0);
    let (exists, zeta_plus) = match zeta_minus {
        None => {
            // (With delta_zero^2 = 1, as when the impact leaves the phase rate as it was, zeta*
            // is infinite or NaN: there is no isolated orbit.)
            let exists =
                zeta_star.value().is_finite() && zeta_star.value() > 0.0 && (delta_zero_sq * zeta_star).value() > v_zero_max.value();
            (exists, if exists { delta_zero_sq * zeta_star } else { T::zero() })
        }
        Some(z) => ((delta_zero_sq * z).value() > v_zero_max.value() && z.value() > 0.0, delta_zero_sq * z),
    };
    let stable = exists && zeta_minus.is_none() && delta_zero_sq.value() < 1.0;

    // On the step zeta(theta) = zeta+ - V(theta); sigma keeps the sign that moves theta from
    // theta+ to theta-.
    let direction = (theta_minus - theta_plus).value().signum();
    let nan = T::from(f64::NAN);
    let mut nodes = Vec::with_capacity(intervals + 1);
    let mut time_integrand = Vec::with_capacity(intervals + 1);
    let mut torque_integrand = Vec::with_capacity(intervals + 1);
    for ((p, &i), &v) in surface_points.iter().zip(&inertia).zip(&v_zero) {
        let zeta = zeta_plus - v;
        // A prescribed step is evaluated everywhere (zeta clamped just above zero), so that
        // design constraints stay defined where zeta dips.
        let profile = zeta_minus.is_some() || (exists && zeta.value() > 0.0);
        let (dtheta, u, dq, ground) = if profile {
            let clamped = if zeta.value() > 1e-9 { zeta } else { T::from(1e-9) };
            let magnitude = if i.value() < 0.0 { -i } else { i };
            let dtheta = (clamped * 2.0).sqrt() / magnitude * direction;
            let (u, ddq) = torque_on_surface(robot, p, dtheta)?;
            let dq = p.dq_dtheta * dtheta;
            (dtheta, u, dq, ground_force(robot, &p.q, &dq, &ddq))
        } else {
            (nan, SVector::repeat(nan), SVector::repeat(nan), Vector2::repeat(nan))
        };
        // dt = d theta / theta', so dt/d theta = 1 / theta' (negative when theta decreases).
        time_integrand.push(T::one() / dtheta);
        torque_integrand.push(u.norm_squared() / dtheta);
        nodes.push(ZeroDynamicsNode { theta: p.theta, q: p.q, dq, ground_force: ground, zeta, dtheta, u });
    }
    let step_length = robot.swing_foot(&end.q)[0];
    let (period, cost, speed, dq_minus) = if exists || zeta_minus.is_some() {
        let period = integral(&time_integrand, theta_plus, theta_minus);
        let effort = integral(&torque_integrand, theta_plus, theta_minus);
        let dtheta_minus = nodes[intervals].dtheta;
        (Some(period), Some(effort / step_length), Some(step_length / period), end.dq_dtheta * dtheta_minus)
    } else {
        (None, None, None, SVector::repeat(nan))
    };
    Ok(ZeroDynamics {
        delta_zero_sq,
        zeta_star,
        v_zero_minus,
        v_zero_max,
        exists,
        stable,
        unactuated: u_index,
        period,
        step_length,
        speed,
        cost,
        q_minus: end.q,
        dq_minus,
        nodes,
    })
}

/// The torque `u*` that keeps the robot on the surface at `p` moving with phase rate `dtheta`,
/// and the acceleration it gives. On the surface `ddq = q' ddtheta + q'' dtheta^2`, so
/// `D ddq + C dq + G = B u` is `N` equations in `u` and `ddtheta`:
/// `[B, -D q'] [u; ddtheta] = D q'' dtheta^2 + C dq + G`. (The same `u*` as the controller's
/// eq. 47 with zero output error, written without its Lie derivatives so that it is generic.)
fn torque_on_surface<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    p: &SurfacePoint<N, T>,
    dtheta: T,
) -> Result<(SVector<T, M>, SVector<T, N>), ZeroDynamicsError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let dq = p.dq_dtheta * dtheta;
    let terms = robot.dynamics_terms(&p.q, &dq);
    let b = robot.input_matrix(&p.q);
    let d_dq = terms.mass_matrix * p.dq_dtheta;
    let system = SMatrix::<T, N, N>::from_fn(|i, j| if j < M { b[(i, j)] } else { -d_dq[i] });
    let rhs = terms.mass_matrix * p.d2q_dtheta2 * (dtheta * dtheta) + terms.coriolis_times_dq + terms.gravity_vector;
    let singular = || ZeroDynamicsError::SingularDecoupling { theta: p.theta.value() };
    let solution = crate::linalg::solve_general(&system, &rhs).ok_or_else(singular)?;
    let u = SVector::<T, M>::from_fn(|i, _| solution[i]);
    let ddq = p.dq_dtheta * solution[M] + p.d2q_dtheta2 * (dtheta * dtheta);
    Ok((u, ddq))
}
