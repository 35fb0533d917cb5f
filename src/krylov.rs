//! Shift-invert block Krylov eigen-solvers for the lowest modes of large models.
//!
//! Symmetric pencil (undamped modes, K phi = lambda M phi, K and M symmetric, M > 0):
//! the block Krylov space of Op = (K - sigma M)^-1 M from a block of p start vectors, kept
//! M-orthonormal by full reorthogonalisation (two passes of block classical Gram-Schmidt,
//! which keeps orthogonality at round-off where one pass does not), and M-orthogonal to
//! given deflation vectors (the rigid-body modes, whose lambda = 0 would otherwise dominate).
//! The Ritz pairs come from K and M projected directly on the basis (V^T K V, V^T M V): their
//! accuracy rests on the subspace only, never on a three-term recurrence. Blocks (not single
//! vectors) because a single Krylov vector finds one copy of a repeated eigenvalue, and the
//! x/y bending of an axisymmetric shaft repeats every lateral frequency (Kubo: four-fold).
//!
//! General real operator (damped, gyroscopic modes; see `modal`): the block Arnoldi basis of
//! the shift-inverted state-space operator, Ritz values of H = V^T Op V.
//!
//! Both stop when the leading Ritz pairs (most dominant for Op, i.e. nearest the shift) have
//! converged, `wanted` plus a margin of one block of them, each with a relative residual
//! below the tolerance: then no eigenvalue nearer the shift than the wanted ones can still be
//! missing from a space that already resolves pairs beyond them.

use faer::{c64, Mat};

use crate::error::ModelError;
use crate::linalg::{real_eigen, symmetric_generalized_eigen};

/// Settings of the Krylov solvers.
#[derive(Debug, Clone, Copy)]
pub struct KrylovOptions {
    /// Vectors per block: at least the largest multiplicity of a wanted eigenvalue.
    pub block_size: usize,
    /// Relative residual below which a Ritz pair counts as converged (see each solver).
    pub tolerance: f64,
    /// Largest basis dimension before giving up.
    pub max_dimension: usize,
}

impl Default for KrylovOptions {
    fn default() -> Self {
        KrylovOptions {
            block_size: 6,
            // Backward error 1e-12 (symmetric; residual 1e-12 of |Op| for the general
            // solver): eigenvalues of the symmetric pencil then carry about twice as many
            // digits (the error goes with the residual squared over the gap).
            tolerance: 1e-12,
            max_dimension: 1200,
        }
    }
}

/// Lowest eigenpairs of a symmetric pencil.
#[derive(Debug, Clone)]
pub struct SymmetricPairs {
    /// Eigenvalues lambda, ascending.
    pub values: Vec<f64>,
    /// M-normalised eigenvectors (column k for `values[k]`), n x wanted.
    pub vectors: Mat<f64>,
    /// Backward error ||K x - lambda M x|| / ((||K|| + |lambda| ||M||) ||x||) of each pair.
    pub residuals: Vec<f64>,
    /// Basis dimension at convergence.
    #[allow(dead_code)] // a diagnostic for debugging the eigen-solver; nothing reads it
    pub dimension: usize,
}

/// Deterministic start vectors (a linear congruential sequence): same results every run.
fn start_block(n: usize, p: usize, seed: u64) -> Mat<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    Mat::from_fn(n, p, |_, _| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    })
}

/// Basis columns allocated at first: room for the usual converged size (the basis of a
/// 10 000-dof state at the 1 200-column cap would take 190 MB per matrix).
fn initial_columns(wanted: usize, p: usize, cap: usize) -> usize {
    (8 * (wanted + p)).min(cap)
}

/// Widens `m` (doubling) until it has `need` columns, at most `cap`.
fn grow(m: &mut Mat<f64>, need: usize, cap: usize) {
    let have = m.ncols();
    if need > have && have < cap {
        let cols = need.max(2 * have).min(cap);
        m.resize_with(m.nrows(), cols, |_, _| 0.0);
    }
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The `wanted` lowest eigenpairs of K x = lambda M x, M-orthogonal to `deflate` (which must
/// be M-orthonormal). `kmul`, `mmul` give K x and M x; `solve` overwrites b with
/// (K - sigma M)^-1 b for a shift sigma below the wanted eigenvalues; `norms` = (||K||, ||M||)
/// estimates for the backward error ||K x - lambda M x|| / ((||K|| + |lambda| ||M||) ||x||)
/// that must fall below the tolerance (a residual relative to ||K x|| alone cannot: round-off
/// in K x is eps ||K|| ||x||, far above eps ||K x|| for the lowest modes of a stiff model).
#[allow(clippy::too_many_arguments)]
pub fn lowest_symmetric(
    n: usize,
    norms: (f64, f64),
    wanted: usize,
    kmul: &dyn Fn(&[f64]) -> Vec<f64>,
    mmul: &dyn Fn(&[f64]) -> Vec<f64>,
    solve: &dyn Fn(&mut [f64]),
    deflate: &[Vec<f64>],
    opts: &KrylovOptions,
) -> Result<SymmetricPairs, ModelError> {
    let free = n.saturating_sub(deflate.len());
    let wanted = wanted.min(free);
    let cap = opts.max_dimension.min(free);
    let p = opts.block_size.max(1);
    let mdef: Vec<Vec<f64>> = deflate.iter().map(|r| mmul(r)).collect();
    let start = initial_columns(wanted, p, cap);
    let mut v = Mat::<f64>::zeros(n, start);
    let mut mv = Mat::<f64>::zeros(n, start);
    let mut kv = Mat::<f64>::zeros(n, start);
    let mut k = 0usize;
    // The first block: Op applied to random vectors (damps the stiff, high modes at once).
    let mut block: Vec<Vec<f64>> = {
        let r = start_block(n, p, 11);
        (0..p)
            .map(|j| {
                let mut b = mmul(r.col_as_slice(j));
                solve(&mut b);
                b
            })
            .collect()
    };
    let mut checked_at = 0usize;
    loop {
        let mut added = Vec::new();
        for m in [&mut v, &mut mv, &mut kv] {
            grow(m, k + p, cap);
        }
        for mut w in block.drain(..) {
            let before = norm(&mmul(&w)).max(norm(&w));
            for _pass in 0..2 {
                for (r, mr) in deflate.iter().zip(&mdef) {
                    let c = dot(mr, &w);
                    w.iter_mut().zip(r).for_each(|(a, b)| *a -= c * b);
                }
                if k > 0 {
                    let wc = faer::MatRef::from_column_major_slice(&w, n, 1);
                    let c = mv.subcols(0, k).transpose() * wc;
                    let corr = v.subcols(0, k) * &c;
                    w.iter_mut()
                        .enumerate()
                        .for_each(|(i, a)| *a -= corr[(i, 0)]);
                }
            }
            let mw = mmul(&w);
            let nm = dot(&w, &mw).max(0.0).sqrt();
            // A vector that the basis (nearly) contains adds nothing: drop it.
            if k >= cap || nm.is_nan() || nm <= 1e-10 * before {
                continue;
            }
            let kw = kmul(&w);
            for i in 0..n {
                v[(i, k)] = w[i] / nm;
                mv[(i, k)] = mw[i] / nm;
                kv[(i, k)] = kw[i] / nm;
            }
            added.push(k);
            k += 1;
        }
        let exhausted = added.is_empty() || k >= cap;
        if k >= checked_at + 4 * p || exhausted {
            checked_at = k;
            if let Some(done) = symmetric_ritz(&v, &mv, &kv, k, wanted, p, norms, opts, exhausted)?
            {
                return Ok(done);
            }
        }
        if exhausted {
            return Err(ModelError::numerics(
                "sparse modal analysis",
                format!(
                    "the lowest {wanted} modes did not converge in a Krylov space of {k} vectors (tolerance {:.1e})",
                    opts.tolerance
                ),
            ));
        }
        block = added
            .iter()
            .map(|&j| {
                let mut b = mv.col_as_slice(j).to_vec();
                solve(&mut b);
                b
            })
            .collect();
    }
}

/// Rayleigh-Ritz on the first k basis vectors; the converged pairs if enough have converged.
#[allow(clippy::too_many_arguments)]
fn symmetric_ritz(
    v: &Mat<f64>,
    mv: &Mat<f64>,
    kv: &Mat<f64>,
    k: usize,
    wanted: usize,
    margin: usize,
    norms: (f64, f64),
    opts: &KrylovOptions,
    exhausted: bool,
) -> Result<Option<SymmetricPairs>, ModelError> {
    let (vk, mvk, kvk) = (v.subcols(0, k), mv.subcols(0, k), kv.subcols(0, k));
    let a = vk.transpose() * kvk;
    let b = vk.transpose() * mvk;
    let a = Mat::from_fn(k, k, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let b = Mat::from_fn(k, k, |i, j| 0.5 * (b[(i, j)] + b[(j, i)]));
    let (theta, y) = symmetric_generalized_eigen(&a, &b)?;
    // Needed: `wanted` + a block beyond them, unless the whole space is in hand.
    let need = if exhausted {
        wanted
    } else {
        (wanted + margin).min(k)
    };
    let mut residuals = Vec::new();
    for (m, &t) in theta.iter().enumerate().take(need) {
        let ym = y.col(m);
        let kx = kvk * ym;
        let mx = mvk * ym;
        let r: f64 = (0..kx.nrows())
            .map(|i| (kx[i] - t * mx[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let xn = (vk * ym).norm_l2();
        let scale = (norms.0 + t.abs() * norms.1) * xn;
        let rel = r / scale.max(f64::MIN_POSITIVE);
        if rel.is_nan() || rel > opts.tolerance {
            return Ok(None);
        }
        residuals.push(rel);
    }
    if residuals.len() < need || need < wanted {
        return Ok(None);
    }
    let yw = y.subcols(0, wanted);
    let vectors = vk * yw;
    Ok(Some(SymmetricPairs {
        values: theta[..wanted].to_vec(),
        vectors,
        residuals: residuals[..wanted].to_vec(),
        dimension: k,
    }))
}

/// A converged Ritz pair of a general real operator.
#[derive(Debug, Clone)]
pub struct RitzPair {
    /// Eigenvalue of the operator.
    pub value: c64,
    /// Unit eigenvector.
    pub vector: Vec<c64>,
    /// ||Op z - theta z|| / |theta| for the unit vector z.
    #[allow(dead_code)] // a diagnostic for debugging the eigen-solver; nothing reads it
    pub residual: f64,
}

/// Dominant eigenpairs of a real operator `apply` (x -> Op x, length n) by block Arnoldi.
/// Pairs are taken in order of decreasing |theta|; `skip(theta)` marks values the caller
/// ignores whether or not converged (e.g. the defective rigid-body root, whose Ritz values
/// converge only to sqrt(eps)); `counts(theta, z)` the ones that count towards `wanted`.
/// Returns the converged leading pairs once `wanted` counted ones plus one block more
/// converged pairs are in hand.
pub fn dominant_general(
    n: usize,
    wanted: usize,
    apply: &dyn Fn(&[f64]) -> Vec<f64>,
    skip: &dyn Fn(c64) -> bool,
    counts: &dyn Fn(c64, &[c64]) -> bool,
    opts: &KrylovOptions,
) -> Result<Vec<RitzPair>, ModelError> {
    let cap = opts.max_dimension.min(n);
    let p = opts.block_size.max(1);
    let start = initial_columns(wanted, p, cap);
    let mut v = Mat::<f64>::zeros(n, start);
    let mut w = Mat::<f64>::zeros(n, start);
    let mut k = 0usize;
    let mut block = {
        let r = start_block(n, p, 23);
        let mut b = Mat::<f64>::zeros(n, p);
        for j in 0..p {
            b.col_as_slice_mut(j)
                .copy_from_slice(&apply(r.col_as_slice(j)));
        }
        b
    };
    // Rayleigh-Ritz costs O(n k^2): done at a basis size that can hold the wanted pairs,
    // then each time the basis has grown by a quarter.
    let mut next_check = 5 * (wanted + p);
    // Columns j whose Op v_j = w_j is not yet in the basis: the last block, and any whose
    // successor candidate was dropped as (nearly) dependent. Only they carry a residual.
    let mut open: Vec<usize> = Vec::new();
    let mut leaky: Vec<usize> = Vec::new();
    let mut sources: Vec<Option<usize>> = vec![None; p];
    loop {
        grow(&mut v, k + block.ncols(), cap);
        grow(&mut w, k + block.ncols(), cap);
        let (added, dropped) = orthogonalise_block(&mut v, k, &mut block, cap);
        leaky.extend(dropped.iter().filter_map(|&c| sources[c]));
        for &j in &added {
            let ax = apply(v.col_as_slice(j));
            w.col_as_slice_mut(j).copy_from_slice(&ax);
        }
        k += added.len();
        open.clone_from(&added);
        let exhausted = added.is_empty() || k >= cap;
        if k >= next_check || exhausted {
            next_check = k + (k / 4).max(p);
            let mut residual_columns = leaky.clone();
            residual_columns.extend(&open);
            if let Some(done) = general_ritz(
                &v,
                &w,
                k,
                &residual_columns,
                wanted,
                p,
                skip,
                counts,
                opts,
                exhausted,
            )? {
                return Ok(done);
            }
        }
        if exhausted {
            return Err(ModelError::numerics(
                "sparse damped modal analysis",
                format!(
                    "the lowest {wanted} damped modes did not converge in a Krylov space of {k} vectors (tolerance {:.1e})",
                    opts.tolerance
                ),
            ));
        }
        block = Mat::from_fn(n, added.len(), |i, c| w[(i, added[c])]);
        sources = added.iter().map(|&j| Some(j)).collect();
    }
}

fn n_rows(m: &Mat<f64>) -> usize {
    m.nrows()
}

/// Orthonormalises the columns of `block` against the first k columns of `v` (two passes of
/// block classical Gram-Schmidt, matrix-matrix products) and among themselves (modified
/// Gram-Schmidt, also twice), appends the ones that keep more than 1e-10 of their norm to
/// `v` (at k, k + 1, ...); returns their column indices in `v` and the block columns dropped.
fn orthogonalise_block(
    v: &mut Mat<f64>,
    k: usize,
    block: &mut Mat<f64>,
    cap: usize,
) -> (Vec<usize>, Vec<usize>) {
    let n = v.nrows();
    let before: Vec<f64> = (0..block.ncols())
        .map(|j| norm(block.col_as_slice(j)))
        .collect();
    for _pass in 0..2 {
        if k > 0 {
            let c = v.subcols(0, k).transpose() * block.as_ref();
            let corr = v.subcols(0, k) * &c;
            *block -= &corr;
        }
    }
    let mut added = Vec::new();
    let mut dropped = Vec::new();
    for (j, &size) in before.iter().enumerate() {
        let mut x = block.col_as_slice(j).to_vec();
        for _pass in 0..2 {
            for &a in &added {
                let c = dot(v.col_as_slice(a), &x);
                let va = v.col_as_slice(a);
                x.iter_mut().zip(va).for_each(|(xi, vi)| *xi -= c * vi);
            }
        }
        let nx = norm(&x);
        if k + added.len() >= cap || nx.is_nan() || nx <= 1e-10 * size {
            dropped.push(j);
            continue;
        }
        let col = k + added.len();
        for i in 0..n {
            v[(i, col)] = x[i] / nx;
        }
        added.push(col);
    }
    (added, dropped)
}

#[allow(clippy::too_many_arguments)]
fn general_ritz(
    v: &Mat<f64>,
    w: &Mat<f64>,
    k: usize,
    residual_columns: &[usize],
    wanted: usize,
    margin: usize,
    skip: &dyn Fn(c64) -> bool,
    counts: &dyn Fn(c64, &[c64]) -> bool,
    opts: &KrylovOptions,
    exhausted: bool,
) -> Result<Option<Vec<RitzPair>>, ModelError> {
    let (vk, wk) = (v.subcols(0, k), w.subcols(0, k));
    let h = vk.transpose() * wk;
    // The part of Op V outside the basis: R = W - V H. For a Ritz pair (theta, z = V y) the
    // residual is Op z - theta z = R y, so ||R y||^2 = y^H (R^T R) y with no cancellation
    // (R is formed first). Only the open columns (see `dominant_general`) are non-zero.
    let q = residual_columns.len();
    let wr = Mat::from_fn(n_rows(v), q, |i, c| wk[(i, residual_columns[c])]);
    let hr = Mat::from_fn(k, q, |i, c| h[(i, residual_columns[c])]);
    let r = &wr - vk * &hr;
    let g = r.transpose() * &r;
    let hk = Mat::from_fn(k, k, |i, j| h[(i, j)]);
    let (theta, y) = real_eigen(&hk)?;
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| theta[b].norm().total_cmp(&theta[a].norm()));
    let n = v.nrows();
    let mut pairs = Vec::new();
    let (mut counted, mut beyond) = (0usize, 0usize);
    for &m in &order {
        let t = theta[m];
        if skip(t) {
            continue;
        }
        let yn: f64 = (0..k).map(|j| y[(j, m)].norm_sqr()).sum::<f64>().sqrt();
        let yv: Vec<c64> = (0..k).map(|j| y[(j, m)] / yn).collect();
        let mut res2 = 0.0;
        for a in 0..q {
            let mut s = c64::new(0.0, 0.0);
            for b in 0..q {
                s += yv[residual_columns[b]] * g[(a, b)];
            }
            res2 += (yv[residual_columns[a]].conj() * s).re;
        }
        let rel = res2.max(0.0).sqrt() / t.norm().max(f64::MIN_POSITIVE);
        if rel.is_nan() || rel > opts.tolerance {
            break;
        }
        // z = V y (real V, complex y): two matrix-vector products.
        let yr = Mat::from_fn(k, 2, |j, c| if c == 0 { yv[j].re } else { yv[j].im });
        let zr = vk * &yr;
        let z: Vec<c64> = (0..n).map(|i| c64::new(zr[(i, 0)], zr[(i, 1)])).collect();
        if counted >= wanted {
            beyond += 1;
        } else if counts(t, &z) {
            counted += 1;
        }
        pairs.push(RitzPair {
            value: t,
            vector: z,
            residual: rel,
        });
        if counted >= wanted && (beyond >= margin || exhausted) {
            return Ok(Some(pairs));
        }
    }
    // A basis of the whole space makes every pair exact: a model with fewer roots than asked
    // for (a 12-dof pair asked for 12 elastic modes) gives all it has.
    if exhausted && (counted >= wanted || k == n) {
        return Ok(Some(pairs));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spring chain fixed at one end has the closed-form eigenvalues
    /// lambda_j = 4 (k/m) sin^2((2j - 1) pi / (2 (2n + 1))).
    #[test]
    fn symmetric_solver_finds_the_lowest_chain_modes() {
        let n = 300;
        let kmul = |x: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let left = if i > 0 { x[i - 1] } else { 0.0 };
                    let right = if i + 1 < n { x[i + 1] } else { 0.0 };
                    let diag = if i + 1 < n { 2.0 } else { 1.0 };
                    diag * x[i] - left - right
                })
                .collect()
        };
        let mmul = |x: &[f64]| x.to_vec();
        let mut dense = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            let c = kmul(&e);
            for j in 0..n {
                dense[(j, i)] = c[j];
            }
        }
        let sigma = -1e-3;
        let shifted = Mat::from_fn(n, n, |i, j| {
            dense[(i, j)] - if i == j { sigma } else { 0.0 }
        });
        let lu = crate::linalg::RealLu::new(&shifted, "chain").unwrap();
        let solve = |b: &mut [f64]| {
            let mut m = Mat::from_fn(n, 1, |i, _| b[i]);
            lu.solve_in_place(&mut m);
            b.iter_mut().enumerate().for_each(|(i, v)| *v = m[(i, 0)]);
        };
        let r = lowest_symmetric(
            n,
            (4.0, 1.0),
            8,
            &kmul,
            &mmul,
            &solve,
            &[],
            &KrylovOptions::default(),
        )
        .unwrap();
        for (j, &l) in r.values.iter().enumerate() {
            let exact = 4.0
                * (((2 * j + 1) as f64) * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64))
                    .sin()
                    .powi(2);
            assert!(
                (l - exact).abs() <= 1e-10 * exact,
                "mode {j}: {l} vs {exact}"
            );
        }
    }
}
