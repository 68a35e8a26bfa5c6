//! Spectral quadrature on Chebyshev points: the zero dynamics are smooth in the phase, so a few
//! dozen samples give integrals (and running integrals) to near machine precision.

use crate::Real;
use std::f64::consts::PI;

/// The `n + 1` Chebyshev-Lobatto points of `[a, b]`, from `a` to `b`.
pub(crate) fn points(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|j| a + (b - a) * 0.5 * (1.0 - (PI * j as f64 / n as f64).cos())).collect()
}

/// The running integral `F(x_j) = int_a^{x_j} f` at the points of [`points`], from the values
/// `f(x_j)` there, by integrating the Chebyshev interpolant term by term.
pub(crate) fn cumulative<T: Real>(values: &[T], a: T, b: T) -> Vec<T> {
    let n = values.len() - 1;
    // Points ascend in x = -cos(j pi / n), so T_k(x_j) = (-1)^k cos(k j pi / n); the cosines
    // repeat with period 2n in k j.
    let table: Vec<f64> = (0..2 * n).map(|m| (PI * m as f64 / n as f64).cos()).collect();
    let basis = |k: usize, j: usize| {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        sign * table[(k * j) % (2 * n)]
    };
    let mut c = vec![T::zero(); n + 3];
    for (k, ck) in c.iter_mut().enumerate().take(n + 1) {
        let mut sum = T::zero();
        for (j, v) in values.iter().enumerate() {
            let weight = if j == 0 || j == n { 0.5 } else { 1.0 };
            sum += *v * (weight * basis(k, j));
        }
        *ck = sum * 2.0 / n as f64;
    }
    c[0] *= T::from(0.5);
    c[n] *= T::from(0.5);
    // int T_0 = T_1, int T_1 = T_2 / 4, int T_k = T_{k+1}/(2(k+1)) - T_{k-1}/(2(k-1)).
    let mut integral = vec![T::zero(); n + 2];
    integral[1] = c[0] - c[2] * 0.5;
    for k in 2..=n + 1 {
        integral[k] = (c[k - 1] - c[k + 1]) / (2.0 * k as f64);
    }
    let half = (b - a) * 0.5;
    let at = |j: usize| -> T { (1..=n + 1).fold(T::zero(), |sum, k| sum + integral[k] * basis(k, j)) };
    let start = at(0);
    (0..=n).map(|j| (at(j) - start) * half).collect()
}

#[cfg(test)]
mod tests {
    use super::{cumulative, points};

    #[test]
    fn running_integrals_of_smooth_functions_are_exact_to_rounding() {
        let (a, b) = (0.4, -0.3);
        let x = points(a, b, 32);
        let f: Vec<f64> = x.iter().map(|t| (3.0 * t).cos() + t * t).collect();
        let integral = cumulative(&f, a, b);
        for (t, value) in x.iter().zip(&integral) {
            let exact = ((3.0 * t).sin() - (3.0 * a).sin()) / 3.0 + (t.powi(3) - a.powi(3)) / 3.0;
            assert!((value - exact).abs() < 1e-14, "at {t}: {value} vs {exact}");
        }
        assert_eq!(x[0], a);
        assert!((x[32] - b).abs() < 1e-16);
    }
}
