//! `f(0), f(1), ..., f(n - 1)` shared among the machine's cores: the columns of a
//! finite-difference Jacobian and the jet passes of a gait design's derivatives are independent.

/// The values of `f` at `0..n`, in order, computed on up to `available_parallelism` threads
/// (each takes every k-th index, so the result does not depend on the thread count).
pub fn map_indices<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let workers = std::thread::available_parallelism().map_or(1, usize::from).clamp(1, n.max(1));
    if workers == 1 {
        return (0..n).map(f).collect();
    }
    let f = &f;
    let mut all: Vec<(usize, T)> = std::thread::scope(|scope| {
        let handles: Vec<_> =
            (0..workers).map(|w| scope.spawn(move || (w..n).step_by(workers).map(|j| (j, f(j))).collect::<Vec<_>>())).collect();
        // A worker only panics if `f` does; pass the panic on rather than lose values.
        handles.into_iter().flat_map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))).collect()
    });
    all.sort_by_key(|(j, _)| *j);
    all.into_iter().map(|(_, v)| v).collect()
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
