//! An adaptive Dormand-Prince 5(4) integrator with dense output, and root location on it.
//!
//! The state is a fixed-size matrix (the simulator uses `[q dq]` as an `N x 2` matrix), so
//! nothing allocates. Events are located by the caller on the dense output of each accepted
//! step ([`DormandPrince::dense`]) with [`locate_root`], which is what makes a guard crossing
//! inside a long step exact rather than a step end.

use nalgebra::SMatrix;

/// A right-hand side `dx/dt = f(t, x)`.
pub trait OdeSystem<const R: usize, const C: usize> {
    /// Why `f` could not be evaluated.
    type Error;
    /// `f(t, x)`.
    fn derivative(&mut self, t: f64, x: &SMatrix<f64, R, C>) -> Result<SMatrix<f64, R, C>, Self::Error>;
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

// Dormand and Prince (1980), with Hairer's dense output (dopri5).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339_200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12_715_105_075.0 / 11_282_082_432.0;
const D3: f64 = 87_487_479_700.0 / 32_700_410_799.0;
const D4: f64 = -10_690_763_975.0 / 1_880_347_072.0;
const D5: f64 = 701_980_252_875.0 / 199_316_789_632.0;
const D6: f64 = -1_453_857_185.0 / 822_651_844.0;
const D7: f64 = 69_997_945.0 / 29_380_423.0;

/// The continuous extension of the last accepted step, of order four.
#[derive(Debug, Clone, Copy)]
struct Dense<const R: usize, const C: usize> {
    t0: f64,
    h: f64,
    r: [SMatrix<f64, R, C>; 5],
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
pub struct DormandPrince<const R: usize, const C: usize> {
    config: IntegratorConfig,
    t: f64,
    x: SMatrix<f64, R, C>,
    f: SMatrix<f64, R, C>,
    h: f64,
    dense: Dense<R, C>,
    stats: Stats,
}

impl<const R: usize, const C: usize> DormandPrince<R, C> {
    /// Starts at `(t0, x0)`, choosing the first step from the local behaviour of `f`.
    pub fn new<S: OdeSystem<R, C>>(
        system: &mut S,
        t0: f64,
        x0: SMatrix<f64, R, C>,
        config: IntegratorConfig,
    ) -> Result<Self, OdeError<S::Error>> {
        let mut stats = Stats::default();
        let f = Self::eval(system, t0, &x0, &mut stats)?;
        let mut me = Self { config, t: t0, x: x0, f, h: 0.0, dense: Dense { t0, h: 0.0, r: [x0; 5] }, stats };
        me.h = me.initial_step(system)?;
        Ok(me)
    }

    /// Restarts from a new state (after an impact), keeping the step size and counters.
    pub fn restart<S: OdeSystem<R, C>>(&mut self, system: &mut S, t: f64, x: SMatrix<f64, R, C>) -> Result<(), OdeError<S::Error>> {
        self.f = Self::eval(system, t, &x, &mut self.stats)?;
        self.t = t;
        self.x = x;
        self.dense = Dense { t0: t, h: 0.0, r: [x; 5] };
        Ok(())
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn x(&self) -> &SMatrix<f64, R, C> {
        &self.x
    }

    /// `f(t, x)` at the current state (kept for the next step: first same as last).
    pub fn derivative(&self) -> &SMatrix<f64, R, C> {
        &self.f
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Start of the last accepted step.
    pub fn step_start(&self) -> f64 {
        self.dense.t0
    }

    fn eval<S: OdeSystem<R, C>>(
        system: &mut S,
        t: f64,
        x: &SMatrix<f64, R, C>,
        stats: &mut Stats,
    ) -> Result<SMatrix<f64, R, C>, OdeError<S::Error>> {
        stats.evaluations += 1;
        system.derivative(t, x).map_err(|error| OdeError::System { t, error })
    }

    fn scaled_norm(&self, v: &SMatrix<f64, R, C>, a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
        let mut sum = 0.0;
        for i in 0..R * C {
            let scale = self.config.atol + self.config.rtol * a[i].abs().max(b[i].abs());
            sum += (v[i] / scale).powi(2);
        }
        (sum / (R * C) as f64).sqrt()
    }

    /// Hairer's starting step: an Euler probe of the second derivative.
    fn initial_step<S: OdeSystem<R, C>>(&mut self, system: &mut S) -> Result<f64, OdeError<S::Error>> {
        let x0 = self.x;
        let d0 = self.scaled_norm(&x0, &x0, &x0);
        let d1 = self.scaled_norm(&self.f, &x0, &x0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(self.config.max_step);
        let x1 = x0 + self.f * h0;
        let f1 = Self::eval(system, self.t + h0, &x1, &mut self.stats)?;
        let d2 = self.scaled_norm(&(f1 - self.f), &x0, &x0) / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(0.2) };
        Ok((100.0 * h0).min(h1).min(self.config.max_step))
    }

    /// Takes one accepted step, ending no later than `t_end`.
    pub fn step<S: OdeSystem<R, C>>(&mut self, system: &mut S, t_end: f64) -> Result<(), OdeError<S::Error>> {
        let mut rejected_last = false;
        loop {
            let h = self.h.min(t_end - self.t).min(self.config.max_step);
            if h < self.config.min_step {
                return Err(OdeError::StepTooSmall { t: self.t, h });
            }
            let (t, x, k1) = (self.t, self.x, self.f);
            let stats = &mut self.stats;
            let k2 = Self::eval(system, t + C2 * h, &(x + k1 * (A21 * h)), stats)?;
            let k3 = Self::eval(system, t + C3 * h, &(x + (k1 * A31 + k2 * A32) * h), stats)?;
            let k4 = Self::eval(system, t + C4 * h, &(x + (k1 * A41 + k2 * A42 + k3 * A43) * h), stats)?;
            let k5 = Self::eval(system, t + C5 * h, &(x + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h), stats)?;
            let k6 = Self::eval(system, t + h, &(x + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h), stats)?;
            let x_new = x + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
            let k7 = Self::eval(system, t + h, &x_new, stats)?;
            let error = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
            let err = self.scaled_norm(&error, &x, &x_new);
            if !err.is_finite() || !x_new.iter().all(|v| v.is_finite()) {
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(OdeError::NonFinite { t });
                }
                self.stats.rejected += 1;
                self.h = h * 0.1;
                rejected_last = true;
                continue;
            }
            // Step-size factor with the usual safety factor and limits.
            let factor = (0.9 * err.powf(-0.2)).clamp(0.2, if rejected_last { 1.0 } else { 10.0 });
            if err <= 1.0 {
                let r2 = x_new - x;
                let r3 = k1 * h - r2;
                let r4 = r2 - k7 * h - r3;
                let r5 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h;
                self.dense = Dense { t0: t, h, r: [x, r2, r3, r4, r5] };
                self.t = t + h;
                self.x = x_new;
                self.f = k7;
                self.h = h * factor;
                self.stats.accepted += 1;
                return Ok(());
            }
            self.stats.rejected += 1;
            self.h = h * factor;
            rejected_last = true;
        }
    }

    /// The state at `t` inside the last accepted step, from the order-four interpolant.
    pub fn dense(&self, t: f64) -> SMatrix<f64, R, C> {
        let d = &self.dense;
        if d.h == 0.0 {
            return d.r[0];
        }
        let s = (t - d.t0) / d.h;
        let s1 = 1.0 - s;
        d.r[0] + (d.r[1] + (d.r[2] + (d.r[3] + d.r[4] * s1) * s) * s1) * s
    }
}

/// One classical fourth-order Runge-Kutta step of size `h` (fixed-step baseline for
/// benchmarks and for users who want a fixed grid).
pub fn rk4_step<S: OdeSystem<R, C>, const R: usize, const C: usize>(
    system: &mut S,
    t: f64,
    x: &SMatrix<f64, R, C>,
    h: f64,
) -> Result<SMatrix<f64, R, C>, S::Error> {
    let k1 = system.derivative(t, x)?;
    let k2 = system.derivative(t + 0.5 * h, &(x + k1 * (0.5 * h)))?;
    let k3 = system.derivative(t + 0.5 * h, &(x + k2 * (0.5 * h)))?;
    let k4 = system.derivative(t + h, &(x + k3 * h))?;
    Ok(x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0))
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
    fn steps_grow_as_the_fifth_root_of_the_tolerance() {
        // A fifth-order method needs 10^(k/5) times the steps for a 10^k tighter tolerance.
        let (_, loose) = oscillate(tolerance(1e-5), 20.0);
        let (_, tight) = oscillate(tolerance(1e-10), 20.0);
        let ratio = tight.stats().accepted as f64 / loose.stats().accepted as f64;
        assert!((ratio - 10.0).abs() < 3.0, "step ratio {ratio}");
    }

    #[test]
    fn fixed_steps_converge_at_fifth_order() {
        // With loose tolerances every step is accepted, so max_step sets h: halving it must
        // shrink the error about 2^5 = 32 times.
        let fixed = |h: f64| IntegratorConfig { rtol: 1.0, atol: 1.0, max_step: h, min_step: 1e-14 };
        let (e1, _) = oscillate(fixed(0.2), 4.0);
        let (e2, _) = oscillate(fixed(0.1), 4.0);
        let order = (e1 / e2).log2();
        assert!((order - 5.0).abs() < 0.6, "observed order {order}");
    }

    #[test]
    fn dense_output_is_accurate_inside_each_step() {
        let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), tolerance(1e-10)).expect("starts");
        let mut worst: f64 = 0.0;
        while ode.t() < 10.0 {
            let t0 = ode.t();
            ode.step(&mut Oscillator, 10.0).expect("steps");
            for k in 1..4 {
                let t = t0 + (ode.t() - t0) * f64::from(k) / 4.0;
                worst = worst.max((ode.dense(t)[0] - t.cos()).abs());
            }
        }
        assert!(worst < 1e-8, "dense output error {worst:e}");
    }

    #[test]
    fn falling_ball_impact_time_matches_the_closed_form() {
        let height = 2.0;
        let exact = (2.0 * height / G).sqrt();
        let mut ode = DormandPrince::new(&mut Ball, 0.0, Vector2::new(height, 0.0), tolerance(1e-10)).expect("starts");
        let hit = loop {
            let t0 = ode.t();
            let y0 = ode.dense(t0)[0];
            ode.step(&mut Ball, 10.0).expect("steps");
            let y1 = ode.x()[0];
            if y0 > 0.0 && y1 <= 0.0 {
                break locate_root(|t| ode.dense(t)[0], t0, ode.t(), y0, y1);
            }
        };
        assert!((hit - exact).abs() < 1e-12, "impact at {hit}, exact {exact}");
        assert!(ode.dense(hit)[0].abs() < 1e-12, "height at the event {}", ode.dense(hit)[0]);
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
