//! `f(0), f(1), ..., f(n - 1)` shared among the machine's cores: the columns of a
//! finite-difference Jacobian, the jet passes of a gait design's derivatives, the cells of a
//! basin are independent.
//!
//! On rayon's pool, whose threads live as long as the process: a gait design asks for its two
//! jet passes some forty times, and starting threads for each (with `available_parallelism`
//! reading the cgroup files every time) took a sixth of the design's time. Nested calls (a
//! basin's cells, each walking) share the one pool instead of multiplying threads.

use rayon::prelude::*;

/// The values of `f` at `0..n`, in order (the result does not depend on the thread count).
pub fn map_indices<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    (0..n).into_par_iter().map(&f).collect()
}

/// How many threads [`map_indices`] shares its work among (the cores, unless
/// `RAYON_NUM_THREADS` says otherwise).
pub fn threads() -> usize {
    rayon::current_num_threads()
}

#[cfg(test)]
mod tests {
    #[test]
    fn values_come_back_in_index_order() {
        let squares = super::map_indices(37, |j| j * j);
        assert_eq!(squares, (0..37).map(|j| j * j).collect::<Vec<_>>());
        assert!(super::map_indices(0, |j| j).is_empty());
    }
}
