//! Bezier polynomials of any degree and their first two derivatives.

use crate::Real;
use nalgebra::SVector;

/// `b(s)`, `b'(s)` and `b''(s)` for every output (derivatives with respect to `s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BezierValues<const M: usize, T = f64> {
    /// `b(s)`.
    pub value: SVector<T, M>,
    /// `db/ds`.
    pub first: SVector<T, M>,
    /// `d2b/ds2`.
    pub second: SVector<T, M>,
}

/// The largest Bezier degree the evaluator handles (its work arrays live on the stack).
pub const MAX_DEGREE: usize = 15;

/// Evaluates the Bezier polynomial with control points `alpha` (column `k` is coefficient `k`
/// of every output) at `s`. The Bernstein bases of degrees `n - 2`, `n - 1` and `n` are rows
/// of one de Casteljau triangle; the derivatives are the lower-degree polynomials on the
/// differences `n (alpha_{k+1} - alpha_k)` and `n (n - 1) (alpha_{k+2} - 2 alpha_{k+1} + alpha_k)`.
pub(crate) fn evaluate<T: Real, const M: usize>(alpha: &[SVector<T, M>], s: T) -> BezierValues<M, T> {
    let n = alpha.len() - 1;
    // The rows of degrees n - 2 and n - 1 are the derivatives' bases.
    let mut lower = [[T::zero(); MAX_DEGREE + 1]; 2];
    let basis = bernstein(s, n, |j, row| {
        if j + 2 == n {
            lower[0][..=j].copy_from_slice(row);
        }
        if j + 1 == n {
            lower[1][..=j].copy_from_slice(row);
        }
    });
    if n == 1 {
        lower[1][0] = T::one();
    }
    if n == 2 {
        lower[0][0] = T::one();
    }
    let mut value = SVector::zeros();
    for k in 0..=n {
        value += alpha[k] * basis[k];
    }
    let mut first = SVector::zeros();
    if n >= 1 {
        for k in 0..n {
            first += (alpha[k + 1] - alpha[k]) * lower[1][k];
        }
        first *= T::from(n as f64);
    }
    let mut second = SVector::zeros();
    if n >= 2 {
        for k in 0..n - 1 {
            second += (alpha[k + 2] - alpha[k + 1] * T::from(2.0) + alpha[k]) * lower[0][k];
        }
        second *= T::from((n * (n - 1)) as f64);
    }
    BezierValues { value, first, second }
}

/// `b(s)` alone (for kinematic checks that need no derivatives): the Bernstein basis, then
/// one weighted sum of the control points.
#[inline]
pub(crate) fn value<T: Real, const M: usize>(alpha: &[SVector<T, M>], s: T) -> SVector<T, M> {
    let basis = bernstein(s, alpha.len() - 1, |_, _| {});
    alpha.iter().zip(&basis).fold(SVector::zeros(), |sum, (a, b)| sum + a * *b)
}

/// The Bernstein basis of degree `n` at `s` by the de Casteljau triangle on scalars, showing
/// `row(j, basis_j)` each lower degree's row on the way (the derivatives' bases).
#[inline(always)]
fn bernstein<T: Real>(s: T, n: usize, mut row: impl FnMut(usize, &[T])) -> [T; MAX_DEGREE + 1] {
    debug_assert!(n <= MAX_DEGREE);
    let t = -s + 1.0;
    let mut basis = [T::zero(); MAX_DEGREE + 1];
    basis[0] = T::one();
    for j in 1..=n {
        for k in (1..=j).rev() {
            basis[k] = t * basis[k] + s * basis[k - 1];
        }
        basis[0] *= t;
        row(j, &basis[..=j]);
    }
    basis
}

/// Packs `b'` and `b''` of the `M` outputs and `1 / (theta- - theta+)` into `out`, the layout
/// of the generated Lie-derivative functions' `bezier` argument (codegen creates their input
/// symbols in this order): `[b'_0 .. b'_{M-1}, b''_0 .. b''_{M-1}, 1 / span]`, `2M + 1` values.
#[inline]
pub fn pack_inputs<T: Real>(db: &[T], ddb: &[T], inv_span: T, out: &mut [T]) {
    let m = db.len();
    out[..m].copy_from_slice(db);
    out[m..2 * m].copy_from_slice(ddb);
    out[2 * m] = inv_span;
}

/// A Bezier polynomial rewritten in powers of `s`, for a controller that evaluates the same
/// curve at every call: Horner's rule gives `b`, `b'` and `b''` in `3 n` multiply-adds per
/// output, against the de Casteljau triangle's `n^2`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PowerForm<const M: usize> {
    /// `c_j` of `b(s) = sum_j c_j s^j`.
    coefficients: Vec<SVector<f64, M>>,
}

impl<const M: usize> PowerForm<M> {
    /// The power form of the curve with control points `alpha`:
    /// `c_j = C(n, j) sum_{k <= j} C(j, k) (-1)^(j - k) alpha_k`.
    pub(crate) fn new(alpha: &[SVector<f64, M>]) -> Self {
        let n = alpha.len().saturating_sub(1);
        let binomial = |n: usize, k: usize| (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
        let coefficients = (0..=n)
            .map(|j| {
                let sum = (0..=j).fold(SVector::<f64, M>::zeros(), |sum, k| {
                    let sign = if (j - k) % 2 == 0 { 1.0 } else { -1.0 };
                    sum + alpha[k] * (sign * binomial(j, k))
                });
                sum * binomial(n, j)
            })
            .collect();
        Self { coefficients }
    }

    /// `b`, `b'` and `b''` at `s` (of any scalar: jets carry derivatives in `s`). The curve
    /// is evaluated in `f64` at the value of `s`, with `b'''` where `s` carries derivatives, and
    /// the chain rule lifts each onto `s`'s: the jets' arithmetic once, not at every power.
    pub(crate) fn evaluate<T: Real>(&self, s: T) -> BezierValues<M, T> {
        let (c, at) = (&self.coefficients, s.value());
        let mut value = SVector::<f64, M>::zeros();
        let mut first = SVector::<f64, M>::zeros();
        let mut second = SVector::<f64, M>::zeros();
        let mut third = SVector::<f64, M>::zeros();
        for j in (0..c.len()).rev() {
            if T::DIRECTIONS > 0 {
                third = third * at + second * 3.0;
            }
            second = second * at + first * 2.0;
            first = first * at + value;
            value = value * at + c[j];
        }
        let lift = |f: &SVector<f64, M>, df: &SVector<f64, M>| SVector::<T, M>::from_fn(|i, _| s.composed(f[i], df[i]));
        BezierValues { value: lift(&value, &first), first: lift(&first, &second), second: lift(&second, &third) }
    }
}

#[cfg(test)]
mod tests {
    use super::evaluate;
    use nalgebra::Vector2;

    fn alpha() -> Vec<Vector2<f64>> {
        vec![
            Vector2::new(0.1, 3.0),
            Vector2::new(0.4, 3.2),
            Vector2::new(-0.2, 3.5),
            Vector2::new(0.7, 2.9),
            Vector2::new(0.3, 3.1),
            Vector2::new(0.9, 3.0),
        ]
    }

    #[test]
    fn end_values_are_the_first_and_last_coefficients() {
        let a = alpha();
        assert_eq!(evaluate(&a, 0.0).value, a[0]);
        assert!((evaluate(&a, 1.0).value - a[5]).norm() < 1e-15);
    }

    #[test]
    fn derivatives_match_central_differences() {
        let a = alpha();
        let h = 1e-5;
        for s in [0.0, 0.13, 0.5, 0.77, 1.0] {
            let v = evaluate(&a, s);
            let fd1 = (evaluate(&a, s + h).value - evaluate(&a, s - h).value) / (2.0 * h);
            let fd2 = (evaluate(&a, s + h).first - evaluate(&a, s - h).first) / (2.0 * h);
            assert!((v.first - fd1).norm() < 1e-8, "b' at {s}");
            assert!((v.second - fd2).norm() < 1e-7, "b'' at {s}");
        }
    }

    #[test]
    fn a_phase_jet_carries_each_derivative_as_the_next_one() {
        use crate::scalar::Jet;
        let (a, power) = (alpha(), super::PowerForm::new(&alpha()));
        for s in [0.0, 0.13, 0.77, 1.0] {
            // s moving at rate 2 in direction 1 (direction 0 still).
            let jets = power.evaluate(Jet::<2>::new(s, [0.0, 2.0]));
            let plain = power.evaluate(s);
            let third = (evaluate(&a, s + 1e-5).second - evaluate(&a, s - 1e-5).second) / 2e-5;
            for i in 0..2 {
                assert_eq!((jets.value[i].re, jets.first[i].re, jets.second[i].re), (plain.value[i], plain.first[i], plain.second[i]));
                assert_eq!(jets.value[i].eps, [0.0, 2.0 * plain.first[i]]);
                assert_eq!(jets.first[i].eps, [0.0, 2.0 * plain.second[i]]);
                assert!((jets.second[i].eps[1] - 2.0 * third[i]).abs() < 1e-5 * (1.0 + third[i].abs()), "b''' at {s}");
            }
        }
    }

    #[test]
    fn every_degree_matches_the_bernstein_sum() {
        for n in 1..=super::MAX_DEGREE {
            let a: Vec<Vector2<f64>> = (0..=n).map(|k| Vector2::new((k as f64 * 1.7).sin(), (k as f64).powi(2) / 10.0)).collect();
            let s = 0.37_f64;
            let binomial = |n: usize, k: usize| (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
            let direct: Vector2<f64> = (0..=n).map(|k| a[k] * (binomial(n, k) * s.powi(k as i32) * (1.0 - s).powi((n - k) as i32))).sum();
            assert!((evaluate(&a, s).value - direct).norm() < 1e-13, "degree {n}");
            assert!((super::value(&a, s) - direct).norm() < 1e-13, "value alone, degree {n}");
        }
    }

    #[test]
    fn the_power_form_agrees_with_de_casteljau_at_every_degree() {
        for n in 1..=super::MAX_DEGREE {
            let a: Vec<Vector2<f64>> = (0..=n).map(|k| Vector2::new((k as f64 * 1.7).sin(), (k as f64).powi(2) / 10.0)).collect();
            let power = super::PowerForm::new(&a);
            for s in [0.0, 0.21, 0.5, 0.93, 1.0] {
                let (p, d) = (power.evaluate(s), evaluate(&a, s));
                // Rewriting in powers of s costs up to 2^n of cancellation in the coefficients.
                let scale = 2.0_f64.powi(n as i32) * 1e-15 * (1 + n * n) as f64;
                assert!((p.value - d.value).norm() < scale, "b, degree {n} at {s}");
                assert!((p.first - d.first).norm() < scale * n as f64, "b', degree {n} at {s}");
                assert!((p.second - d.second).norm() < scale * (n * n) as f64, "b'', degree {n} at {s}");
            }
        }
    }

    #[test]
    fn a_line_of_control_points_gives_a_line() {
        let line: Vec<Vector2<f64>> = (0..5).map(|k| Vector2::new(k as f64 / 4.0, 1.0)).collect();
        let v = evaluate(&line, 0.3);
        assert!((v.value[0] - 0.3).abs() < 1e-15 && (v.first[0] - 1.0).abs() < 1e-14 && v.second[0].abs() < 1e-13);
    }
}
