//! Output gains that make a gait stable in full order. `delta_zero^2 < 1` is necessary, not
//! sufficient: the full-order Poincare map also depends on how fast the outputs converge. For
//! gains high enough its spectrum tends to `delta_zero^2` and zeros (Westervelt et al. 2007,
//! Thm. 5.5), so the search walks from the default time constant towards faster ones, then
//! towards slower ones, and takes the first that clears the margins: the softest that works
//! near the default. Two margins: the spectral radius below `1 - margin`, and every eigenvalue
//! but the zero dynamics' own (the one nearest `delta_zero^2`) at most `max_transverse`, so that
//! the output error shrinks by a clear factor per step. The second matters: a gait whose
//! transverse eigenvalue is 0.73 is stable, yet a 10 % push drives its impacts out of the
//! friction cone before the error dies out (the knee walker at 1 m/s, eps = 0.08 s).

use super::poincare::PoincareConfig;
use super::{AnalysisError, Gains, Gait, GaitAnalysis, VirtualConstraints, analyze_gait_with};

/// The time constants the search may use and the stability margin it needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSearch {
    /// The fastest output time constant allowed (s): `kp = 1/eps^2`, `kd = 2/eps`.
    pub eps_min: f64,
    /// The slowest allowed (s).
    pub eps_max: f64,
    /// Every full-order eigenvalue must have modulus at most `1 - margin`.
    pub margin: f64,
    /// Every eigenvalue but the zero dynamics' (the one nearest `delta_zero^2`) must have
    /// modulus at most this.
    pub max_transverse: f64,
}

impl Default for GainSearch {
    /// `eps` in [0.01, 0.2] s, margin 0.02, transverse eigenvalues at most 0.5.
    fn default() -> Self {
        Self { eps_min: 0.01, eps_max: 0.2, margin: 0.02, max_transverse: 0.5 }
    }
}

/// The largest modulus among the eigenvalues `[re, im]` other than the one nearest the real
/// `delta_zero_sq` (the zero dynamics' own): the modes the output gains set.
pub fn transverse_radius(eigenvalues: &[(f64, f64)], delta_zero_sq: f64) -> f64 {
    let own = (0..eigenvalues.len())
        .min_by(|&a, &b| {
            let distance = |k: usize| (eigenvalues[k].0 - delta_zero_sq).hypot(eigenvalues[k].1);
            distance(a).total_cmp(&distance(b))
        })
        .unwrap_or(usize::MAX);
    eigenvalues.iter().enumerate().filter(|&(k, _)| k != own).map(|(_, &(re, im))| re.hypot(im)).fold(0.0, f64::max)
}

/// The time constant tried first: [`Gains::default`]'s.
const EPS_FIRST: f64 = 0.1;
/// Successive time constants differ by this factor.
const EPS_RATIO: f64 = 0.8;

impl GainSearch {
    /// The time constants in the order they are tried: the default (clamped into range), then
    /// faster ones by a factor 0.8 down to `eps_min`, then slower ones up to `eps_max`.
    pub fn candidates(&self) -> Vec<f64> {
        let first = EPS_FIRST.clamp(self.eps_min, self.eps_max);
        let mut out = vec![first];
        let mut eps = first * EPS_RATIO;
        while eps > self.eps_min * (1.0 - 1e-9) {
            out.push(eps);
            eps *= EPS_RATIO;
        }
        if out.last().is_some_and(|&last| last > self.eps_min * (1.0 + 1e-9)) {
            out.push(self.eps_min);
        }
        let mut eps = first / EPS_RATIO;
        while eps < self.eps_max * (1.0 + 1e-9) {
            out.push(eps);
            eps /= EPS_RATIO;
        }
        out
    }
}

/// Why no gains were found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GainSearchError {
    /// The range or margin makes no sense.
    #[error(
        "the gain search needs 0 < eps_min <= eps_max, 0 <= margin < 1 and 0 < max_transverse < 1 (got eps in [{eps_min}, {eps_max}], margin {margin}, max_transverse {max_transverse})"
    )]
    BadRange {
        /// As given.
        eps_min: f64,
        /// As given.
        eps_max: f64,
        /// As given.
        margin: f64,
        /// As given.
        max_transverse: f64,
    },
    /// The gait cannot be analyzed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The zero dynamics have no periodic orbit.
    #[error("no gains can stabilize the gait: it has no periodic orbit (zeta does not stay positive along the step)")]
    NoOrbit,
    /// The zero dynamics are not stable, so no gains can make the gait stable.
    #[error("no gains can stabilize the gait: delta_zero^2 = {delta_zero_sq:.6} is not below 1 (the zero dynamics are unstable)")]
    ZeroDynamicsUnstable {
        /// `delta_zero^2`.
        delta_zero_sq: f64,
    },
    /// The gains asked for leave the gait unstable.
    #[error(
        "under the gains asked for (kp = {kp}, kd = {kd}) the largest full-order eigenvalue modulus is {radius:.4} (delta_zero^2 = {delta_zero_sq:.4})"
    )]
    FixedUnstable {
        /// Proportional gain.
        kp: f64,
        /// Derivative gain.
        kd: f64,
        /// The spectral radius under them.
        radius: f64,
        /// `delta_zero^2`.
        delta_zero_sq: f64,
    },
    /// Every time constant in range leaves an eigenvalue outside `1 - margin`, or a transverse
    /// one above `max_transverse`.
    #[error(
        "no output gains with eps in [{eps_min}, {eps_max}] s put every full-order eigenvalue within {limit} of the origin \
         and the transverse ones within {max_transverse} (the best, eps = {best_eps:.4} s, leaves {best_radius:.4}, transverse \
         {best_transverse:.4}; delta_zero^2 = {delta_zero_sq:.4}){}",
        hint(*delta_zero_sq, *limit)
    )]
    NoneStable {
        /// The range searched.
        eps_min: f64,
        /// The range searched.
        eps_max: f64,
        /// `1 - margin`.
        limit: f64,
        /// The transverse limit.
        max_transverse: f64,
        /// The time constant that came nearest (the smallest excess over either limit).
        best_eps: f64,
        /// Its spectral radius.
        best_radius: f64,
        /// Its largest transverse eigenvalue modulus.
        best_transverse: f64,
        /// The gait's `delta_zero^2` (a lower bound on the radius for high gains).
        delta_zero_sq: f64,
    },
}

fn hint(delta_zero_sq: f64, limit: f64) -> &'static str {
    if delta_zero_sq > limit {
        ": delta_zero^2 itself is past the limit, so design with a smaller max_delta_zero_sq or ask for a smaller margin"
    } else {
        ": widen the range (eps_min) or ask for smaller margins"
    }
}

/// The gait's analysis under the first gains of `search` whose full-order spectral radius is
/// at most `1 - margin`.
pub fn stabilizing_gains<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
    search: &GainSearch,
    poincare: &PoincareConfig,
) -> Result<GaitAnalysis<N, M>, GainSearchError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let GainSearch { eps_min, eps_max, margin, max_transverse } = *search;
    let transverse_ok = max_transverse > 0.0 && max_transverse < 1.0;
    if !(eps_min > 0.0 && eps_min <= eps_max && eps_max.is_finite() && (0.0..1.0).contains(&margin) && transverse_ok) {
        return Err(GainSearchError::BadRange { eps_min, eps_max, margin, max_transverse });
    }
    let limit = 1.0 - margin;
    // The nearest miss: (excess over the limits, eps, radius, transverse).
    let mut best: Option<(f64, f64, f64, f64)> = None;
    let mut delta_zero_sq = f64::NAN;
    for eps in search.candidates() {
        let analysis = analyze_gait_with(robot, gait, Gains::from_epsilon(eps), poincare);
        // A time constant whose fixed point is not found is skipped; others may work.
        let analysis = match analysis {
            Ok(a) => a,
            Err(AnalysisError::Poincare(_)) => continue,
            Err(e) => return Err(e.into()),
        };
        delta_zero_sq = analysis.zero_dynamics.delta_zero_sq;
        if !analysis.zero_dynamics.exists {
            return Err(GainSearchError::NoOrbit);
        }
        if !analysis.zero_dynamics.stable {
            return Err(GainSearchError::ZeroDynamicsUnstable { delta_zero_sq });
        }
        let Some(poincare) = analysis.full_order.as_ref() else { continue };
        let radius = poincare.spectral_radius();
        let transverse = transverse_radius(&poincare.eigenvalues, delta_zero_sq);
        if radius <= limit && transverse <= max_transverse {
            return Ok(analysis);
        }
        let excess = (radius - limit).max(transverse - max_transverse);
        if best.is_none_or(|(e, ..)| excess < e) {
            best = Some((excess, eps, radius, transverse));
        }
    }
    let (_, best_eps, best_radius, best_transverse) = best.unwrap_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN));
    Err(GainSearchError::NoneStable { eps_min, eps_max, limit, max_transverse, best_eps, best_radius, best_transverse, delta_zero_sq })
}
