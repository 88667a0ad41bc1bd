//! The sparsity of the pressure system, found once at load time.
//!
//! A circuit's node matrix `K` is sparse: a work line couples to its valve's supply node and
//! to its partner line, a supply node to its valves. Eliminated in a bad order (the supply
//! node first) every line couples to every other; in minimum-degree order (lines first,
//! shared supply last) the factors stay as sparse as `K`. [`Pattern::new`] picks that order
//! and the structural non-zeros of the `L` and `U` factors, so that the numeric LU and the
//! solves of each step touch only those. `K` stays stored densely (it is ~10 × 10); the
//! pattern only says which entries can be non-zero.

/// [`BLOCK`] right-hand-side columns of one row: the multi-column kernels work on panels of
/// these, stored block-major (`panel[b * n + i]` holds row `i` of columns `4b..4b + 4`), so
/// every inner loop is a zip over contiguous fixed-width arrays.
pub type Block = [f64; 4];

/// Columns per [`Block`].
pub const BLOCK: usize = 4;

/// Blocks needed for `columns` columns.
pub const fn blocks(columns: usize) -> usize {
    columns.div_ceil(BLOCK)
}

/// Entry (`row`, `col`) of a block-major panel with `n` rows.
#[inline]
pub fn at(panel: &[Block], n: usize, row: usize, col: usize) -> f64 {
    panel[(col / BLOCK) * n + row][col % BLOCK]
}

/// Mutable entry (`row`, `col`) of a block-major panel with `n` rows.
#[inline]
pub fn at_mut(panel: &mut [Block], n: usize, row: usize, col: usize) -> &mut f64 {
    &mut panel[(col / BLOCK) * n + row][col % BLOCK]
}

/// Compressed rows: `idx[start[i]..start[i + 1]]` are row `i`'s columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rows {
    pub start: Vec<usize>,
    pub idx: Vec<usize>,
}

impl Rows {
    fn from(rows: &[Vec<usize>]) -> Rows {
        let mut start = vec![0];
        let mut idx = Vec::new();
        for r in rows {
            idx.extend_from_slice(r);
            start.push(idx.len());
        }
        Rows { start, idx }
    }

    #[inline]
    pub fn row(&self, i: usize) -> &[usize] {
        &self.idx[self.start[i]..self.start[i + 1]]
    }
}

/// Structural non-zeros of the factors of a structurally symmetric `n × n` matrix.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pattern {
    pub n: usize,
    /// Row `i`: columns `j < i` of `L`.
    pub lower: Rows,
    /// Row `i`: columns `j > i` of `U`.
    pub upper: Rows,
    /// Column `k`: rows `i > k` below the pivot.
    pub below: Rows,
}

/// A minimum-degree elimination order for the graph with `edges` on `n` nodes:
/// `order[k]` is the node eliminated `k`-th.
pub fn minimum_degree_order(n: usize, edges: &[(usize, usize)]) -> Vec<usize> {
    let mut adj = vec![vec![false; n]; n];
    for &(a, b) in edges {
        if a != b {
            adj[a][b] = true;
            adj[b][a] = true;
        }
    }
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for _ in 0..n {
        let degree = |v: usize, adj: &Vec<Vec<bool>>, done: &Vec<bool>| {
            (0..n).filter(|&u| !done[u] && adj[v][u]).count()
        };
        let Some(v) = (0..n)
            .filter(|&v| !done[v])
            .min_by_key(|&v| (degree(v, &adj, &done), v))
        else {
            break;
        };
        let nb: Vec<usize> = (0..n).filter(|&u| !done[u] && adj[v][u]).collect();
        for &a in &nb {
            for &b in &nb {
                if a != b {
                    adj[a][b] = true;
                }
            }
        }
        done[v] = true;
        order.push(v);
    }
    order
}

impl Pattern {
    /// The factor pattern of a matrix with the diagonal and `edges` (both directions), in
    /// the natural elimination order.
    pub fn new(n: usize, edges: &[(usize, usize)]) -> Pattern {
        let mut s = vec![vec![false; n]; n];
        for (i, row) in s.iter_mut().enumerate() {
            row[i] = true;
        }
        for &(a, b) in edges {
            s[a][b] = true;
            s[b][a] = true;
        }
        // Eliminating k joins all its later neighbours to each other.
        for k in 0..n {
            let later: Vec<usize> = (k + 1..n).filter(|&j| s[k][j]).collect();
            for &i in &later {
                for &j in &later {
                    s[i][j] = true;
                }
            }
        }
        let lower: Vec<Vec<usize>> = (0..n)
            .map(|i| (0..i).filter(|&j| s[i][j]).collect())
            .collect();
        let upper: Vec<Vec<usize>> = (0..n)
            .map(|i| (i + 1..n).filter(|&j| s[i][j]).collect())
            .collect();
        let below: Vec<Vec<usize>> = (0..n)
            .map(|k| (k + 1..n).filter(|&i| s[i][k]).collect())
            .collect();
        Pattern {
            n,
            lower: Rows::from(&lower),
            upper: Rows::from(&upper),
            below: Rows::from(&below),
        }
    }

    /// LU factorization in place without pivoting (row-major, entries outside the pattern
    /// zero); `inv` receives the reciprocal pivots. Returns the failing pivot on a zero or
    /// non-finite one.
    pub fn factor(&self, a: &mut [f64], inv: &mut [f64]) -> Result<(), usize> {
        let n = self.n;
        for k in 0..n {
            let piv = a[k * n + k];
            if !(piv != 0.0 && piv.is_finite()) {
                return Err(k);
            }
            let r = 1.0 / piv;
            inv[k] = r;
            for &i in self.below.row(k) {
                let f = a[i * n + k] * r;
                a[i * n + k] = f;
                if f == 0.0 {
                    continue;
                }
                for &j in self.upper.row(k) {
                    a[i * n + j] -= f * a[k * n + j];
                }
            }
        }
        Ok(())
    }

    /// Solves `L U X = B` in place for a block-major panel `b` of right-hand sides (see
    /// [`Block`]).
    pub fn solve(&self, a: &[f64], inv: &[f64], b: &mut [Block]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        for panel in b.chunks_exact_mut(n) {
            for i in 1..n {
                let mut acc = panel[i];
                for &j in self.lower.row(i) {
                    let (l, z) = (a[i * n + j], panel[j]);
                    for k in 0..BLOCK {
                        acc[k] -= l * z[k];
                    }
                }
                panel[i] = acc;
            }
            for i in (0..n).rev() {
                let mut acc = panel[i];
                for &j in self.upper.row(i) {
                    let (u, z) = (a[i * n + j], panel[j]);
                    for k in 0..BLOCK {
                        acc[k] -= u * z[k];
                    }
                }
                let r = inv[i];
                for x in acc.iter_mut() {
                    *x *= r;
                }
                panel[i] = acc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_lu_solves_a_star_shaped_system_without_fill() {
        // Node 0 is a hub joined to 1..4; minimum degree takes the leaves 3 and 4 first.
        let edges = [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2)];
        let order = minimum_degree_order(5, &edges);
        assert_eq!(&order[..2], &[3, 4]);
        let mut pos = [0; 5];
        for (k, &v) in order.iter().enumerate() {
            pos[v] = k;
        }
        let renamed: Vec<(usize, usize)> = edges.iter().map(|&(a, b)| (pos[a], pos[b])).collect();
        let p = Pattern::new(5, &renamed);
        let nnz: usize = (0..5).map(|i| p.lower.row(i).len()).sum();
        assert_eq!(nnz, edges.len(), "no fill");
        let n = 5;
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = 10.0 + i as f64;
        }
        for &(x, y) in &renamed {
            a[x * n + y] = -1.0 - x as f64 * 0.1;
            a[y * n + x] = -2.0 + y as f64 * 0.1;
        }
        let x = [1.0, -2.0, 0.5, 3.0, -1.0];
        // One right-hand side in column 0 of a one-block panel.
        let mut b = vec![[0.0; BLOCK]; n];
        for i in 0..n {
            b[i][0] = (0..n).map(|j| a[i * n + j] * x[j]).sum();
        }
        let mut inv = vec![0.0; n];
        p.factor(&mut a, &mut inv).unwrap();
        p.solve(&a, &inv, &mut b);
        for i in 0..n {
            assert!((b[i][0] - x[i]).abs() < 1e-12, "{b:?}");
        }
    }
}
