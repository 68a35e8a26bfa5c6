//! The guard inside an integration step: the swing foot's height above the landing, known
//! with its rate and acceleration at both ends of the step, interpolated in time.

/// The guard's height (m) with its first two time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct GuardJet {
    pub(super) height: f64,
    pub(super) rate: f64,
    pub(super) acceleration: f64,
}

/// The guard at `t` from the quintic Hermite interpolant through both ends of a step: exact
/// for a quintic in time and `O(h^6)` otherwise, the order of interpolating `q` and evaluating
/// the foot there, with no kinematics evaluated inside the step.
pub(super) fn quintic_hermite(t0: f64, start: &GuardJet, t1: f64, end: &GuardJet, t: f64) -> f64 {
    let h = t1 - t0;
    if h == 0.0 {
        return end.height;
    }
    let s = (t - t0) / h;
    let (s2, s3) = (s * s, s * s * s);
    let (s4, s5) = (s3 * s, s3 * s2);
    let weight_end = 10.0 * s3 - 15.0 * s4 + 6.0 * s5;
    let slope0 = (s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5) * h;
    let slope1 = (-4.0 * s3 + 7.0 * s4 - 3.0 * s5) * h;
    let curve0 = 0.5 * (s2 - 3.0 * s3 + 3.0 * s4 - s5) * h * h;
    let curve1 = 0.5 * (s3 - 2.0 * s4 + s5) * h * h;
    start.height * (1.0 - weight_end)
        + end.height * weight_end
        + start.rate * slope0
        + end.rate * slope1
        + start.acceleration * curve0
        + end.acceleration * curve1
}

#[cfg(test)]
mod tests {
    use super::{GuardJet, quintic_hermite};

    #[test]
    fn the_quintic_hermite_reproduces_a_quintic_exactly() {
        // y(t) = t^5 - 2 t^3 + t on [0.3, 0.8]: values, rates and accelerations at the ends
        // determine it.
        let jet = |t: f64| GuardJet {
            height: t.powi(5) - 2.0 * t.powi(3) + t,
            rate: 5.0 * t.powi(4) - 6.0 * t * t + 1.0,
            acceleration: 20.0 * t.powi(3) - 12.0 * t,
        };
        let (start, end) = (jet(0.3), jet(0.8));
        for k in 0..=10 {
            let t = 0.3 + 0.05 * f64::from(k);
            assert!((quintic_hermite(0.3, &start, 0.8, &end, t) - jet(t).height).abs() < 1e-14, "at {t}");
        }
        // A sextic is not: the interpolant is of degree five, not a fit to more.
        let sextic = |t: f64| GuardJet { height: t.powi(6), rate: 6.0 * t.powi(5), acceleration: 30.0 * t.powi(4) };
        let middle = quintic_hermite(0.3, &sextic(0.3), 0.8, &sextic(0.8), 0.55);
        assert!((middle - 0.55f64.powi(6)).abs() > 1e-6);
    }
}
