//! Row-wise work on the QP's column-major matrices, done over their contiguous columns:
//! nalgebra's element iterators and strided row views cost several times the arithmetic at
//! the subproblems' sizes (hundreds of rows, a dozen or two columns).

use nalgebra::{DMatrix, DVector};

/// Each row's largest magnitude.
pub(super) fn row_maxima(matrix: &DMatrix<f64>) -> Vec<f64> {
    let mut largest = vec![0.0_f64; matrix.nrows()];
    for column in columns(matrix) {
        for (l, &v) in largest.iter_mut().zip(column) {
            *l = l.max(v.abs());
        }
    }
    largest
}

/// Each row's sum of magnitudes.
pub(super) fn row_sums_of_magnitudes(matrix: &DMatrix<f64>) -> Vec<f64> {
    let mut sums = vec![0.0_f64; matrix.nrows()];
    for column in columns(matrix) {
        for (s, &v) in sums.iter_mut().zip(column) {
            *s += v.abs();
        }
    }
    sums
}

/// `update(entry, factors[i])` for every entry of row `i`, in place.
pub(super) fn update_rows(matrix: &mut DMatrix<f64>, factors: &[f64], update: impl Fn(&mut f64, f64)) {
    let rows = matrix.nrows();
    if rows == 0 {
        return;
    }
    for column in matrix.as_mut_slice().chunks_exact_mut(rows) {
        for (v, &f) in column.iter_mut().zip(factors) {
            update(v, f);
        }
    }
}

/// `N x - b`.
pub(super) fn residual(normals: &DMatrix<f64>, x: &DVector<f64>, bounds: &DVector<f64>) -> DVector<f64> {
    accumulated(-bounds, normals, x)
}

/// `A x`.
pub(super) fn product(matrix: &DMatrix<f64>, x: &DVector<f64>) -> DVector<f64> {
    accumulated(DVector::zeros(matrix.nrows()), matrix, x)
}

/// `start + A x`, four columns at a time (each entry's sum still taken column by column, in
/// order, so the rounding is a plain loop's; a quarter of the loads and stores of `start`).
fn accumulated(mut start: DVector<f64>, matrix: &DMatrix<f64>, x: &DVector<f64>) -> DVector<f64> {
    let rows = matrix.nrows();
    if rows == 0 {
        return start;
    }
    let s = start.as_mut_slice();
    let mut blocks = matrix.as_slice().chunks_exact(4 * rows).zip(x.as_slice().chunks_exact(4));
    for (block, xs) in blocks.by_ref() {
        let (c0, rest) = block.split_at(rows);
        let (c1, rest) = rest.split_at(rows);
        let (c2, c3) = rest.split_at(rows);
        for i in 0..rows {
            s[i] = s[i] + c0[i] * xs[0] + c1[i] * xs[1] + c2[i] * xs[2] + c3[i] * xs[3];
        }
    }
    let done = 4 * (matrix.ncols() / 4);
    for (column, &xj) in columns(matrix).skip(done).zip(&x.as_slice()[done..]) {
        for (s, &v) in s.iter_mut().zip(column) {
            *s += v * xj;
        }
    }
    start
}

/// Row `i` times `factors[i]`, for every row.
pub(super) fn scaled_rows(matrix: &DMatrix<f64>, factors: &[f64]) -> DMatrix<f64> {
    let entries = columns(matrix).flat_map(|column| column.iter().zip(factors).map(|(v, f)| v * f));
    DMatrix::from_iterator(matrix.nrows(), matrix.ncols(), entries)
}

fn columns(matrix: &DMatrix<f64>) -> impl Iterator<Item = &[f64]> {
    matrix.as_slice().chunks_exact(matrix.nrows().max(1)).take(if matrix.nrows() == 0 { 0 } else { matrix.ncols() })
}

#[cfg(test)]
mod tests {
    use nalgebra::{dmatrix, dvector};

    #[test]
    fn row_operations_agree_with_nalgebra() {
        let a = dmatrix![1.0, -4.0, 2.0; -0.5, 0.25, 3.0; 0.0, 0.0, -7.0; 2.0, 1.0, 1.0];
        let x = dvector![0.3, -1.1, 2.0];
        let b = dvector![0.5, -1.0, 2.0, 0.0];
        assert_eq!(super::row_maxima(&a), (0..4).map(|i| a.row(i).amax()).collect::<Vec<_>>());
        assert_eq!(super::row_sums_of_magnitudes(&a), (0..4).map(|i| a.row(i).abs().sum()).collect::<Vec<_>>());
        assert!((super::residual(&a, &x, &b) - (&a * &x - &b)).amax() < 1e-15);
        assert!((super::product(&a, &x) - &a * &x).amax() < 1e-15);
        // Past a block of four columns, and in the plain loop's order of summation exactly.
        let wide = nalgebra::DMatrix::from_fn(5, 6, |i, j| ((i * 7 + j * 3) % 11) as f64 / 3.0 - 1.4);
        let y = nalgebra::DVector::from_fn(6, |j, _| 0.7 - j as f64 / 9.0);
        let in_order = nalgebra::DVector::from_fn(5, |i, _| (0..6).fold(0.0, |s, j| s + wide[(i, j)] * y[j]));
        assert_eq!(super::product(&wide, &y), in_order);
        assert_eq!(
            super::scaled_rows(&a, &[2.0, -1.0, 0.5, 0.0]),
            dmatrix![2.0, -8.0, 4.0; 0.5, -0.25, -3.0; 0.0, 0.0, -3.5; 0.0, 0.0, 0.0]
        );
        let mut scaled = a.clone();
        super::update_rows(&mut scaled, &[2.0, -1.0, 0.5, 0.0], |v, f| *v *= f);
        assert_eq!(scaled, dmatrix![2.0, -8.0, 4.0; 0.5, -0.25, -3.0; 0.0, 0.0, -3.5; 0.0, 0.0, 0.0]);
        let empty = nalgebra::DMatrix::<f64>::zeros(0, 3);
        assert!(super::row_maxima(&empty).is_empty() && super::residual(&empty, &x, &dvector![]).is_empty());
    }
}
