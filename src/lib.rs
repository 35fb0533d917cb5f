//! # gearsim
//!
//! Non-linear dynamics of spur-gear / shaft / bearing systems: finite-element shafts on elastic
//! bearings, coupled by spur-gear meshes with backlash, excited by the static transmission error
//! and solved by harmonic balance over a speed sweep (a re-creation of NLGRD v2.0, METU 1999).
//!
//! The pipeline runs one way:
//!
//! 1. [`case`]: read a TOML case file (`case::load`), validated with errors that name the field;
//! 2. [`elements`] -> [`model`]: typed elements assembled into shaft blocks (`Model::from_case`);
//! 3. [`mesh`]: the gear-mesh interface (kinematics of the line of action, the backlash dead
//!    zone and mesh force law, STE and stiffness excitation);
//! 4. [`modal`]: natural frequencies, mode shapes, Campbell diagram;
//! 5. [`condense`] -> [`hb`] -> [`sweep`]: the linear model condensed onto the non-linear
//!    coordinates at each speed, the harmonic balance of its non-linear elements, the speed
//!    sweep (continuation, stability: [`stability`]); [`sim`] integrates the same model in time;
//! 6. [`output`]: CSV tables and SVG plots.
//!
//! ```
//! use gearsim::{case, model::Model, modal, sweep};
//! // 1. Read and validate a case file.
//! let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
//! // 2. Assemble the finite-element model (shaft blocks, bearings, gears, meshes).
//! let model = Model::from_case(&loaded).unwrap();
//! // 3-4. The gear-pair mode of Kubo's rig sits near 4.8 kHz.
//! let modes = modal::analyse(&model, 12).unwrap();
//! assert!(modes.modes.iter().any(|m| (m.frequency_hz - 4781.0).abs() < 50.0));
//! // 5. Harmonic balance at three speeds, up and down.
//! let mut opts = sweep::SweepOptions::from_analysis(&loaded.case().analysis);
//! opts.speeds_rpm = vec![6000.0, 11600.0, 14000.0];
//! let result = sweep::run(&model, &opts, &|| {}).unwrap();
//! let mesh = result.mesh_index("test_pair").unwrap();
//! let peak = result.branches[0].points[1].values().unwrap().meshes[mesh].dslr_max;
//! assert!(peak > 2.0 && peak < 2.3);
//! // 6. Writers: gearsim::output::sweep::write_sweep(dir, &result) writes CSV and SVG.
//! ```

pub mod banded;
pub mod case;
pub mod condense;
pub mod elements;
pub mod error;
pub mod hb;
pub mod input;
pub mod krylov;
pub mod ldp;
pub mod linalg;
pub mod mesh;
pub mod modal;
pub mod model;
pub mod output;
pub mod ratio;
pub mod reduced;
pub mod report;
pub mod sim;
pub mod sparse;
pub mod stability;
pub mod study;
pub mod sweep;
