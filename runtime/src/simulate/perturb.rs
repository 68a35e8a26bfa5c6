//! States near a gait's fixed point: perturbing one, measuring how far one is, and how fast
//! a run closes in; and the peaks a run's samples reach.

use super::Sample;
use nalgebra::SVector;

/// The largest torques and friction ratio over a run's samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peaks<const M: usize> {
    /// `max |u_i|` per motor (N m).
    pub torque: SVector<f64, M>,
    /// `max |F_t| / F_n` (NaN-free: a sample without normal force counts as infinite).
    pub friction_ratio: f64,
}

/// The peaks over `samples` (zeros for none).
pub fn peaks<const N: usize, const M: usize>(samples: &[Sample<N, M>]) -> Peaks<M> {
    let mut out = Peaks { torque: SVector::<f64, M>::zeros(), friction_ratio: 0.0 };
    for s in samples {
        for i in 0..M {
            out.torque[i] = out.torque[i].max(s.u[i].abs());
        }
        let f = s.ground_force;
        let ratio = if f[1] > 0.0 { f[0].abs() / f[1] } else { f64::INFINITY };
        out.friction_ratio = out.friction_ratio.max(ratio);
    }
    out
}

/// A change to one entry of the state `[q; dq]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    /// The entry: `0..N` for `q`, `N..2N` for `dq`.
    pub index: usize,
    /// How it changes.
    pub change: Change,
}

/// How a [`Perturbation`] changes its entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    /// Adds this (rad or rad/s).
    Offset(f64),
    /// Multiplies by `1 + r` (`r = 0.1` is +10 %).
    Relative(f64),
}

/// `(q, dq)` with every perturbation applied in turn; indices past `2N` are ignored.
pub fn perturb<const N: usize>(
    q: &SVector<f64, N>,
    dq: &SVector<f64, N>,
    perturbations: &[Perturbation],
) -> (SVector<f64, N>, SVector<f64, N>) {
    let (mut q, mut dq) = (*q, *dq);
    for p in perturbations {
        let entry = if p.index < N { q.get_mut(p.index) } else { dq.get_mut(p.index - N) };
        if let Some(x) = entry {
            *x = match p.change {
                Change::Offset(d) => *x + d,
                Change::Relative(r) => *x * (1.0 + r),
            };
        }
    }
    (q, dq)
}

/// `|[q; dq] - [q*; dq*]|`, the Euclidean distance of a state to a fixed point.
pub fn distance_to_fixed_point<const N: usize>(
    q: &SVector<f64, N>,
    dq: &SVector<f64, N>,
    q_star: &SVector<f64, N>,
    dq_star: &SVector<f64, N>,
) -> f64 {
    ((q - q_star).norm_squared() + (dq - dq_star).norm_squared()).sqrt()
}

/// The contraction per step that a run's distances to the fixed point show over its second
/// half, `(d_last / d_mid)^(1 / (last - mid))`; `None` with fewer than four steps. Near a
/// stable fixed point it approaches the largest eigenvalue modulus of the step map.
pub fn observed_contraction(distances: &[f64]) -> Option<f64> {
    (distances.len() >= 4).then(|| {
        let (mid, last) = (distances.len() / 2, distances.len() - 1);
        (distances[last] / distances[mid]).powf(1.0 / (last - mid) as f64)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn perturbations_change_the_entries_they_name() {
        let (q, dq) = perturb(
            &Vector2::new(1.0, 2.0),
            &Vector2::new(3.0, 4.0),
            &[Perturbation { index: 2, change: Change::Relative(0.1) }, Perturbation { index: 1, change: Change::Offset(-0.5) }],
        );
        assert_eq!((q, dq), (Vector2::new(1.0, 1.5), Vector2::new(3.0 * 1.1, 4.0)));
    }

    #[test]
    fn a_geometric_run_contracts_at_its_ratio() {
        let distances: Vec<f64> = (0..10).map(|k| 0.3 * 0.6_f64.powi(k)).collect();
        assert!((observed_contraction(&distances).unwrap_or(f64::NAN) - 0.6).abs() < 1e-12);
        assert_eq!(observed_contraction(&distances[..3]), None);
        let (a, b) = (Vector2::new(0.0, 0.0), Vector2::new(3.0, 0.0));
        assert_eq!(distance_to_fixed_point(&a, &a, &b, &Vector2::new(0.0, 4.0)), 5.0);
    }
}
