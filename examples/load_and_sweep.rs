//! Load a case file, sweep it, print the largest dynamic-to-static load ratio of each mesh.
//!
//! `cargo run --release --example load_and_sweep [case.toml]` (default cases/kubo.toml; a
//! coarse 500 rpm grid so that it takes seconds: the case's own grid is 50 rpm).

use std::io::Write;

use gearsim::{case, sweep, Model, SweepOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or("cases/kubo.toml".into());
    run(path.as_ref(), &mut std::io::stdout().lock())
}

/// Load `path`, sweep it on the coarse grid and write one line per mesh to `out`
/// (tests/examples.rs runs this and checks the lines).
pub fn run(path: &std::path::Path, out: &mut dyn Write) -> Result<(), Box<dyn std::error::Error>> {
    let loaded = case::load(path)?;
    let model = Model::from_case(&loaded)?;
    let opts = SweepOptions {
        speeds_rpm: (2..=32).map(|i| 500.0 * i as f64).collect(),
        ..SweepOptions::from_analysis(&loaded.case().analysis)
    };
    let result = sweep::run(&model, &opts)?;
    for (mesh, peak) in result.max_dslr_per_mesh() {
        match peak {
            Some(p) => writeln!(
                out,
                "{mesh}: max DSLR {:.3} at {:.0} rpm ({} sweep)",
                p.dslr,
                p.speed_rpm,
                p.direction.name()
            )?,
            None => writeln!(out, "{mesh}: no converged point")?,
        }
    }
    Ok(())
}
