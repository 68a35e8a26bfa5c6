//! Where the interval minima of one evaluation fell, so that its jet evaluation takes the
//! derivatives at the same points.

use super::extrema::{Passing, interval_minimum};
use crate::Real;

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

    /// `min f` over `[a, b]`, as `f` at its minimizer: searched in `f64` (and recorded), or
    /// the recorded one. A replay past the recorded points gives NaN, which the caller refuses.
    pub(super) fn minimum<T: Real>(&mut self, f: impl Fn(T) -> T, a: f64, b: f64) -> T {
        let at = match &mut self.cursor {
            None => {
                let (at, _) = interval_minimum(|t| f(T::from(t)).value(), a, b);
                self.points.push(at);
                at
            }
            Some(next) => {
                *next += 1;
                self.points.get(*next - 1).copied().unwrap_or(f64::NAN)
            }
        };
        f(T::from(at))
    }

    /// The passing phase: located by `locate` the first time, recorded after.
    pub(super) fn passing(&mut self, locate: impl FnOnce() -> Option<Passing>) -> Option<Passing> {
        *self.passing.get_or_insert_with(locate)
    }
}
