//! Where the interval minima of one evaluation fell, so that its jet evaluation takes the
//! derivatives at the same points.

use super::extrema::{Passing, interval_minimum, polynomial_minimum};
use crate::Real;
use nalgebra::SVector;

/// The minimizers of an `f64` evaluation, found by search, or replayed in a jet evaluation of
/// the same point (the problem's shape fixes their order).
#[derive(Debug, Clone, Default)]
pub(super) struct Minimizers {
    points: Vec<f64>,
    /// `None` while searching; the next point to replay otherwise.
    cursor: Option<usize>,
    /// Where the swing foot passed the stance foot, once located.
    passing: Option<Option<Passing>>,
}

impl Minimizers {
    /// Empty, to search.
    pub(super) fn search() -> Self {
        Self::default()
    }

    /// The points found so far, to replay from the first.
    pub(super) fn replay(&self) -> Self {
        Self { points: self.points.clone(), cursor: Some(0), passing: self.passing }
    }

    /// `min f` over `[a, b]`, as `f` at its minimizer (searched in `f64`, or replayed).
    pub(super) fn minimum<T: Real>(&mut self, f: impl Fn(T) -> T, a: f64, b: f64) -> T {
        let at = self.locate(|| interval_minimum(|t| f(T::from(t)).value(), a, b).0);
        f(T::from(at))
    }

    /// `min (sign p(s) + shift)` over `[a, b]` for the scalar Bezier polynomial `p` with control
    /// points `curve`, as [`Self::minimum`] does it but located by [`polynomial_minimum`].
    pub(super) fn polynomial_minimum<T: Real>(&mut self, curve: &[SVector<T, 1>], sign: f64, shift: f64, a: f64, b: f64) -> T {
        let at = self.locate(|| {
            let mut points = [0.0_f64; crate::hzd::MAX_DEGREE + 1];
            for (p, c) in points.iter_mut().zip(curve) {
                *p = c[0].value() * sign + shift;
            }
            polynomial_minimum(&points[..curve.len()], a, b).0
        });
        crate::hzd::bezier::value(curve, T::from(at))[0] * sign + shift
    }

    /// The next minimizer: found by `search` (and recorded), or the recorded one. A replay past
    /// the recorded points gives NaN, which the caller refuses.
    fn locate(&mut self, search: impl FnOnce() -> f64) -> f64 {
        match &mut self.cursor {
            None => {
                let at = search();
                self.points.push(at);
                at
            }
            Some(next) => {
                *next += 1;
                self.points.get(*next - 1).copied().unwrap_or(f64::NAN)
            }
        }
    }

    /// The passing phase: located by `locate` the first time, recorded after.
    pub(super) fn passing(&mut self, locate: impl FnOnce() -> Option<Passing>) -> Option<Passing> {
        *self.passing.get_or_insert_with(locate)
    }
}
