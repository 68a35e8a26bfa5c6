//! Bezier polynomials of any degree and their first two derivatives.

use nalgebra::SVector;

/// `b(s)`, `b'(s)` and `b''(s)` for every output (derivatives with respect to `s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BezierValues<const M: usize> {
    /// `b(s)`.
    pub value: SVector<f64, M>,
    /// `db/ds`.
    pub first: SVector<f64, M>,
    /// `d2b/ds2`.
    pub second: SVector<f64, M>,
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The Bernstein basis `C(n, k) s^k (1 - s)^(n - k)` summed against `points`.
fn bernstein<const M: usize>(points: impl Iterator<Item = SVector<f64, M>>, degree: usize, s: f64) -> SVector<f64, M> {
    let mut sum = SVector::zeros();
    for (k, p) in points.enumerate() {
        sum += p * (binomial(degree, k) * s.powi(k as i32) * (1.0 - s).powi((degree - k) as i32));
    }
    sum
}

/// Evaluates the Bezier polynomial with control points `alpha` (column `k` is coefficient `k`
/// of every output) at `s`. The derivative of a degree-`n` Bezier polynomial is the degree
/// `n - 1` one on the differences `n (alpha_{k+1} - alpha_k)`.
pub(crate) fn evaluate<const M: usize>(alpha: &[SVector<f64, M>], s: f64) -> BezierValues<M> {
    let n = alpha.len() - 1;
    let value = bernstein(alpha.iter().copied(), n, s);
    let first = if n >= 1 {
        bernstein(alpha.windows(2).map(|w| (w[1] - w[0]) * n as f64), n - 1, s)
    } else {
        SVector::zeros()
    };
    let second = if n >= 2 {
        let scale = (n * (n - 1)) as f64;
        bernstein(alpha.windows(3).map(|w| (w[2] - w[1] * 2.0 + w[0]) * scale), n - 2, s)
    } else {
        SVector::zeros()
    };
    BezierValues { value, first, second }
}

#[cfg(test)]
mod tests {
    use super::evaluate;
    use nalgebra::Vector2;

    fn alpha() -> Vec<Vector2<f64>> {
        vec![Vector2::new(0.1, 3.0), Vector2::new(0.4, 3.2), Vector2::new(-0.2, 3.5), Vector2::new(0.7, 2.9), Vector2::new(0.3, 3.1), Vector2::new(0.9, 3.0)]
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
    fn a_line_of_control_points_gives_a_line() {
        let line: Vec<Vector2<f64>> = (0..5).map(|k| Vector2::new(k as f64 / 4.0, 1.0)).collect();
        let v = evaluate(&line, 0.3);
        assert!((v.value[0] - 0.3).abs() < 1e-15 && (v.first[0] - 1.0).abs() < 1e-14 && v.second[0].abs() < 1e-13);
    }
}
