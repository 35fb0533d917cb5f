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
//! 5. the linear model condensed onto the non-linear coordinates at each speed, [`hb`]: the
//!    harmonic balance of its non-linear elements, [`sweep`]: the speed sweep (continuation,
//!    stability: [`stability`]); [`sim`] integrates the same model in time;
//! 6. [`output`]: CSV tables and SVG plots; [`study`]: parameter studies over many variants
//!    (and their shards for many machines); [`iso6336`]: ISO 6336-1 method B's dynamic factor
//!    beside the computed one.
//!
//! ```
//! use gearsim::{case, modal, sweep, Model, SweepOptions};
//! // 1. Read and validate a case file (or build one: `case::CaseBuilder`).
//! let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
//! // 2. Assemble the finite-element model (shaft blocks, bearings, gears, meshes).
//! let model = Model::from_case(&loaded).unwrap();
//! // 3-4. The gear-pair mode of Kubo's rig sits near 4.8 kHz.
//! let modes = modal::analyse(&model, 12).unwrap();
//! assert!((modes.mesh_mode().unwrap().frequency_hz - 4781.0).abs() < 50.0);
//! // 5. Harmonic balance at three speeds, up and down.
//! let opts = SweepOptions {
//!     speeds_rpm: vec![6000.0, 11600.0, 14000.0],
//!     ..SweepOptions::from_analysis(&loaded.case().analysis)
//! };
//! let result = sweep::run(&model, &opts).unwrap();
//! let peak = result.max_dslr_of("test_pair").unwrap();
//! assert!(peak.dslr > 2.0 && peak.dslr < 2.3);
//! // 6. Writers: gearsim::output::sweep::write_sweep(dir, &result) writes CSV and SVG.
//! ```
//!
//! The main types are at the crate root ([`LoadedCase`], [`CaseBuilder`], [`Model`],
//! [`SweepOptions`], [`SweepResult`], [`ModalResult`], ...); docs/library.md walks through
//! embedding the library, and `examples/` has three short programs.

pub mod case;
mod case_builder;
pub mod elements;
pub mod error;
pub mod hb;
pub mod iso6336;
pub mod ldp;
pub mod mesh;
pub mod modal;
pub mod model;
pub mod optimize;
pub mod output;
pub mod parallel;
pub mod report;
pub mod sim;
pub mod stability;
pub mod study;
pub mod sweep;

// Numerical kernels: not part of the API.
// Reading input files; public for the Python bindings (python/src), which build an edited case
// from its TOML tree with `from_toml_value` as a study builds its variants.
#[doc(hidden)]
pub mod input;
pub(crate) mod krylov;
pub(crate) mod ratio;
pub(crate) mod sparse;
// Kernels and internals that integration tests and the binary reach: public for them only.
// Banded LU (tests/banded_lu.rs checks it against dense LU).
#[doc(hidden)]
pub mod banded;
// Condensation onto the mesh coordinates (tests/condense_paths.rs compares its paths).
#[doc(hidden)]
pub mod condense;
pub mod pole_residue;
// Dense eigen-solvers (tests/model_physics.rs uses the generalized symmetric one).
#[doc(hidden)]
pub mod linalg;
// The reduced (modal) model of the stability analysis and the truncated time domain
// (the `simulate` command and tests/continuation.rs, tests/mesh_stiffness.rs build one).
#[doc(hidden)]
pub mod reduced;

pub use case::{Case, CaseBuilder, LoadedCase};
pub use error::{CaseError, FieldError, ModelError};
pub use modal::ModalResult;
pub use model::Model;
pub use study::{Study, StudyResult};
pub use sweep::{Direction, PeakDslr, SweepError, SweepOptions, SweepResult};
