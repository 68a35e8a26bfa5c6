//! The scalar that model functions and the zero-dynamics chain are generic over: `f64` for
//! simulation, forward-mode dual numbers ([`Jet`]) for the exact derivatives of gait design.
//!
//! Generated code calls [`sin`], [`cos`] and [`sincos`] from here: for `f64` they are `libm`'s
//! (one shared argument reduction; faster than glibc's), for a jet they carry the derivative.

use nalgebra::{Const, RealField, SVector, U1};
use num_dual::DualSVec64;
use std::ops::{Add, Div, Mul, Sub};

/// A real number, or a real number with its derivatives in `K` directions.
pub trait Real:
    RealField + Copy + From<f64> + Add<f64, Output = Self> + Sub<f64, Output = Self> + Mul<f64, Output = Self> + Div<f64, Output = Self>
{
    /// The value (a jet's real part).
    fn value(self) -> f64;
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
}

impl Real for f64 {
    #[inline(always)]
    fn value(self) -> f64 {
        self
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
}

/// A value with its derivatives in `K` directions (forward-mode automatic differentiation).
pub type Jet<const K: usize> = DualSVec64<K>;

impl<const K: usize> Real for Jet<K> {
    #[inline]
    fn value(self) -> f64 {
        self.re
    }
    #[inline]
    fn sin_and_cos(self) -> (Self, Self) {
        let (s, c) = libm::sincos(self.re);
        (Jet::new(s, self.eps * c), Jet::new(c, self.eps * -s))
    }
}

/// The jet of `value` seeded with derivative 1 in direction `direction` (`None`: a constant).
pub fn seeded<const K: usize>(value: f64, direction: Option<usize>) -> Jet<K> {
    let jet = Jet::from_re(value);
    match direction {
        Some(k) => jet.derivative(k),
        None => jet,
    }
}

/// The derivatives of `jet` in its `K` directions.
pub fn derivatives<const K: usize>(jet: &Jet<K>) -> SVector<f64, K> {
    jet.eps.unwrap_generic(Const::<K>, U1)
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
}
