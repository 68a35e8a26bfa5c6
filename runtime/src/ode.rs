//! An adaptive Dormand-Prince 8(5,3) integrator (Hairer's DOP853) with order-seven dense
//! output, and root location on it.
//!
//! The state is a fixed-size matrix (the simulator uses `[q dq]` as an `N x 2` matrix), so
//! nothing allocates. Events are located by the caller on the dense output of each accepted
//! step ([`DormandPrince::interpolant`]) with [`locate_root`], which is what makes a guard
//! crossing inside a long step exact rather than a step end.

mod coefficients;

use crate::Real;
use coefficients::*;
use nalgebra::SMatrix;

/// The step-size controller's constants, DOP853's defaults (Hairer's `dop853.f`): the next
/// step is `h SAFETY err^(-1/8)`, at least `MIN_SHRINK h` and at most `MAX_GROWTH h` (no
/// growth right after a rejection).
const SAFETY: f64 = 0.9;
/// See [`SAFETY`].
const MIN_SHRINK: f64 = 0.333;
/// See [`SAFETY`].
const MAX_GROWTH: f64 = 6.0;

/// `m c`, a state (or stage) times a tableau coefficient or a step size. The coefficient is
/// a plain number: on jets that is half the work of multiplying by a constant jet.
#[inline(always)]
fn scaled<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>, c: f64) -> SMatrix<T, R, C> {
    m.map(|v| v * c)
}

/// A right-hand side `dx/dt = f(t, x)`.
pub trait OdeSystem<const R: usize, const C: usize, T = f64> {
    /// Why `f` could not be evaluated.
    type Error;
    /// `f(t, x)`.
    fn derivative(&mut self, t: f64, x: &SMatrix<T, R, C>) -> Result<SMatrix<T, R, C>, Self::Error>;
}

/// Error control and step limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorConfig {
    /// Relative tolerance of the local error.
    pub rtol: f64,
    /// Absolute tolerance of the local error.
    pub atol: f64,
    /// Largest step (s); also bounds how far an event can hide inside one step.
    pub max_step: f64,
    /// Smallest step before the integration is declared stuck (s).
    pub min_step: f64,
}

impl Default for IntegratorConfig {
    /// `rtol = atol = 1e-10`: the accuracy the walking benchmarks and tests ask for.
    fn default() -> Self {
        Self { rtol: 1e-10, atol: 1e-10, max_step: 0.05, min_step: 1e-14 }
    }
}

/// Why integration stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError<E> {
    /// The right-hand side failed.
    #[error("right-hand side failed at t = {t}")]
    System {
        /// Time of the failing evaluation.
        t: f64,
        /// The system's error.
        error: E,
    },
    /// The step size fell below the minimum (a singularity or a stiff region).
    #[error("step size {h:e} below the minimum at t = {t}")]
    StepTooSmall {
        /// Time reached.
        t: f64,
        /// The step size asked for.
        h: f64,
    },
    /// The state became NaN or infinite.
    #[error("non-finite state at t = {t}")]
    NonFinite {
        /// Time reached.
        t: f64,
    },
}

/// The last accepted step: its ends, the stages its continuous extension is built from, and
/// that extension once asked for (three more evaluations, so only when needed).
#[derive(Debug, Clone, Copy)]
struct LastStep<const R: usize, const C: usize, T> {
    t0: f64,
    h: f64,
    x0: SMatrix<T, R, C>,
    x1: SMatrix<T, R, C>,
    /// Stages 1 and 6 to 13 (stage 13 is the derivative at the step's end).
    stages: [SMatrix<T, R, C>; 9],
    dense: Option<[SMatrix<T, R, C>; 8]>,
}

impl<const R: usize, const C: usize, T: Real> LastStep<R, C, T> {
    /// A step of length zero at `(t, x)` (the start, or just after a restart).
    fn at(t: f64, x: SMatrix<T, R, C>, f: SMatrix<T, R, C>) -> Self {
        Self { t0: t, h: 0.0, x0: x, x1: x, stages: [f; 9], dense: Some([x; 8]) }
    }
}

/// The order-seven continuous extension of one step.
#[derive(Debug, Clone, Copy)]
pub struct Interpolant<'a, const R: usize, const C: usize, T = f64> {
    t0: f64,
    h: f64,
    r: &'a [SMatrix<T, R, C>; 8],
}

impl<const R: usize, const C: usize, T: Real> Interpolant<'_, R, C, T> {
    /// The state at `t` inside the step.
    pub fn at(&self, t: f64) -> SMatrix<T, R, C> {
        let r = self.r;
        if self.h == 0.0 {
            return r[0];
        }
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let (a, b) = (|m: SMatrix<T, R, C>| scaled(&m, s), |m: SMatrix<T, R, C>| scaled(&m, s1));
        r[0] + a(r[1] + b(r[2] + a(r[3] + b(r[4] + a(r[5] + b(r[6] + a(r[7])))))))
    }
}

/// Both ends of the last accepted step: time, state and derivative.
#[derive(Debug, Clone, Copy)]
pub struct StepEnds<'a, const R: usize, const C: usize, T = f64> {
    /// Start time.
    pub t0: f64,
    /// End time.
    pub t1: f64,
    /// State at the start.
    pub x0: &'a SMatrix<T, R, C>,
    /// Derivative at the start.
    pub f0: &'a SMatrix<T, R, C>,
    /// State at the end.
    pub x1: &'a SMatrix<T, R, C>,
    /// Derivative at the end.
    pub f1: &'a SMatrix<T, R, C>,
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

/// The integrator's state between steps.
#[derive(Debug, Clone)]
pub struct DormandPrince<const R: usize, const C: usize, T = f64> {
    config: IntegratorConfig,
    t: f64,
    x: SMatrix<T, R, C>,
    f: SMatrix<T, R, C>,
    h: f64,
    last: LastStep<R, C, T>,
    stats: Stats,
}

impl<const R: usize, const C: usize, T: Real> DormandPrince<R, C, T> {
    /// Starts at `(t0, x0)`, choosing the first step from the local behaviour of `f`.
    pub fn new<S: OdeSystem<R, C, T>>(
        system: &mut S,
        t0: f64,
        x0: SMatrix<T, R, C>,
        config: IntegratorConfig,
    ) -> Result<Self, OdeError<S::Error>> {
        let mut stats = Stats::default();
        let f = Self::eval(system, t0, &x0, &mut stats)?;
        let mut me = Self { config, t: t0, x: x0, f, h: 0.0, last: LastStep::at(t0, x0, f), stats };
        me.h = me.initial_step(system)?;
        Ok(me)
    }

    /// Restarts from a new state (after an impact), keeping the step size and counters.
    pub fn restart<S: OdeSystem<R, C, T>>(&mut self, system: &mut S, t: f64, x: SMatrix<T, R, C>) -> Result<(), OdeError<S::Error>> {
        self.f = Self::eval(system, t, &x, &mut self.stats)?;
        self.t = t;
        self.x = x;
        self.last = LastStep::at(t, x, self.f);
        Ok(())
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn x(&self) -> &SMatrix<T, R, C> {
        &self.x
    }

    /// `f(t, x)` at the current state (kept for the next step: first same as last).
    pub fn derivative(&self) -> &SMatrix<T, R, C> {
        &self.f
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Start of the last accepted step.
    pub fn step_start(&self) -> f64 {
        self.last.t0
    }

    /// Both ends of the last accepted step (no evaluations: for cheap interpolation).
    pub fn step_ends(&self) -> StepEnds<'_, R, C, T> {
        let last = &self.last;
        StepEnds { t0: last.t0, t1: last.t0 + last.h, x0: &last.x0, f0: &last.stages[0], x1: &last.x1, f1: &last.stages[8] }
    }

    /// The order-seven interpolant of the last accepted step, built on first use (three
    /// evaluations per step).
    pub fn interpolant<S: OdeSystem<R, C, T>>(&mut self, system: &mut S) -> Result<Interpolant<'_, R, C, T>, OdeError<S::Error>> {
        if self.last.dense.is_none() {
            let r = Self::continuous_extension(system, &self.last, &mut self.stats)?;
            self.last.dense = Some(r);
        }
        let last = &self.last;
        let r = last.dense.as_ref().expect("built above");
        Ok(Interpolant { t0: last.t0, h: last.h, r })
    }

    fn eval<S: OdeSystem<R, C, T>>(
        system: &mut S,
        t: f64,
        x: &SMatrix<T, R, C>,
        stats: &mut Stats,
    ) -> Result<SMatrix<T, R, C>, OdeError<S::Error>> {
        stats.evaluations += 1;
        system.derivative(t, x).map_err(|error| OdeError::System { t, error })
    }

    fn scaled_norm(&self, v: &SMatrix<T, R, C>, a: &SMatrix<T, R, C>, b: &SMatrix<T, R, C>) -> f64 {
        let mut sum = 0.0;
        for i in 0..R * C {
            let scale = self.config.atol + self.config.rtol * a[i].value().abs().max(b[i].value().abs());
            sum += (v[i].value() / scale).powi(2);
        }
        (sum / (R * C) as f64).sqrt()
    }

    /// Hairer's starting step: an Euler probe of the second derivative (Hairer, Norsett and
    /// Wanner, Solving ODEs I, II.4, with DOP853's constants).
    fn initial_step<S: OdeSystem<R, C, T>>(&mut self, system: &mut S) -> Result<f64, OdeError<S::Error>> {
        let x0 = self.x;
        let d0 = self.scaled_norm(&x0, &x0, &x0);
        let d1 = self.scaled_norm(&self.f, &x0, &x0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(self.config.max_step);
        let x1 = x0 + scaled(&self.f, h0);
        let f1 = Self::eval(system, self.t + h0, &x1, &mut self.stats)?;
        let d2 = self.scaled_norm(&(f1 - self.f), &x0, &x0) / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(1.0 / 8.0) };
        Ok((100.0 * h0).min(h1).min(self.config.max_step))
    }

    /// Takes one accepted step, ending no later than `t_end`.
    pub fn step<S: OdeSystem<R, C, T>>(&mut self, system: &mut S, t_end: f64) -> Result<(), OdeError<S::Error>> {
        let mut rejected_last = false;
        loop {
            let h = self.h.min(t_end - self.t).min(self.config.max_step);
            if h < self.config.min_step {
                return Err(OdeError::StepTooSmall { t: self.t, h });
            }
            let (t, x, k1) = (self.t, self.x, self.f);
            let stats = &mut self.stats;
            let mut stage = |c: f64, increment: SMatrix<T, R, C>| Self::eval(system, t + c * h, &(x + scaled(&increment, h)), stats);
            let k2 = stage(C2, scaled(&k1, A21))?;
            let k3 = stage(C3, scaled(&k1, A31) + scaled(&k2, A32))?;
            let k4 = stage(C4, scaled(&k1, A41) + scaled(&k3, A43))?;
            let k5 = stage(C5, scaled(&k1, A51) + scaled(&k3, A53) + scaled(&k4, A54))?;
            let k6 = stage(C6, scaled(&k1, A61) + scaled(&k4, A64) + scaled(&k5, A65))?;
            let k7 = stage(C7, scaled(&k1, A71) + scaled(&k4, A74) + scaled(&k5, A75) + scaled(&k6, A76))?;
            let k8 = stage(C8, scaled(&k1, A81) + scaled(&k4, A84) + scaled(&k5, A85) + scaled(&k6, A86) + scaled(&k7, A87))?;
            let k9 =
                stage(C9, scaled(&k1, A91) + scaled(&k4, A94) + scaled(&k5, A95) + scaled(&k6, A96) + scaled(&k7, A97) + scaled(&k8, A98))?;
            let k10 = stage(
                C10,
                scaled(&k1, A101)
                    + scaled(&k4, A104)
                    + scaled(&k5, A105)
                    + scaled(&k6, A106)
                    + scaled(&k7, A107)
                    + scaled(&k8, A108)
                    + scaled(&k9, A109),
            )?;
            let k11 = stage(
                C11,
                scaled(&k1, A111)
                    + scaled(&k4, A114)
                    + scaled(&k5, A115)
                    + scaled(&k6, A116)
                    + scaled(&k7, A117)
                    + scaled(&k8, A118)
                    + scaled(&k9, A119)
                    + scaled(&k10, A1110),
            )?;
            let k12 = stage(
                1.0,
                scaled(&k1, A121)
                    + scaled(&k4, A124)
                    + scaled(&k5, A125)
                    + scaled(&k6, A126)
                    + scaled(&k7, A127)
                    + scaled(&k8, A128)
                    + scaled(&k9, A129)
                    + scaled(&k10, A1210)
                    + scaled(&k11, A1211),
            )?;
            let slope = scaled(&k1, B1)
                + scaled(&k6, B6)
                + scaled(&k7, B7)
                + scaled(&k8, B8)
                + scaled(&k9, B9)
                + scaled(&k10, B10)
                + scaled(&k11, B11)
                + scaled(&k12, B12);
            let x_new = x + scaled(&slope, h);
            // The fifth-order estimate, damped by the third-order one where that is smaller
            // (Hairer's stretched error estimate).
            let third = slope - scaled(&k1, BHH1) - scaled(&k9, BHH2) - scaled(&k12, BHH3);
            let fifth = scaled(&k1, ER1)
                + scaled(&k6, ER6)
                + scaled(&k7, ER7)
                + scaled(&k8, ER8)
                + scaled(&k9, ER9)
                + scaled(&k10, ER10)
                + scaled(&k11, ER11)
                + scaled(&k12, ER12);
            let (e5, e3) = (self.scaled_sum(&fifth, &x, &x_new), self.scaled_sum(&third, &x, &x_new));
            let denominator = if e5 + 0.01 * e3 > 0.0 { e5 + 0.01 * e3 } else { 1.0 };
            let err = h * e5 / (denominator * (R * C) as f64).sqrt();
            if !err.is_finite() || !x_new.iter().all(|v| v.is_finite()) {
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(OdeError::NonFinite { t });
                }
                self.stats.rejected += 1;
                self.h = h * 0.1;
                rejected_last = true;
                continue;
            }
            // Step-size factor `SAFETY err^(-1/8)` within Hairer's limits; the eighth root as
            // three square roots, a third of the cost of `powf` on every step.
            let grow = if rejected_last { 1.0 } else { MAX_GROWTH };
            let factor = (SAFETY / err.sqrt().sqrt().sqrt()).clamp(MIN_SHRINK, grow);
            if err <= 1.0 {
                let k13 = Self::eval(system, t + h, &x_new, &mut self.stats)?;
                let stages = [k1, k6, k7, k8, k9, k10, k11, k12, k13];
                self.last = LastStep { t0: t, h, x0: x, x1: x_new, stages, dense: None };
                self.t = t + h;
                self.x = x_new;
                self.f = k13;
                self.h = h * factor;
                self.stats.accepted += 1;
                return Ok(());
            }
            self.stats.rejected += 1;
            self.h = h * factor;
            rejected_last = true;
        }
    }

    /// `sum (v_i / scale_i)^2`, the scale from both ends of the step.
    fn scaled_sum(&self, v: &SMatrix<T, R, C>, a: &SMatrix<T, R, C>, b: &SMatrix<T, R, C>) -> f64 {
        let mut sum = 0.0;
        for i in 0..R * C {
            let scale = self.config.atol + self.config.rtol * a[i].value().abs().max(b[i].value().abs());
            sum += (v[i].value() / scale).powi(2);
        }
        sum
    }

    /// The order-seven interpolant of a step, from its stages 1 and 6-13 and three more.
    fn continuous_extension<S: OdeSystem<R, C, T>>(
        system: &mut S,
        last: &LastStep<R, C, T>,
        stats: &mut Stats,
    ) -> Result<[SMatrix<T, R, C>; 8], OdeError<S::Error>> {
        let (t, h, x) = (last.t0, last.h, last.x0);
        let [k1, k6, k7, k8, k9, k10, k11, k12, k13] = last.stages;
        let mut stage = |c: f64, increment: SMatrix<T, R, C>| Self::eval(system, t + c * h, &(x + scaled(&increment, h)), stats);
        let k14 = stage(
            C14,
            scaled(&k1, A141)
                + scaled(&k7, A147)
                + scaled(&k8, A148)
                + scaled(&k9, A149)
                + scaled(&k10, A1410)
                + scaled(&k11, A1411)
                + scaled(&k12, A1412)
                + scaled(&k13, A1413),
        )?;
        let k15 = stage(
            C15,
            scaled(&k1, A151)
                + scaled(&k6, A156)
                + scaled(&k7, A157)
                + scaled(&k8, A158)
                + scaled(&k11, A1511)
                + scaled(&k12, A1512)
                + scaled(&k13, A1513)
                + scaled(&k14, A1514),
        )?;
        let k16 = stage(
            C16,
            scaled(&k1, A161)
                + scaled(&k6, A166)
                + scaled(&k7, A167)
                + scaled(&k8, A168)
                + scaled(&k9, A169)
                + scaled(&k13, A1613)
                + scaled(&k14, A1614)
                + scaled(&k15, A1615),
        )?;
        let stages = [k1, k6, k7, k8, k9, k10, k11, k12, k13, k14, k15, k16];
        let difference = last.x1 - x;
        let bspl = scaled(&k1, h) - difference;
        let mut r = [x, difference, bspl, difference - scaled(&k13, h) - bspl, x, x, x, x];
        for (row, weights) in DENSE.iter().enumerate() {
            r[4 + row] = scaled(&stages.iter().zip(weights).fold(SMatrix::zeros(), |sum, (k, &weight)| sum + scaled(k, weight)), h);
        }
        Ok(r)
    }
}

/// One classical fourth-order Runge-Kutta step of size `h` (fixed-step baseline for
/// benchmarks and for users who want a fixed grid).
pub fn rk4_step<S: OdeSystem<R, C, T>, const R: usize, const C: usize, T: Real>(
    system: &mut S,
    t: f64,
    x: &SMatrix<T, R, C>,
    h: f64,
) -> Result<SMatrix<T, R, C>, S::Error> {
    let k1 = system.derivative(t, x)?;
    let k2 = system.derivative(t + 0.5 * h, &(x + scaled(&k1, 0.5 * h)))?;
    let k3 = system.derivative(t + 0.5 * h, &(x + scaled(&k2, 0.5 * h)))?;
    let k4 = system.derivative(t + h, &(x + scaled(&k3, h)))?;
    Ok(x + scaled(&(k1 + scaled(&(k2 + k3), 2.0) + k4), h / 6.0))
}

/// Finds `t` in `[a, b]` with `f(t) = 0` given `f(a)` and `f(b)` of opposite signs, by the
/// Illinois variant of regula falsi with bisection safeguards; converges to a bracket of a
/// few ulps of `t`.
pub fn locate_root(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64, mut fb: f64) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300) {
            break;
        }
        let mut t = (a * fb - b * fa) / (fb - fa);
        if !(t > a.min(b) && t < a.max(b)) {
            t = 0.5 * (a + b);
        }
        let ft = f(t);
        if ft == 0.0 {
            return t;
        }
        if (ft > 0.0) == (fb > 0.0) {
            b = t;
            fb = ft;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = t;
            fa = ft;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    if fa.abs() < fb.abs() { a } else { b }
}

#[cfg(test)]
mod tests {
    use super::{DormandPrince, IntegratorConfig, OdeSystem, locate_root};
    use nalgebra::Vector2;
    use std::convert::Infallible;

    /// `x'' = -x`: `x = cos t` from `(1, 0)`.
    struct Oscillator;

    impl OdeSystem<2, 1> for Oscillator {
        type Error = Infallible;
        fn derivative(&mut self, _t: f64, x: &Vector2<f64>) -> Result<Vector2<f64>, Infallible> {
            Ok(Vector2::new(x[1], -x[0]))
        }
    }

    /// A ball falling from rest: `y'' = -g`.
    struct Ball;

    const G: f64 = 9.81;

    impl OdeSystem<2, 1> for Ball {
        type Error = Infallible;
        fn derivative(&mut self, _t: f64, x: &Vector2<f64>) -> Result<Vector2<f64>, Infallible> {
            Ok(Vector2::new(x[1], -G))
        }
    }

    fn oscillate(config: IntegratorConfig, t_end: f64) -> (f64, DormandPrince<2, 1>) {
        let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), config).expect("starts");
        while ode.t() < t_end {
            ode.step(&mut Oscillator, t_end).expect("steps");
        }
        ((ode.x()[0] - t_end.cos()).abs().max((ode.x()[1] + t_end.sin()).abs()), ode)
    }

    fn tolerance(tol: f64) -> IntegratorConfig {
        IntegratorConfig { rtol: tol, atol: tol, max_step: 10.0, min_step: 1e-14 }
    }

    #[test]
    fn harmonic_oscillator_error_follows_the_tolerance() {
        for tol in [1e-6, 1e-8, 1e-10, 1e-12] {
            let (error, _) = oscillate(tolerance(tol), 10.0);
            // Local control gives a global error within a small multiple of the tolerance.
            assert!(error < 50.0 * tol && error > 1e-3 * tol, "tol {tol:e}: error {error:e}");
        }
    }

    #[test]
    fn steps_grow_as_the_eighth_root_of_the_tolerance() {
        // An eighth-order method needs 10^(k/8) times the steps for a 10^k tighter tolerance:
        // 10^(6/8) = 5.6 from 1e-4 to 1e-10.
        let (_, loose) = oscillate(tolerance(1e-4), 40.0);
        let (_, tight) = oscillate(tolerance(1e-10), 40.0);
        let ratio = tight.stats().accepted as f64 / loose.stats().accepted as f64;
        assert!((ratio - 5.6).abs() < 1.2, "step ratio {ratio}");
    }

    #[test]
    fn fixed_steps_converge_at_eighth_order() {
        // With loose tolerances every step is accepted, so max_step sets h: halving it must
        // shrink the error about 2^8 = 256 times.
        let fixed = |h: f64| IntegratorConfig { rtol: 1.0, atol: 1.0, max_step: h, min_step: 1e-14 };
        let (e1, _) = oscillate(fixed(0.4), 8.0);
        let (e2, _) = oscillate(fixed(0.2), 8.0);
        let order = (e1 / e2).log2();
        assert!((order - 8.0).abs() < 0.6, "observed order {order} ({e1:e}, {e2:e})");
    }

    #[test]
    fn dense_output_converges_at_seventh_order() {
        // The interpolant's error in the middle of fixed steps shrinks 2^7 = 128 times per halving.
        let fixed = |h: f64| IntegratorConfig { rtol: 1.0, atol: 1.0, max_step: h, min_step: 1e-14 };
        let error = |h: f64| {
            let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), fixed(h)).expect("starts");
            let mut worst: f64 = 0.0;
            while ode.t() < 4.0 - 1e-12 {
                let t0 = ode.t();
                ode.step(&mut Oscillator, 4.0).expect("steps");
                let t = 0.5 * (t0 + ode.t());
                // Measured against the step's own start, so that only the interpolation counts.
                let dense = ode.interpolant(&mut Oscillator).expect("interpolates");
                let local = dense.at(t)[0] - (t0.cos() * (t - t0).cos() - t0.sin() * (t - t0).sin());
                worst = worst.max((local - (dense.at(t0)[0] - t0.cos())).abs());
            }
            worst
        };
        let order = (error(0.8) / error(0.4)).log2();
        assert!(order > 6.5, "observed dense-output order {order}");
    }

    #[test]
    fn dense_output_is_accurate_inside_each_step() {
        let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), tolerance(1e-10)).expect("starts");
        let mut worst: f64 = 0.0;
        while ode.t() < 10.0 {
            let t0 = ode.t();
            ode.step(&mut Oscillator, 10.0).expect("steps");
            let t1 = ode.t();
            let dense = ode.interpolant(&mut Oscillator).expect("interpolates");
            for k in 1..4 {
                let t = t0 + (t1 - t0) * f64::from(k) / 4.0;
                worst = worst.max((dense.at(t)[0] - t.cos()).abs());
            }
        }
        assert!(worst < 1e-9, "dense output error {worst:e}");
    }

    #[test]
    fn falling_ball_impact_time_matches_the_closed_form() {
        let height = 2.0;
        let exact = (2.0 * height / G).sqrt();
        let mut ode = DormandPrince::new(&mut Ball, 0.0, Vector2::new(height, 0.0), tolerance(1e-10)).expect("starts");
        let hit = loop {
            let (t0, y0) = (ode.t(), ode.x()[0]);
            ode.step(&mut Ball, 10.0).expect("steps");
            let (t1, y1) = (ode.t(), ode.x()[0]);
            if y0 > 0.0 && y1 <= 0.0 {
                let dense = ode.interpolant(&mut Ball).expect("interpolates");
                let hit = locate_root(|t| dense.at(t)[0], t0, t1, y0, y1);
                break (hit, dense.at(hit)[0]);
            }
        };
        let (hit, height) = hit;
        assert!((hit - exact).abs() < 1e-12, "impact at {hit}, exact {exact}");
        assert!(height.abs() < 1e-12, "height at the event {height}");
    }

    #[test]
    fn rk4_converges_at_fourth_order() {
        let error = |h: f64| {
            let mut x = Vector2::new(1.0, 0.0);
            let steps = (2.0 / h).round() as usize;
            for k in 0..steps {
                x = super::rk4_step(&mut Oscillator, k as f64 * h, &x, h).expect("steps");
            }
            (x[0] - 2.0_f64.cos()).abs()
        };
        let order = (error(0.1) / error(0.05)).log2();
        assert!((order - 4.0).abs() < 0.3, "observed order {order}");
    }

    #[test]
    fn root_location_converges_to_machine_precision() {
        let root = locate_root(|t| t * t - 2.0, 0.0, 3.0, -2.0, 7.0);
        assert!((root - 2.0_f64.sqrt()).abs() <= 4.0 * f64::EPSILON * 2.0, "root {root}");
    }
}
