//! Mode tracking over speed for the Campbell diagram: each mode is followed from one speed to
//! the next by the modal assurance criterion (MAC) of its eigenvectors,
//!
//! ```text
//! MAC(x, y) = |x^H M y|^2 / ((x^H M x) (y^H M y))      (mass-weighted; 1 = same shape),
//! ```
//!
//! and the roots of a speed are given to the branches by the assignment of largest total MAC
//! (Hungarian algorithm, Kuhn-Munkres), not greedily and not by frequency order. Two modes
//! whose frequencies cross (a forward whirl rising through a torsional mode) keep their
//! branches, so the lines of the diagram cross instead of swapping at the crossing; two modes
//! that couple (veering) exchange their shapes gradually and the MAC follows the shape.
//!
//! Each branch is compared with its last root (its shape at the previous speed where it had
//! one), so a branch missing at one speed (fewer roots found there) continues later. The
//! mass weighting makes the criterion independent of the units of the dofs (metres against
//! radians); it needs M x next to x, which the Campbell solvers compute anyway.

use num_complex::Complex64;

/// A mode shape as the tracking compares it: the shape x and its mass-weighted image M x.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeShape {
    /// Eigenvector x (any scaling and phase).
    pub shape: Vec<Complex64>,
    /// M x with the model's mass matrix M (same length as `shape`).
    pub mass_shape: Vec<Complex64>,
}

impl ModeShape {
    /// A shape compared without mass weighting (M = I), e.g. for synthetic vectors.
    pub fn unweighted(shape: Vec<Complex64>) -> Self {
        Self {
            mass_shape: shape.clone(),
            shape,
        }
    }
}

/// Mass-weighted modal assurance criterion of two shapes, in [0, 1] (0 for a zero or
/// mismatched shape, never NaN).
pub fn mac(a: &ModeShape, b: &ModeShape) -> f64 {
    if a.shape.len() != b.shape.len() {
        return 0.0;
    }
    let dot = |x: &[Complex64], my: &[Complex64]| -> Complex64 {
        x.iter().zip(my).map(|(xi, yi)| xi.conj() * yi).sum()
    };
    let ab = dot(&a.shape, &b.mass_shape).norm_sqr();
    let aa = dot(&a.shape, &a.mass_shape).re;
    let bb = dot(&b.shape, &b.mass_shape).re;
    let den = aa * bb;
    if den > 0.0 && den.is_finite() && ab.is_finite() {
        (ab / den).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Branches through the roots of successive speeds (see the module doc).
///
/// Feed the roots of each speed in speed order with [`Tracker::push`]; only the last shape of
/// each branch is kept, so the memory does not grow with the number of speeds.
#[derive(Debug, Clone, Default)]
pub struct Tracker {
    /// Last shape of each branch (`None`: the branch has not started yet).
    last: Vec<Option<ModeShape>>,
}

/// Where each branch is at one speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Per branch: index of its root among the roots pushed for this speed.
    pub roots: Vec<Option<usize>>,
    /// Per branch: MAC between this root and the branch's previous root (1 for a branch that
    /// starts here, NaN for a branch without a root at this speed).
    pub mac: Vec<f64>,
}

impl Tracker {
    /// A tracker with no branch yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of branches so far.
    pub fn branch_count(&self) -> usize {
        self.last.len()
    }

    /// Assign the roots of the next speed to the branches. At the first speed root i starts
    /// branch i; later roots go to the branches by the largest total MAC with each branch's
    /// last shape, and roots left over (more roots than branches) start new branches.
    pub fn push(&mut self, roots: &[ModeShape]) -> Step {
        let n_b = self.last.len();
        let weights: Vec<Vec<f64>> = self
            .last
            .iter()
            .map(|l| {
                roots
                    .iter()
                    .map(|r| l.as_ref().map_or(0.0, |l| mac(l, r)))
                    .collect()
            })
            .collect();
        let assigned = max_weight_assignment(&weights, roots.len());
        let mut step = Step {
            roots: vec![None; n_b],
            mac: vec![f64::NAN; n_b],
        };
        let mut taken = vec![false; roots.len()];
        for (b, a) in assigned.iter().enumerate() {
            if let Some(j) = *a {
                step.roots[b] = Some(j);
                step.mac[b] = if self.last[b].is_some() {
                    weights[b][j]
                } else {
                    1.0
                };
                taken[j] = true;
                self.last[b] = Some(roots[j].clone());
            }
        }
        for (j, r) in roots.iter().enumerate() {
            if !taken[j] {
                self.last.push(Some(r.clone()));
                step.roots.push(Some(j));
                step.mac.push(1.0);
            }
        }
        step
    }
}

/// Track whole sets of roots at once: per speed, per branch, the index of the branch's root
/// (see [`Tracker`]). Every row has the final branch count.
pub fn track_modes(per_speed: &[Vec<ModeShape>]) -> Vec<Vec<Option<usize>>> {
    let mut tracker = Tracker::new();
    let mut rows: Vec<Vec<Option<usize>>> =
        per_speed.iter().map(|r| tracker.push(r).roots).collect();
    let n = tracker.branch_count();
    for r in &mut rows {
        r.resize(n, None);
    }
    rows
}

/// Row -> column assignment maximising the total weight (weights >= 0), rows = branches,
/// `cols` columns; every row gets a column while columns remain. Kuhn-Munkres with
/// potentials on the square matrix padded with zeros (O(n^3); n is the mode count).
fn max_weight_assignment(w: &[Vec<f64>], cols: usize) -> Vec<Option<usize>> {
    let rows = w.len();
    let n = rows.max(cols);
    if n == 0 {
        return Vec::new();
    }
    // Minimise cost = 1 - weight (MAC <= 1), padding cost 1 (weight 0).
    let cost = |i: usize, j: usize| -> f64 {
        if i < rows && j < cols {
            1.0 - w[i][j]
        } else {
            1.0
        }
    };
    // 1-based arrays of the classical formulation; p[j] = row matched to column j.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; n + 1];
    let mut p = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        let mut minv = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0usize;
            for j in 1..=n {
                if !used[j] {
                    let cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![None; rows];
    for (j, &i) in p.iter().enumerate().skip(1) {
        if (1..=rows).contains(&i) && j <= cols {
            out[i - 1] = Some(j - 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(n: usize, i: usize) -> ModeShape {
        let mut v = vec![Complex64::new(0.0, 0.0); n];
        v[i] = Complex64::new(1.0, 0.0);
        ModeShape::unweighted(v)
    }

    #[test]
    fn assignment_beats_greedy() {
        // Greedy on row 0 would take column 0 (0.9) and leave row 1 with 0.1; the best total
        // is 0.8 + 0.85.
        let w = vec![vec![0.9, 0.8], vec![0.85, 0.1]];
        assert_eq!(max_weight_assignment(&w, 2), vec![Some(1), Some(0)]);
    }

    #[test]
    fn rectangular_assignments() {
        let w = vec![vec![0.1, 0.2, 0.9]];
        assert_eq!(max_weight_assignment(&w, 3), vec![Some(2)]);
        let w = vec![vec![0.3], vec![0.7], vec![0.1]];
        assert_eq!(max_weight_assignment(&w, 1), vec![None, Some(0), None]);
    }

    #[test]
    fn mac_ignores_phase_and_scale() {
        let a = ModeShape::unweighted(vec![Complex64::new(1.0, 0.0), Complex64::new(0.0, 2.0)]);
        let k = Complex64::new(0.0, -3.0);
        let b = ModeShape::unweighted(a.shape.iter().map(|x| x * k).collect());
        assert!((mac(&a, &b) - 1.0).abs() < 1e-12);
        assert_eq!(mac(&unit(3, 0), &unit(3, 1)), 0.0);
    }

    #[test]
    fn swapped_order_is_followed() {
        let speeds = vec![
            vec![unit(2, 0), unit(2, 1)],
            vec![unit(2, 1), unit(2, 0)],
            vec![unit(2, 1)],
            vec![unit(2, 0), unit(2, 1), unit(2, 0)],
        ];
        let t = track_modes(&speeds);
        assert_eq!(t[0], vec![Some(0), Some(1), None]);
        assert_eq!(t[1], vec![Some(1), Some(0), None]);
        assert_eq!(t[2], vec![None, Some(0), None]);
        assert_eq!(t[3][1], Some(1));
        assert!(t[3][0] == Some(0) || t[3][0] == Some(2));
        assert!(t[3][2].is_some());
    }
}
