//! Small fixed-cost dense linear algebra on the leading `n x n` block of fixed-capacity
//! matrices: Cholesky solves and symmetric eigendecomposition by a fixed number of cyclic
//! Jacobi sweeps (no data-dependent iteration counts, no allocation, no panics).

use nalgebra::{ComplexField, SMatrix, SVector};

/// Number of cyclic Jacobi sweeps: quadratic convergence makes 12 sweeps exact to
/// machine precision for the sizes used here (n <= 64).
pub const JACOBI_SWEEPS: usize = 12;

/// Symmetric eigendecomposition `A = V diag(w) V^T` of the leading `n x n` block of `a`.
/// `a` is overwritten (its diagonal holds the eigenvalues); returns `(w, V)`.
pub fn symmetric_eigen<const N: usize>(
    a: &mut SMatrix<f64, N, N>,
    n: usize,
) -> (SVector<f64, N>, SMatrix<f64, N, N>) {
    let mut v = SMatrix::<f64, N, N>::zeros();
    for i in 0..n {
        v[(i, i)] = 1.0;
    }
    for _ in 0..JACOBI_SWEEPS {
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let app = a[(p, p)];
                let aqq = a[(q, q)];
                // Rotation angle that zeroes a_pq (Golub and Van Loan, Alg. 8.4.1).
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + ComplexField::sqrt(theta * theta + 1.0));
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / ComplexField::sqrt(t * t + 1.0);
                let s = t * c;
                for k in 0..n {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let vkp = v[(k, p)];
                    let vkq = v[(k, q)];
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut w = SVector::<f64, N>::zeros();
    for i in 0..n {
        w[i] = a[(i, i)];
    }
    (w, v)
}

/// In-place Cholesky factorisation `A = L L^T` of the leading `n x n` block (lower triangle
/// written). Returns `false` if the block is not positive definite.
pub fn cholesky<const N: usize>(a: &mut SMatrix<f64, N, N>, n: usize) -> bool {
    cholesky_above(a, n, 0.0).is_ok()
}

/// [`cholesky`] that also refuses a pivot `L_jj^2` of at most `floor` (a matrix singular up
/// to rounding), returning the first such `j`.
pub fn cholesky_above<const N: usize>(
    a: &mut SMatrix<f64, N, N>,
    n: usize,
    floor: f64,
) -> Result<(), usize> {
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > floor) {
            return Err(j);
        }
        let d = ComplexField::sqrt(d);
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves `L L^T x = b` in place with the factor from [`cholesky`].
pub fn cholesky_solve<const N: usize>(l: &SMatrix<f64, N, N>, n: usize, b: &mut SVector<f64, N>) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let mut a = SMatrix::<f64, 4, 4>::new(
            4.0, 1.0, 2.0, 0.5, 1.0, 3.0, 0.0, 1.0, 2.0, 0.0, 5.0, 2.0, 0.5, 1.0, 2.0, 6.0,
        );
        let a0 = a;
        let (w, v) = symmetric_eigen(&mut a, 4);
        let back = v * SMatrix::<f64, 4, 4>::from_diagonal(&w) * v.transpose();
        assert!((back - a0).abs().max() < 1e-12);
        assert!(
            (v.transpose() * v - SMatrix::<f64, 4, 4>::identity())
                .abs()
                .max()
                < 1e-12
        );
    }

    #[test]
    fn cholesky_solves() {
        let a = SMatrix::<f64, 3, 3>::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let mut l = a;
        assert!(cholesky(&mut l, 3));
        let mut x = SVector::<f64, 3>::new(1.0, 2.0, 3.0);
        cholesky_solve(&l, 3, &mut x);
        assert!((a * x - SVector::<f64, 3>::new(1.0, 2.0, 3.0)).abs().max() < 1e-12);
        let mut bad = SMatrix::<f64, 3, 3>::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(!cholesky(&mut bad, 3));
    }
}
