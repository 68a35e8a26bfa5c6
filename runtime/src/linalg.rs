//! Small fixed-size linear algebra on the hot path.
//!
//! nalgebra's general Cholesky costs about 80 ns on a 3 x 3 mass matrix; the adjugates and
//! the unrolled `LDL^T` of [`SpdSolver`] cost a few, which is most of the difference between
//! a forward-dynamics call of 140 ns and one under 40.

use crate::Real;
use nalgebra::{SMatrix, SVector};
use std::ops::Mul;

/// `a b` for small fixed-size matrices of any scalar, summed in the order nalgebra's product
/// sums (so `f64` results are the same), without the general product's overhead per element,
/// which on jets is most of a closed-loop evaluation's cost.
#[inline]
pub fn product<T: Real, const R: usize, const K: usize, const C: usize>(a: &SMatrix<T, R, K>, b: &SMatrix<T, K, C>) -> SMatrix<T, R, C> {
    SMatrix::from_fn(|i, j| (0..K).fold(T::zero(), |sum, k| sum + a[(i, k)] * b[(k, j)]))
}

/// `a x` for a constant matrix `a` and a vector of any scalar: each entry of `x` times an
/// `f64` (on jets, half the work of a product whose constants are jets), summed as
/// [`product`] sums.
#[inline]
pub fn constant_product<T: Real, const R: usize, const K: usize>(a: &SMatrix<f64, R, K>, x: &SVector<T, K>) -> SVector<T, R> {
    SVector::from_fn(|i, _| (0..K).fold(T::zero(), |sum, k| sum + x[k] * a[(i, k)]))
}

/// `a x` for a matrix `a` of any scalar and a constant `x`, summed as [`product`] sums.
#[inline]
pub fn product_by_constant<T: Real, const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<T, R, K>,
    x: &SMatrix<f64, K, C>,
) -> SMatrix<T, R, C> {
    SMatrix::from_fn(|i, j| (0..K).fold(T::zero(), |sum, k| sum + a[(i, k)] * x[(k, j)]))
}

/// A symmetric positive definite matrix made ready to solve with, with as few divisions in
/// sequence as its size allows: `LDL^T` takes one division per pivot, each waiting for the one
/// before, and on a mass matrix that chain is most of the solve.
///
/// - Up to `3 x 3`: the adjugate and the determinant's reciprocal (one division, the
///   cofactors independent of each other). A solve multiplies by the adjugate while the
///   division is still running and scales by the reciprocal last.
/// - `4 x 4` to `6 x 6`: the same on the leading `3 x 3` block `A` and on its Schur complement
///   scaled by `det A` (`det A C - B^T adj(A) B`, no division), so that the two reciprocals
///   run side by side, one division deep.
/// - Larger: the unrolled `LDL^T` factors (no square roots).
///
/// The size alone decides which, so the factors share one layout and carry no tag: a solver of
/// the small sizes is no larger than its adjugate and reciprocal (a larger enum of the three
/// cost the three-link closed-loop law 4 % more instructions in copies).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpdSolver<const N: usize, T = f64> {
    /// Up to `3 x 3`, `adj(A)`. Blocks: `adj(A)` top left, the coupling `adj(A) B` top right
    /// and `adj(S')` (`S' = det A C - B^T adj(A) B`) bottom right. `LDL^T`: `L` below the
    /// diagonal.
    factors: [[T; N]; N],
    /// Up to `3 x 3`, `[1 / det A]`. Blocks: `[1 / det A, det A, 1 / det S']`. `LDL^T`: the
    /// pivots' reciprocals.
    scalars: [T; N],
}

/// The largest size a block's adjugate takes.
const BLOCK: usize = 3;

/// The adjugate of a symmetric block of up to `3 x 3` (its leading `size x size` used), its
/// determinant and the determinant's reciprocal.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Adjugate<T> {
    adjugate: [[T; BLOCK]; BLOCK],
    det: T,
    reciprocal: T,
}

impl<const N: usize, T: Real> SpdSolver<N, T> {
    /// Prepares `a`; `None` when a pivot `d_j` of its `LDL^T` is not positive (so `a` is not
    /// positive definite, or holds a NaN), relative to the size of `a`'s diagonal. Up to `6 x 6`
    /// the pivots are ratios of leading principal minors (Sylvester's criterion), checked
    /// without dividing.
    #[inline]
    pub fn new(a: &SMatrix<T, N, N>) -> Option<Self> {
        let tiny = f64::EPSILON * (0..N).map(|i| a[(i, i)].value().abs()).fold(0.0, f64::max);
        match N {
            1..=BLOCK => {
                let block = adjugate(|i, j| a[(i, j)], N, tiny)?;
                let mut scalars = [T::zero(); N];
                scalars[0] = block.reciprocal;
                Some(Self { factors: std::array::from_fn(|i| std::array::from_fn(|j| block.adjugate[i][j])), scalars })
            }
            4..=6 => blocks(a, tiny),
            _ => ldlt(a, tiny),
        }
    }

    /// `A^-1 b`, column by column.
    #[inline]
    pub fn solve<const C: usize>(&self, b: &SMatrix<T, N, C>) -> SMatrix<T, N, C> {
        self.solve_carrying(b)
    }

    /// `A^-1 b` for `b` of another scalar that multiplies by the factors' (with `f64` factors,
    /// jets whose derivatives the solve carries through the values' factorization). A method
    /// of its own so that [`Self::solve`], on the simulations' hot path, is not generic in `b`:
    /// that cost RABBIT's closed-loop field its inlining (about 4 % more instructions a step).
    #[inline]
    pub fn solve_carrying<S, const C: usize>(&self, b: &SMatrix<S, N, C>) -> SMatrix<S, N, C>
    where
        S: Real + Mul<T, Output = S>,
    {
        let Self { factors, scalars } = self;
        match N {
            1..=BLOCK => SMatrix::from_fn(|i, j| (0..N).fold(S::zero(), |sum, k| sum + b[(k, j)] * factors[i][k]) * scalars[0]),
            4..=6 => {
                let mut x = *b;
                let m = N - BLOCK;
                let (leading_reciprocal, det_leading, schur_reciprocal) = (scalars[0], scalars[1], scalars[2]);
                for c in 0..C {
                    // A x1 + B x2 = b1, B^T x1 + C x2 = b2: x2 = adj(S') (det A b2 - (adj(A) B)^T b1) / det S',
                    // then x1 = (adj(A) b1 - adj(A) B x2) / det A.
                    let b1: [S; BLOCK] = std::array::from_fn(|k| b[(k, c)]);
                    let y: [S; BLOCK] = std::array::from_fn(|i| (0..BLOCK).fold(S::zero(), |sum, k| sum + b1[k] * factors[i][k]));
                    let r: [S; BLOCK] = std::array::from_fn(|i| {
                        if i >= m {
                            return S::zero();
                        }
                        (0..BLOCK).fold(b[(BLOCK + i, c)] * det_leading, |sum, k| sum - b1[k] * factors[k][BLOCK + i])
                    });
                    for i in 0..m {
                        x[(BLOCK + i, c)] = (0..m).fold(S::zero(), |sum, k| sum + r[k] * factors[BLOCK + i][BLOCK + k]) * schur_reciprocal;
                    }
                    for i in 0..BLOCK {
                        x[(i, c)] = (0..m).fold(y[i], |sum, k| sum - x[(BLOCK + k, c)] * factors[i][BLOCK + k]) * leading_reciprocal;
                    }
                }
                x
            }
            _ => {
                let (l, d_inv) = (factors, scalars);
                let mut x = *b;
                for c in 0..C {
                    // L y = b, then D z = y, then L^T x = z.
                    for i in 0..N {
                        let mut s = x[(i, c)];
                        for k in 0..i {
                            s -= x[(k, c)] * l[i][k];
                        }
                        x[(i, c)] = s;
                    }
                    for i in 0..N {
                        x[(i, c)] = x[(i, c)] * d_inv[i];
                    }
                    for i in (0..N).rev() {
                        let mut s = x[(i, c)];
                        for k in i + 1..N {
                            s -= x[(k, c)] * l[k][i];
                        }
                        x[(i, c)] = s;
                    }
                }
                x
            }
        }
    }
}

/// The adjugate of the symmetric `size x size` (`size <= 3`) matrix whose entries `entry`
/// gives, `None` unless every pivot `minor_j / minor_(j-1)` exceeds `tiny`.
#[inline]
fn adjugate<T: Real>(entry: impl Fn(usize, usize) -> T, size: usize, tiny: f64) -> Option<Adjugate<T>> {
    let positive = |minor: T, previous: T| minor.value() > tiny * previous.value();
    let (zero, one) = (T::zero(), T::one());
    let a00 = entry(0, 0);
    if !positive(a00, one) {
        return None;
    }
    let done = |adjugate, det: T| Some(Adjugate { adjugate, det, reciprocal: one / det });
    if size == 1 {
        return done([[one, zero, zero], [zero; BLOCK], [zero; BLOCK]], a00);
    }
    let (a01, a11) = (entry(0, 1), entry(1, 1));
    let minor2 = a00 * a11 - a01 * a01;
    if !positive(minor2, a00) {
        return None;
    }
    if size == 2 {
        return done([[a11, -a01, zero], [-a01, a00, zero], [zero; BLOCK]], minor2);
    }
    let (a02, a12, a22) = (entry(0, 2), entry(1, 2), entry(2, 2));
    let c00 = a11 * a22 - a12 * a12;
    let c01 = a02 * a12 - a01 * a22;
    let c02 = a01 * a12 - a02 * a11;
    let c11 = a00 * a22 - a02 * a02;
    let c12 = a01 * a02 - a00 * a12;
    let det = a00 * c00 + a01 * c01 + a02 * c02;
    if !positive(det, minor2) {
        return None;
    }
    done([[c00, c01, c02], [c01, c11, c12], [c02, c12, minor2]], det)
}

/// The block factors of a `4 x 4` to `6 x 6` `a`. The pivots past the leading block are those
/// of the scaled Schur complement `S'` divided by `det A`, so its minors are checked against
/// `tiny det A`.
#[inline]
fn blocks<T: Real, const N: usize>(a: &SMatrix<T, N, N>, tiny: f64) -> Option<SpdSolver<N, T>> {
    let m = N - BLOCK;
    let leading = adjugate(|i, j| a[(i, j)], BLOCK, tiny)?;
    let mut factors = [[T::zero(); N]; N];
    for (k, row) in factors.iter_mut().take(BLOCK).enumerate() {
        row[..BLOCK].copy_from_slice(&leading.adjugate[k]);
        for i in 0..m {
            row[BLOCK + i] = (0..BLOCK).fold(T::zero(), |sum, j| sum + leading.adjugate[k][j] * a[(j, BLOCK + i)]);
        }
    }
    let scaled_schur = |i: usize, j: usize| {
        (0..BLOCK).fold(a[(BLOCK + i, BLOCK + j)] * leading.det, |sum, k| sum - a[(k, BLOCK + i)] * factors[k][BLOCK + j])
    };
    let schur = adjugate(scaled_schur, m, tiny * leading.det.value())?;
    for i in 0..m {
        factors[BLOCK + i][BLOCK..].copy_from_slice(&schur.adjugate[i][..m]);
    }
    let mut scalars = [T::zero(); N];
    scalars[..3].copy_from_slice(&[leading.reciprocal, leading.det, schur.reciprocal]);
    Some(SpdSolver { factors, scalars })
}

/// The unrolled `LDL^T` factors of `a`, `None` when a pivot is not above `tiny`.
#[inline]
fn ldlt<T: Real, const N: usize>(a: &SMatrix<T, N, N>, tiny: f64) -> Option<SpdSolver<N, T>> {
    let mut l = [[T::zero(); N]; N];
    let mut d = [T::zero(); N];
    let mut d_inv = [T::zero(); N];
    for j in 0..N {
        let mut dj = a[(j, j)];
        for k in 0..j {
            dj -= l[j][k] * l[j][k] * d[k];
        }
        if dj.value().is_nan() || dj.value() <= tiny {
            return None;
        }
        d[j] = dj;
        d_inv[j] = T::one() / dj;
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k] * d[k];
            }
            l[i][j] = s * d_inv[j];
        }
    }
    Some(SpdSolver { factors: l, scalars: d_inv })
}

/// Solves `A X = B` for symmetric positive definite `A`; `None` when `A` is not, or when the
/// solution is not finite. On jets the values are solved in `f64` (the same numbers as an `f64`
/// solve) and the derivatives from `A dX = dB - dA X` through the values' factors: a
/// factorization in `f64` and two products, where the factorization on jets carries every
/// intermediate's derivatives.
#[inline]
pub fn solve_spd<T: Real, const N: usize, const C: usize>(a: &SMatrix<T, N, N>, b: &SMatrix<T, N, C>) -> Option<SMatrix<T, N, C>> {
    if T::DIRECTIONS > 0 {
        return solve_spd_through_values(a, b);
    }
    let x = SpdSolver::new(a)?.solve(b);
    x.iter().all(|v| v.value().is_finite()).then_some(x)
}

/// [`solve_spd`] on jets, kept apart so that the `f64` solve inlines as it would alone.
fn solve_spd_through_values<T: Real, const N: usize, const C: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, C>,
) -> Option<SMatrix<T, N, C>> {
    let solver = SpdSolver::new(&a.map(|v| v.value()))?;
    let x = solver.solve(&b.map(|v| v.value()));
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    // The residual's values (about zero) are not used; its derivatives are `dB - dA X`.
    let dx = solver.solve_carrying(&(b - product_by_constant(a, &x)));
    Some(dx.zip_map(&x, |d, v| d.with_value(v)))
}

/// The inverse of a general square `a` (the decoupling matrix), `None` when it is singular or
/// not finite. Up to `4 x 4` it is the adjugate times the determinant's reciprocal: the
/// `4 x 4` one from the twelve `2 x 2` minors of its top and bottom row pairs (Laplace's
/// expansion), each used three times, about 80 multiplications where nalgebra's cofactor formula
/// takes about 200 and on RABBIT's walking step was a tenth of the time. Larger: nalgebra's LU.
#[inline]
pub fn inverse<T: Real, const N: usize>(a: &SMatrix<T, N, N>) -> Option<SMatrix<T, N, N>> {
    let m = |i: usize, j: usize| a[(i, j)];
    let (adjugate, det) = match N {
        1 => (SMatrix::from_element(T::one()), m(0, 0)),
        2 => (SMatrix::from_fn(|i, j| [[m(1, 1), -m(0, 1)], [-m(1, 0), m(0, 0)]][i][j]), m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0)),
        3 => {
            let cofactor = |i: usize, j: usize| {
                let (r0, r1, c0, c1) = ((i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3);
                m(r0, c0) * m(r1, c1) - m(r0, c1) * m(r1, c0)
            };
            let det = m(0, 0) * cofactor(0, 0) + m(0, 1) * cofactor(0, 1) + m(0, 2) * cofactor(0, 2);
            (SMatrix::from_fn(|i, j| cofactor(j, i)), det)
        }
        4 => {
            // `s[k]`: the minors of rows 0 and 1 on the column pairs `PAIRS[k]`, `c[k]` those of
            // rows 2 and 3; the determinant pairs each with its complement.
            const PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
            let minor = |r: usize, (j, k): (usize, usize)| m(r, j) * m(r + 1, k) - m(r, k) * m(r + 1, j);
            let s = PAIRS.map(|p| minor(0, p));
            let c = PAIRS.map(|p| minor(2, p));
            let det = s[0] * c[5] - s[1] * c[4] + s[2] * c[3] + s[3] * c[2] - s[4] * c[1] + s[5] * c[0];
            // Entry (i, j) is the cofactor of a(j, i), expanded along the row of j's pair that
            // remains, with the other pair's minors.
            #[rustfmt::skip]
            let adjugate = SMatrix::from_row_slice(&[
                m(1, 1) * c[5] - m(1, 2) * c[4] + m(1, 3) * c[3],
                -m(0, 1) * c[5] + m(0, 2) * c[4] - m(0, 3) * c[3],
                m(3, 1) * s[5] - m(3, 2) * s[4] + m(3, 3) * s[3],
                -m(2, 1) * s[5] + m(2, 2) * s[4] - m(2, 3) * s[3],
                -m(1, 0) * c[5] + m(1, 2) * c[2] - m(1, 3) * c[1],
                m(0, 0) * c[5] - m(0, 2) * c[2] + m(0, 3) * c[1],
                -m(3, 0) * s[5] + m(3, 2) * s[2] - m(3, 3) * s[1],
                m(2, 0) * s[5] - m(2, 2) * s[2] + m(2, 3) * s[1],
                m(1, 0) * c[4] - m(1, 1) * c[2] + m(1, 3) * c[0],
                -m(0, 0) * c[4] + m(0, 1) * c[2] - m(0, 3) * c[0],
                m(3, 0) * s[4] - m(3, 1) * s[2] + m(3, 3) * s[0],
                -m(2, 0) * s[4] + m(2, 1) * s[2] - m(2, 3) * s[0],
                -m(1, 0) * c[3] + m(1, 1) * c[1] - m(1, 2) * c[0],
                m(0, 0) * c[3] - m(0, 1) * c[1] + m(0, 2) * c[0],
                -m(3, 0) * s[3] + m(3, 1) * s[1] - m(3, 2) * s[0],
                m(2, 0) * s[3] - m(2, 1) * s[1] + m(2, 2) * s[0],
            ]);
            (adjugate, det)
        }
        _ => return a.try_inverse().filter(|inverse| inverse.iter().all(|x| x.value().is_finite())),
    };
    let value = det.value();
    if value == 0.0 || !value.is_finite() {
        return None;
    }
    Some(adjugate * (T::one() / det))
}

/// Solves `A x = b` for a general square `A` by Gaussian elimination with partial pivoting
/// (nalgebra's LU needs dimensions known to typenum, which const-generic code cannot name);
/// `None` when a pivot vanishes or the solution is not finite.
pub fn solve_general<T: Real, const N: usize>(a: &SMatrix<T, N, N>, b: &SVector<T, N>) -> Option<SVector<T, N>> {
    let (mut a, mut x) = (*a, *b);
    let scale = a.iter().map(|v| v.value().abs()).fold(0.0, f64::max);
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| a[(i, col)].value().abs().total_cmp(&a[(j, col)].value().abs()))?;
        let magnitude = a[(pivot, col)].value().abs();
        if magnitude.is_nan() || magnitude <= f64::EPSILON * scale {
            return None;
        }
        a.swap_rows(col, pivot);
        x.swap_rows(col, pivot);
        for row in col + 1..N {
            let factor = a[(row, col)] / a[(col, col)];
            for k in col..N {
                let delta = a[(col, k)] * factor;
                a[(row, k)] -= delta;
            }
            let delta = x[col] * factor;
            x[row] -= delta;
        }
    }
    for row in (0..N).rev() {
        let mut sum = x[row];
        for k in row + 1..N {
            sum -= a[(row, k)] * x[k];
        }
        x[row] = sum / a[(row, row)];
    }
    x.iter().all(|v| v.value().is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::{constant_product, solve_spd};
    use crate::scalar::{Jet, derivatives, seeded};
    use nalgebra::{SMatrix, SVector};

    fn spd<const N: usize>(seed: u64) -> SMatrix<f64, N, N> {
        let mut state = seed;
        let a = SMatrix::<f64, N, N>::from_fn(|_, _| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        a * a.transpose() + SMatrix::identity() * 0.1
    }

    fn solves<const N: usize>() {
        for seed in 0..50 {
            let a = spd::<N>(seed);
            let x = SVector::<f64, N>::from_fn(|i, _| i as f64 - 1.5);
            let solved = solve_spd(&a, &(a * x)).expect("SPD");
            assert!((solved - x).norm() < 1e-9 * (1.0 + x.norm()), "N = {N}, seed {seed}");
        }
    }

    #[test]
    fn solves_symmetric_positive_definite_systems_of_several_sizes() {
        solves::<1>();
        solves::<2>();
        solves::<3>();
        solves::<4>();
        solves::<5>();
        solves::<6>();
        solves::<7>();
        solves::<8>();
    }

    #[test]
    fn general_systems_are_solved_with_pivoting_and_singular_ones_refused() {
        // A zero leading entry needs the row swap.
        let a = SMatrix::<f64, 3, 3>::new(0.0, 2.0, 1.0, 1.0, -1.0, 0.5, 3.0, 0.2, -2.0);
        let x = SVector::<f64, 3>::new(0.3, -1.2, 2.5);
        let solved = super::solve_general(&a, &(a * x)).expect("regular");
        assert!((solved - x).norm() < 1e-14);
        let singular = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 4.0);
        assert!(super::solve_general(&singular, &SVector::<f64, 2>::new(1.0, 0.0)).is_none());
    }

    /// A seeded general (non-symmetric) matrix, diagonally weighted so that it is regular.
    fn general<const N: usize>(seed: u64) -> SMatrix<f64, N, N> {
        let mut state = seed.wrapping_add(17);
        SMatrix::from_fn(|i, j| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5 + if i == j { 0.8 } else { 0.0 }
        })
    }

    fn inverts<const N: usize>() {
        for seed in 0..50 {
            let a = general::<N>(seed);
            let inverse = super::inverse(&a).expect("regular");
            let lu = nalgebra::DMatrix::from_column_slice(N, N, a.as_slice()).lu().try_inverse().expect("regular");
            let scale = lu.amax();
            assert!(
                (nalgebra::DMatrix::from_column_slice(N, N, inverse.as_slice()) - &lu).amax() < 1e-13 * scale,
                "N = {N}, seed {seed}: against LU"
            );
            assert!((a * inverse - SMatrix::<f64, N, N>::identity()).amax() < 1e-13 * scale * a.amax(), "N = {N}, seed {seed}");
            // A zero row makes every expansion exactly zero; a NaN makes it not finite.
            for bad in [0.0, f64::NAN] {
                let mut singular = a;
                singular.row_mut(seed as usize % N).fill(bad);
                assert!(super::inverse(&singular).is_none(), "N = {N}, seed {seed}: row of {bad} accepted");
            }
        }
        // On jets: d(A^-1) = -A^-1 dA A^-1.
        let (a, da) = (general::<N>(3), general::<N>(4));
        let jets = SMatrix::<Jet<1>, N, N>::from_fn(|i, j| Jet::new(a[(i, j)], [da[(i, j)]]));
        let inverse = super::inverse(&jets).expect("regular");
        let plain = super::inverse(&a).expect("regular");
        let expected = -plain * da * plain;
        assert!((inverse.map(|x| x.eps[0]) - expected).amax() < 1e-12 * expected.amax(), "N = {N}: derivative");
        assert!((inverse.map(|x| x.re) - plain).amax() == 0.0, "N = {N}: the values are the f64 inverse");
    }

    #[test]
    fn general_inverses_equal_lu_s_and_singular_ones_are_refused() {
        inverts::<1>();
        inverts::<2>();
        inverts::<3>();
        inverts::<4>();
        inverts::<5>();
        inverts::<6>();
    }

    #[test]
    fn a_constant_product_equals_nalgebra_s_bit_for_bit_and_carries_the_derivatives() {
        let a = spd::<3>(7).fixed_view::<2, 3>(0, 0).into_owned();
        let x = SVector::<f64, 3>::new(0.3, -1.7, 2.9);
        assert_eq!(constant_product(&a, &x), a * x);
        let jets = SVector::<Jet<3>, 3>::from_fn(|i, _| seeded(x[i], Some(i)));
        let product = constant_product(&a, &jets);
        for i in 0..2 {
            assert_eq!(product[i].re, (a * x)[i]);
            assert_eq!(derivatives(&product[i]), a.row(i).transpose());
        }
    }

    /// The jets' solve (values in `f64`, derivatives through the values' factors) against the
    /// factorization carried out on jets, and against differences of `f64` solves.
    fn jets_solve<const N: usize>() {
        for seed in 0..20 {
            let (a, da) = (spd::<N>(seed), spd::<N>(seed + 100));
            let b = SMatrix::<f64, N, 2>::from_fn(|i, j| (i as f64 - 1.5) * (j as f64 + 0.5));
            let db = SMatrix::<f64, N, 2>::from_fn(|i, j| 0.3 * i as f64 - j as f64);
            // Direction 0 moves A by dA, direction 1 moves B by dB.
            let a_jets = SMatrix::<Jet<2>, N, N>::from_fn(|i, j| Jet::new(a[(i, j)], [da[(i, j)], 0.0]));
            let b_jets = SMatrix::<Jet<2>, N, 2>::from_fn(|i, j| Jet::new(b[(i, j)], [0.0, db[(i, j)]]));
            let implicit = solve_spd(&a_jets, &b_jets).expect("SPD");
            let on_jets = super::SpdSolver::new(&a_jets).expect("SPD").solve(&b_jets);
            let plain = solve_spd(&a, &b).expect("SPD");
            let h = 1e-6;
            let along = |k: usize| {
                let moved = |t: f64| solve_spd(&(a + da * (t * (1 - k) as f64)), &(b + db * (t * k as f64))).expect("SPD");
                (moved(h) - moved(-h)) / (2.0 * h)
            };
            for k in 0..2 {
                let exact = implicit.map(|x| x.eps[k]);
                let scale = 1.0 + exact.amax();
                assert!((exact - on_jets.map(|x| x.eps[k])).amax() < 1e-12 * scale, "N = {N}, seed {seed}, direction {k}");
                assert!((exact - along(k)).amax() < 1e-6 * scale, "N = {N}, seed {seed}, direction {k}: differences");
            }
            assert_eq!(implicit.map(|x| x.re), plain, "N = {N}, seed {seed}: the values are the f64 solve's");
        }
    }

    #[test]
    fn jets_solve_through_the_values_factors_with_the_derivatives_of_the_solution() {
        jets_solve::<2>();
        jets_solve::<3>();
        jets_solve::<5>();
        jets_solve::<7>();
    }

    #[test]
    fn refuses_indefinite_and_nan_matrices() {
        let b = SVector::<f64, 2>::new(1.0, 1.0);
        assert!(solve_spd(&SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0), &b).is_none());
        assert!(solve_spd(&SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, f64::NAN), &b).is_none());
        assert!(solve_spd(&SMatrix::<f64, 2, 2>::zeros(), &b).is_none());
        // A positive diagonal and positive leading 2 x 2 minor, but a negative determinant: the
        // last pivot is what refuses it.
        let indefinite = SMatrix::<f64, 3, 3>::new(2.0, 1.0, 1.9, 1.0, 2.0, 1.9, 1.9, 1.9, 2.0);
        assert!(indefinite.determinant() < 0.0);
        assert!(solve_spd(&indefinite, &SVector::<f64, 3>::new(1.0, 0.0, 0.0)).is_none());
        // A NaN anywhere is refused too, not only on the diagonal.
        let mut nan = SMatrix::<f64, 3, 3>::identity();
        nan[(1, 2)] = f64::NAN;
        nan[(2, 1)] = f64::NAN;
        assert!(solve_spd(&nan, &SVector::<f64, 3>::new(1.0, 0.0, 0.0)).is_none());
    }

    /// `L diag(d) L^T` with a unit lower-triangular `L`: its `LDL^T` pivots are `d`.
    fn with_pivots<const N: usize>(pivots: [f64; N], seed: u64) -> SMatrix<f64, N, N> {
        let mixing = spd::<N>(seed);
        let l = SMatrix::<f64, N, N>::from_fn(|i, j| match i.cmp(&j) {
            std::cmp::Ordering::Greater => mixing[(i, j)],
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Less => 0.0,
        });
        l * SMatrix::from_diagonal(&SVector::from(pivots)) * l.transpose()
    }

    fn refuses_each_pivot<const N: usize>() {
        let b = SVector::<f64, N>::from_element(1.0);
        for seed in 0..10 {
            let positive = with_pivots([1.0; N], seed);
            let x = solve_spd(&positive, &b).expect("positive pivots");
            assert!((positive * x - b).amax() < 1e-10 * positive.amax() * (1.0 + x.amax()), "N = {N}, seed {seed}");
            for bad in 0..N {
                for value in [-0.5, -1e-6, f64::NAN] {
                    let mut pivots = [1.0; N];
                    pivots[bad] = value;
                    let a = with_pivots(pivots, seed);
                    assert!(solve_spd(&a, &b).is_none(), "N = {N}, seed {seed}: pivot {bad} = {value} accepted");
                }
            }
        }
    }

    #[test]
    fn every_pivot_of_every_size_is_checked_in_blocks_and_in_ldlt() {
        refuses_each_pivot::<2>();
        refuses_each_pivot::<3>();
        refuses_each_pivot::<4>();
        refuses_each_pivot::<5>();
        refuses_each_pivot::<6>();
        refuses_each_pivot::<7>();
    }

    #[test]
    fn a_late_pivot_refuses_what_the_leading_block_cannot_see() {
        // Five by five: the leading 3 x 3 is positive definite, the whole is not (its last
        // pivot is negative), and a NaN below the diagonal, far from it, is refused too.
        let b = SVector::<f64, 5>::from_element(1.0);
        let mut indefinite = SMatrix::<f64, 5, 5>::identity() * 2.0;
        indefinite[(0, 4)] = 1.9;
        indefinite[(4, 0)] = 1.9;
        indefinite[(3, 4)] = 1.0;
        indefinite[(4, 3)] = 1.0;
        assert!(indefinite.fixed_view::<3, 3>(0, 0).cholesky().is_some() && indefinite.cholesky().is_none());
        assert!(solve_spd(&indefinite, &b).is_none());
        let mut nan = SMatrix::<f64, 5, 5>::identity();
        nan[(4, 1)] = f64::NAN;
        nan[(1, 4)] = f64::NAN;
        assert!(solve_spd(&nan, &b).is_none());
    }
}
