//! The scalar that model functions and the zero-dynamics chain are generic over: `f64` for
//! simulation, forward-mode dual numbers ([`Jet`]) for exact derivatives (gait design, the
//! variational equations of a step, sensitivities to the model).
//!
//! Generated code calls [`sin`], [`cos`] and [`sincos`] from here: for `f64` they are `libm`'s
//! (one shared argument reduction; faster than glibc's), for a jet they carry the derivative.

use nalgebra::{RealField, SVector};
use std::ops::{Add, Div, Mul, Sub};

mod jet;

pub use jet::Jet;

/// A real number, or a real number with its derivatives in `K` directions.
pub trait Real:
    RealField + Copy + From<f64> + Add<f64, Output = Self> + Sub<f64, Output = Self> + Mul<f64, Output = Self> + Div<f64, Output = Self>
{
    /// How many derivative directions the scalar carries (`0` for `f64`): code that can find
    /// a derivative more cheaply than by arithmetic on jets asks this first.
    const DIRECTIONS: usize;
    /// The value (a jet's real part).
    fn value(self) -> f64;
    /// `f(self)`, given `f` and `f'` at its value: the chain rule, for a function evaluated in
    /// `f64` (`f64` takes `f` alone).
    fn composed(self, f: f64, derivative: f64) -> Self;
    /// `(sin x, cos x)`.
    fn sin_and_cos(self) -> (Self, Self);
    /// `sin x` alone (cheaper than both for `f64`).
    fn sine(self) -> Self {
        self.sin_and_cos().0
    }
    /// `cos x` alone.
    fn cosine(self) -> Self {
        self.sin_and_cos().1
    }
    /// A model quantity (a parameter, the slope's sine) worth `value` whose derivative along
    /// direction `lane` is `derivative`: how jets differentiate with respect to the model, not
    /// the state. `f64` (or a jet with fewer than `lane + 1` directions) keeps the value alone.
    fn with_derivative(value: f64, derivative: f64, lane: usize) -> Self;
    /// `self` with its value replaced and its derivatives kept: for code that finds the value
    /// in `f64` and the derivatives by arithmetic on jets whose values it does not need.
    fn with_value(self, value: f64) -> Self;
}

impl Real for f64 {
    const DIRECTIONS: usize = 0;
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn composed(self, f: f64, _: f64) -> Self {
        f
    }
    #[inline(always)]
    fn sin_and_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline(always)]
    fn sine(self) -> Self {
        libm::sin(self)
    }
    #[inline(always)]
    fn cosine(self) -> Self {
        libm::cos(self)
    }
    #[inline(always)]
    fn with_derivative(value: f64, _: f64, _: usize) -> Self {
        value
    }
    #[inline(always)]
    fn with_value(self, value: f64) -> Self {
        value
    }
}

impl<const K: usize> Real for Jet<K> {
    const DIRECTIONS: usize = K;
    #[inline]
    fn value(self) -> f64 {
        self.re
    }
    #[inline]
    fn composed(self, f: f64, derivative: f64) -> Self {
        self.chain(f, derivative)
    }
    #[inline]
    fn sin_and_cos(self) -> (Self, Self) {
        nalgebra::ComplexField::sin_cos(self)
    }
    #[inline]
    fn with_derivative(value: f64, derivative: f64, lane: usize) -> Self {
        let mut jet = Jet::constant(value);
        if let Some(e) = jet.eps.get_mut(lane) {
            *e = derivative;
        }
        jet
    }
    #[inline(always)]
    fn with_value(self, value: f64) -> Self {
        Jet::new(value, self.eps)
    }
}

/// The jet of `value` seeded with derivative 1 in direction `direction` (`None`: a constant).
pub fn seeded<const K: usize>(value: f64, direction: Option<usize>) -> Jet<K> {
    <Jet<K> as Real>::with_derivative(value, 1.0, direction.unwrap_or(K))
}

/// The derivatives of `jet` in its `K` directions.
pub fn derivatives<const K: usize>(jet: &Jet<K>) -> SVector<f64, K> {
    SVector::from(jet.eps)
}

/// `sin x`.
#[inline(always)]
pub fn sin<T: Real>(x: T) -> T {
    x.sine()
}

/// `cos x`.
#[inline(always)]
pub fn cos<T: Real>(x: T) -> T {
    x.cosine()
}

/// `(sin x, cos x)` with one argument reduction.
#[inline(always)]
pub fn sincos<T: Real>(x: T) -> (T, T) {
    x.sin_and_cos()
}

/// `sqrt x`.
#[inline(always)]
pub fn sqrt<T: Real>(x: T) -> T {
    x.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jets_carry_the_derivatives_of_sin_and_cos() {
        let x = seeded::<2>(0.7, Some(1));
        let (s, c) = sincos(x * 3.0);
        assert!((s.re - 2.1_f64.sin()).abs() < 1e-15);
        assert!((derivatives(&s) - SVector::<f64, 2>::new(0.0, 3.0 * 2.1_f64.cos())).norm() < 1e-14);
        assert!((derivatives(&c) - SVector::<f64, 2>::new(0.0, -3.0 * 2.1_f64.sin())).norm() < 1e-14);
        let root = sqrt(x + 0.3);
        assert!((derivatives(&root)[1] - 0.5).abs() < 1e-15);
    }

    #[test]
    fn a_model_quantity_keeps_its_value_and_carries_its_derivative_in_its_lane_alone() {
        let jet = <Jet<3> as Real>::with_derivative(0.3, -2.5, 1);
        assert_eq!(jet.re, 0.3);
        assert_eq!(derivatives(&jet), SVector::<f64, 3>::new(0.0, -2.5, 0.0));
        assert_eq!(derivatives(&<Jet<3> as Real>::with_derivative(0.3, 1.0, 3)), SVector::<f64, 3>::zeros());
        assert_eq!(<f64 as Real>::with_derivative(0.3, 1.0, 0), 0.3);
    }
}
