//! Extremes of smooth functions of the phase over intervals: how the kinematic constraints
//! (clearance, configuration bounds) hold between the quadrature nodes, not only at them.

use crate::hzd::MAX_DEGREE;

/// Pieces of the step (or of its stretch with the swing foot ahead) on which the clearance
/// is imposed, each by its minimum.
pub(super) const CLEARANCE_PIECES: usize = 16;

/// Piece `k` of [0, 1].
pub(super) fn piece(k: usize) -> (f64, f64) {
    (k as f64 / CLEARANCE_PIECES as f64, (k + 1) as f64 / CLEARANCE_PIECES as f64)
}

/// Where the swing foot gets ahead of the stance foot for the rest of the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Passing {
    /// It passes at this phase (`x` crosses zero upwards there).
    At(f64),
    /// It is ahead from the start of the step.
    FromStart,
}

/// The phase at which the swing foot passes the stance foot (`x` turns positive, the last
/// time it does before theta-), to full precision by bisection; `None` if it is never ahead
/// before the last node.
pub(super) fn passing_phase(x: &impl Fn(f64) -> f64, nodes: &[f64]) -> Option<Passing> {
    let values: Vec<f64> = nodes.iter().map(|&t| x(t)).collect();
    let k = (0..nodes.len().saturating_sub(1)).rev().find(|&k| values[k] <= 0.0 && values[k + 1] > 0.0);
    let Some(k) = k else {
        return values.first().is_some_and(|&v| v > 0.0).then_some(Passing::FromStart);
    };
    let (mut behind, mut ahead) = (nodes[k], nodes[k + 1]);
    for _ in 0..60 {
        let middle = 0.5 * (behind + ahead);
        if x(middle) > 0.0 {
            ahead = middle;
        } else {
            behind = middle;
        }
    }
    Some(Passing::At(0.5 * (behind + ahead)))
}

/// Where on `[a, b]` `f` is smallest, and its value there: five samples, then Brent's search
/// between the smallest one's neighbours (within an interval between quadrature nodes the
/// constraint functions are smooth and have at most one minimum).
pub(super) fn interval_minimum(f: impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    // On the stack: this runs thousands of times per evaluation of the design problem.
    let samples: [(f64, f64); 5] = std::array::from_fn(|i| {
        let t = a + (b - a) * i as f64 / 4.0;
        (t, f(t))
    });
    let (best, &lowest) = samples.iter().enumerate().min_by(|x, y| x.1.1.total_cmp(&y.1.1)).unwrap_or((0, &(a, f64::NAN)));
    // The minimum lies between the best sample's neighbours (an endpoint's only neighbour).
    let (lo, hi) = (samples[best.saturating_sub(1)].0, samples[(best + 1).min(4)].0);
    brent(f, (lo, hi), lowest, LOCATION_TOLERANCE * (b - a))
}

/// How closely [`interval_minimum`] locates a minimizer, relative to the interval (the golden
/// search it replaced left `2.3e-4`). Not much tighter: at `1e-7` RABBIT's design stalled at the
/// iteration limit, most likely because steps that short compare values that differ by
/// rounding alone, so that the minimizer (where the jets take the minimum's derivatives)
/// moved at random from one evaluation to the next.
const LOCATION_TOLERANCE: f64 = 1e-4;

/// Brent's minimization (Algorithms for Minimization without Derivatives, 1973, ch. 5) of `f`
/// on `bracket` from its best point so far, to within `tolerance` (plus a relative `1e-8`):
/// a parabola through the three best points where it steps inside the bracket and shrinks
/// the steps, else a golden-section step into the larger part. On a smooth minimum it takes
/// six or seven evaluations where golden section alone took eighteen, and locates it closer
/// (the design's interval minima were a sixth of its cost).
fn brent(f: impl Fn(f64) -> f64, (mut lo, mut hi): (f64, f64), (x0, f0): (f64, f64), tolerance: f64) -> (f64, f64) {
    const GOLDEN_SECTION: f64 = 0.381_966_011_250_105_1;
    const MAX_EVALUATIONS: usize = 60;
    // The best point, the second best, and the previous second best.
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut fx, mut fw, mut fv) = (f0, f0, f0);
    // The last step, and the one before it.
    let (mut step, mut previous): (f64, f64) = (0.0, 0.0);
    for _ in 0..MAX_EVALUATIONS {
        let middle = 0.5 * (lo + hi);
        let tol = 1e-8 * x.abs() + tolerance;
        if (x - middle).abs() <= 2.0 * tol - 0.5 * (hi - lo) {
            break;
        }
        // The parabola through (x, w, v): its minimum is at x + p / q.
        let (mut p, mut q) = (0.0, 0.0);
        if previous.abs() > tol {
            let r = (x - w) * (fx - fv);
            q = (x - v) * (fx - fw);
            p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
        }
        // It is taken when it lands inside the bracket and moves less than half the step
        // before last (so that the steps shrink); else golden section.
        let parabolic = q != 0.0 && p.abs() < (0.5 * q * previous).abs() && p > q * (lo - x) && p < q * (hi - x);
        if parabolic {
            previous = step;
            step = p / q;
            let u = x + step;
            if u - lo < 2.0 * tol || hi - u < 2.0 * tol {
                step = if x < middle { tol } else { -tol };
            }
        } else {
            previous = if x < middle { hi - x } else { lo - x };
            step = GOLDEN_SECTION * previous;
        }
        // Never closer than `tol` to the best point: `f` cannot tell them apart.
        let u = if step.abs() >= tol { x + step } else { x + tol.copysign(step) };
        let fu = f(u);
        if fu <= fx {
            if u < x {
                hi = x;
            } else {
                lo = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                lo = u;
            } else {
                hi = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

/// Where on `[a, b]` the scalar Bezier polynomial with control points `points` (on `[0, 1]`) is
/// smallest, and its value there. Its control points on `[a, b]` (two de Casteljau splits)
/// bound it from below: when none lies below the smaller end value, that end is the minimum,
/// which is the usual case between nearby nodes; otherwise [`interval_minimum`]'s search.
pub(super) fn polynomial_minimum(points: &[f64], a: f64, b: f64) -> (f64, f64) {
    let n = points.len() - 1;
    let piece = restrict(points, a, b);
    let ends = if piece[0] <= piece[n] { (a, piece[0]) } else { (b, piece[n]) };
    if piece[..=n].iter().all(|&c| c >= ends.1) {
        return ends;
    }
    interval_minimum(|s| split(points, s).0[n], a, b)
}

/// The control points of the part on `[a, b]` of a Bezier polynomial on `[0, 1]`: the left
/// part of a split at `b`, then the right part of that one split at `a / b`.
fn restrict(points: &[f64], a: f64, b: f64) -> [f64; MAX_DEGREE + 1] {
    let n = points.len() - 1;
    let (left, _) = split(points, b);
    if a > 0.0 { split(&left[..=n], a / b).1 } else { left }
}

/// De Casteljau's algorithm at `t`: the control points of the parts on `[0, t]` and `[t, 1]`
/// (the last of the first, and the first of the second, is the value at `t`).
fn split(points: &[f64], t: f64) -> ([f64; MAX_DEGREE + 1], [f64; MAX_DEGREE + 1]) {
    let n = points.len() - 1;
    let mut work = [0.0_f64; MAX_DEGREE + 1];
    work[..=n].copy_from_slice(points);
    let (mut left, mut right) = ([0.0_f64; MAX_DEGREE + 1], [0.0_f64; MAX_DEGREE + 1]);
    (left[0], right[n]) = (work[0], work[n]);
    for r in 1..=n {
        for i in 0..=n - r {
            work[i] = (1.0 - t) * work[i] + t * work[i + 1];
        }
        (left[r], right[n - r]) = (work[0], work[n - r]);
    }
    (left, right)
}

#[cfg(test)]
mod tests {
    use super::{LOCATION_TOLERANCE, Passing, interval_minimum, passing_phase, polynomial_minimum, restrict, split};

    fn bezier_value(points: &[f64], s: f64) -> f64 {
        split(points, s).0[points.len() - 1]
    }

    #[test]
    fn a_restricted_bezier_polynomial_is_the_same_curve() {
        let points = [0.3, -1.2, 2.0, 0.7, -0.4];
        let (a, b) = (0.23, 0.61);
        let piece = restrict(&points, a, b);
        for k in 0..=10 {
            let u = f64::from(k) / 10.0;
            let direct = bezier_value(&points, a + u * (b - a));
            assert!((bezier_value(&piece[..points.len()], u) - direct).abs() < 1e-14, "at {u}");
        }
    }

    #[test]
    fn polynomial_minima_at_an_end_and_inside_are_found() {
        // Monotone on the interval: the end, exactly; a dip inside: the search's point.
        let points = [0.3, -1.2, 2.0, 0.7, -0.4];
        let (at, low) = polynomial_minimum(&points, 0.5, 0.6);
        let ends = [(0.5, bezier_value(&points, 0.5)), (0.6, bezier_value(&points, 0.6))];
        let lower = if ends[0].1 <= ends[1].1 { ends[0] } else { ends[1] };
        assert_eq!((at, low), lower);
        let (at, low) = polynomial_minimum(&points, 0.0, 0.6);
        let samples = (0..=6000).map(|k| bezier_value(&points, f64::from(k) / 10_000.0)).fold(f64::INFINITY, f64::min);
        assert!(at > 0.0 && at < 0.6 && low <= samples + 1e-9 && low >= samples - 1e-7, "{at}, {low} vs {samples}");
    }

    #[test]
    fn the_minimum_between_samples_and_at_the_ends_is_found() {
        // Interior, off every sample; near an end (between the first two samples); at an end.
        // On a parabola the first parabolic step lands on the minimum.
        let parabola = |c: f64| move |t: f64| (t - c) * (t - c) - 1.0;
        for c in [0.37, 0.1, 0.618] {
            let (at, found) = interval_minimum(parabola(c), 0.0, 1.0);
            assert!((-1.0..-1.0 + 1e-13).contains(&found), "minimum at {c}: {found}");
            assert!((at - c).abs() < 2.0 * LOCATION_TOLERANCE && found == parabola(c)(at), "minimizer {at} for {c}");
        }
        assert_eq!(interval_minimum(parabola(-0.5), 0.0, 1.0), (0.0, 0.25 - 1.0));
    }

    #[test]
    fn a_smooth_minimum_is_located_to_the_tolerance_in_few_evaluations() {
        // Not a polynomial, minima off the samples and near the bracket's ends, on intervals
        // of different widths; the golden search this replaced took 23 evaluations.
        for (c, a, b) in [(0.4321, 0.0, 1.0), (0.26, 0.25, 0.5), (1.9, 1.0, 2.0), (3.0001, 3.0, 3.2)] {
            let calls = std::cell::Cell::new(0);
            let f = |t: f64| {
                calls.set(calls.get() + 1);
                ((t - c) * 3.0).cosh() + 0.3 * (t - c).powi(3)
            };
            let (at, found) = interval_minimum(f, a, b);
            // (f' = 3 sinh 3(t - c) + 0.9 (t - c)^2 is zero at c alone nearby.)
            let minimizer = c;
            assert!((at - minimizer).abs() < 2.0 * LOCATION_TOLERANCE * (b - a), "minimizer {at} for {minimizer} on [{a}, {b}]");
            // Second order in the location's error (f'' = 9 at the minimum), never below it.
            let excess = found - f(minimizer);
            assert!((-1e-15..=4.5 * (2.0 * LOCATION_TOLERANCE * (b - a)).powi(2)).contains(&excess), "value {found}, {excess:e} above");
            assert!(calls.get() <= 12, "{} evaluations for c = {c}", calls.get());
        }
    }

    #[test]
    fn the_passing_phase_is_the_last_upward_crossing_to_full_precision() {
        let nodes: Vec<f64> = (0..=20).map(|k| f64::from(k) / 20.0).collect();
        let x = |t: f64| (t - 0.4321).sin();
        let Some(Passing::At(theta)) = passing_phase(&x, &nodes) else { panic!("it passes") };
        assert!((theta - 0.4321).abs() < 1e-15);
        assert_eq!(passing_phase(&|t: f64| t + 1.0, &nodes), Some(Passing::FromStart), "ahead from the start");
        assert_eq!(passing_phase(&|t: f64| -1.0 - t, &nodes), None, "never ahead");
    }
}
