//! Load a case file, sweep it, print the largest dynamic-to-static load ratio of each mesh.
//!
//! `cargo run --release --example load_and_sweep [case.toml]` (default cases/kubo.toml; a
//! coarse 500 rpm grid so that it takes seconds: the case's own grid is 50 rpm).

use gearsim::{case, sweep, Model, SweepOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or("cases/kubo.toml".into());
    let loaded = case::load(path.as_ref())?;
    let model = Model::from_case(&loaded)?;
    let opts = SweepOptions {
        speeds_rpm: (2..=32).map(|i| 500.0 * i as f64).collect(),
        ..SweepOptions::from_analysis(&loaded.case().analysis)
    };
    let result = sweep::run(&model, &opts)?;
    for (mesh, peak) in result.max_dslr_per_mesh() {
        match peak {
            Some(p) => println!(
                "{mesh}: max DSLR {:.3} at {:.0} rpm ({} sweep)",
                p.dslr,
                p.speed_rpm,
                p.direction.name()
            ),
            None => println!("{mesh}: no converged point"),
        }
    }
    Ok(())
}
