//! Helical meshes and bearing clearances in one model: cases/helical.toml with two bearings
//! of different shafts in radial clearance (different clearances and stiffnesses, so that a
//! swap of their condensed coordinates shows) and a probe at each. The coordinates the
//! solvers keep are ordered meshes, then (ux, uy) of each bearing in clearance, then probes,
//! then the bearings' axial triples; this checks the order against closed forms: each loaded
//! journal sits at c + F / k from the bearing centre, and the thrust is W tan(beta_b) on the
//! locating bearings as without clearance.

use std::path::Path;

use gearsim::case;
use gearsim::model::Model;
use gearsim::sweep::{self, SweepOptions};

/// (bearing, clearance m, stiffness N/m) of the two bearings put in clearance.
const CLEARANCES: [(&str, f64, f64); 2] = [("pinion_left", 5e-6, 2e9), ("gear_right", 8e-6, 3e9)];

fn case_text() -> String {
    let mut text = std::fs::read_to_string("cases/helical.toml").unwrap();
    for (name, c, k) in CLEARANCES {
        let at = text.find(&format!("name = \"{name}\"")).unwrap();
        let (head, tail) = text.split_at(at);
        let tail = tail
            .replacen("kxx_n_per_m = 3.503e12", &format!("kxx_n_per_m = {k:e}"), 1)
            .replacen(
                "kyy_n_per_m = 3.503e12",
                &format!("kyy_n_per_m = {k:e}\nradial_clearance_m = {c:e}"),
                1,
            );
        text = format!("{head}{tail}");
    }
    // Probes at the two journals, before the [drive] table.
    let at = text.find("\n[drive]").unwrap();
    text.insert_str(
        at,
        "\n[[probes]]\nname = \"pinion_journal\"\nshaft = \"pinion_shaft\"\nnode = 4\ndirections = [\"x\", \"y\"]\n\
         [[probes]]\nname = \"gear_journal\"\nshaft = \"gear_shaft\"\nnode = 2\ndirections = [\"x\", \"y\"]\n",
    );
    text
}

#[test]
fn journals_in_clearance_beside_a_helical_mesh_sit_at_c_plus_f_over_k() {
    let loaded = case::parse(&case_text(), Path::new("helical_clearance.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let opts = SweepOptions {
        speeds_rpm: vec![2000.0, 3000.0],
        time_history_speeds_rpm: Vec::new(),
        ..SweepOptions::from_analysis(&loaded.case().analysis)
    };
    let result = sweep::run(&model, &opts).unwrap();
    let w = loaded.case().meshes[0].static_load_n;
    let axial = w * model.meshes[0].base_helix_angle_rad.tan();
    let (mut checked, mut loaded) = (0, 0);
    for p in result.branches.iter().flat_map(|b| &b.points) {
        let v = p
            .values()
            .unwrap_or_else(|| panic!("{} rpm not solved", p.speed_rpm));
        for (probe, (name, c, k)) in CLEARANCES.iter().enumerate() {
            let b = &v.bearings[result.bearing_index(name).unwrap()];
            let journal = &v.probes[probe];
            // Mean displacement X_0 of ux and uy at the journal.
            let (x0, y0) = (journal.harmonics[0][0].0, journal.harmonics[1][0].0);
            let r0 = x0.hypot(y0);
            let contact = b.clearance.expect("clearance reported");
            if b.static_force_n > 1e-6 {
                // Pressed onto the race: at c + F / k, on the race the whole period.
                let expected = c + b.static_force_n / k;
                assert!(
                    (r0 - expected).abs() < 1e-3 * b.static_force_n / k,
                    "{name} at {} rpm: journal at {r0} m, c + F/k = {expected} m (F = {} N)",
                    p.speed_rpm,
                    b.static_force_n
                );
                assert_eq!(contact.contact_fraction, 1.0, "{name}: always on the race");
                loaded += 1;
            } else {
                // Unloaded (its shaft's stiffer bearing carries the load): inside the
                // clearance, never touching.
                assert!(
                    r0 < *c,
                    "{name}: journal at {r0} m, clearance {c} m, no force"
                );
                assert_eq!(contact.contact_fraction, 0.0, "{name}: never on the race");
                assert_eq!(contact.max_radial_force_n, 0.0);
            }
            checked += 1;
        }
        // The thrust on the locating bearings, as without clearance.
        for (name, sign) in [("pinion_left", 1.0), ("gear_left", -1.0)] {
            let a = v.bearings[result.bearing_index(name).unwrap()]
                .axial
                .expect("axial forces of a helical model");
            assert!(
                (a.static_axial_force_n - sign * axial).abs() < 1e-6 * axial,
                "{name}: {} N, expected {} N",
                a.static_axial_force_n,
                sign * axial
            );
        }
    }
    assert_eq!(checked, 2 * 2 * result.branches.len());
    // The pinion's journal carries load at every point: the closed form was checked.
    assert!(
        loaded >= 2 * result.branches.len(),
        "{loaded} loaded journals"
    );
}
