//! Mesh phasing: the relative timing of the meshes' excitations in a train.
//!
//! Each mesh's STE and stiffness variation are periodic over its mesh cycle; in a train the
//! cycles of two meshes start at different instants. Mesh j's excitation is delayed by
//! gamma_j mesh cycles (a fraction in [0, 1)) behind the common time origin:
//!
//! ```text
//! e_j(theta) = e_j0(theta - 2 pi gamma_j)   =>   E_jh -> E_jh exp(-i 2 pi h gamma_j)
//! ```
//!
//! (the same for the stiffness harmonics K_jh), with theta the mesh phase of the STE
//! convention (`ste`) and e_j0 the mesh's STE source as given. This is Parker & Lin's
//! convention (k_n(t) = k(t - gamma_n T_m); R. G. Parker, J. Lin, "Mesh phasing relationships
//! in planetary and epicyclic gears", J. Mech. Des. 126 (2004) 365-370).
//!
//! Where a gear G (Z teeth, spin sense sigma) takes part in an earlier mesh a and in mesh b,
//! the geometry fixes the lag of b's tooth passages behind a's (derived in
//! docs/case-format.md, "Mesh phasing"):
//!
//! ```text
//! lambda_ab = frac( Z psi / (2 pi) - delta / 2 ),   gamma_b = frac(gamma_a + lambda_ab)
//! ```
//!
//! psi the angle at G's centre from mesh a's pitch point to mesh b's, measured in G's sense
//! of rotation (the pitch points lie on the lines of centres, so psi comes from the shaft
//! positions), delta = 1 when the two meshes load opposite flanks of G's teeth (G driven in
//! one and driving in the other: an idler) and 0 when the same flanks (G drives both or is
//! driven by both). The delta/2 is the angular tooth thickness at the pitch circle in tooth
//! pitches, s/p = 1/2 for standard teeth (no profile shift; the backlash, a percent of a
//! pitch, is neglected).

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::case::Case;
use crate::error::ModelError;

/// Phases are rounded to this grid (cycles): an angle of a whole or half number of tooth
/// pitches gives Z psi / (2 pi) a few ulps away from the exact fraction (0.4999999999999982
/// for 15 pitches - 1/2), which should read as what it is; 1e-12 of a cycle is far below any
/// effect on the response.
const GRID: f64 = 1e12;

/// A centre distance below this (m) means the positions were not given (both at the default
/// origin): the geometry does not fix the phase.
const COINCIDENT_M: f64 = 1e-12;

/// Relative mismatch allowed between a centre distance from the positions and the sum of the
/// pitch radii: operating centre distances of profile-shifted gears differ from the standard
/// one by a few percent; a larger gap is a position in the wrong unit or the wrong shaft.
const CENTRE_DISTANCE_TOLERANCE: f64 = 0.1;

/// The fraction of x in [0, 1), rounded to 1e-12 of a cycle (the phase grid of this module).
pub fn fraction(x: f64) -> f64 {
    let f = ((x - x.floor()) * GRID).round() / GRID;
    if f >= 1.0 {
        0.0
    } else {
        f
    }
}

/// The lag (mesh cycles, in [0, 1)) of mesh b's tooth passages behind mesh a's through their
/// shared gear: `teeth` Z, `spin_sign` sigma (+1 turning in +z), `angle_rad` the angle from
/// mesh a's pitch point to mesh b's counted positive in +z, `opposite_flanks` delta = 1.
pub fn shared_gear_lag(teeth: u32, spin_sign: f64, angle_rad: f64, opposite_flanks: bool) -> f64 {
    let psi = spin_sign.signum() * angle_rad;
    let delta = if opposite_flanks { 0.5 } else { 0.0 };
    fraction(teeth as f64 * psi / (2.0 * PI) - delta)
}

/// Harmonics X_h (h = 1..) of a mesh-periodic quantity delayed by `phase` mesh cycles:
/// X_h exp(-i 2 pi h phase). A zero phase returns the harmonics untouched (bit for bit).
pub fn delay(harmonics: &[Complex64], phase: f64) -> Vec<Complex64> {
    if phase == 0.0 {
        return harmonics.to_vec();
    }
    harmonics
        .iter()
        .enumerate()
        .map(|(i, x)| x * Complex64::from_polar(1.0, -2.0 * PI * (i + 1) as f64 * phase))
        .collect()
}

/// How a mesh's phase was set.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum PhaseSource {
    /// `meshes[].mesh_phase` in the case.
    Given,
    /// From the positions, through the gear shared with mesh `from`.
    Geometry { from: usize },
    /// Not determined (no gear shared with an earlier mesh, or no positions): 0.
    Undetermined,
}

/// The phase gamma_j (mesh cycles, [0, 1)) of every mesh of a validated case and where it
/// came from: the case's `mesh_phase` when given, else from the geometry through the first
/// earlier mesh that shares a gear with it, else 0. `shaft_spin_sign[s]` is the sign of
/// shaft s's spin (+1 in +z), from the model's speed ratios.
pub fn resolve(
    case: &Case,
    shaft_spin_sign: &[f64],
) -> Result<Vec<(f64, PhaseSource)>, ModelError> {
    let mut phases: Vec<(f64, PhaseSource)> = Vec::with_capacity(case.meshes.len());
    for (j, m) in case.meshes.iter().enumerate() {
        if let Some(g) = m.mesh_phase {
            phases.push((g, PhaseSource::Given));
            continue;
        }
        let shared = case.meshes[..j].iter().enumerate().find_map(|(i, a)| {
            [&m.driver, &m.driven]
                .into_iter()
                .find(|g| **g == a.driver || **g == a.driven)
                .map(|g| (i, g.clone()))
        });
        let Some((i, gear)) = shared else {
            phases.push((0.0, PhaseSource::Undetermined));
            continue;
        };
        match geometric_lag(case, i, j, &gear, shaft_spin_sign)? {
            Some(lag) => phases.push((
                fraction(phases[i].0 + lag),
                PhaseSource::Geometry { from: i },
            )),
            None => phases.push((0.0, PhaseSource::Undetermined)),
        }
    }
    Ok(phases)
}

/// The lag of mesh j behind mesh i through gear `gear`, or None when no position is given.
fn geometric_lag(
    case: &Case,
    i: usize,
    j: usize,
    gear: &str,
    shaft_spin_sign: &[f64],
) -> Result<Option<f64>, ModelError> {
    let gear_at = |name: &str| {
        let g = case
            .gear_index(name)
            .expect("validated case: mesh gears exist");
        let s = case
            .shaft_index(&case.gears[g].shaft)
            .expect("validated case: gear shafts exist");
        (g, s)
    };
    let (g, sg) = gear_at(gear);
    let partner = |k: usize| {
        let m = &case.meshes[k];
        if m.driver == gear {
            m.driven.as_str()
        } else {
            m.driver.as_str()
        }
    };
    let centre = case.shafts[sg].position_m;
    let mut directions = Vec::with_capacity(2);
    for k in [i, j] {
        let (pg, ps) = gear_at(partner(k));
        let p = case.shafts[ps].position_m;
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        directions.push((dx, dy, pg, ps, k));
    }
    let given = directions
        .iter()
        .filter(|d| d.0.hypot(d.1) > COINCIDENT_M)
        .count();
    if given == 0 {
        return Ok(None);
    }
    for &(dx, dy, pg, ps, k) in &directions {
        let field = format!("shafts[{ps}].position_m");
        let distance = dx.hypot(dy);
        if distance <= COINCIDENT_M {
            return Err(ModelError::input(
                field,
                format!(
                    "shaft \"{}\" sits on the axis of shaft \"{}\", but the positions of the other shafts of meshes[{i}] and meshes[{j}] are given: they set the two meshes' phasing, so give every position (or meshes[{j}].mesh_phase)",
                    case.shafts[ps].name, case.shafts[sg].name
                ),
            ));
        }
        if case.meshes[k].internal {
            return Err(ModelError::input(
                format!("meshes[{j}].mesh_phase"),
                format!(
                    "the phasing through gear \"{gear}\" is not derived from the positions when meshes[{k}] is internal (the ring's tooth spaces face inwards); give mesh_phase"
                ),
            ));
        }
        let expected = (case.gears[g].pitch_diameter_m + case.gears[pg].pitch_diameter_m) / 2.0;
        if ((distance - expected) / expected).abs() > CENTRE_DISTANCE_TOLERANCE {
            return Err(ModelError::input(
                field,
                format!(
                    "the centre distance {distance:.6} m to shaft \"{}\" differs from the pitch radii's sum {expected:.6} m of \"{gear}\" and \"{}\" by more than {:.0} %: the positions set the phasing of meshes[{i}] and meshes[{j}] (give them in m, or meshes[{j}].mesh_phase)",
                    case.shafts[sg].name,
                    case.gears[pg].name,
                    CENTRE_DISTANCE_TOLERANCE * 100.0
                ),
            ));
        }
    }
    let angle = |d: &(f64, f64, usize, usize, usize)| d.1.atan2(d.0);
    let angle_rad = angle(&directions[1]) - angle(&directions[0]);
    // G drives one mesh and is driven in the other: the contacts are on opposite flanks.
    let drives = |k: usize| case.meshes[k].driver == gear;
    let opposite = drives(i) != drives(j);
    Ok(Some(shared_gear_lag(
        case.gears[g].teeth,
        shaft_spin_sign[sg],
        angle_rad,
        opposite,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_idler_with_meshes_opposite_is_in_phase_for_odd_teeth() {
        // psi = pi, opposite flanks: lambda = frac(Z/2 - 1/2): 0 for odd Z (a tooth faces a
        // tooth space across the idler), 1/2 for even Z.
        assert_eq!(shared_gear_lag(31, 1.0, PI, true), 0.0);
        assert_eq!(shared_gear_lag(30, 1.0, PI, true), 0.5);
        // Same flanks (a gear driving two others on opposite sides): the reverse.
        assert_eq!(shared_gear_lag(30, 1.0, PI, false), 0.0);
        assert_eq!(shared_gear_lag(31, -1.0, PI, false), 0.5);
    }

    #[test]
    fn the_angle_is_counted_in_the_sense_of_rotation() {
        // A quarter turn with 30 teeth is 7.5 pitches ahead in +z and 7.5 behind in -z; with
        // 29 teeth 7.25 ahead (lag 0.25) or 7.25 behind (lag 0.75).
        assert_eq!(shared_gear_lag(30, 1.0, PI / 2.0, false), 0.5);
        assert!((shared_gear_lag(29, 1.0, PI / 2.0, false) - 0.25).abs() < 1e-12);
        assert!((shared_gear_lag(29, -1.0, PI / 2.0, false) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn a_delay_rotates_harmonic_h_by_h_times_the_phase() {
        let x = vec![Complex64::new(1.0, 0.0), Complex64::new(0.0, 2.0)];
        assert_eq!(delay(&x, 0.0), x);
        let d = delay(&x, 0.25);
        // h = 1: exp(-i pi/2) = -i; h = 2: exp(-i pi) = -1.
        assert!((d[0] - Complex64::new(0.0, -1.0)).norm() < 1e-15);
        assert!((d[1] - Complex64::new(0.0, -2.0)).norm() < 1e-15);
        // A delay of gamma moves the waveform: x_d(theta) = x(theta - 2 pi gamma).
        let theta = 0.7;
        let at = |h: &[Complex64], t: f64| super::super::ste::evaluate(h, t);
        assert!((at(&d, theta) - at(&x, theta - PI / 2.0)).abs() < 1e-14);
    }
}
