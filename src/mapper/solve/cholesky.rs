//! A small dense symmetric positive-definite solve (Cholesky), on reused buffers: the inner step
//! of every Gauss–Newton iteration.

/// Solves `a · x = b` for the symmetric positive-definite `n × n` row-major `a`, overwriting `a`
/// with its Cholesky factor and `b` with `x`. Returns false when `a` is not positive definite.
///
/// Only the lower triangle is read. Inner loops are slice dot products (no per-element index
/// checks), which halved the solve's share of a frame.
pub fn solve_in_place(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    let a = &mut a[..n * n];
    let b = &mut b[..n];
    for j in 0..n {
        let row_j = &mut a[j * n..(j + 1) * n];
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        row_j[j] = d;
        let (head, tail) = a.split_at_mut((j + 1) * n);
        let row_j = &head[j * n..j * n + j];
        for row_i in tail.chunks_exact_mut(n) {
            row_i[j] = (row_i[j] - dot(&row_i[..j], row_j)) / d;
        }
    }
    for i in 0..n {
        let row = &a[i * n..i * n + i + 1];
        b[i] = (b[i] - dot(&row[..i], &b[..i])) / row[i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

/// `Σ x_k y_k` over the common length, in index order.
fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).fold(0.0, |s, (p, q)| s + p * q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system_and_rejects_an_indefinite_one() {
        let mut a = vec![4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3).map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum()).collect();
        assert!(solve_in_place(&mut a, &mut b, 3));
        for (got, want) in b.iter().zip(x) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        let mut bad = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!solve_in_place(&mut bad, &mut [1.0, 1.0], 2));
    }
}
