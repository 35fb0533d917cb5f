//! Banded storage of a shaft block's matrices.
//!
//! A shaft's elements couple a node only with its neighbours (a segment joins nodes j and
//! j + 1; bearings, disks and gears sit on one node), so each block matrix is banded with a
//! half bandwidth of 2 * 6 - 1 = 11 dof. Storing the band instead of the dense n x n square
//! keeps a refined model small: a 5 000-dof shaft needs 0.9 MB per matrix instead of 200 MB
//! (five matrices per shaft; a 10 000-dof Kubo rig would need 2 GB dense before any solve).
//! Entries outside the band read as zero through the same `m[(i, j)]` indexing a dense
//! matrix offers; the band widens by itself if an element ever couples nodes farther apart.

use faer::Mat;

/// Zero read outside the band.
static ZERO: f64 = 0.0;

/// A square banded matrix (row-major band, `2 * half_bandwidth + 1` entries per row).
#[derive(Debug, Clone)]
pub struct BlockMatrix {
    n: usize,
    half_bandwidth: usize,
    /// Row i, column j at `i * (2 * half_bandwidth + 1) + (j + half_bandwidth - i)`.
    band: Vec<f64>,
}

impl BlockMatrix {
    /// An n x n zero matrix with half bandwidth 0 (the band grows as entries are added).
    pub fn zeros(n: usize) -> Self {
        BlockMatrix {
            n,
            half_bandwidth: 0,
            band: vec![0.0; n],
        }
    }

    /// Number of rows (= columns).
    pub fn nrows(&self) -> usize {
        self.n
    }

    /// Number of columns (= rows).
    pub fn ncols(&self) -> usize {
        self.n
    }

    /// Largest |i - j| that may hold a non-zero entry.
    pub fn half_bandwidth(&self) -> usize {
        self.half_bandwidth
    }

    fn offset(&self, i: usize, j: usize) -> Option<usize> {
        let w = self.half_bandwidth;
        (i < self.n && j < self.n && i.abs_diff(j) <= w).then(|| i * (2 * w + 1) + j + w - i)
    }

    /// Adds `value` to entry (i, j), widening the band if (i, j) lies outside it.
    pub fn add(&mut self, i: usize, j: usize, value: f64) {
        assert!(
            i < self.n && j < self.n,
            "block entry ({i}, {j}) outside {0}x{0}",
            self.n
        );
        if value == 0.0 {
            return;
        }
        if i.abs_diff(j) > self.half_bandwidth {
            self.widen(i.abs_diff(j));
        }
        let o = self.offset(i, j).expect("inside the band after widening");
        self.band[o] += value;
    }

    fn widen(&mut self, w: usize) {
        let mut wider = BlockMatrix {
            n: self.n,
            half_bandwidth: w,
            band: vec![0.0; self.n * (2 * w + 1)],
        };
        for (i, j, v) in self.entries() {
            let o = wider.offset(i, j).expect("a narrower band fits");
            wider.band[o] = v;
        }
        *self = wider;
    }

    /// The stored non-zero entries (i, j, value), row by row.
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let w = self.half_bandwidth;
        (0..self.n).flat_map(move |i| {
            (i.saturating_sub(w)..(i + w + 1).min(self.n)).filter_map(move |j| {
                let v = self.band[i * (2 * w + 1) + j + w - i];
                (v != 0.0).then_some((i, j, v))
            })
        })
    }

    /// y = A x.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for (i, j, v) in self.entries() {
            y[i] += v * x[j];
        }
        y
    }

    /// The dense copy (small models, tests).
    pub fn to_dense(&self) -> Mat<f64> {
        let mut m = Mat::zeros(self.n, self.n);
        for (i, j, v) in self.entries() {
            m[(i, j)] = v;
        }
        m
    }
}

impl std::ops::Index<(usize, usize)> for BlockMatrix {
    type Output = f64;

    /// Entry (i, j); zero outside the band. Panics outside the matrix, like a dense matrix.
    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        assert!(
            i < self.n && j < self.n,
            "block entry ({i}, {j}) outside {0}x{0}",
            self.n
        );
        match self.offset(i, j) {
            Some(o) => &self.band[o],
            None => &ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_grows_and_reads_like_a_dense_matrix() {
        let mut b = BlockMatrix::zeros(5);
        b.add(0, 0, 1.0);
        b.add(1, 2, 2.0);
        b.add(4, 1, 3.0);
        b.add(1, 2, 0.5);
        assert_eq!(b.half_bandwidth(), 3);
        let d = b.to_dense();
        for i in 0..5 {
            for j in 0..5 {
                assert_eq!(b[(i, j)], d[(i, j)]);
            }
        }
        assert_eq!(b[(1, 2)], 2.5);
        assert_eq!(b[(4, 1)], 3.0);
        assert_eq!(b[(0, 4)], 0.0);
        assert_eq!(
            b.mul_vec(&[1.0, 1.0, 1.0, 1.0, 1.0]),
            vec![1.0, 2.5, 0.0, 0.0, 3.0]
        );
    }
}
