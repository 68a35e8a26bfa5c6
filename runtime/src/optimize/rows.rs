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

/// `start + A x`, column by column.
fn accumulated(mut start: DVector<f64>, matrix: &DMatrix<f64>, x: &DVector<f64>) -> DVector<f64> {
    for (column, &xj) in columns(matrix).zip(x.as_slice()) {
        for (s, &v) in start.as_mut_slice().iter_mut().zip(column) {
            *s += v * xj;
        }
    }
    start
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
        let mut scaled = a.clone();
        super::update_rows(&mut scaled, &[2.0, -1.0, 0.5, 0.0], |v, f| *v *= f);
        assert_eq!(scaled, dmatrix![2.0, -8.0, 4.0; 0.5, -0.25, -3.0; 0.0, 0.0, -3.5; 0.0, 0.0, 0.0]);
        let empty = nalgebra::DMatrix::<f64>::zeros(0, 3);
        assert!(super::row_maxima(&empty).is_empty() && super::residual(&empty, &x, &dvector![]).is_empty());
    }
}
