//! Mesh laws selectable per mesh (issue 10): the damper acting only while the teeth touch
//! (`damping_law = "contact_only"`), in the harmonic balance (exact harmonics and Jacobian of
//! the switched damper, tests in src/hb/exact.rs and src/hb/residual.rs) and in the time
//! integrator alike, checked here against time integrations of the same model that the test
//! runs itself; and the elastic force output.
//!
//! Model: cases/light_pair.toml (Kubo's gears as rigid bodies at a quarter load, zeta = 0.05,
//! 0.1 mm backlash, no loss factor: both methods solve the same equations).

use std::path::Path;

mod td_common;

use gearsim::case::{self, DampingLaw, LoadedCase};
use gearsim::hb::ContactRegime;
use gearsim::model::Model;
use gearsim::sim::analysis::{steady_response, Periodicity};
use gearsim::sweep::{self, Direction, PointStatus, SweepOptions};

fn light_pair(law: DampingLaw, start: f64, stop: f64, step: f64) -> (LoadedCase, Model) {
    let loaded = case::load(Path::new("cases/light_pair.toml"))
        .expect("shipped case")
        .edit(|c| {
            c.meshes[0].damping_law = law;
            c.analysis.speed_start_rpm = start;
            c.analysis.speed_stop_rpm = stop;
            c.analysis.speed_step_rpm = step;
        })
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    (loaded, model)
}

#[test]
fn contact_only_damping_matches_the_time_integration_with_tooth_separation() {
    let (loaded, model) = light_pair(DampingLaw::ContactOnly, 8000.0, 20000.0, 500.0);
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.time_history_speeds_rpm.clear();
    let r = sweep::run(&model, &opts).expect("sweep runs");
    let (_, always_model) = light_pair(DampingLaw::Always, 8000.0, 20000.0, 500.0);
    let always = sweep::run(&always_model, &opts).expect("sweep runs");
    let sim = td_common::hb_check_options();
    let up = r
        .branches
        .iter()
        .find(|b| b.direction == Direction::Up)
        .unwrap();
    let up_always = always
        .branches
        .iter()
        .find(|b| b.direction == Direction::Up)
        .unwrap();
    let mut checked = 0;
    let mut largest_change: f64 = 0.0;
    println!("speed_rpm regime dslr_hb dslr_td rel elastic_hb elastic_td | always");
    for (p, pa) in up.points.iter().zip(&up_always.points) {
        if p.status() != PointStatus::Converged || p.period() != Some(1) {
            continue;
        }
        let m = &p.values().unwrap().meshes[0];
        if m.regime != ContactRegime::SingleSided {
            continue;
        }
        // From the HB orbit perturbed by 0.1 %: the integration must stay on it.
        let y0 = td_common::perturbed_hb_state(&model, p.speed_rpm, &p.coefficients, 1);
        let td = steady_response(&model, p.speed_rpm, &sim, Some(y0)).unwrap();
        let t = &td.summary.meshes[0];
        let rel = (t.dslr_max - m.dslr_max).abs() / m.dslr_max;
        let rel_e = (t.elastic_dslr_max - m.elastic_dslr_max).abs() / m.elastic_dslr_max;
        let a = pa
            .values()
            .map(|v| v.meshes[0].dslr_max)
            .unwrap_or(f64::NAN);
        println!(
            "{} {:?} {:.5} {:.5} {rel:.1e} {:.5} {:.5} | {a:.5}",
            p.speed_rpm, m.regime, m.dslr_max, t.dslr_max, m.elastic_dslr_max, t.elastic_dslr_max
        );
        assert_eq!(
            td.summary.periodicity,
            Periodicity::Period1,
            "{} rpm",
            p.speed_rpm
        );
        // 2e-3: the 40-harmonic HB against the integrated orbit (as for the always-on damper).
        assert!(
            rel < 2e-3,
            "{} rpm: HB {} TD {}",
            p.speed_rpm,
            m.dslr_max,
            t.dslr_max
        );
        assert!(
            rel_e < 2e-3,
            "{} rpm: elastic HB {} TD {}",
            p.speed_rpm,
            m.elastic_dslr_max,
            t.elastic_dslr_max
        );
        // (F can still dip below zero just before a separation, k (p - b) + c p' < 0 while
        // the teeth touch and part fast; inside the gap it is zero.)
        if a.is_finite() {
            largest_change = largest_change.max((a - m.dslr_max).abs() / a);
        }
        checked += 1;
    }
    println!(
        "checked {checked} separating speeds; largest change against the always-on damper {:.1} %",
        100.0 * largest_change
    );
    assert!(checked >= 3, "only {checked} separating period-1 speeds");
    // The two laws differ once the teeth separate.
    assert!(
        largest_change > 0.01,
        "contact-only damping changed the DSLR by {largest_change}"
    );
}
