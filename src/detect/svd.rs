//! The low-rank split of a detector filter into separable (row, column) pairs, as dlib's
//! `scan_fhog_pyramid::build_fhog_filterbank` makes it: a singular value decomposition
//! (Golub–Reinsch, the algorithm of dlib's `svd4`, with the same operation order so the float
//! filters come out bit-identical), then `√σ`-scaled singular vector pairs for every singular
//! value above `max(1e-4, 0.001·σ_max)`.

/// A dense row-major matrix of `f64`.
#[derive(Clone)]
pub(crate) struct Mat {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Mat {
    pub(crate) fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }

    fn at(&self, r: usize, c: usize) -> f64 {
        self.data[r * self.cols + c]
    }

    fn at_mut(&mut self, r: usize, c: usize) -> &mut f64 {
        &mut self.data[r * self.cols + c]
    }

    fn transposed(&self) -> Self {
        let mut t = Self::zeros(self.cols, self.rows);
        for r in 0..self.rows {
            for c in 0..self.cols {
                *t.at_mut(c, r) = self.at(r, c);
            }
        }
        t
    }

    /// Column `c`, as a vector.
    fn column(&self, c: usize) -> Vec<f64> {
        (0..self.rows).map(|r| self.at(r, c)).collect()
    }

    /// Applies the plane rotation `(a, b) ← (a·c + b·s, b·c − a·s)` to columns `i` and `j`.
    fn rotate_columns(&mut self, i: usize, j: usize, c: f64, s: f64) {
        for r in 0..self.rows {
            let (a, b) = (self.at(r, i), self.at(r, j));
            *self.at_mut(r, i) = a * c + b * s;
            *self.at_mut(r, j) = -a * s + b * c;
        }
    }
}

/// `a = u · diag(q) · vᵀ` for an `m × n` matrix with `m ≥ n`: `u` is `m × n` (or `m × m` with
/// `full_u`), `q` the `n` singular values (unsorted), `v` is `n × n`.
struct Svd {
    u: Mat,
    q: Vec<f64>,
    v: Mat,
}

/// Golub and Reinsch's SVD (Handbook for Automatic Computation, vol. II), in the operation
/// order of dlib's `svd4`: Householder bidiagonalisation, accumulation of the right and left
/// transformations, then implicit-shift QR on the bidiagonal form.
fn golub_reinsch(a: &Mat, full_u: bool) -> Svd {
    let (m, n) = (a.rows, a.cols);
    let mut u = Mat::zeros(m, if full_u { m } else { n });
    for r in 0..m {
        u.data[r * u.cols..][..n].copy_from_slice(&a.data[r * n..][..n]);
    }
    let mut q = vec![0.0; n];
    let mut e = vec![0.0; n];
    let mut v = Mat::zeros(n, n);
    let (g, norm) = bidiagonalise(&mut u, &mut q, &mut e);
    accumulate_right(&u, &e, g, &mut v);
    accumulate_left(&mut u, &q, n);
    diagonalise(&mut u, &mut q, &mut e, &mut v, f64::EPSILON * norm);
    Svd { u, q, v }
}

/// The sign convention of the Householder steps: `−sign(f)·√s`.
fn householder_g(f: f64, s: f64) -> f64 {
    if f < 0.0 {
        s.sqrt()
    } else {
        -s.sqrt()
    }
}

/// Householder reduction to bidiagonal form, in place in `u`'s first `n` columns. Returns the
/// last `g` (the accumulation step starts from it) and the largest `|q_i| + |e_i|`.
fn bidiagonalise(u: &mut Mat, q: &mut [f64], e: &mut [f64]) -> (f64, f64) {
    let (m, n) = (u.rows, q.len());
    let tol = f64::MIN_POSITIVE / f64::EPSILON;
    let (mut g, mut x) = (0.0f64, 0.0f64);
    for i in 0..n {
        e[i] = g;
        let l = i + 1;
        let mut s = 0.0;
        for j in i..m {
            s += u.at(j, i) * u.at(j, i);
        }
        if s < tol {
            g = 0.0;
        } else {
            let f = u.at(i, i);
            g = householder_g(f, s);
            let h = f * g - s;
            *u.at_mut(i, i) = f - g;
            for j in l..n {
                let mut s = 0.0;
                for k in i..m {
                    s += u.at(k, i) * u.at(k, j);
                }
                let f = s / h;
                for k in i..m {
                    *u.at_mut(k, j) += f * u.at(k, i);
                }
            }
        }
        q[i] = g;
        let mut s = 0.0;
        for j in l..n {
            s += u.at(i, j) * u.at(i, j);
        }
        if s < tol {
            g = 0.0;
        } else {
            let f = u.at(i, i + 1);
            g = householder_g(f, s);
            let h = f * g - s;
            *u.at_mut(i, i + 1) = f - g;
            for (j, ej) in e.iter_mut().enumerate().skip(l) {
                *ej = u.at(i, j) / h;
            }
            for j in l..m {
                let mut s = 0.0;
                for k in l..n {
                    s += u.at(j, k) * u.at(i, k);
                }
                for (k, &ek) in e.iter().enumerate().skip(l) {
                    *u.at_mut(j, k) += s * ek;
                }
            }
        }
        let y = q[i].abs() + e[i].abs();
        if y > x {
            x = y;
        }
    }
    (g, x)
}

/// Builds `v` from the right-hand Householder vectors left in `u`'s rows.
fn accumulate_right(u: &Mat, e: &[f64], mut g: f64, v: &mut Mat) {
    let n = v.rows;
    let mut l = n;
    for i in (0..n).rev() {
        if g != 0.0 {
            let h = u.at(i, i + 1) * g;
            for j in l..n {
                *v.at_mut(j, i) = u.at(i, j) / h;
            }
            for j in l..n {
                let mut s = 0.0;
                for k in l..n {
                    s += u.at(i, k) * v.at(k, j);
                }
                for k in l..n {
                    *v.at_mut(k, j) += s * v.at(k, i);
                }
            }
        }
        for j in l..n {
            *v.at_mut(i, j) = 0.0;
            *v.at_mut(j, i) = 0.0;
        }
        *v.at_mut(i, i) = 1.0;
        g = e[i];
        l = i;
    }
}

/// Turns `u` from the left-hand Householder vectors into the left singular basis.
fn accumulate_left(u: &mut Mat, q: &[f64], n: usize) {
    let (m, ucols) = (u.rows, u.cols);
    for i in n..m {
        for j in n..ucols {
            *u.at_mut(i, j) = 0.0;
        }
        if i < ucols {
            *u.at_mut(i, i) = 1.0;
        }
    }
    for i in (0..n).rev() {
        let l = i + 1;
        let g = q[i];
        for j in l..ucols {
            *u.at_mut(i, j) = 0.0;
        }
        if g != 0.0 {
            let h = u.at(i, i) * g;
            for j in l..ucols {
                let mut s = 0.0;
                for k in l..m {
                    s += u.at(k, i) * u.at(k, j);
                }
                let f = s / h;
                for k in i..m {
                    *u.at_mut(k, j) += f * u.at(k, i);
                }
            }
            for j in i..m {
                *u.at_mut(j, i) /= g;
            }
        } else {
            for j in i..m {
                *u.at_mut(j, i) = 0.0;
            }
        }
        *u.at_mut(i, i) += 1.0;
    }
}

/// Implicit-shift QR iterations on the bidiagonal `(q, e)` until every superdiagonal element
/// is below `eps`, at most 300 sweeps per singular value (then dlib gives up, and so do we).
fn diagonalise(u: &mut Mat, q: &mut [f64], e: &mut [f64], v: &mut Mat, eps: f64) {
    let n = q.len();
    for k in (0..n).rev() {
        let mut iterations = 0;
        loop {
            let l = split_point(q, e, k, eps);
            if let Split::Cancel(l) = l {
                cancel(u, q, e, l, k, eps);
            }
            let l = match l {
                Split::Converged(l) | Split::Cancel(l) => l,
            };
            let z = q[k];
            if l == k {
                if z < 0.0 {
                    q[k] = -z;
                    for j in 0..n {
                        *v.at_mut(j, k) = -v.at(j, k);
                    }
                }
                break;
            }
            iterations += 1;
            if iterations > 300 {
                return;
            }
            qr_sweep(u, q, e, v, l, k);
        }
    }
}

/// Where the bidiagonal splits above row `k`: at `l` with a negligible `e_l` (or `l = 0`), or
/// at a negligible `q_{l−1}`, whose `e_l` must first be cancelled.
enum Split {
    Converged(usize),
    Cancel(usize),
}

fn split_point(q: &[f64], e: &[f64], k: usize, eps: f64) -> Split {
    let mut l = k;
    loop {
        if e[l].abs() <= eps || l == 0 {
            return Split::Converged(l);
        }
        if q[l - 1].abs() <= eps {
            return Split::Cancel(l);
        }
        l -= 1;
    }
}

/// Givens rotations that zero `e_l` when `q_{l−1}` is negligible.
fn cancel(u: &mut Mat, q: &mut [f64], e: &mut [f64], l: usize, k: usize, eps: f64) {
    let (mut c, mut s) = (0.0f64, 1.0f64);
    for i in l..=k {
        let f = s * e[i];
        e[i] *= c;
        if f.abs() <= eps {
            return;
        }
        let g = q[i];
        let h = (f * f + g * g).sqrt();
        q[i] = h;
        c = g / h;
        s = -f / h;
        u.rotate_columns(l - 1, i, c, s);
    }
}

/// One QR step with the shift from the bottom 2×2 minor of rows `l..=k`.
fn qr_sweep(u: &mut Mat, q: &mut [f64], e: &mut [f64], v: &mut Mat, l: usize, k: usize) {
    let mut x = q[l];
    let y = q[k - 1];
    let g = e[k - 1];
    let h = e[k];
    let z = q[k];
    let mut f = ((y - z) * (y + z) + (g - h) * (g + h)) / (2.0 * h * y);
    let g = (f * f + 1.0).sqrt();
    f = ((x - z) * (x + z) + h * (y / (if f < 0.0 { f - g } else { f + g }) - h)) / x;
    let (mut c, mut s) = (1.0f64, 1.0f64);
    for i in l + 1..=k {
        let mut g = e[i];
        let mut y = q[i];
        let mut h = s * g;
        g *= c;
        let mut z = (f * f + h * h).sqrt();
        e[i - 1] = z;
        c = f / z;
        s = h / z;
        f = x * c + g * s;
        g = -x * s + g * c;
        h = y * s;
        y *= c;
        v.rotate_columns(i - 1, i, c, s);
        z = (f * f + h * h).sqrt();
        q[i - 1] = z;
        if z != 0.0 {
            c = f / z;
            s = h / z;
        }
        f = c * g + s * y;
        x = -s * g + c * y;
        u.rotate_columns(i - 1, i, c, s);
    }
    e[l] = 0.0;
    e[k] = f;
    q[k] = x;
}

/// A separable approximation term: `filter(r, c) ≈ Σ column[r] · row[c]`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SeparablePair {
    /// Applied along each row (length = filter width).
    pub row: Vec<f32>,
    /// Applied along each column (length = filter height).
    pub col: Vec<f32>,
}

/// dlib's separable split of one `rows × cols` filter plane (`build_fhog_filterbank`): the SVD
/// (of the transpose when the filter is wider than tall), singular triples sorted by value,
/// and a pair `(√σ·v, √σ·u)` for each σ not rounded to zero.
pub(crate) fn separable_pairs(filter: &Mat) -> Vec<SeparablePair> {
    let (rows, cols) = (filter.rows, filter.cols);
    let (u, w, v) = if rows >= cols {
        let svd = golub_reinsch(filter, false);
        (svd.u, svd.q, svd.v)
    } else {
        // dlib's `svd3` for wide matrices: decompose the transpose, swap the roles of u and v,
        // and pad u and the singular values with zeros up to `cols`.
        let svd = golub_reinsch(&filter.transposed(), true);
        let mut u = Mat::zeros(rows, cols);
        for r in 0..rows {
            u.data[r * cols..][..rows].copy_from_slice(&svd.v.data[r * rows..][..rows]);
        }
        let mut w = svd.q;
        w.resize(cols, 0.0);
        (u, w, svd.u)
    };
    // dlib sorts with `std::sort` on reversed iterators; for these short vectors that is an
    // insertion sort, so ties keep their order: a stable descending sort.
    let mut order: Vec<usize> = (0..w.len()).collect();
    order.sort_by(|&a, &b| w[b].partial_cmp(&w[a]).unwrap_or(std::cmp::Ordering::Equal));
    let largest = w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let thresh = (largest * 0.001).max(1e-4);
    order
        .into_iter()
        .filter(|&j| w[j] >= thresh || w[j] <= -thresh)
        .map(|j| {
            let scale = w[j].sqrt();
            let cast = |vector: Vec<f64>| vector.into_iter().map(|x| (x * scale) as f32).collect();
            SeparablePair { row: cast(v.column(j)), col: cast(u.column(j)) }
        })
        .collect()
}

/// Builds a `rows × cols` matrix from row-major values.
pub(crate) fn matrix(rows: usize, cols: usize, data: &[f64]) -> Mat {
    Mat { rows, cols, data: data.to_vec() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_matrix(rows: usize, cols: usize) -> Mat {
        let data: Vec<f64> =
            (0..rows * cols).map(|i| ((i * 37 % 17) as f64 - 8.0) / 9.0 + (i % 3) as f64).collect();
        matrix(rows, cols, &data)
    }

    /// `u · diag(q) · vᵀ`.
    fn product(svd: &Svd, rows: usize, cols: usize) -> Vec<f64> {
        let mut out = vec![0.0; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                out[r * cols + c] =
                    (0..svd.q.len()).map(|k| svd.u.at(r, k) * svd.q[k] * svd.v.at(c, k)).sum();
            }
        }
        out
    }

    #[test]
    fn the_decomposition_reproduces_the_matrix() {
        for (rows, cols, full_u) in
            [(10, 10, false), (6, 4, false), (6, 4, true), (5, 1, false), (1, 1, false)]
        {
            let a = test_matrix(rows, cols);
            let svd = golub_reinsch(&a, full_u);
            assert!(svd.q.iter().all(|&q| q >= 0.0));
            for (x, y) in a.data.iter().zip(product(&svd, rows, cols)) {
                assert!((x - y).abs() < 1e-12, "{rows}x{cols}: {x} vs {y}");
            }
            // v is orthogonal.
            for i in 0..cols {
                for j in 0..cols {
                    let dot: f64 = (0..cols).map(|k| svd.v.at(k, i) * svd.v.at(k, j)).sum();
                    assert!((dot - f64::from(u8::from(i == j))).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn pairs_rebuild_low_rank_filters_of_any_shape() {
        for (rows, cols) in [(10, 10), (6, 4), (4, 6), (1, 5), (5, 1)] {
            // A sum of three rank-one terms of well separated sizes.
            let mut data = vec![0.0; rows * cols];
            for (k, weight) in [1.0, -0.5, 0.25].into_iter().enumerate() {
                for r in 0..rows {
                    for c in 0..cols {
                        let (u, v) = (((r + k) % 3) as f64 + 0.5, ((c * (k + 1)) % 4) as f64 - 1.0);
                        data[r * cols + c] += weight * u * v;
                    }
                }
            }
            let pairs = separable_pairs(&matrix(rows, cols, &data));
            assert!(pairs.len() <= 3.min(rows).min(cols));
            for r in 0..rows {
                for c in 0..cols {
                    let back: f64 = pairs.iter().map(|p| f64::from(p.col[r]) * f64::from(p.row[c])).sum();
                    assert!((back - data[r * cols + c]).abs() < 1e-5, "{rows}x{cols}");
                }
            }
        }
    }

    #[test]
    fn rank_one_filters_give_one_pair() {
        let col = [1.0, -2.0, 0.5];
        let row = [0.25, 1.0, 3.0, -1.0];
        let data: Vec<f64> = col.iter().flat_map(|c| row.iter().map(move |r| c * r)).collect();
        let pairs = separable_pairs(&matrix(3, 4, &data));
        assert_eq!(pairs.len(), 1);
        assert!(separable_pairs(&Mat::zeros(3, 3)).is_empty());
    }
}
