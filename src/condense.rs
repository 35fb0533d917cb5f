//! Condensation of the linear model onto the non-linear coordinates (the mesh coordinates),
//! harmonic by harmonic: what turns an assembled [`Model`] into the [`HarmonicProblem`] of
//! each speed. It sits between the model and the solver: `hb/` knows nothing of it.
//!
//! At harmonic k (frequency w = k w0) each shaft block has the dynamic stiffness
//!     D_s = K_s + i H_s + i w (C_s + Omega_s G_s) - w^2 M_s
//! and the meshes couple the blocks by rank-one terms kappa_j w_j w_j^T, kappa_j = k_j + i w c_j.
//! With the structure-only solves X_W = D^-1 W and X_F = D^-1 F (per block: blocks are chains
//! of nodes, so their matrices are banded: banded LU with pivoting, O(n b^2)), the structure
//! receptance is alpha_s = W^T X_W and by Woodbury
//!     alpha  = (I + alpha_s kappa)^-1 alpha_s                (condensed mesh receptance)
//!     p_lin  = (I + alpha_s kappa)^-1 (W^T X_F + e)          (linear mesh response)
//!     x      = x_lin - X~_W G,   X~_W = X_W (I + kappa alpha_s)^-1,
//!     x_lin  = X_F - X~_W kappa (W^T X_F + e)
//! so that the harmonic-balance problem is P_k + alpha_k G_k - p_lin_k = 0 (thesis eq. 3.20)
//! and every other dof follows from the same solves. e is the kinematic excitation of p
//! (eccentricity minus STE). Harmonic 0 is the static problem of the coupled system, solved
//! once per model with its rigid-body modes removed (`modal::StaticSolver`), so that a
//! torsionally free drive train is handled exactly and the mean mesh force equals W.
//! The hysteretic term i H is applied at k >= 1 only (a loss factor has no meaning at rest).
//!
//! Speed (issue 11): a shaft block's kept dof fall apart into independent groups that its
//! matrices do not couple (torsion, axial motion, bending in both planes through the
//! gyroscopic and bearing cross terms), so D_s is block-diagonal after a permutation. Each
//! group is factorised on its own, with its own (smaller) bandwidth, and its non-zero entries
//! of K, M, C, G and H are stored once per sweep in band storage, so that D_s is combined per
//! speed and harmonic without reading the dense matrices ([`Condensation::at`]). Band
//! elimination never mixes rows of different groups (their entries are exact zeros, so every
//! pivot, multiplier and update is the one of the whole-block factorisation), so the result is
//! the one of the whole-block path to the last bit but the sign of a zero;
//! [`Condensation::at_reference`] keeps that path for the tests. See docs/sweep.md, "Speed".

use faer::Mat;
use num_complex::Complex64;
use rayon::prelude::*;
use std::sync::{Mutex, OnceLock};

use crate::banded::{BandedLu, BandedMatrix};
use crate::error::ModelError;
use crate::hb::{BearingContact, HarmonicProblem, HbError, MeshContact, NonlinearElement};
use crate::linalg::DenseLu;
use crate::modal::StaticSolver;
use crate::model::Model;
use crate::pole_residue::{GroupEntry, PoleResidue};
use crate::ratio::Ratio;

/// Responses at the observed dof for one harmonic: x = x_lin - x_w G (x_w row-major obs x m).
#[derive(Debug, Clone)]
pub struct HarmonicRecovery {
    /// Linear response x_lin of each observed dof (m or rad).
    pub x_lin: Vec<Complex64>,
    /// X~_W: response of each observed dof to a unit correction force on each mesh
    /// coordinate (m/N, row-major observed x meshes).
    pub x_w: Vec<Complex64>,
}

/// Everything the sweep needs at one speed. Mesh j of the model is coordinate j and element j
/// of the problem, and column j of the recovery and excitation data.
#[derive(Debug, Clone)]
pub struct SpeedPoint {
    /// Driver (reference shaft) speed (rpm).
    pub speed_rpm: f64,
    /// The condensed non-linear problem.
    pub problem: HarmonicProblem,
    /// Recovery data per harmonic 0..=K.
    pub recovery: Vec<HarmonicRecovery>,
    /// Kinematic excitation e of each mesh coordinate (eccentricity - STE) per harmonic 0..=K (m).
    pub excitation: Vec<Vec<Complex64>>,
    /// Harmonic of the problem's fundamental that is the mesh frequency of each mesh.
    pub mesh_orders: Vec<u64>,
}

/// Largest number of harmonics of the common fundamental balanced (period-1 motion; a
/// period-n family balances n times as many of its own fundamental).
pub const MAX_BALANCED_HARMONICS: usize = 200;

/// One non-zero entry of a shaft block's matrices in the band storage of its group.
#[derive(Debug, Clone, Copy)]
struct BandEntry {
    /// Index into the storage of `BandedMatrix::zeros(n, bandwidth, bandwidth)`.
    index: usize,
    /// Row, column (in the group's order) and the parts of K, M, C, G, H.
    parts: GroupEntry,
}

/// A group of kept dof of a shaft block that no matrix entry couples to the others (a
/// connected component of the blocks' sparsity): its own banded system.
#[derive(Debug, Clone)]
struct BandGroup {
    /// Order of the group's system.
    order: usize,
    /// Half-bandwidth in the group's order (largest |a - c| of a non-zero entry).
    bandwidth: usize,
    /// The entries that any of K, M, C, G, H has non-zero, built once per sweep.
    entries: Vec<BandEntry>,
    /// Positions in the group of the dof whose response is read (the coupling dof of every
    /// condensed coordinate, the observed dof): the rows a pole-residue form computes.
    rows: Vec<usize>,
    /// The positions of the coupling dof alone (what the problem without recovery reads).
    coupling_rows: Vec<usize>,
    /// Whether a pole-residue form of the group is tried (it would cost less per harmonic
    /// than the band LU: see `forms_pay`).
    use_forms: bool,
    /// Whether the spin enters the group (gyroscopic entries on a spinning shaft): then the
    /// spin over the frequency, hence the form, differs per harmonic.
    per_harmonic: bool,
    /// Candidate pairings of the group's dof into forward and backward whirl
    /// (`PoleResidue::new_split`): (x, y, +1) and (theta_y, theta_x, sigma) of every node, for
    /// either sign sigma of the rotations; empty if the group's dof do not pair up so.
    whirl_pairs: Vec<Vec<(usize, usize, f64)>>,
}

/// The whirl pairings of a group of block dof `list` (node-major, `DOF_PER_NODE` per node):
/// every node's x with its y and theta_y with theta_x, for both signs of the rotations; none
/// if a dof has no partner (an axial or torsional dof, or half of a pair missing).
fn whirl_pairs(list: &[usize]) -> Vec<Vec<(usize, usize, f64)>> {
    use crate::model::{Dof, DOF_PER_NODE};
    let position = |node: usize, dof: Dof| {
        list.iter()
            .position(|&i| i == DOF_PER_NODE * node + dof.index())
    };
    let mut candidates = Vec::new();
    for sigma in [-1.0, 1.0] {
        let mut pairs = Vec::new();
        for &i in list {
            let (node, dof) = (i / DOF_PER_NODE, Dof::ALL[i % DOF_PER_NODE]);
            let partner = match dof {
                Dof::Ux => (Dof::Uy, 1.0),
                Dof::Ry => (Dof::Rx, sigma),
                Dof::Uy | Dof::Rx => continue,
                Dof::Uz | Dof::Rz => return Vec::new(),
            };
            let (Some(p), Some(q)) = (position(node, dof), position(node, partner.0)) else {
                return Vec::new();
            };
            pairs.push((p, q, partner.1));
        }
        if 2 * pairs.len() != list.len() {
            return Vec::new();
        }
        candidates.push(pairs);
    }
    candidates
}

/// The groups of one shaft block and where each kept dof sits in them.
#[derive(Debug, Clone)]
struct ShaftBands {
    groups: Vec<BandGroup>,
    /// Block dof -> (group, position in the group), for the kept dof.
    place: Vec<Option<(usize, usize)>>,
}

/// The groups of a shaft block's `kept` dof, connected by `nonzero(i, j)` (block indices).
fn shaft_bands(
    block: &crate::model::ShaftBlock,
    kept: &[usize],
    nonzero: impl Fn(usize, usize) -> bool,
) -> ShaftBands {
    let n = block.mass.nrows();
    let mut place: Vec<Option<(usize, usize)>> = vec![None; n];
    let mut members: Vec<Vec<usize>> = Vec::new();
    // Flood fill over the kept dof; each group lists its dof in block order, which keeps the
    // relative order (hence every pivot choice) of the whole-block elimination.
    let mut group_of = vec![usize::MAX; n];
    for &seed in kept {
        if group_of[seed] != usize::MAX {
            continue;
        }
        let g = members.len();
        group_of[seed] = g;
        let mut stack = vec![seed];
        let mut list = Vec::new();
        while let Some(i) = stack.pop() {
            list.push(i);
            for &j in kept {
                if group_of[j] == usize::MAX && nonzero(i, j) {
                    group_of[j] = g;
                    stack.push(j);
                }
            }
        }
        list.sort_unstable();
        members.push(list);
    }
    let groups = members
        .iter()
        .enumerate()
        .map(|(g, list)| {
            for (a, &i) in list.iter().enumerate() {
                place[i] = Some((g, a));
            }
            let mut bandwidth = 0;
            for (a, &i) in list.iter().enumerate() {
                for (c, &j) in list.iter().enumerate() {
                    if nonzero(i, j) {
                        bandwidth = bandwidth.max(a.abs_diff(c));
                    }
                }
            }
            let shape = BandedMatrix::zeros(list.len(), bandwidth, bandwidth);
            let mut entries = Vec::new();
            for (a, &i) in list.iter().enumerate() {
                for (c, &j) in list.iter().enumerate() {
                    let parts = [
                        block.stiffness[(i, j)],
                        block.mass[(i, j)],
                        block.damping[(i, j)],
                        block.gyroscopic[(i, j)],
                        block.hysteretic[(i, j)],
                    ];
                    if parts.iter().any(|&v| v != 0.0) {
                        // Inside the band by construction of `bandwidth`.
                        if let Ok(index) = shape.storage_index(a, c) {
                            entries.push(BandEntry {
                                index,
                                parts: GroupEntry {
                                    row: a,
                                    col: c,
                                    stiffness: parts[0],
                                    mass: parts[1],
                                    damping: parts[2],
                                    gyroscopic: parts[3],
                                    hysteretic: parts[4],
                                },
                            });
                        }
                    }
                }
            }
            BandGroup {
                order: list.len(),
                bandwidth,
                entries,
                rows: Vec::new(),
                coupling_rows: Vec::new(),
                use_forms: false,
                per_harmonic: false,
                whirl_pairs: whirl_pairs(list),
            }
        })
        .collect();
    ShaftBands { groups, place }
}

/// Whether a pole-residue form of `group` costs less per harmonic than its band LU, with
/// `loads` force dof on the shaft and `columns` right-hand sides (complex multiply-adds: the
/// LU about n (b + 1) (2 b + 1) plus n (3 b + 1) per solve; the form 2n per input and per
/// row read, per column, plus a division per pole).
fn forms_pay(group: &BandGroup, loads: usize, columns: usize) -> bool {
    let (n, b) = (group.order, group.bandwidth);
    let band = n * (b + 1) * (2 * b + 1) + n * (3 * b + 1) * columns;
    let inputs = group.rows.len() + loads;
    let form = 2 * n * (inputs + group.rows.len()) * columns + 8 * n;
    !group.rows.is_empty() && form < band
}

/// Which factorisation [`Condensation`] uses for the shaft blocks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BlockPath {
    /// One band LU per independent group, assembled from the stored parts.
    Groups,
    /// One band LU per whole shaft block, assembled from the dense matrices (the reference).
    WholeBlock,
}

/// The structure-only results of one harmonic, summed over the shafts.
struct StructureResponse {
    /// alpha_s = W^T D^-1 W (row-major m x m).
    alpha_s: Vec<Complex64>,
    /// W^T D^-1 F.
    p_free: Vec<Complex64>,
    /// D^-1 W at the observed dof (row-major observed x m).
    xw_obs: Vec<Complex64>,
    /// D^-1 F at the observed dof.
    xf_obs: Vec<Complex64>,
}

/// What one harmonic contributes to a [`SpeedPoint`].
struct HarmonicData {
    receptance: Vec<Complex64>,
    linear_response: Vec<Complex64>,
    recovery: HarmonicRecovery,
    excitation: Vec<Complex64>,
}

/// One band group's storage and pivot buffers, lent to each of its factorisations and given
/// back (zeroed) after the solve.
struct BandBuffers {
    matrix: BandedMatrix,
    pivots: Vec<usize>,
    inv_diag: Vec<Complex64>,
}

impl BandBuffers {
    /// Zero-sized stand-in while the buffers are lent (allocates nothing).
    fn lent() -> Self {
        BandBuffers {
            matrix: BandedMatrix::zeros(0, 0, 0),
            pivots: Vec::new(),
            inv_diag: Vec::new(),
        }
    }
}

/// Per-task buffers of the harmonic solves, so that a harmonic allocates only what it
/// returns: the m x m LU of the Woodbury step and its small vectors and inverses, the
/// structure results, and per shaft and group the band buffers and right-hand sides.
struct HarmonicWorkspace {
    lu: DenseLu<Complex64>,
    bands: Vec<Vec<BandBuffers>>,
    /// The band factors of the shaft being solved (emptied per shaft, capacity kept).
    factors: Vec<Option<BandedLu>>,
    rhs: Vec<Vec<Vec<Complex64>>>,
    /// Modal coordinates of the pole-residue solves.
    modal: Vec<f64>,
    structure: StructureResponse,
    /// Mesh dynamic stiffness kappa_j, N/m (length m).
    kappa: Vec<Complex64>,
    /// Free response plus kinematic excitation at the mesh coordinates, m (length m).
    drive: Vec<Complex64>,
    /// kappa_j drive_j, N (length m).
    kappa_drive: Vec<Complex64>,
    /// Coupling correction of the observed responses (length observed).
    correction: Vec<Complex64>,
    /// (I + alpha_s kappa)^-1 and (I + kappa alpha_s)^-1, row-major m x m.
    a_inv: Vec<Complex64>,
    c_inv: Vec<Complex64>,
}

/// A [`HarmonicWorkspace`] lent by [`Condensation`]'s pool, returned to it on drop.
struct PooledWorkspace<'a> {
    ws: Option<HarmonicWorkspace>,
    pool: &'a Mutex<Vec<HarmonicWorkspace>>,
}

impl Drop for PooledWorkspace<'_> {
    fn drop(&mut self) {
        if let Some(ws) = self.ws.take() {
            self.pool.lock().unwrap_or_else(|e| e.into_inner()).push(ws);
        }
    }
}

/// The condensation of a model, with what is independent of speed computed once.
pub struct Condensation<'m> {
    model: &'m Model,
    /// Buffers of the harmonic solves, lent to one rayon task at a time.
    pool: Mutex<Vec<HarmonicWorkspace>>,
    observed: Vec<usize>,
    /// Fundamental as a multiple of the reference shaft speed.
    fundamental: Ratio,
    /// Number of harmonics of the fundamental.
    harmonics: usize,
    /// Mesh-frequency multiple of the fundamental, per mesh.
    mesh_order: Vec<u64>,
    /// The non-linear elements: mesh j on coordinate j, with its stiffness variation over
    /// the fundamental period.
    elements: Vec<NonlinearElement>,
    /// The condensed coordinates: mesh j is coordinate j, then ux and uy of every bearing in
    /// clearance (bearing order).
    coordinates: Vec<CondensedCoordinate>,
    /// Static (harmonic 0) data.
    alpha0: Vec<Complex64>,
    plin0: Vec<Complex64>,
    recovery0: HarmonicRecovery,
    /// AFT samples (0: the hb default).
    time_samples: usize,
    /// Per shaft: the independent groups of kept dof with their parts in band storage.
    bands: Vec<ShaftBands>,
    /// Per shaft: the block dof that are solved (those connected, through non-zero matrix
    /// entries, to a mesh, a force or an observed dof), in block order.
    kept: Vec<Vec<usize>>,
    /// Per shaft: block dof -> position among the kept dof.
    position: Vec<Vec<Option<usize>>>,
    /// Half-bandwidth of each reduced shaft block (largest |i - j| of a non-zero entry).
    bandwidth: Vec<usize>,
    /// Per shaft and group, the pole-residue forms: per harmonic (index k - 1) or one for all;
    /// `None` where the form failed its check (the band LU is used); empty where forms do not
    /// pay. Built on the first speed asked for ([`Condensation::ensure_forms`]), outside the
    /// parallel harmonics.
    forms: OnceLock<Vec<Vec<Vec<Option<PoleResidue>>>>>,
}

/// The non-linear element of every mesh: mesh j on coordinate j, its force law and the
/// mesh-harmonic series K_h of k(t) - k_h as real coefficients of the fundamental (harmonic h
/// of mesh j is harmonic h mesh_order[j] of the fundamental), up to harmonic `harmonics`.
fn mesh_elements(model: &Model, mesh_order: &[u64], harmonics: usize) -> Vec<NonlinearElement> {
    model
        .meshes
        .iter()
        .zip(mesh_order)
        .enumerate()
        .map(|(j, (mesh, &order))| {
            let mut stiffness_variation_n_per_m = Vec::new();
            if mesh.has_varying_stiffness() {
                let mut c = vec![0.0; 2 * harmonics + 1];
                // Harmonics of the record frequency (mesh frequency / N), as the STE.
                let order = order / mesh.record_mesh_cycles.max(1);
                for (i, k) in mesh.stiffness_variation_n_per_m.iter().enumerate() {
                    let at = (i + 1) * order as usize;
                    if at <= harmonics {
                        c[2 * at - 1] = k.re;
                        c[2 * at] = k.im;
                    }
                }
                stiffness_variation_n_per_m = c;
            }
            NonlinearElement::Mesh(MeshContact {
                coordinate: j,
                force: mesh.force(),
                stiffness_variation_n_per_m,
            })
        })
        .collect()
}

/// A condensed non-linear coordinate q = w . x with the linear coupling kappa = k + i w c that
/// the condensation takes out of the blocks (a mesh: its coupling vector, mean stiffness and
/// damping), or none (a bearing's ux or uy: its linear stiffness and damping stay in the
/// shaft block, only the clearance's correction acts on the coordinate).
#[derive(Debug, Clone)]
struct CondensedCoordinate {
    /// (global dof, dq/dx) pairs.
    coupling: Vec<(usize, f64)>,
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
}

/// The condensed coordinates of `model`: every mesh, then ux and uy of every bearing in
/// clearance.
fn condensed_coordinates(model: &Model) -> Vec<CondensedCoordinate> {
    let mut out: Vec<CondensedCoordinate> = model
        .meshes
        .iter()
        .map(|mesh| CondensedCoordinate {
            coupling: mesh.coupling.clone(),
            stiffness_n_per_m: mesh.stiffness_n_per_m,
            damping_n_s_per_m: mesh.damping_n_s_per_m,
        })
        .collect();
    for (_, b, _) in model.clearance_bearings() {
        for dof in [b.dof_x, b.dof_y] {
            out.push(CondensedCoordinate {
                coupling: vec![(dof, 1.0)],
                stiffness_n_per_m: 0.0,
                damping_n_s_per_m: 0.0,
            });
        }
    }
    out
}

/// The clearance element of every bearing in clearance, on the coordinates after the `meshes`
/// mesh coordinates (ux, uy in bearing order).
fn bearing_elements(model: &Model, meshes: usize) -> Vec<NonlinearElement> {
    model
        .clearance_bearings()
        .enumerate()
        .map(|(i, (_, _, law))| {
            NonlinearElement::Bearing(BearingContact {
                coordinates: [meshes + 2 * i, meshes + 2 * i + 1],
                law,
            })
        })
        .collect()
}

/// Where a shaft solve failed: the shaft and the frequency `w` (rad/s).
fn shaft_context(shaft: &crate::model::ShaftModel, w: f64) -> String {
    format!(
        "dynamic stiffness of shaft \"{}\" at {:.1} Hz",
        shaft.name,
        w / (2.0 * std::f64::consts::PI)
    )
}

/// Rejects a shaft's dynamic stiffness whose smallest over largest pivot `ratio` is below
/// 1e-14 (singular or nearly so: a block resonance without damping).
fn check_pivots(ratio: f64, context: impl Fn() -> String) -> Result<(), ModelError> {
    if ratio < 1e-14 {
        return Err(ModelError::numerics(
            context(),
            "the matrix is singular or nearly so",
        ));
    }
    Ok(())
}

fn cz(re: f64) -> Complex64 {
    Complex64::new(re, 0.0)
}

/// The inverse of a small complex matrix (row-major m x m, m = the mesh count, the size of
/// `lu`), or `None` if it is singular or nearly so (see [`DenseLu::factor`]).
/// Factorises I + P in `lu` (n = m), P_ij = `product(i, j)`, and writes the inverse into
/// `inverse` if one is asked for; false if the matrix is singular. No meshes (a plain rotor):
/// the 0 x 0 matrix, which is its own inverse.
fn factor_coupled(
    lu: &mut DenseLu<Complex64>,
    m: usize,
    product: impl Fn(usize, usize) -> Complex64,
    inverse: Option<&mut [Complex64]>,
) -> bool {
    if m == 0 {
        return true;
    }
    let a = lu.matrix_mut();
    for i in 0..m {
        for j in 0..m {
            a[i * m + j] = product(i, j);
        }
        a[i * m + i] += 1.0;
    }
    if !lu.factor() {
        return false;
    }
    if let Some(inverse) = inverse {
        lu.inverse_into(inverse);
    }
    true
}

fn matmul(
    a: &[Complex64],
    b: &[Complex64],
    rows: usize,
    inner: usize,
    cols: usize,
) -> Vec<Complex64> {
    let mut c = vec![cz(0.0); rows * cols];
    matmul_into(a, b, rows, inner, cols, &mut c);
    c
}

/// [`matmul`] into `c` (length rows x cols, overwritten).
fn matmul_into(
    a: &[Complex64],
    b: &[Complex64],
    rows: usize,
    inner: usize,
    cols: usize,
    c: &mut [Complex64],
) {
    c.fill(cz(0.0));
    for i in 0..rows {
        for k in 0..inner {
            let aik = a[i * inner + k];
            for j in 0..cols {
                c[i * cols + j] += aik * b[k * cols + j];
            }
        }
    }
}

impl<'m> Condensation<'m> {
    /// Prepare the condensation of `model`, recovering the dof listed in `observed`.
    /// `time_samples` is the AFT sample count (0: automatic).
    pub fn new(
        model: &'m Model,
        observed: Vec<usize>,
        time_samples: usize,
    ) -> Result<Self, ModelError> {
        Self::with_period(model, observed, time_samples, 1)
    }

    /// The condensation for responses of `period` fundamental periods (a period-n motion
    /// after period doublings): the fundamental is divided by `period` and the harmonics
    /// multiplied by it, so that the same highest frequency is balanced; the excitations sit
    /// on every `period`-th harmonic. `time_samples` 0 chooses the default for the larger
    /// harmonic count.
    pub fn with_period(
        model: &'m Model,
        observed: Vec<usize>,
        time_samples: usize,
        period: u64,
    ) -> Result<Self, ModelError> {
        if period == 0 {
            return Err(ModelError::input("period", "must be at least 1"));
        }
        // Fundamental: the largest frequency of which every excitation is a whole multiple.
        // Without meshes (a plain rotor) the shaft speed, 1x, takes the place of the mesh
        // frequency: the harmonics are its orders.
        let base: Vec<Ratio> = if model.meshes.is_empty() {
            vec![Ratio::new(1, 1)]
        } else {
            model.meshes.iter().map(|m| m.mesh_frequency).collect()
        };
        let mut freqs = base.clone();
        for m in &model.meshes {
            freqs.extend(m.eccentricities.iter().map(|e| e.frequency));
            // A hunting-cycle STE (tooth spacing errors) repeats at mesh frequency / N.
            if m.record_mesh_cycles > 1 {
                freqs.push(m.record_frequency());
            }
        }
        freqs.extend(model.forces.iter().map(|f| f.frequency));
        let common = freqs[1..].iter().fold(freqs[0], |a, &b| a.gcd(b));
        let fundamental = common.times(Ratio::new(1, period));
        let time_samples = time_samples * period as usize;
        let mesh_order: Vec<u64> = model
            .meshes
            .iter()
            .map(|m| m.mesh_frequency.divide_exact(fundamental).unwrap_or(1))
            .collect();
        let max_order = base
            .iter()
            .map(|f| f.divide_exact(fundamental).unwrap_or(1))
            .max()
            .unwrap_or(1) as usize;
        let harmonics = model.mesh_harmonics * max_order;
        // The documented cap of analysis.harmonics (200) holds for the harmonics balanced over
        // one period of the excitations: a shaft-order excitation makes the fundamental the
        // shaft frequency and multiplies them by the mesh order (10 mesh harmonics of a
        // 25-tooth pinion: 250), at a cost that grows like their square.
        let per_period = harmonics / period as usize;
        if per_period > MAX_BALANCED_HARMONICS {
            let mesh_order_1 = max_order / period as usize;
            let fits = (MAX_BALANCED_HARMONICS / mesh_order_1.max(1)).max(1);
            // Which excitations set so low a fundamental: the meshes' own frequencies (tooth
            // counts that share little) or shaft-order excitations.
            let mesh_common = base[1..].iter().fold(base[0], |a, &b| a.gcd(b));
            let message = if model.meshes.len() > 1 && mesh_common == common {
                let list = model
                    .meshes
                    .iter()
                    .map(|m| format!("\"{}\" {:.4}", m.name, m.mesh_frequency.value()))
                    .collect::<Vec<_>>()
                    .join(", ");
                format!(
                    "the excitations need {per_period} harmonics of their common fundamental ({} mesh harmonics x mesh order {mesh_order_1}: the mesh frequencies, {list} x the driver speed, have the common fundamental {:.4} x the driver speed), above the cap of {MAX_BALANCED_HARMONICS}; use at most {fits} mesh harmonics, or tooth counts whose mesh frequencies share a larger common divisor",
                    model.mesh_harmonics,
                    common.value(),
                )
            } else {
                format!(
                    "the excitations need {per_period} harmonics of their common fundamental ({} mesh harmonics x mesh order {mesh_order_1}: the shaft-order excitations make the fundamental {:.4} x the driver speed), above the cap of {MAX_BALANCED_HARMONICS}; use at most {fits} mesh harmonics, or drop or change the shaft-order excitations (eccentricities, unbalances, torque fluctuations) so that their orders share more with the mesh frequency",
                    model.mesh_harmonics,
                    common.value(),
                )
            };
            return Err(ModelError::input("analysis.harmonics", message));
        }
        for f in &freqs {
            let order = f.divide_exact(fundamental).unwrap_or(0) as usize;
            if order > harmonics {
                return Err(ModelError::input(
                    "torque_fluctuations",
                    format!(
                        "an excitation at {} times the driver speed lies above the highest harmonic kept ({} x {}); raise analysis.harmonics",
                        f.value(),
                        model.mesh_harmonics,
                        if model.meshes.is_empty() { "the shaft speed" } else { "mesh frequency" }
                    ),
                ));
            }
        }
        let n = model.dof_count();
        let coordinates = condensed_coordinates(model);
        let m = coordinates.len();
        let statics = StaticSolver::new(model)?;
        let mut rhs = Mat::<f64>::zeros(n, m + 1);
        for (j, mesh) in coordinates.iter().enumerate() {
            for &(i, c) in &mesh.coupling {
                rhs[(i, j)] += c;
            }
        }
        for i in 0..n {
            rhs[(i, m)] = model.static_force[i];
        }
        let x = statics.solve(&rhs)?;
        let mut alpha0 = vec![cz(0.0); m * m];
        let mut plin0 = vec![cz(0.0); m];
        for (a, mesh) in coordinates.iter().enumerate() {
            for &(i, c) in &mesh.coupling {
                for b in 0..m {
                    alpha0[a * m + b] += cz(c * x[(i, b)]);
                }
                plin0[a] += cz(c * x[(i, m)]);
            }
        }
        let recovery0 = HarmonicRecovery {
            x_lin: observed.iter().map(|&i| cz(x[(i, m)])).collect(),
            x_w: observed
                .iter()
                .flat_map(|&i| (0..m).map(move |b| (i, b)))
                .map(|(i, b)| cz(x[(i, b)]))
                .collect(),
        };
        // Dof connected to nothing excited or observed (e.g. the free tilt of a rigid gear on
        // plain bearings, whose gyroscopic block is singular at w = W Ip / Id) are left out of
        // the block solves: their response is zero and they would only make D singular.
        let mut kept = Vec::new();
        let mut bands = Vec::new();
        let mut position = Vec::new();
        let mut bandwidth = Vec::new();
        for sh in &model.shafts {
            let b = &sh.block;
            let n = sh.dofs.len();
            let nonzero = |i: usize, j: usize| {
                [
                    &b.mass,
                    &b.damping,
                    &b.gyroscopic,
                    &b.hysteretic,
                    &b.stiffness,
                ]
                .iter()
                .any(|mat| mat[(i, j)] != 0.0 || mat[(j, i)] != 0.0)
            };
            let mut reached = vec![false; n];
            let mut stack: Vec<usize> = Vec::new();
            let seeds = coordinates
                .iter()
                .flat_map(|mesh| mesh.coupling.iter().map(|&(i, _)| i))
                .chain(model.forces.iter().map(|f| f.dof))
                .chain(observed.iter().copied());
            for g in seeds {
                if sh.dofs.contains(&g) && !reached[g - sh.dofs.start] {
                    reached[g - sh.dofs.start] = true;
                    stack.push(g - sh.dofs.start);
                }
            }
            while let Some(i) = stack.pop() {
                for j in 0..n {
                    if !reached[j] && nonzero(i, j) {
                        reached[j] = true;
                        stack.push(j);
                    }
                }
            }
            let k: Vec<usize> = (0..n).filter(|&i| reached[i]).collect();
            let mut pos = vec![None; n];
            for (a, &i) in k.iter().enumerate() {
                pos[i] = Some(a);
            }
            let mut w = 0;
            for (a, &i) in k.iter().enumerate() {
                for (c, &j) in k.iter().enumerate() {
                    if nonzero(i, j) {
                        w = w.max(a.abs_diff(c));
                    }
                }
            }
            let mut shaft_band = shaft_bands(b, &k, nonzero);
            let coupled = coordinates
                .iter()
                .flat_map(|c| c.coupling.iter().map(|&(i, _)| i));
            for (i, is_coupling) in coupled
                .map(|i| (i, true))
                .chain(observed.iter().map(|&i| (i, false)))
            {
                if sh.dofs.contains(&i) {
                    if let Some((g, a)) = shaft_band.place[i - sh.dofs.start] {
                        shaft_band.groups[g].rows.push(a);
                        if is_coupling {
                            shaft_band.groups[g].coupling_rows.push(a);
                        }
                    }
                }
            }
            let loads = model
                .forces
                .iter()
                .filter(|f| sh.dofs.contains(&f.dof))
                .count();
            for group in &mut shaft_band.groups {
                group.rows.sort_unstable();
                group.rows.dedup();
                group.coupling_rows.sort_unstable();
                group.coupling_rows.dedup();
                group.use_forms = forms_pay(group, loads, m + 1);
                group.per_harmonic = sh.speed_ratio != 0.0
                    && group.entries.iter().any(|e| e.parts.gyroscopic != 0.0);
            }
            bands.push(shaft_band);
            kept.push(k);
            position.push(pos);
            bandwidth.push(w);
        }
        Ok(Condensation {
            forms: OnceLock::new(),
            pool: Mutex::new(Vec::new()),
            bands,
            kept,
            position,
            bandwidth,
            model,
            observed,
            fundamental,
            harmonics,
            elements: {
                let mut elements = mesh_elements(model, &mesh_order, harmonics);
                elements.extend(bearing_elements(model, model.meshes.len()));
                elements
            },
            coordinates,
            mesh_order,
            alpha0,
            plin0,
            recovery0,
            time_samples,
        })
    }

    /// Builds the pole-residue forms of every group where they pay, once. They are computed
    /// before any lock is taken and only then stored: faer's eigen-solution may run on rayon,
    /// whose waiting threads take other tasks, and building inside `OnceLock::get_or_init`
    /// from the parallel harmonics could re-enter the initialisation on the same thread (a
    /// deadlock). Two callers racing both build; one result is kept.
    fn ensure_forms(&self) -> &[Vec<Vec<Option<PoleResidue>>>] {
        if let Some(forms) = self.forms.get() {
            return forms;
        }
        // Every shaft's forms at once: their harmonics are one pool of parallel work.
        let built: Vec<Vec<Vec<Option<PoleResidue>>>> = self
            .bands
            .par_iter()
            .zip(self.model.shafts.par_iter())
            .map(|(sb, shaft)| {
                sb.groups
                    .iter()
                    .map(|group| {
                        if !group.use_forms {
                            return Vec::new();
                        }
                        let entries: Vec<GroupEntry> =
                            group.entries.iter().map(|e| e.parts).collect();
                        let count = if group.per_harmonic {
                            self.harmonics
                        } else {
                            1
                        };
                        (1..=count)
                            .into_par_iter()
                            .map(|k| {
                                // Spin over the harmonic's frequency: Omega_s / w = ratio / (k f).
                                let beta = if group.per_harmonic {
                                    shaft.speed_ratio / (k as f64 * self.fundamental.value())
                                } else {
                                    0.0
                                };
                                // The whirl split where the group has that structure
                                // exactly (a quarter of the eigen-solution), else the whole.
                                group
                                    .whirl_pairs
                                    .iter()
                                    .find_map(|pairs| {
                                        PoleResidue::new_split(group.order, &entries, beta, pairs)
                                    })
                                    .or_else(|| PoleResidue::new(group.order, &entries, beta))
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        self.forms.get_or_init(|| built)
    }

    /// The pole-residue form of group `g` of shaft `si` at harmonic `k` (1-based), if it has
    /// one (else the group keeps its band LU). [`Condensation::ensure_forms`] must have run.
    fn form(&self, si: usize, g: usize, k: usize) -> Option<&PoleResidue> {
        let group = &self.bands[si].groups[g];
        let slot = if group.per_harmonic {
            k.checked_sub(1)?
        } else {
            0
        };
        self.forms.get()?.get(si)?.get(g)?.get(slot)?.as_ref()
    }

    /// How many groups use a pole-residue form at harmonic `k` (1-based), per shaft (for
    /// diagnostics, benchmarks and tests).
    pub fn pole_residue_groups(&self, k: usize) -> Vec<usize> {
        self.ensure_forms();
        (0..self.bands.len())
            .map(|si| {
                (0..self.bands[si].groups.len())
                    .filter(|&g| self.form(si, g, k).is_some())
                    .count()
            })
            .collect()
    }

    /// Number of harmonics of the fundamental that are balanced.
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// Fundamental as a multiple of the driver speed.
    pub fn fundamental(&self) -> Ratio {
        self.fundamental
    }

    /// Which harmonic of the fundamental is the first mesh-frequency harmonic of each mesh.
    pub fn mesh_orders(&self) -> &[u64] {
        &self.mesh_order
    }

    /// The non-linear elements of every speed's problem: mesh j on coordinate j, with its
    /// force law and stiffness variation over the fundamental period (the same at every
    /// speed).
    pub fn elements(&self) -> &[NonlinearElement] {
        &self.elements
    }

    /// (order, half-bandwidth) of each independent group of kept dof, per shaft: the banded
    /// systems [`Condensation::at`] factorises at every harmonic (for diagnostics and
    /// benchmarks).
    pub fn block_groups(&self) -> Vec<Vec<(usize, usize)>> {
        self.bands
            .iter()
            .map(|sb| sb.groups.iter().map(|g| (g.order, g.bandwidth)).collect())
            .collect()
    }

    /// The observed dof (global indices), in the order of the recovery vectors.
    pub fn observed(&self) -> &[usize] {
        &self.observed
    }

    /// Fundamental (rad/s) at a driver speed (rpm).
    pub fn fundamental_rad_s(&self, speed_rpm: f64) -> f64 {
        Model::reference_speed_rad_s(speed_rpm) * self.fundamental.value()
    }

    /// Condensed problem and recovery data at one driver speed (rpm): one band LU per
    /// independent group of each shaft block, assembled from the parts stored once per sweep.
    pub fn at(&self, speed_rpm: f64) -> Result<SpeedPoint, ModelError> {
        self.at_with(speed_rpm, BlockPath::Groups, true)
    }

    /// The condensed problem alone at one driver speed (rpm): what [`Condensation::at`]
    /// gives as its `problem`, bit for bit, without solving for the observed dof (the
    /// continuation's predictors, correctors and derivatives need no recovery).
    pub fn problem_at(&self, speed_rpm: f64) -> Result<HarmonicProblem, ModelError> {
        self.at_with(speed_rpm, BlockPath::Groups, false)
            .map(|p| p.problem)
    }

    /// The same as [`Condensation::at`] through one band LU per whole shaft block assembled
    /// from the dense matrices at every speed and harmonic (the path before issue 11): the
    /// reference of the tests of the faster path, slower but otherwise interchangeable.
    pub fn at_reference(&self, speed_rpm: f64) -> Result<SpeedPoint, ModelError> {
        self.at_with(speed_rpm, BlockPath::WholeBlock, true)
    }

    /// The responses of the observed dof at one driver speed (rpm), per harmonic 0..=K,
    /// without a harmonic-balance problem: the whole answer for a model without meshes (a
    /// plain rotor, whose response is the linear one), for which [`Condensation::at`] has no
    /// non-linear coordinate to make a problem of.
    pub fn recovery_at(&self, speed_rpm: f64) -> Result<Vec<HarmonicRecovery>, ModelError> {
        let mut recovery = vec![self.recovery0.clone()];
        for data in self.harmonic_data(speed_rpm, BlockPath::Groups, true) {
            recovery.push(data?.recovery);
        }
        Ok(recovery)
    }

    /// The data of harmonics 1..=K at one driver speed, in harmonic order.
    fn harmonic_data(
        &self,
        speed_rpm: f64,
        path: BlockPath,
        recover: bool,
    ) -> Vec<Result<HarmonicData, ModelError>> {
        if path == BlockPath::Groups {
            self.ensure_forms();
        }
        // The harmonics are independent: in parallel, one workspace per rayon task (the
        // arclength continuation asks for one speed at a time, so this is where a second
        // thread finds work in the traced sweep). Results are kept in harmonic order and the
        // first failing harmonic is the one reported, as on one thread.
        (1..=self.harmonics)
            .into_par_iter()
            .map_init(
                || self.pooled_workspace(),
                |ws, k| {
                    let ws = ws
                        .ws
                        .as_mut()
                        .expect("a pooled workspace is lent until drop");
                    self.harmonic(k, speed_rpm, path, recover, ws)
                },
            )
            .collect()
    }

    /// The speed point through `path`; without `recover` only the problem (the recovery
    /// data are left empty and the observed dof are not solved for where that saves work).
    fn at_with(
        &self,
        speed_rpm: f64,
        path: BlockPath,
        recover: bool,
    ) -> Result<SpeedPoint, ModelError> {
        let m = self.coordinates.len();
        let w0 = self.fundamental_rad_s(speed_rpm);
        let mut receptance = vec![self.alpha0.clone()];
        let mut linear_response = vec![self.plin0.clone()];
        let mut recovery = vec![self.recovery0.clone()];
        let mut excitation = vec![vec![cz(0.0); m]];
        for data in self.harmonic_data(speed_rpm, path, recover) {
            let data = data?;
            receptance.push(data.receptance);
            linear_response.push(data.linear_response);
            recovery.push(data.recovery);
            excitation.push(data.excitation);
        }
        let mut problem = HarmonicProblem::new(
            self.harmonics,
            self.elements.clone(),
            w0,
            receptance,
            linear_response,
        )
        .map_err(|e| match e {
            // Element j < meshes is mesh j, then the bearings in clearance: name the field.
            HbError::InvalidElement { element, reason } => {
                let meshes = self.model.meshes.len();
                let field = if element < meshes {
                    format!("meshes[{element}]")
                } else {
                    // An element past the clearance bearings would be a condensation bug:
                    // name the table rather than a wrong bearing.
                    match self.model.clearance_bearings().nth(element - meshes) {
                        Some((i, _, _)) => format!("bearings[{i}].radial_clearance_m"),
                        None => "bearings".to_string(),
                    }
                };
                ModelError::input(field, reason)
            }
            e => ModelError::numerics("harmonic problem", e.to_string()),
        })?;
        if self.time_samples > 0 {
            problem = problem
                .with_time_samples(self.time_samples)
                .map_err(|e| ModelError::input("analysis.time_samples", e.to_string()))?;
        }
        Ok(SpeedPoint {
            speed_rpm,
            problem,
            recovery,
            excitation,
            mesh_orders: self.mesh_order.clone(),
        })
    }

    /// A workspace from the pool (a new one if every pooled one is in use); it goes back to
    /// the pool when the task ends, so a sweep allocates about one per thread instead of a
    /// few per speed.
    fn pooled_workspace(&self) -> PooledWorkspace<'_> {
        // A poisoned pool only means another task panicked; its buffers are still buffers.
        let ws = self
            .pool
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_else(|| self.workspace());
        PooledWorkspace {
            ws: Some(ws),
            pool: &self.pool,
        }
    }

    /// Buffers of one harmonic's solves, reused over the harmonics one task computes.
    fn workspace(&self) -> HarmonicWorkspace {
        let m = self.coordinates.len();
        HarmonicWorkspace {
            lu: DenseLu::new(m),
            bands: self
                .bands
                .iter()
                .map(|sb| {
                    sb.groups
                        .iter()
                        .map(|g| BandBuffers {
                            matrix: BandedMatrix::zeros(g.order, g.bandwidth, g.bandwidth),
                            pivots: Vec::with_capacity(g.order),
                            inv_diag: Vec::with_capacity(g.order),
                        })
                        .collect()
                })
                .collect(),
            factors: Vec::new(),
            rhs: self
                .bands
                .iter()
                .map(|sb| {
                    sb.groups
                        .iter()
                        .map(|g| vec![cz(0.0); g.order * (m + 1)])
                        .collect()
                })
                .collect(),
            modal: Vec::new(),
            structure: self.structure_zeros(),
            kappa: vec![cz(0.0); m],
            drive: vec![cz(0.0); m],
            kappa_drive: vec![cz(0.0); m],
            correction: vec![cz(0.0); self.observed.len()],
            a_inv: vec![cz(0.0); m * m],
            c_inv: vec![cz(0.0); m * m],
        }
    }

    /// Receptance, linear response, recovery data and excitation of harmonic `k` >= 1 at
    /// driver speed `speed_rpm` (rpm).
    fn harmonic(
        &self,
        k: usize,
        speed_rpm: f64,
        path: BlockPath,
        recover: bool,
        ws: &mut HarmonicWorkspace,
    ) -> Result<HarmonicData, ModelError> {
        let model = self.model;
        let m = self.coordinates.len();
        let n_obs = self.observed.len();
        let spin = Model::reference_speed_rad_s(speed_rpm);
        let w0 = self.fundamental_rad_s(speed_rpm);
        let w = k as f64 * w0;
        let order = self.fundamental.times(Ratio::new(k as u64, 1));
        // Kinematic excitation e_j of each mesh coordinate at this harmonic.
        let mut e = vec![cz(0.0); m];
        for (j, mesh) in model.meshes.iter().enumerate() {
            let mo = self.mesh_order[j] as usize;
            // The STE's harmonics are of the record frequency (mesh frequency / N).
            let mo = mo / mesh.record_mesh_cycles.max(1) as usize;
            if k % mo == 0 {
                if let Some(ste) = mesh.ste_harmonics_m.get(k / mo - 1) {
                    e[j] -= ste;
                }
            }
            for ecc in &mesh.eccentricities {
                if ecc.frequency == order {
                    e[j] += ecc.amplitude_m;
                }
            }
        }
        match path {
            BlockPath::Groups => self.structure_groups(k, w, spin, order, recover, ws)?,
            BlockPath::WholeBlock => ws.structure = self.structure_whole_block(w, spin, order)?,
        }
        let HarmonicWorkspace {
            lu,
            structure,
            kappa,
            drive,
            kappa_drive,
            correction,
            a_inv,
            c_inv,
            ..
        } = ws;
        let StructureResponse {
            alpha_s,
            p_free,
            xw_obs,
            xf_obs,
        } = &*structure;
        for (kappa, mesh) in kappa.iter_mut().zip(&self.coordinates) {
            *kappa = Complex64::new(mesh.stiffness_n_per_m, w * mesh.damping_n_s_per_m);
        }
        let kappa = &*kappa;
        let singular = || {
            ModelError::numerics(
                "mesh condensation",
                format!("singular coupled receptance at harmonic {k}, {speed_rpm} rpm"),
            )
        };
        // A = I + alpha_s kappa ; C = I + kappa alpha_s.
        let a_product = |i: usize, j: usize| alpha_s[i * m + j] * kappa[j];
        if !factor_coupled(lu, m, a_product, Some(a_inv)) {
            return Err(singular());
        }
        let alpha = matmul(a_inv, alpha_s, m, m, m);
        for ((d, a), b) in drive.iter_mut().zip(p_free).zip(&e) {
            *d = a + b;
        }
        let plin = matmul(a_inv, drive, m, m, 1);
        // Factorised without recovery too (the problem alone fails where `at` does), but
        // inverted only for the recovery, its one use.
        let c_product = |i: usize, j: usize| kappa[i] * alpha_s[i * m + j];
        if !factor_coupled(lu, m, c_product, recover.then_some(&mut c_inv[..])) {
            return Err(singular());
        }
        if !recover {
            return Ok(HarmonicData {
                receptance: alpha,
                linear_response: plin,
                recovery: HarmonicRecovery {
                    x_lin: Vec::new(),
                    x_w: Vec::new(),
                },
                excitation: e,
            });
        }
        let xw_tilde = matmul(xw_obs, c_inv, n_obs, m, m);
        for ((kd, a), b) in kappa_drive.iter_mut().zip(kappa).zip(&*drive) {
            *kd = a * b;
        }
        matmul_into(&xw_tilde, kappa_drive, n_obs, m, 1, correction);
        let x_lin: Vec<Complex64> = xf_obs
            .iter()
            .zip(&*correction)
            .map(|(a, b)| a - b)
            .collect();
        Ok(HarmonicData {
            receptance: alpha,
            linear_response: plin,
            recovery: HarmonicRecovery {
                x_lin,
                x_w: xw_tilde,
            },
            excitation: e,
        })
    }

    /// Fills the right-hand sides of shaft `shaft` at excitation order `order` (driver spin
    /// `spin`, rad/s): column j < m the coupling vector of mesh j, column m the forces, through
    /// `add(place, column, value)` for every dof that `place` maps into the solved systems.
    /// Returns whether anything loads the shaft (else its response is zero).
    fn load_shaft<P: Copy>(
        &self,
        shaft: &crate::model::ShaftModel,
        spin: f64,
        order: Ratio,
        place: impl Fn(usize) -> Option<P>,
        mut add: impl FnMut(P, usize, Complex64),
    ) -> bool {
        let model = self.model;
        let m = self.coordinates.len();
        let r = &shaft.dofs;
        let mut touched = false;
        for (j, mesh) in self.coordinates.iter().enumerate() {
            for &(i, c) in &mesh.coupling {
                if let Some(at) = place(i) {
                    add(at, j, cz(c));
                    touched = true;
                }
            }
        }
        for f in &model.forces {
            if f.frequency == order && r.contains(&f.dof) {
                let scale = if f.unbalance {
                    let ws = model.shafts[f.shaft].speed_ratio * spin;
                    ws * ws
                } else {
                    1.0
                };
                if let Some(at) = place(f.dof) {
                    add(at, m, f.amplitude * scale);
                    touched = true;
                }
            }
        }
        touched
    }

    /// Adds shaft `r`'s part of alpha_s and W^T D^-1 F, and its observed responses, from
    /// `at(i, column)`: the solution of right-hand side `column` at global dof `i`.
    fn gather_shaft(
        &self,
        r: &std::ops::Range<usize>,
        at: impl Fn(usize, usize) -> Complex64,
        recover: bool,
        out: &mut StructureResponse,
    ) {
        let m = self.coordinates.len();
        for (a, mesh) in self.coordinates.iter().enumerate() {
            for &(i, c) in &mesh.coupling {
                if r.contains(&i) {
                    for bb in 0..m {
                        out.alpha_s[a * m + bb] += at(i, bb) * c;
                    }
                    out.p_free[a] += at(i, m) * c;
                }
            }
        }
        if !recover {
            return;
        }
        for (o, &i) in self.observed.iter().enumerate() {
            if r.contains(&i) {
                for bb in 0..m {
                    out.xw_obs[o * m + bb] = at(i, bb);
                }
                out.xf_obs[o] = at(i, m);
            }
        }
    }

    /// Zeroed structure results for this model's meshes and observed dof.
    fn structure_zeros(&self) -> StructureResponse {
        let m = self.coordinates.len();
        let n_obs = self.observed.len();
        StructureResponse {
            alpha_s: vec![cz(0.0); m * m],
            p_free: vec![cz(0.0); m],
            xw_obs: vec![cz(0.0); n_obs * m],
            xf_obs: vec![cz(0.0); n_obs],
        }
    }

    /// The structure-only solves of one harmonic (frequency `w`, rad/s, driver spin `spin`,
    /// rad/s, excitation order `order`) through one band LU per whole shaft block.
    fn structure_whole_block(
        &self,
        w: f64,
        spin: f64,
        order: Ratio,
    ) -> Result<StructureResponse, ModelError> {
        let m = self.coordinates.len();
        let mut out = self.structure_zeros();
        for (si, shaft) in self.model.shafts.iter().enumerate() {
            let r = shaft.dofs.clone();
            let b = &shaft.block;
            let omega_s = shaft.speed_ratio * spin;
            let bw = self.bandwidth[si];
            let kept = &self.kept[si];
            let pos = &self.position[si];
            let ns = kept.len();
            if ns == 0 {
                continue;
            }
            let d = BandedMatrix::from_dense_fn(ns, bw, bw, |a, c| {
                let (i, j) = (kept[a], kept[c]);
                Complex64::new(
                    b.stiffness[(i, j)] - w * w * b.mass[(i, j)],
                    b.hysteretic[(i, j)] + w * (b.damping[(i, j)] + omega_s * b.gyroscopic[(i, j)]),
                )
            });
            let place = |i: usize| r.contains(&i).then(|| pos[i - r.start]).flatten();
            // Right-hand sides, column-major ns x (m + 1): the m mesh vectors, then the forces.
            let mut rhs = vec![cz(0.0); ns * (m + 1)];
            if !self.load_shaft(shaft, spin, order, place, |a, column, v| {
                rhs[column * ns + a] += v
            }) {
                continue;
            }
            let context = || shaft_context(shaft, w);
            let lu =
                BandedLu::factor(d).map_err(|e| ModelError::numerics(context(), e.to_string()))?;
            check_pivots(lu.pivot_ratio(), context)?;
            lu.solve_many_in_place(&mut rhs, m + 1)
                .map_err(|e| ModelError::numerics(context(), e.to_string()))?;
            let at = |i: usize, c: usize| place(i).map(|a| rhs[c * ns + a]).unwrap_or_default();
            self.gather_shaft(&r, at, true, &mut out);
        }
        Ok(out)
    }

    /// The structure-only solves of harmonic `k` (frequency `w`, rad/s, driver spin `spin`,
    /// rad/s, excitation order `order`) per independent group: through the group's
    /// pole-residue form where it has one, else one band LU with the group's matrix combined
    /// from the stored parts into the workspace's band storage, solved in its right-hand
    /// sides. Errors and singularity judgement are those of the whole block: the smallest
    /// over the largest pivot of its loaded band groups, and no form evaluated at a pole (a
    /// group that nothing loads at harmonic `k` responds with zeros and is not factorised).
    fn structure_groups(
        &self,
        k: usize,
        w: f64,
        spin: f64,
        order: Ratio,
        recover: bool,
        ws: &mut HarmonicWorkspace,
    ) -> Result<(), ModelError> {
        let m = self.coordinates.len();
        let HarmonicWorkspace {
            bands: buffers,
            factors,
            rhs,
            modal,
            structure: out,
            ..
        } = ws;
        // Zero as `structure_zeros` (the observed parts are written only with recovery).
        out.alpha_s.fill(cz(0.0));
        out.p_free.fill(cz(0.0));
        out.xw_obs.fill(cz(0.0));
        out.xf_obs.fill(cz(0.0));
        for (si, shaft) in self.model.shafts.iter().enumerate() {
            let r = shaft.dofs.clone();
            let bands = &self.bands[si];
            if bands.groups.is_empty() {
                continue;
            }
            let place = |i: usize| r.contains(&i).then(|| bands.place[i - r.start]).flatten();
            let rhs = &mut rhs[si];
            for column in rhs.iter_mut() {
                column.fill(cz(0.0));
            }
            if !self.load_shaft(shaft, spin, order, place, |(g, a), column, v| {
                rhs[g][column * bands.groups[g].order + a] += v
            }) {
                continue;
            }
            let context = || shaft_context(shaft, w);
            let omega_s = shaft.speed_ratio * spin;
            factors.clear();
            let (mut pivot_min, mut pivot_max) = (f64::INFINITY, 0.0_f64);
            for (g, group) in bands.groups.iter().enumerate() {
                // Beyond the frequencies its check covered the form is not used (far above
                // every pole the mass line comes out of cancelling terms).
                if let Some(form) = self.form(si, g, k).filter(|f| f.covers(w)) {
                    // A pole within round-off of w: the matrix is singular, as the band
                    // path's pivot test would find.
                    if form.nearest_pole_distance(w) < 1e-14 {
                        check_pivots(0.0, context)?;
                    }
                    let loaded = rhs[g].iter().any(|z| *z != cz(0.0));
                    let rows = if recover {
                        &group.rows
                    } else {
                        &group.coupling_rows
                    };
                    if loaded && !form.solve_in_place(w, &mut rhs[g], m + 1, rows, modal) {
                        check_pivots(0.0, context)?;
                    }
                    factors.push(None);
                    continue;
                }
                // A group that nothing loads at this harmonic (a spur train's axial chains:
                // no mesh coupling or force acts along the axis) has the zero response, which
                // the right-hand sides already hold: no factorisation. Its pivots then stay
                // out of the singularity test, which can only pass where it failed before
                // (a resonance of a subsystem that nothing excites, and that moves nothing).
                if rhs[g].iter().all(|z| *z == cz(0.0)) {
                    factors.push(None);
                    continue;
                }
                let BandBuffers {
                    mut matrix,
                    pivots,
                    inv_diag,
                } = std::mem::replace(&mut buffers[si][g], BandBuffers::lent());
                if matrix.n() != group.order {
                    // The storage was not given back (an earlier solve in this workspace
                    // failed and returned early): start from fresh zeros.
                    matrix = BandedMatrix::zeros(group.order, group.bandwidth, group.bandwidth);
                }
                let data = matrix.storage_mut();
                // The expression of the whole-block path, entry by entry (same rounding).
                for e in &group.entries {
                    data[e.index] = e.parts.dynamic_stiffness(w, omega_s);
                }
                let lu = BandedLu::factor_reusing(matrix, pivots, inv_diag)
                    .map_err(|e| ModelError::numerics(context(), e.to_string()))?;
                let (lo, hi) = lu.pivot_extremes();
                pivot_min = pivot_min.min(lo);
                pivot_max = pivot_max.max(hi);
                factors.push(Some(lu));
            }
            if pivot_max > 0.0 {
                check_pivots(pivot_min / pivot_max, context)?;
            }
            for ((g, lu), group) in factors.drain(..).enumerate().zip(&bands.groups) {
                let Some(lu) = lu else { continue };
                // A group without load has the zero response: no solve needed.
                if recover {
                    if rhs[g].iter().any(|z| *z != cz(0.0)) {
                        lu.solve_many_in_place(&mut rhs[g], m + 1)
                            .map_err(|e| ModelError::numerics(context(), e.to_string()))?;
                    }
                } else {
                    // Without recovery a column is read only into the sums of alpha_s and
                    // W^T D^-1 F, which start from +0: an unloaded column's solution (zeros,
                    // of either sign) adds nothing to them, so it is not solved (the force
                    // column of a model without forces at this harmonic).
                    for column in rhs[g].chunks_exact_mut(group.order) {
                        if column.iter().any(|z| *z != cz(0.0)) {
                            lu.solve_in_place(column)
                                .map_err(|e| ModelError::numerics(context(), e.to_string()))?;
                        }
                    }
                }
                let (matrix, pivots, inv_diag) = lu.into_buffers();
                buffers[si][g] = BandBuffers {
                    matrix,
                    pivots,
                    inv_diag,
                };
            }
            let at = |i: usize, c: usize| {
                place(i)
                    .map(|(g, a)| rhs[g][c * bands.groups[g].order + a])
                    .unwrap_or_default()
            };
            self.gather_shaft(&r, at, recover, out);
        }
        Ok(())
    }
}
