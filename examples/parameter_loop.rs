//! Vary backlash and load of Kubo's rig in code and print, per variant, the largest DSLR and
//! the speed at which it occurs (the resonance speed).
//!
//! `cargo run --release --example parameter_loop`

use std::io::Write;

use gearsim::{case, sweep, Model, SweepOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run(&mut std::io::stdout().lock())
}

/// The loop, one CSV line per variant written to `out` (tests/examples.rs runs this and
/// checks the lines).
pub fn run(out: &mut dyn Write) -> Result<(), Box<dyn std::error::Error>> {
    let base = case::load("cases/kubo.toml".as_ref())?;
    // Around the main resonance (near 12 000 rpm) only, on a 250 rpm grid: seconds per variant.
    let speeds_rpm: Vec<f64> = (40..=60).map(|i| 250.0 * i as f64).collect();
    writeln!(out, "backlash_m,static_load_n,max_dslr,resonance_speed_rpm")?;
    for backlash_m in [0.0, 5e-5, 1e-4] {
        for static_load_n in [1147.5, 2295.0, 4590.0] {
            // Each edit is validated again, as a case file would be.
            let variant = base.clone().edit(|c| {
                c.meshes[0].backlash_m = backlash_m;
                c.meshes[0].static_load_n = static_load_n;
            })?;
            let model = Model::from_case(&variant)?;
            let opts = SweepOptions {
                speeds_rpm: speeds_rpm.clone(),
                ..SweepOptions::from_analysis(&variant.case().analysis)
            };
            let peak = sweep::run(&model, &opts)?
                .max_dslr_of("test_pair")
                .ok_or("no converged point")?;
            writeln!(
                out,
                "{backlash_m:e},{static_load_n},{:.6},{:.0}",
                peak.dslr, peak.speed_rpm
            )?;
        }
    }
    Ok(())
}
