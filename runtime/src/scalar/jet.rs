//! [`Jet`]: a value with its first derivatives in `K` directions, in plain arrays.
//!
//! num-dual's `DualSVec64` keeps the derivatives in an `Option` (so that a constant costs
//! nothing), and every operation pays a branch and a copy for it; on the variational equations
//! and the gait design's gradients, where every quantity carries derivatives, that was most of
//! their cost. Here an operation is one value and `K` fused updates that the compiler
//! vectorizes. The traits nalgebra's `RealField` asks for are implemented below, each function
//! with its derivative; comparisons look at the value alone.

use approx::{AbsDiffEq, RelativeEq, UlpsEq};
use nalgebra::{ComplexField, Field, RealField, SimdValue};
use num_traits::{FromPrimitive, Num, One, Signed, Zero};
use simba::scalar::SubsetOf;
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign};

/// A value `re` with its derivatives `eps` in `K` directions (forward-mode automatic
/// differentiation).
#[derive(Debug, Clone, Copy)]
pub struct Jet<const K: usize> {
    /// The value.
    pub re: f64,
    /// The derivatives, one per direction.
    pub eps: [f64; K],
}

impl<const K: usize> Jet<K> {
    /// A value with the given derivatives.
    #[inline(always)]
    pub const fn new(re: f64, eps: [f64; K]) -> Self {
        Self { re, eps }
    }

    /// A constant: every derivative zero.
    #[inline(always)]
    pub const fn constant(re: f64) -> Self {
        Self { re, eps: [0.0; K] }
    }

    /// `f(self)` given `f = f(re)` and `df = f'(re)`: the chain rule.
    #[inline(always)]
    pub(super) fn chain(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e *= df;
        }
        Self { re: f, eps }
    }

    /// `a * self.eps + b * other.eps`, the derivative of anything bilinear in the two.
    #[inline(always)]
    fn combine(self, a: f64, other: Self, b: f64) -> [f64; K] {
        let mut eps = self.eps;
        for (e, o) in eps.iter_mut().zip(other.eps) {
            *e = *e * a + o * b;
        }
        eps
    }

    /// Whether every derivative is zero (a constant).
    fn is_constant(&self) -> bool {
        self.eps.iter().all(|&e| e == 0.0)
    }
}

impl<const K: usize> Default for Jet<K> {
    fn default() -> Self {
        Self::constant(0.0)
    }
}

impl<const K: usize> From<f64> for Jet<K> {
    #[inline(always)]
    fn from(re: f64) -> Self {
        Self::constant(re)
    }
}

impl<const K: usize> fmt::Display for Jet<K> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} + {:?}ε", self.re, self.eps)
    }
}

impl<const K: usize> PartialEq for Jet<K> {
    /// Equal values (as `PartialOrd` compares them), whatever the derivatives.
    #[inline(always)]
    fn eq(&self, other: &Self) -> bool {
        self.re == other.re
    }
}

impl<const K: usize> PartialOrd for Jet<K> {
    #[inline(always)]
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        self.re.partial_cmp(&other.re)
    }
}

impl<const K: usize> Neg for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.chain(-self.re, -1.0)
    }
}

impl<const K: usize> Add for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: Self) -> Self {
        Self { re: self.re + rhs.re, eps: self.combine(1.0, rhs, 1.0) }
    }
}

impl<const K: usize> Sub for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, rhs: Self) -> Self {
        Self { re: self.re - rhs.re, eps: self.combine(1.0, rhs, -1.0) }
    }
}

impl<const K: usize> Mul for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: Self) -> Self {
        Self { re: self.re * rhs.re, eps: self.combine(rhs.re, rhs, self.re) }
    }
}

impl<const K: usize> Div for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn div(self, rhs: Self) -> Self {
        // The value by division, not by the reciprocal the derivatives use, so that it is
        // the f64 quotient to the bit (`a * (1 / b)` is not, at some `a, b`).
        let inverse = 1.0 / rhs.re;
        let re = self.re / rhs.re;
        Self { re, eps: self.combine(inverse, rhs, -re * inverse) }
    }
}

impl<const K: usize> Rem for Jet<K> {
    type Output = Self;
    /// `x - trunc(x / y) y`, differentiated where the quotient's integer part is constant.
    fn rem(self, rhs: Self) -> Self {
        let quotient = (self.re / rhs.re).trunc();
        Self { re: self.re % rhs.re, eps: self.combine(1.0, rhs, -quotient) }
    }
}

impl<const K: usize> Add<f64> for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: f64) -> Self {
        Self { re: self.re + rhs, eps: self.eps }
    }
}

impl<const K: usize> Sub<f64> for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, rhs: f64) -> Self {
        Self { re: self.re - rhs, eps: self.eps }
    }
}

impl<const K: usize> Mul<f64> for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: f64) -> Self {
        self.chain(self.re * rhs, rhs)
    }
}

impl<const K: usize> Div<f64> for Jet<K> {
    type Output = Self;
    #[inline(always)]
    fn div(self, rhs: f64) -> Self {
        let inverse = 1.0 / rhs;
        self.chain(self.re / rhs, inverse)
    }
}

/// `op=` from `op`, for a right-hand side of type `$rhs`.
macro_rules! assign_ops {
    ($rhs:ty: $($trait:ident $method:ident $op:tt),*) => {$(
        impl<const K: usize> $trait<$rhs> for Jet<K> {
            #[inline(always)]
            fn $method(&mut self, rhs: $rhs) {
                *self = *self $op rhs;
            }
        }
    )*};
}

assign_ops!(Jet<K>: AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /, RemAssign rem_assign %);
assign_ops!(f64: AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl<const K: usize> Zero for Jet<K> {
    #[inline(always)]
    fn zero() -> Self {
        Self::constant(0.0)
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.re == 0.0
    }
}

impl<const K: usize> One for Jet<K> {
    #[inline(always)]
    fn one() -> Self {
        Self::constant(1.0)
    }
}

impl<const K: usize> Num for Jet<K> {
    type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
    fn from_str_radix(text: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
        f64::from_str_radix(text, radix).map(Self::constant)
    }
}

impl<const K: usize> Signed for Jet<K> {
    fn abs(&self) -> Self {
        if self.re.is_sign_negative() { -*self } else { *self }
    }
    fn abs_sub(&self, other: &Self) -> Self {
        if self.re <= other.re { Self::zero() } else { *self - *other }
    }
    fn signum(&self) -> Self {
        Self::constant(self.re.signum())
    }
    fn is_positive(&self) -> bool {
        self.re > 0.0
    }
    fn is_negative(&self) -> bool {
        self.re < 0.0
    }
}

impl<const K: usize> FromPrimitive for Jet<K> {
    fn from_i64(n: i64) -> Option<Self> {
        f64::from_i64(n).map(Self::constant)
    }
    fn from_u64(n: u64) -> Option<Self> {
        f64::from_u64(n).map(Self::constant)
    }
    fn from_f64(n: f64) -> Option<Self> {
        Some(Self::constant(n))
    }
}

impl<const K: usize> AbsDiffEq for Jet<K> {
    type Epsilon = Self;
    fn default_epsilon() -> Self {
        Self::constant(f64::default_epsilon())
    }
    fn abs_diff_eq(&self, other: &Self, epsilon: Self) -> bool {
        self.re.abs_diff_eq(&other.re, epsilon.re)
    }
}

impl<const K: usize> RelativeEq for Jet<K> {
    fn default_max_relative() -> Self {
        Self::constant(f64::default_max_relative())
    }
    fn relative_eq(&self, other: &Self, epsilon: Self, max_relative: Self) -> bool {
        self.re.relative_eq(&other.re, epsilon.re, max_relative.re)
    }
}

impl<const K: usize> UlpsEq for Jet<K> {
    fn default_max_ulps() -> u32 {
        f64::default_max_ulps()
    }
    fn ulps_eq(&self, other: &Self, epsilon: Self, max_ulps: u32) -> bool {
        self.re.ulps_eq(&other.re, epsilon.re, max_ulps)
    }
}

// A jet is a scalar to nalgebra: one SIMD lane, itself. simba's trait has unchecked accessors
// declared `unsafe`; these check nothing because there is nothing to check.
#[allow(unsafe_code)]
impl<const K: usize> SimdValue for Jet<K> {
    const LANES: usize = 1;
    type Element = Self;
    type SimdBool = bool;
    #[inline(always)]
    fn splat(value: Self) -> Self {
        value
    }
    #[inline(always)]
    fn extract(&self, _: usize) -> Self {
        *self
    }
    #[inline(always)]
    unsafe fn extract_unchecked(&self, _: usize) -> Self {
        *self
    }
    #[inline(always)]
    fn replace(&mut self, _: usize, value: Self) {
        *self = value;
    }
    #[inline(always)]
    unsafe fn replace_unchecked(&mut self, _: usize, value: Self) {
        *self = value;
    }
    #[inline(always)]
    fn select(self, condition: bool, other: Self) -> Self {
        if condition { self } else { other }
    }
}

impl<const K: usize> Field for Jet<K> {}

impl<const K: usize> SubsetOf<Jet<K>> for Jet<K> {
    fn to_superset(&self) -> Self {
        *self
    }
    fn from_superset_unchecked(element: &Self) -> Self {
        *element
    }
    fn is_in_subset(_: &Self) -> bool {
        true
    }
}

/// Plain numbers are the constant jets.
macro_rules! constants_are_jets {
    ($($t:ty),*) => {$(
        impl<const K: usize> SubsetOf<Jet<K>> for $t {
            fn to_superset(&self) -> Jet<K> {
                Jet::constant(f64::from(*self))
            }
            fn from_superset_unchecked(element: &Jet<K>) -> Self {
                element.re as $t
            }
            fn is_in_subset(element: &Jet<K>) -> bool {
                element.is_constant()
            }
        }
    )*};
}

constants_are_jets!(f32, f64);

impl<const K: usize> ComplexField for Jet<K> {
    type RealField = Self;

    fn from_real(re: Self) -> Self {
        re
    }
    fn real(self) -> Self {
        self
    }
    fn imaginary(self) -> Self {
        Self::zero()
    }
    fn modulus(self) -> Self {
        Signed::abs(&self)
    }
    fn modulus_squared(self) -> Self {
        self * self
    }
    fn argument(self) -> Self {
        Self::constant(if self.re.is_sign_negative() { std::f64::consts::PI } else { 0.0 })
    }
    fn norm1(self) -> Self {
        Signed::abs(&self)
    }
    fn scale(self, factor: Self) -> Self {
        self * factor
    }
    fn unscale(self, factor: Self) -> Self {
        self / factor
    }
    fn floor(self) -> Self {
        Self::constant(self.re.floor())
    }
    fn ceil(self) -> Self {
        Self::constant(self.re.ceil())
    }
    fn round(self) -> Self {
        Self::constant(self.re.round())
    }
    fn trunc(self) -> Self {
        Self::constant(self.re.trunc())
    }
    fn fract(self) -> Self {
        Self { re: self.re.fract(), eps: self.eps }
    }
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    fn abs(self) -> Self {
        Signed::abs(&self)
    }
    fn hypot(self, other: Self) -> Self {
        let h = self.re.hypot(other.re);
        Self { re: h, eps: self.combine(self.re / h, other, other.re / h) }
    }
    fn recip(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r)
    }
    fn conjugate(self) -> Self {
        self
    }
    fn sin(self) -> Self {
        let (s, c) = libm::sincos(self.re);
        self.chain(s, c)
    }
    fn cos(self) -> Self {
        let (s, c) = libm::sincos(self.re);
        self.chain(c, -s)
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = libm::sincos(self.re);
        (self.chain(s, c), self.chain(c, -s))
    }
    fn tan(self) -> Self {
        let t = self.re.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn asin(self) -> Self {
        self.chain(self.re.asin(), 1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn acos(self) -> Self {
        self.chain(self.re.acos(), -1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn atan(self) -> Self {
        self.chain(self.re.atan(), 1.0 / (1.0 + self.re * self.re))
    }
    fn sinh(self) -> Self {
        self.chain(self.re.sinh(), self.re.cosh())
    }
    fn cosh(self) -> Self {
        self.chain(self.re.cosh(), self.re.sinh())
    }
    fn tanh(self) -> Self {
        let t = self.re.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn asinh(self) -> Self {
        self.chain(self.re.asinh(), 1.0 / (self.re * self.re + 1.0).sqrt())
    }
    fn acosh(self) -> Self {
        self.chain(self.re.acosh(), 1.0 / (self.re * self.re - 1.0).sqrt())
    }
    fn atanh(self) -> Self {
        self.chain(self.re.atanh(), 1.0 / (1.0 - self.re * self.re))
    }
    fn log(self, base: Self) -> Self {
        self.ln() / base.ln()
    }
    fn log2(self) -> Self {
        self.chain(self.re.log2(), 1.0 / (self.re * std::f64::consts::LN_2))
    }
    fn log10(self) -> Self {
        self.chain(self.re.log10(), 1.0 / (self.re * std::f64::consts::LN_10))
    }
    fn ln(self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    fn ln_1p(self) -> Self {
        self.chain(self.re.ln_1p(), 1.0 / (1.0 + self.re))
    }
    fn sqrt(self) -> Self {
        let root = self.re.sqrt();
        self.chain(root, 0.5 / root)
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn exp2(self) -> Self {
        let e = self.re.exp2();
        self.chain(e, e * std::f64::consts::LN_2)
    }
    fn exp_m1(self) -> Self {
        self.chain(self.re.exp_m1(), self.re.exp())
    }
    fn powi(self, n: i32) -> Self {
        match n {
            0 => Self::one(),
            _ => self.chain(self.re.powi(n), f64::from(n) * self.re.powi(n - 1)),
        }
    }
    /// `x^n`; where `n` carries derivatives too, they enter through `x^n ln x` (defined for
    /// `x > 0` alone, as the real power is).
    fn powf(self, n: Self) -> Self {
        let power = self.re.powf(n.re);
        let by_base = if n.re == 0.0 { 0.0 } else { n.re * self.re.powf(n.re - 1.0) };
        if n.is_constant() {
            return self.chain(power, by_base);
        }
        Self { re: power, eps: self.combine(by_base, n, power * self.re.ln()) }
    }
    fn powc(self, n: Self) -> Self {
        self.powf(n)
    }
    fn cbrt(self) -> Self {
        let root = self.re.cbrt();
        self.chain(root, 1.0 / (3.0 * root * root))
    }
    /// The value and every derivative finite: a non-finite derivative is caught where it first
    /// appears.
    fn is_finite(&self) -> bool {
        self.re.is_finite() && self.eps.iter().all(|e| e.is_finite())
    }
    fn try_sqrt(self) -> Option<Self> {
        (self.re >= 0.0).then(|| self.sqrt())
    }
}

impl<const K: usize> RealField for Jet<K> {
    fn is_sign_positive(&self) -> bool {
        self.re.is_sign_positive()
    }
    fn is_sign_negative(&self) -> bool {
        self.re.is_sign_negative()
    }
    fn copysign(self, sign: Self) -> Self {
        if self.re.is_sign_negative() == sign.re.is_sign_negative() { self } else { -self }
    }
    fn max(self, other: Self) -> Self {
        if other.re > self.re { other } else { self }
    }
    fn min(self, other: Self) -> Self {
        if other.re < self.re { other } else { self }
    }
    fn clamp(self, min: Self, max: Self) -> Self {
        RealField::min(RealField::max(self, min), max)
    }
    /// `atan2(y = self, x = other)`.
    fn atan2(self, other: Self) -> Self {
        let r2 = self.re * self.re + other.re * other.re;
        Self { re: self.re.atan2(other.re), eps: self.combine(other.re / r2, other, -self.re / r2) }
    }
    fn min_value() -> Option<Self> {
        Some(Self::constant(f64::MIN))
    }
    fn max_value() -> Option<Self> {
        Some(Self::constant(f64::MAX))
    }
    fn pi() -> Self {
        Self::constant(std::f64::consts::PI)
    }
    fn two_pi() -> Self {
        Self::constant(std::f64::consts::TAU)
    }
    fn frac_pi_2() -> Self {
        Self::constant(std::f64::consts::FRAC_PI_2)
    }
    fn frac_pi_3() -> Self {
        Self::constant(std::f64::consts::FRAC_PI_3)
    }
    fn frac_pi_4() -> Self {
        Self::constant(std::f64::consts::FRAC_PI_4)
    }
    fn frac_pi_6() -> Self {
        Self::constant(std::f64::consts::FRAC_PI_6)
    }
    fn frac_pi_8() -> Self {
        Self::constant(std::f64::consts::FRAC_PI_8)
    }
    fn frac_1_pi() -> Self {
        Self::constant(std::f64::consts::FRAC_1_PI)
    }
    fn frac_2_pi() -> Self {
        Self::constant(std::f64::consts::FRAC_2_PI)
    }
    fn frac_2_sqrt_pi() -> Self {
        Self::constant(std::f64::consts::FRAC_2_SQRT_PI)
    }
    fn e() -> Self {
        Self::constant(std::f64::consts::E)
    }
    fn log2_e() -> Self {
        Self::constant(std::f64::consts::LOG2_E)
    }
    fn log10_e() -> Self {
        Self::constant(std::f64::consts::LOG10_E)
    }
    fn ln_2() -> Self {
        Self::constant(std::f64::consts::LN_2)
    }
    fn ln_10() -> Self {
        Self::constant(std::f64::consts::LN_10)
    }
}

#[cfg(test)]
mod tests {
    use super::Jet;
    use nalgebra::{ComplexField, RealField};

    /// `f` at `x` against a central difference of its value, on a jet seeded in direction 1
    /// of 2 (direction 0 must stay zero).
    fn check(name: &str, x: f64, f: impl Fn(Jet<2>) -> Jet<2>) {
        let jet = f(Jet::new(x, [0.0, 1.0]));
        let h = 1e-6;
        let difference = (f(Jet::constant(x + h)).re - f(Jet::constant(x - h)).re) / (2.0 * h);
        assert_eq!(jet.eps[0], 0.0, "{name}");
        assert!((jet.eps[1] - difference).abs() < 1e-7 * (1.0 + difference.abs()), "{name}: {} against {difference}", jet.eps[1]);
        assert_eq!(jet.re, f(Jet::constant(x)).re, "{name}: the value does not depend on the derivatives");
    }

    #[test]
    fn every_function_carries_its_derivative() {
        let y = Jet::<2>::new(0.4, [1.0, -0.7]);
        type Case = (&'static str, f64, fn(Jet<2>) -> Jet<2>);
        let cases: [Case; 30] = [
            ("mul", 0.8, |x| x * x * 3.0),
            ("div", 0.8, |x| (x + 1.0) / (x * x + 2.0)),
            ("sub", 0.8, |x| -x + 2.0 - x * 0.5),
            ("rem", 2.3, |x| x % Jet::constant(0.7)),
            ("rem by", 2.3, |x| Jet::constant(5.0) % x),
            ("neg", 0.8, |x| -x),
            ("recip", 0.8, ComplexField::recip),
            ("sin", 0.8, ComplexField::sin),
            ("cos", 0.8, ComplexField::cos),
            ("sin_cos", 0.8, |x| x.sin_cos().0 * x.sin_cos().1),
            ("tan", 0.8, ComplexField::tan),
            ("asin", 0.3, ComplexField::asin),
            ("acos", 0.3, ComplexField::acos),
            ("atan", 0.8, ComplexField::atan),
            ("sinh", 0.8, ComplexField::sinh),
            ("cosh", 0.8, ComplexField::cosh),
            ("tanh", 0.8, ComplexField::tanh),
            ("asinh", 0.8, ComplexField::asinh),
            ("acosh", 1.8, ComplexField::acosh),
            ("atanh", 0.3, ComplexField::atanh),
            ("ln", 0.8, ComplexField::ln),
            ("log2", 0.8, ComplexField::log2),
            ("log10", 0.8, ComplexField::log10),
            ("ln_1p", 0.8, ComplexField::ln_1p),
            ("sqrt", 0.8, ComplexField::sqrt),
            ("exp", 0.8, ComplexField::exp),
            ("exp2", 0.8, ComplexField::exp2),
            ("exp_m1", 0.8, ComplexField::exp_m1),
            ("powi", 0.8, |x| x.powi(3) + x.powi(-2)),
            ("cbrt", 0.8, ComplexField::cbrt),
        ];
        for (name, x, f) in cases {
            check(name, x, f);
        }
        check("powf", 0.8, |x| x.powf(Jet::constant(2.5)));
        check("powf in the exponent", 0.8, |x| Jet::constant(1.7).powf(x));
        check("hypot", 0.8, |x| x.hypot(x * 2.0 + 1.0));
        check("atan2", 0.8, |x| (x * 2.0).atan2(-x - 0.3));
        check("abs", -0.8, ComplexField::abs);
        check("log", 0.8, |x| x.log(Jet::constant(3.0)));
        check("mul_add", 0.8, |x| x.mul_add(x, x * 2.0));
        // Two directions at once: y moves in both, x in the second alone.
        let (x, f) = (Jet::<2>::new(0.8, [0.0, 1.0]), |x: Jet<2>| x * y + y / x);
        let expected = [0.8 + 1.0 / 0.8, 0.4 - 0.8 * 0.7 - 0.7 / 0.8 - 0.4 / 0.64];
        for (d, e) in f(x).eps.iter().zip(expected) {
            assert!((d - e).abs() < 1e-15, "{d} against {e}");
        }
    }

    #[test]
    fn comparisons_and_choices_look_at_the_value() {
        let (a, b) = (Jet::<1>::new(1.0, [5.0]), Jet::<1>::new(2.0, [-5.0]));
        assert!(a < b);
        assert_eq!(RealField::max(a, b).eps, [-5.0]);
        assert_eq!(RealField::min(a, b).eps, [5.0]);
        assert_eq!(RealField::clamp(Jet::<1>::new(3.0, [1.0]), a, b).eps, [-5.0]);
        assert_eq!(RealField::copysign(a, -b).re, -1.0);
        assert!(!Jet::<1>::new(1.0, [f64::NAN]).is_finite(), "a NaN derivative is not finite");
        assert!(Jet::<1>::new(-1.0, [0.0]).try_sqrt().is_none());
    }

    #[test]
    fn a_quotient_s_value_is_the_f64_quotient_to_the_bit() {
        // `a * (1 / b)` differs from `a / b` in the last bit for many of these pairs.
        let mut differ = 0;
        for i in 1..200 {
            let (a, b) = (0.1 * i as f64 + 0.013, 3.0 + 0.37 * i as f64);
            differ += usize::from(a * (1.0 / b) != a / b);
            assert_eq!((Jet::<1>::new(a, [1.0]) / Jet::<1>::new(b, [2.0])).re, a / b);
            assert_eq!((Jet::<1>::new(a, [1.0]) / b).re, a / b);
        }
        assert!(differ > 0, "the pairs do not tell division from the reciprocal's product");
    }
}
