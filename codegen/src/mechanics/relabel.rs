//! The relabeling matrix `R` of the impact map, derived from the leg swap and checked.

use super::Mechanics;
use crate::spec::{Impact, RobotSpec, SpecError};
use crate::symbolic::{Atom, Evaluator, Poly, Pool, SymbolKind};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `R` with `q+ = R q-`: the new absolute angle of each body is the old one of its partner.
pub(super) fn relabel_matrix(spec: &RobotSpec, mech: &mut Mechanics, angles: &[Poly]) -> Result<Vec<Vec<f64>>, SpecError> {
    let n = mech.dof();
    let span = &spec.spans.impact;
    let defaults = spec.default_parameters();
    let r = match &spec.impact {
        Impact::Relabel(r) => r.clone(),
        Impact::Swap(pairs) => {
            let nb = angles.len();
            let mut partner: Vec<usize> = (0..nb).collect();
            for &(a, b) in pairs {
                partner[a] = b;
                partner[b] = a;
            }
            let at_defaults = mech.point(&defaults, &vec![0.0; n], &vec![0.0; n]);
            let mut a = DMatrix::zeros(nb, n);
            let mut offset = vec![0.0; nb];
            for (b, angle) in angles.iter().enumerate() {
                let linear = linear_coefficients(&mech.pool, angle, &mech.symbols.q).ok_or_else(|| {
                    spec.source.error(
                        span,
                        format!(
                            "the angle of body `{}` is not linear in the coordinates; give `relabel = [[...]]` instead of `swap`",
                            spec.bodies[b].name
                        ),
                    )
                })?;
                for (k, c) in linear.into_iter().enumerate() {
                    a[(b, k)] = c;
                }
                // What is left is constant: evaluate it at q = 0 with the default parameters.
                offset[b] = Evaluator::<f64>::new(&mech.pool, &at_defaults).eval(angle);
            }
            let permuted = DMatrix::from_fn(nb, n, |b, k| a[(partner[b], k)]);
            let normal = a.transpose() * &a;
            // (A rank test would not end on an infinite entry.)
            let finite = normal.iter().all(|v| v.is_finite());
            let Some(inverse) = normal.clone().try_inverse().filter(|_| finite && normal.rank(1e-9) == n) else {
                return Err(spec
                    .source
                    .error(span, "the body angles do not determine the coordinates; give `relabel = [[...]]` instead of `swap`"));
            };
            let r = inverse * a.transpose() * &permuted;
            let residual = (&a * &r - &permuted).abs().max();
            let offsets = (0..nb).map(|b| (offset[partner[b]] - offset[b]).abs()).fold(0.0, f64::max);
            if residual > 1e-9 || offsets > 1e-9 {
                return Err(spec.source.error(span, "no relabeling of the coordinates exchanges the angles of the swapped bodies"));
            }
            (0..n).map(|i| (0..n).map(|j| clean(r[(i, j)])).collect()).collect()
        }
    };
    check_swap(spec, mech, &r, &defaults)?;
    Ok(r)
}

/// Coefficients of `q` when `p` is linear in the coordinates plus a coordinate-free part.
pub(super) fn linear_coefficients(pool: &Pool, p: &Poly, q: &[crate::symbolic::Symbol]) -> Option<Vec<f64>> {
    let mut out = vec![0.0; q.len()];
    for t in p.terms() {
        if !pool.mono_dependence(t.mono).has(SymbolKind::Coordinate) {
            continue;
        }
        match pool.mono(t.mono).factors() {
            &[(atom, 1)] => match pool.atom(atom) {
                Atom::Symbol(s) => out[q.iter().position(|x| x == s)?] += t.coef,
                _ => return None,
            },
            _ => return None,
        }
    }
    Some(out)
}

/// Rounds entries that are integers up to rounding.
fn clean(x: f64) -> f64 {
    if (x - x.round()).abs() < 1e-12 { x.round() + 0.0 } else { x }
}

/// After relabeling, the new swing foot must be where the old stance foot was, and the mass
/// must be distributed as before: `p2(Rq) = -p2(q)` and `com(Rq) = com(q) - p2(q)`.
fn check_swap(spec: &RobotSpec, mech: &Mechanics, r: &[Vec<f64>], defaults: &[f64]) -> Result<(), SpecError> {
    let n = mech.dof();
    let zeros = vec![0.0; n];
    // Three seeded configurations in [-0.75, 0.75]^n.
    let mut rng = ChaCha8Rng::seed_from_u64(0x2545_f491_4f6c_dd1d);
    for _ in 0..3 {
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-0.75..0.75)).collect();
        let rq: Vec<f64> = (0..n).map(|i| (0..n).map(|j| r[i][j] * q[j]).sum()).collect();
        let before = mech.point(defaults, &q, &zeros);
        let after = mech.point(defaults, &rq, &zeros);
        let mut at_q = Evaluator::new(&mech.pool, &before);
        let mut at_rq = Evaluator::new(&mech.pool, &after);
        let foot: Vec<f64> = mech.swing_foot.iter().map(|p| at_q.eval(p)).collect();
        let scale = 1.0 + foot.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for a in 0..2 {
            let new_foot = at_rq.eval(&mech.swing_foot[a]);
            if (new_foot + foot[a]).abs() > 1e-9 * scale {
                return Err(spec.source.error(&spec.spans.impact, format!(
                    "the relabeling does not map the stance foot `{}` onto the swing foot `{}`: after the swap the new swing foot is not where the old stance foot was",
                    spec.point_name(spec.stance_foot),
                    spec.point_name(spec.swing_foot)
                )));
            }
            let com = at_q.eval(&mech.center_of_mass[a]);
            let new_com = at_rq.eval(&mech.center_of_mass[a]);
            if (new_com - (com - foot[a])).abs() > 1e-9 * scale {
                return Err(spec.source.error(
                    &spec.spans.impact,
                    "the swapped bodies do not carry the same masses at the same places: the relabeled robot is a different robot",
                ));
            }
        }
    }
    Ok(())
}
