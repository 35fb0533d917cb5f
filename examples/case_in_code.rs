//! Build Kubo's rig (cases/kubo.toml, without its load-distribution table) in code with
//! [`CaseBuilder`], then print its natural frequencies and sweep it around the main resonance.
//!
//! `cargo run --release --example case_in_code`

use gearsim::case::{
    Analysis, Bearing, CaseBuilder, Gear, Inertia, Location, Material, Mesh, Segment, Shaft,
    SteSource,
};
use gearsim::{modal, sweep, CaseError, LoadedCase, Model, SweepOptions};

/// Kubo's four-square rig (thesis Table 5.3) as cases/kubo.toml has it, validated.
pub fn kubo_rig() -> Result<LoadedCase, CaseError> {
    kubo_builder().build()
}

/// Kubo's rig, ready to build (or to change first).
pub fn kubo_builder() -> CaseBuilder {
    let steel = "steel";
    let torsion_shaft = Segment::new(0.05, 0.03, steel); // 30 mm, 50 mm per element
    let seat = Segment::new(0.010, 0.045, steel); // stiff 45 mm gear seat
                                                  // The thesis's bearing stiffness and damping, the same in x and y.
    let bearing =
        |name: &str, shaft: &str, node| Bearing::isotropic(name, shaft, node, 3.503e12, 3.503e5);
    let gear = |name: &str, shaft: &str, node| {
        Gear::new(name, shaft, node, 25, 0.100, 0.015)
            .base_diameter_m(0.094)
            .mass_kg(0.925)
            .polar_inertia_kg_m2(1.152e-3)
    };
    CaseBuilder::new("kubo")
        .title("Kubo's rig (thesis Table 5.3): 25/25 teeth, m = 4 mm, heavily damped (zeta = 0.1)")
        .material(Material::steel(steel).loss_factor(0.01))
        .shaft(
            Shaft::new("pinion_shaft")
                .segments(4, torsion_shaft.clone())
                .segments(2, seat.clone()),
        )
        .shaft(
            Shaft::new("gear_shaft")
                .position_m(0.1, 0.0)
                .segments(2, seat)
                .segments(4, torsion_shaft),
        )
        .bearing(bearing("pinion_left", "pinion_shaft", 4))
        .bearing(bearing("pinion_right", "pinion_shaft", 6))
        .bearing(bearing("gear_left", "gear_shaft", 0))
        .bearing(bearing("gear_right", "gear_shaft", 2))
        .bearing(bearing("motor_bearing", "pinion_shaft", 0))
        .bearing(bearing("load_bearing", "gear_shaft", 6))
        .inertia(Inertia::new("motor", "pinion_shaft", 0, 5.762e-3))
        .inertia(Inertia::new("load", "gear_shaft", 6, 1.152e-3))
        .gear(gear("pinion", "pinion_shaft", 5))
        .gear(gear("gear", "gear_shaft", 1))
        .mesh(
            Mesh::new("test_pair", "pinion", "gear", 2295.0, 0.1)
                .mesh_stiffness_n_per_m(0.2587e9)
                .backlash_m(1.0e-4)
                .ste(SteSource::rectangular(2.479e-6, 1.56)),
        )
        .drive(
            Location::new("pinion_shaft", 0),
            Location::new("gear_shaft", 6),
        )
        .analysis(
            Analysis::over_speeds(1000.0, 16000.0, 50.0)
                .harmonics(10)
                .tolerance(1e-9)
                .max_iterations(60)
                .time_history_speeds_rpm(vec![6000.0, 11000.0, 12000.0])
                .modes(16),
        )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run(&mut std::io::stdout().lock())
}

/// Build, print the modes, sweep around the resonance; the lines go to `out`
/// (tests/examples.rs runs this and checks the lines).
pub fn run(out: &mut dyn std::io::Write) -> Result<(), Box<dyn std::error::Error>> {
    let loaded = kubo_rig()?;
    let model = Model::from_case(&loaded)?;
    let modes = modal::analyse(&model, 8)?;
    for m in &modes.modes {
        writeln!(
            out,
            "mode {}: {:8.1} Hz  {}",
            m.number,
            m.frequency_hz,
            m.energy.character()
        )?;
    }
    if let Some(m) = modes.mesh_mode() {
        // Resonance where the mesh frequency (25 teeth x speed) meets the gear-pair mode.
        writeln!(
            out,
            "gear-pair mode {:.1} Hz: resonance near {:.0} rpm",
            m.frequency_hz,
            m.frequency_hz * 60.0 / 25.0
        )?;
    }
    // Around the main resonance only (the case's 301 points take longer).
    let opts = SweepOptions {
        speeds_rpm: (40..=60).map(|i| 250.0 * i as f64).collect(),
        time_history_speeds_rpm: Vec::new(),
        ..SweepOptions::from_analysis(&loaded.case().analysis)
    };
    let result = sweep::run(&model, &opts)?;
    let peak = result
        .max_dslr_of("test_pair")
        .ok_or("no converged point")?;
    writeln!(
        out,
        "test_pair: max DSLR {:.3} at {:.0} rpm",
        peak.dslr, peak.speed_rpm
    )?;
    Ok(())
}
