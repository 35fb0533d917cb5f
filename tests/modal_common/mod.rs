//! Shared by tests/modal_sparse.rs and benches/modes.rs: Kubo's rig refined.

use std::path::Path;

use gearsim::case::{self, Case};
use gearsim::model::Model;

/// Kubo's rig with every shaft segment split in `split` (nodes renumbered).
pub fn kubo_refined(split: usize) -> Model {
    let loaded = case::load(Path::new("cases/kubo.toml"))
        .expect("shipped case loads")
        .edit(|c: &mut Case| {
            for s in &mut c.shafts {
                let mut segs = Vec::new();
                for seg in &s.segments {
                    for _ in 0..split {
                        let mut q = seg.clone();
                        q.length_m /= split as f64;
                        segs.push(q);
                    }
                }
                s.segments = segs;
            }
            for b in &mut c.bearings {
                b.node *= split;
            }
            for g in &mut c.gears {
                g.node *= split;
            }
            for d in &mut c.inertias {
                d.node *= split;
            }
            for l in [c.drive.input.as_mut(), c.drive.output.as_mut()]
                .into_iter()
                .flatten()
            {
                l.node *= split;
            }
        })
        .expect("refined case is valid");
    Model::from_case(&loaded).expect("model builds")
}
