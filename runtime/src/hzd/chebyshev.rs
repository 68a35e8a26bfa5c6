//! Spectral quadrature on Chebyshev points: the zero dynamics are smooth in the phase, so a few
//! dozen samples give integrals (and running integrals) to near machine precision.

use crate::Real;
use rustdct::{Dct1, DctPlanner};
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, PoisonError};

/// The `n + 1` Chebyshev-Lobatto points of `[a, b]`, from `a` to `b`.
pub(crate) fn points(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|j| a + (b - a) * 0.5 * (1.0 - (PI * j as f64 / n as f64).cos())).collect()
}

/// The running integral `F(x_j) = int_a^{x_j} f` at the points of [`points`], from the values
/// `f(x_j)` there: the integration matrix ([`weights`]) applied to them, or for more points
/// than it is kept for, the interpolant integrated directly.
pub(crate) fn cumulative<T: Real>(values: &[T], a: T, b: T) -> Vec<T> {
    let n = values.len() - 1;
    let half = (b - a) * 0.5;
    match weights(n) {
        Some(weights) => (0..=n).map(|i| dot(&weights[i * (n + 1)..(i + 1) * (n + 1)], values) * half).collect(),
        None => spectral_running_integral(values, false).into_iter().map(|v| v * half).collect(),
    }
}

/// `int_a^b f` alone (the last entry of [`cumulative`], at a row's cost: Clenshaw-Curtis).
pub(crate) fn integral<T: Real>(values: &[T], a: T, b: T) -> T {
    let n = values.len() - 1;
    let total = match weights(n) {
        Some(weights) => dot(&weights[n * (n + 1)..], values),
        None => spectral_running_integral(values, true)[0],
    };
    total * ((b - a) * 0.5)
}

/// The most intervals whose integration matrix is kept: building one costs `O(n^2 log n)` (a
/// running integral per column), paid back over a design's hundreds of evaluations at a few
/// dozen intervals, but not by a one-off fine evaluation.
const KEPT_WEIGHTS: usize = 128;

fn dot<T: Real>(weights: &[f64], values: &[T]) -> T {
    weights.iter().zip(values).fold(T::zero(), |sum, (w, v)| sum + *v * *w)
}

/// The integration matrices computed so far, by `n` (a design uses one or two). Shared by
/// every thread: a design evaluates its jets on the pool's threads ([`crate::parallel`]).
static WEIGHTS: Mutex<Vec<(usize, Arc<[f64]>)>> = Mutex::new(Vec::new());

/// The matrix `W` (row-major, `(n + 1)^2`) with `int_{-1}^{x_i} f = sum_j W_ij f(x_j)` on the
/// `n + 1` points of `[-1, 1]`: the running integral is linear in the samples, and the same few
/// `n` come back at every evaluation of a design, so it is computed once per `n`.
fn weights(n: usize) -> Option<Arc<[f64]>> {
    if n > KEPT_WEIGHTS {
        return None;
    }
    Some(kept(&WEIGHTS, n, || {
        let mut w = vec![0.0; (n + 1) * (n + 1)];
        let mut unit = vec![0.0; n + 1];
        for j in 0..=n {
            unit[j] = 1.0;
            for (i, value) in spectral_running_integral(&unit, false).into_iter().enumerate() {
                w[i * (n + 1) + j] = value;
            }
            unit[j] = 0.0;
        }
        w.into()
    }))
}

/// The value for `key` in `cache`, made by `make` the first time. It is made outside the lock
/// (two threads may both make it; the first kept wins), and a poisoned lock still holds whole
/// entries: each is pushed complete.
fn kept<V: Clone>(cache: &Mutex<Vec<(usize, V)>>, key: usize, make: impl FnOnce() -> V) -> V {
    let find = |entries: &[(usize, V)]| entries.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone());
    if let Some(value) = find(&cache.lock().unwrap_or_else(PoisonError::into_inner)) {
        return value;
    }
    let value = make();
    let mut entries = cache.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(kept) = find(&entries) {
        return kept;
    }
    entries.push((key, value.clone()));
    value
}

/// The running integral on `[-1, 1]` from samples at the points, by integrating the Chebyshev
/// interpolant term by term: at every point, or (`last_only`) at the last alone.
fn spectral_running_integral<T: Real>(values: &[T], last_only: bool) -> Vec<T> {
    let n = values.len() - 1;
    let sign = |k: usize| if k % 2 == 0 { 1.0 } else { -1.0 };
    // Points ascend in x = -cos(j pi / n), so T_k(x_j) = (-1)^k cos(k j pi / n): the
    // coefficients are a DCT-I of the samples.
    let mut c: Vec<T> = cosine_transform(values).into_iter().enumerate().map(|(k, sum)| sum * (sign(k) * 2.0 / n as f64)).collect();
    c[0] *= T::from(0.5);
    c[n] *= T::from(0.5);
    c.extend([T::zero(), T::zero()]);
    // int T_0 = T_1, int T_1 = T_2 / 4, int T_k = T_{k+1}/(2(k+1)) - T_{k-1}/(2(k-1)).
    let mut integral = vec![T::zero(); n + 2];
    integral[1] = c[0] - c[2] * 0.5;
    for k in 2..=n + 1 {
        integral[k] = (c[k - 1] - c[k + 1]) / (2.0 * k as f64);
    }
    // F(x_j) = sum_k integral_k (-1)^k cos(k j pi / n): at x_0 every cosine is 1, at x_n
    // each is (-1)^k.
    let start = integral.iter().enumerate().skip(1).fold(T::zero(), |sum, (k, &term)| sum + term * sign(k));
    if last_only {
        return vec![integral.iter().skip(1).fold(T::zero(), |sum, &term| sum + term) - start];
    }
    // The terms k = 1..=n are a DCT-I (which halves its last one, hence the 2); the term
    // k = n + 1 has cos((n + 1) j pi / n) = (-1)^j cos(j pi / n).
    let mut terms: Vec<T> = (0..=n).map(|k| if k == 0 { T::zero() } else { integral[k] * sign(k) }).collect();
    terms[n] *= T::from(2.0);
    let last = integral[n + 1] * sign(n + 1);
    cosine_transform(&terms)
        .into_iter()
        .enumerate()
        .map(|(j, sum)| sum + last * (sign(j) * (PI * j as f64 / n as f64).cos()) - start)
        .collect()
}

/// The DCT-I `X_k = (x_0 + (-1)^k x_n) / 2 + sum_{j=1}^{n-1} x_j cos(pi j k / n)`: for `f64`
/// by rustdct in `O(n log n)` (the direct sums were most of a fine grid's cost, at 513 points),
/// for jets by the direct sums.
fn cosine_transform<T: Real>(x: &[T]) -> Vec<T> {
    let n = x.len() - 1;
    if T::DIRECTIONS == 0 {
        let mut buffer: Vec<f64> = x.iter().map(|v| v.value()).collect();
        dct_plan(n + 1).process_dct1(&mut buffer);
        return buffer.into_iter().map(T::from).collect();
    }
    // The cosines repeat with period 2n in j k, whose remainder is carried along each sum.
    let period = 2 * n;
    let table: Vec<f64> = (0..period).map(|m| (PI * m as f64 / n as f64).cos()).collect();
    (0..=n)
        .map(|k| {
            let (mut sum, mut m) = (T::zero(), 0);
            for (j, v) in x.iter().enumerate() {
                let weight = if j == 0 || j == n { 0.5 } else { 1.0 };
                sum += *v * (weight * table[m]);
                m = if m + k >= period { m + k - period } else { m + k };
            }
            sum
        })
        .collect()
}

/// The DCT-I plans made so far, by length (planning costs more than one transform).
static DCT_PLANS: Mutex<Vec<(usize, Plan)>> = Mutex::new(Vec::new());

type Plan = Arc<dyn Dct1<f64>>;

fn dct_plan(len: usize) -> Plan {
    kept(&DCT_PLANS, len, || DctPlanner::new().plan_dct1(len))
}

#[cfg(test)]
mod tests {
    use super::{cumulative, integral, points};

    #[test]
    fn running_integrals_of_smooth_functions_are_exact_to_rounding() {
        let (a, b) = (0.4, -0.3);
        let x = points(a, b, 32);
        let f: Vec<f64> = x.iter().map(|t| (3.0 * t).cos() + t * t).collect();
        let running = cumulative(&f, a, b);
        let exact = |t: f64| ((3.0 * t).sin() - (3.0 * a).sin()) / 3.0 + (t.powi(3) - a.powi(3)) / 3.0;
        for (t, value) in x.iter().zip(&running) {
            assert!((value - exact(*t)).abs() < 1e-14, "at {t}: {value} vs {}", exact(*t));
        }
        assert!((integral(&f, a, b) - exact(b)).abs() < 1e-14);
        assert_eq!(x[0], a);
        assert!((x[32] - b).abs() < 1e-16);
    }

    /// The `f64` transform (rustdct) and the jets' direct sums are the same linear map: a jet
    /// carrying the samples as its derivative too gets the `f64` result in both parts.
    #[test]
    fn the_fast_transform_equals_the_direct_sums() {
        use crate::scalar::{Jet, derivatives};
        for n in [1, 2, 8, 33, 200, 512] {
            let f: Vec<f64> = points(-0.2, 0.9, n).iter().map(|t| (2.0 * t).sin() * (1.0 + t * t) + 0.3).collect();
            let jets: Vec<Jet<1>> = f.iter().map(|&v| Jet::new(v, [v])).collect();
            for last_only in [false, true] {
                let fast = super::spectral_running_integral(&f, last_only);
                let direct = super::spectral_running_integral(&jets, last_only);
                assert_eq!(fast.len(), direct.len());
                for (a, b) in fast.iter().zip(&direct) {
                    assert!((a - b.re).abs() < 1e-13 && (a - derivatives(b)[0]).abs() < 1e-13, "n = {n}: {a} against {b:?}");
                }
            }
        }
    }

    /// The integration matrix for another `n` is its own, not the first one's from the cache.
    #[test]
    fn each_number_of_points_has_its_own_weights() {
        for n in [8, 16, 8, 24, super::KEPT_WEIGHTS + 8] {
            let x = points(0.0, 1.0, n);
            let f: Vec<f64> = x.iter().map(|t| t.powi(7)).collect();
            assert!((integral(&f, 0.0, 1.0) - 0.125).abs() < 1e-14, "n = {n}");
        }
    }
}
