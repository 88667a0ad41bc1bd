//! Dense Cholesky factorization of the small symmetric positive definite system of eq. (10),
//! in place on a row-major buffer sized once from the model. Only the lower triangle is read
//! and written.

/// Factors `a = L Lᵀ` in place (lower triangle). Returns the failing pivot on a matrix that
/// is not positive definite (or holds a non-finite number).
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> Result<(), usize> {
    for j in 0..n {
        let (upto_j, below) = a.split_at_mut((j + 1) * n);
        let row_j = &mut upto_j[j * n..];
        let mut d = row_j[j];
        for x in &row_j[..j] {
            d -= x * x;
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        row_j[j] = d;
        let inv = 1.0 / d;
        let row_j: &[f64] = &row_j[..j];
        for row_i in below.chunks_exact_mut(n) {
            let mut s = row_i[j];
            for (x, y) in row_i[..j].iter().zip(row_j) {
                s -= x * y;
            }
            row_i[j] = s * inv;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place, with `l` from [`cholesky_in_place`]. Both sweeps run
/// along the rows of `L`, which are contiguous.
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for (i, row) in l.chunks_exact(n).enumerate().take(n) {
        let (done, rest) = b.split_at_mut(i);
        let s: f64 = row[..i].iter().zip(done.iter()).map(|(x, y)| x * y).sum();
        rest[0] = (rest[0] - s) / row[i];
    }
    for (i, row) in l.chunks_exact(n).enumerate().take(n).rev() {
        let (before, rest) = b.split_at_mut(i);
        let xi = rest[0] / row[i];
        rest[0] = xi;
        for (bk, lik) in before.iter_mut().zip(&row[..i]) {
            *bk -= lik * xi;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_spd_system() {
        let n = 4;
        let m = [
            4.0, 1.0, 0.5, 0.2, 1.0, 3.0, 0.3, 0.1, 0.5, 0.3, 2.0, 0.4, 0.2, 0.1, 0.4, 1.5,
        ];
        let x_ref = [1.0, -2.0, 0.5, 3.0];
        let mut b = [0.0; 4];
        for i in 0..n {
            for k in 0..n {
                b[i] += m[i * n + k] * x_ref[k];
            }
        }
        let mut l = m;
        cholesky_in_place(&mut l, n).unwrap();
        cholesky_solve(&l, n, &mut b);
        for i in 0..n {
            assert!((b[i] - x_ref[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_an_indefinite_matrix() {
        let mut m = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_in_place(&mut m, 2), Err(1));
    }
}
