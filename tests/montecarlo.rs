//! Tolerance Monte Carlo studies (docs/montecarlo.md): reproducibility from the seeds, a
//! sample rerun alone, percentiles against a closed-form distribution propagated through the
//! whole sweep, ISO 1328-1:2013 tolerances against hand-worked values, and bad input.
//!
//! `cargo test --release --test montecarlo -- --nocapture` prints the numbers.

use std::path::{Path, PathBuf};
use std::process::Command;

use gearsim::study::{self, montecarlo, Study, StudyResult};

fn studies_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/studies")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearsim_mc_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The shipped Kubo tolerance study cut to `samples` samples and three speeds (the parse is
/// anchored at the shipped file, so its relative base resolves).
fn reduced_kubo_text(samples: usize) -> String {
    let text = std::fs::read_to_string(studies_dir().join("tolerance_kubo.toml")).unwrap();
    let text = text.replace("samples = 32 ", &format!("samples = {samples} "));
    assert!(text.contains(&format!("samples = {samples} ")));
    text.replace("speed_start_rpm = 7500.0", "speed_start_rpm = 9500.0")
        .replace("speed_step_rpm = 250.0", "speed_step_rpm = 500.0")
        .replace("speed_stop_rpm = 12000.0", "speed_stop_rpm = 10500.0")
}

fn parse_kubo(text: &str) -> Study {
    study::parse(text, &studies_dir().join("tolerance_kubo.toml")).unwrap()
}

fn run(s: &Study) -> StudyResult {
    study::run(s).unwrap()
}

/// Every number a variant produced, as bits: summary maxima, mode, and each sweep point's DSLR.
fn fingerprint(r: &StudyResult, label: &str) -> Vec<u64> {
    let v = r.variants.iter().find(|v| v.label == label).unwrap();
    let m = &v.summary.meshes[0];
    let mut bits = vec![
        m.max_dslr.to_bits(),
        m.resonance_speed_rpm.to_bits(),
        m.min_dslr.to_bits(),
        m.mean_mesh_stiffness_n_per_m.to_bits(),
        m.ste_peak_to_peak_m.to_bits(),
        v.summary.mesh_mode_hz.to_bits(),
    ];
    for b in &v.sweep.branches {
        for p in &b.points {
            if let Some((hi, lo)) = p.motion_dslr(0) {
                bits.extend([hi.to_bits(), lo.to_bits()]);
            }
        }
    }
    bits.extend(v.parameter_values.iter().map(|x| x.to_bits()));
    bits
}

#[test]
fn same_seed_same_bits_and_a_sample_rerun_alone_matches_the_full_run() {
    let text = reduced_kubo_text(4);
    let (a, b) = (parse_kubo(&text), parse_kubo(&text));
    let (pa, pb) = (
        a.monte_carlo.as_ref().unwrap(),
        b.monte_carlo.as_ref().unwrap(),
    );
    assert_eq!(pa, pb, "same file, same plan");
    // The per-sample seed is ChaCha8's first output on stream i of the master seed.
    for s in &pa.samples {
        use rand_chacha::rand_core::{RngCore, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20261224);
        rng.set_stream(s.number as u64);
        assert_eq!(s.seed, rng.next_u64(), "sample {}", s.number);
    }
    let (ra, rb) = (run(&a), run(&b));
    for s in &pa.samples {
        assert_eq!(fingerprint(&ra, &s.label), fingerprint(&rb, &s.label));
    }
    // The drawn values differ between samples (6 parameters, continuous distributions).
    assert_ne!(pa.samples[0].values, pa.samples[1].values);

    // Sample 3 alone: same seed, values and every result bit.
    let one = montecarlo::only_sample(&a, 3).unwrap();
    assert_eq!(one.variants.len(), 1);
    let plan = one.monte_carlo.as_ref().unwrap();
    assert_eq!(plan.samples, vec![pa.samples[2].clone()]);
    let r1 = run(&one);
    assert_eq!(fingerprint(&r1, "sample=3"), fingerprint(&ra, "sample=3"));
    let mc = r1.monte_carlo.as_ref().unwrap();
    assert_eq!(mc.samples.len(), 1);
    assert_eq!(
        mc.samples[0].quantities[0],
        ra.variants[2].summary.meshes[0].max_dslr
    );
    assert!(
        montecarlo::only_sample(&a, 5).is_err(),
        "there are 4 samples"
    );
    assert!(
        montecarlo::only_sample(&a, 0).is_err(),
        "samples count from 1"
    );

    // Another master seed draws other values.
    let c = parse_kubo(&text.replace("seed = 20261224", "seed = 20261225"));
    assert_ne!(
        c.monte_carlo.as_ref().unwrap().samples[0].values,
        pa.samples[0].values
    );
    println!(
        "sample 3: seed {}, max DSLR {}",
        plan.samples[0].seed, mc.samples[0].quantities[0]
    );
}

/// The `samples.csv` row of sample `n` in `dir`, without its first two columns.
fn samples_row(dir: &Path, n: usize) -> String {
    let t = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    t.lines()
        .find(|l| l.starts_with(&format!("{n},")))
        .unwrap()
        .to_string()
}

#[test]
fn cli_sample_flag_reruns_one_sample_with_the_same_row() {
    let dir = temp_dir("cli");
    // A copy of the reduced study beside the shipped one's base, by absolute path.
    let base = studies_dir().join("../kubo.toml").canonicalize().unwrap();
    let text = reduced_kubo_text(3).replace(
        "base = \"../kubo.toml\"",
        &format!("base = {:?}", base.display().to_string()),
    );
    let file = dir.join("tol.toml");
    std::fs::write(&file, text).unwrap();
    let bin = env!("CARGO_BIN_EXE_gearsim");
    let full = dir.join("full");
    let one = dir.join("one");
    for (out, extra) in [(&full, vec![]), (&one, vec!["--sample", "2"])] {
        let st = Command::new(bin)
            .arg("study")
            .arg(&file)
            .arg("-o")
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
    }
    let row = samples_row(&one, 2);
    assert_eq!(row, samples_row(&full, 2), "same seed, values and results");
    let rows = std::fs::read_to_string(one.join("samples.csv")).unwrap();
    assert_eq!(rows.lines().count(), 2, "header and sample 2 only");
    for f in [
        "samples.csv",
        "percentiles.csv",
        "convergence.csv",
        "convergence_max_dslr.svg",
        "histogram_max_dslr.svg",
        "histogram_resonance_speed_rpm.svg",
        "tolerances.csv",
        "distributions.csv",
        "summary.csv",
        "sweeps.csv",
    ] {
        assert!(full.join(f).is_file(), "{f}");
    }
    let bad = Command::new(bin)
        .arg("study")
        .arg(studies_dir().join("mean_load.toml"))
        .arg("-o")
        .arg(dir.join("bad"))
        .args(["--sample", "1"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let m = String::from_utf8_lossy(&bad.stderr);
    assert!(
        m.contains("mean_load.toml") && m.contains("monte_carlo"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Standard normal density and quantiles used below (independent of the crate).
fn phi(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}
/// Standard normal quantile by bisection of the cumulative distribution, itself by Simpson's
/// rule of `phi` from 0 (plenty for the levels 0.01-0.99 used here).
fn inverse_phi(p: f64) -> f64 {
    let cdf = |z: f64| {
        let m = 400;
        let h = z / m as f64;
        let mut acc = phi(0.0) + phi(z);
        for i in 1..m {
            acc += phi(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        0.5 + acc * h / 3.0
    };
    let (mut lo, mut hi) = (-8.0, 8.0);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
/// z_q for q = 0.05, 0.5, 0.95 (tables).
const Z: [(f64, f64); 3] = [
    (0.05, -1.644_853_626_951_472),
    (0.5, 0.0),
    (0.95, 1.644_853_626_951_472),
];

#[test]
fn percentiles_of_a_normally_scattered_load_converge_to_the_closed_form() {
    // Lin's pair with a linear mesh (b = 0) and a constant mesh stiffness: the dynamic mesh
    // force does not depend on the static load W, so max DSLR = 1 + A / W with A the largest
    // dynamic force over the grid. With W ~ N(W0, s) the q-quantile of max DSLR is
    // 1 + A / (W0 + s z_{1-q}) (a falling function of W), and its mean E[1 + A/W].
    let (w0, s, n) = (2540.0, 254.0, 400usize);
    let dir = temp_dir("load");
    let base = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("cases/lin.toml")
        .canonicalize()
        .unwrap();
    let text = format!(
        r#"base = {:?}
[set]
"meshes[0].backlash_m" = 0.0
[analysis]
speed_start_rpm = 10000.0
speed_stop_rpm = 12000.0
speed_step_rpm = 1000.0
sweep = "forward"
time_history_speeds_rpm = []
[monte_carlo]
samples = {n}
seed = 7
[[monte_carlo.scatter]]
field = "meshes[0].static_load_n"
distribution = "normal"
standard_deviation = {s}
label = "static_load_n"
"#,
        base.display().to_string()
    );
    let path = dir.join("load.toml");
    let st = study::parse(&text, &path).unwrap();
    let r = run(&st);
    let mc = r.monte_carlo.as_ref().unwrap();
    assert_eq!(mc.samples.len(), n);
    // Mean default = the base's nominal load.
    match mc.parameters[0].distribution {
        montecarlo::Distribution::Normal { mean, .. } => assert_eq!(mean, w0),
        other => panic!("{other:?}"),
    }
    // The closed form per sample: (DSLR - 1) W is one constant A (to the solver tolerance).
    let a: Vec<f64> = mc
        .samples
        .iter()
        .map(|x| (x.quantities[0] - 1.0) * x.values[0])
        .collect();
    let a0 = a[0];
    for (i, ai) in a.iter().enumerate() {
        assert!(
            ((ai - a0) / a0).abs() < 1e-6,
            "sample {}: A {ai} vs {a0}",
            i + 1
        );
    }
    let e = &mc.estimates[0];
    assert_eq!(mc.quantities[0], "max_dslr");
    for (k, &(q, _)) in Z.iter().enumerate() {
        // The DSLR q-quantile comes from the load's (1-q)-quantile.
        let z_w = -Z[k].1;
        let w = w0 + s * z_w;
        let exact = 1.0 + a0 / w;
        // Asymptotic standard error of a sample quantile: sqrt(q (1-q) / n) / f(x_q), with
        // the density of DSLR f(x) = phi(z_w) / s * A / (x - 1)^2.
        let density = phi(z_w) / s * a0 / (exact - 1.0).powi(2);
        let se = (q * (1.0 - q) / n as f64).sqrt() / density;
        let (est, lo, hi) = e.percentiles[k];
        println!(
            "P{:.0}: estimate {est:.6} [{lo:.6}, {hi:.6}], exact {exact:.6}, standard error {se:.2e}",
            q * 100.0
        );
        // 4 standard errors: a correct estimator fails this with probability 6e-5.
        assert!((est - exact).abs() < 4.0 * se, "P{}", q * 100.0);
        // The reported interval's ends are the order statistics of ranks
        // r = ceil(n q - 1.96 sqrt(n q (1-q))) and s = ceil(n q + 1.96 sqrt(...)); the
        // k-th order statistic estimates the quantile at k / (n + 1): each end within 4 of its
        // own standard errors of the closed form there.
        let nf = n as f64;
        let h = 1.96 * (nf * q * (1.0 - q)).sqrt();
        for (end, rank) in [(lo, (nf * q - h).ceil()), (hi, (nf * q + h).ceil())] {
            let level = rank / (nf + 1.0);
            let z_w = -inverse_phi(level);
            let w = w0 + s * z_w;
            let exact_end = 1.0 + a0 / w;
            let density = phi(z_w) / s * a0 / (exact_end - 1.0).powi(2);
            let se = (level * (1.0 - level) / nf).sqrt() / density;
            println!("  interval end (rank {rank}): {end:.6}, closed form {exact_end:.6}");
            assert!(
                (end - exact_end).abs() < 4.0 * se,
                "P{} end {end}",
                q * 100.0
            );
        }
    }
    // Mean: E[1 + A/W] by Simpson's rule over W0 +- 8 s.
    let (m, lo, hi) = (2000usize, w0 - 8.0 * s, w0 + 8.0 * s);
    let h = (hi - lo) / m as f64;
    let f = |w: f64| (1.0 + a0 / w) * phi((w - w0) / s) / s;
    let mut integral = f(lo) + f(hi);
    for i in 1..m {
        integral += f(lo + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    let exact_mean = integral * h / 3.0;
    let se_mean = e.standard_deviation / (n as f64).sqrt();
    println!(
        "mean: estimate {:.6} [{:.6}, {:.6}], exact {exact_mean:.6}",
        e.mean, e.mean_ci.0, e.mean_ci.1
    );
    assert!((e.mean - exact_mean).abs() < 4.0 * se_mean);
    assert!(((e.mean_ci.1 - e.mean) - 1.96 * se_mean).abs() < 1e-3 * se_mean);
    // The convergence table ends at the full estimate and starts from one sample.
    let last = mc.convergence.last().unwrap();
    assert_eq!(last.samples, n);
    assert_eq!(last.estimates[0], *e);
    assert_eq!(mc.convergence[0].samples, 1);
    // The estimate's error shrinks with the samples: at n/16 it is not better bounded than
    // at n (interval of the mean about 4 times as wide).
    let early = &mc
        .convergence
        .iter()
        .find(|c| c.samples == 25)
        .unwrap()
        .estimates[0];
    let width = |x: &montecarlo::Estimate| x.mean_ci.1 - x.mean_ci.0;
    assert!(
        width(early) > 2.0 * width(e),
        "{} vs {}",
        width(early),
        width(e)
    );
    // The writers produce the files from this result.
    let files = gearsim::output::study::write_study(&dir, &r).unwrap();
    let csv = std::fs::read_to_string(dir.join("percentiles.csv")).unwrap();
    assert!(
        csv.starts_with("quantity,samples,standard_deviation,mean,"),
        "{csv}"
    );
    assert!(!csv.contains("NaN"));
    assert!(files.iter().any(|f| f.ends_with("histogram_max_dslr.svg")));
    assert!(
        !dir.join("tolerances.csv").exists(),
        "no ISO entry, no table"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn draws_follow_their_distributions() {
    // 4 000 samples of a uniform and of a truncated normal (no sweep: the draws alone).
    let params = vec![
        montecarlo::Parameter {
            label: "u".into(),
            fields: vec!["a".into()],
            distribution: montecarlo::Distribution::Uniform { min: 2.0, max: 5.0 },
            origin: "test".into(),
            per_tooth: None,
        },
        montecarlo::Parameter {
            label: "t".into(),
            fields: vec!["b".into()],
            // Truncated at +-1 sigma: variance sigma^2 (1 - 2 phi(1) / (2 Phi(1) - 1)).
            distribution: montecarlo::Distribution::Normal {
                mean: 10.0,
                standard_deviation: 2.0,
                min: 8.0,
                max: 12.0,
            },
            origin: "test".into(),
            per_tooth: None,
        },
    ];
    let n = 4000;
    let draws: Vec<Vec<f64>> = (1..=n)
        .map(|i| montecarlo::draw_values(&params, montecarlo::sample_seed(1, i)).unwrap())
        .collect();
    let stats = |k: usize| {
        let x: Vec<f64> = draws.iter().map(|d| d[k]).collect();
        let m = x.iter().sum::<f64>() / n as f64;
        let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1) as f64;
        let (lo, hi) = x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
                (a.min(y), b.max(y))
            });
        (m, v, lo, hi)
    };
    let (m, v, lo, hi) = stats(0);
    println!("uniform: mean {m}, variance {v} (exact 3.5, 0.75)");
    assert!((m - 3.5).abs() < 4.0 * (0.75f64 / n as f64).sqrt());
    assert!((v - 0.75).abs() < 0.05 * 0.75);
    assert!(lo >= 2.0 && hi <= 5.0);
    let (m, v, lo, hi) = stats(1);
    let big_phi_1 = 0.841_344_746_068_543; // Phi(1)
    let exact_var = 4.0 * (1.0 - 2.0 * phi(1.0) / (2.0 * big_phi_1 - 1.0));
    println!("truncated normal: mean {m}, variance {v} (exact 10, {exact_var})");
    assert!((m - 10.0).abs() < 4.0 * (exact_var / n as f64).sqrt());
    assert!((v - exact_var).abs() < 0.06 * exact_var);
    assert!(lo >= 8.0 && hi <= 12.0);
}

#[test]
fn iso1328_tolerances_match_hand_worked_values() {
    // ISO 1328-1:2013 eqs. (5), (7), (10), by hand, rounded (> 10 um to 1 um, 5-10 um to
    // 0.5 um, < 5 um to 0.1 um):
    // class 6, m_n 4, d 100, b 15 (Kubo's gears), sqrt(2)^1 = 1.41421:
    //   f_pT  = (0.1 + 1.6 + 5) 1.41421 = 9.475 -> 9.5
    //   f_HaT = (1.6 + 0.1 + 4) 1.41421 = 8.061 -> 8.0
    //   f_HbT = (0.5 + 0.35 sqrt(15) + 4) 1.41421 = 5.8555 x 1.41421 = 8.281 -> 8.5
    // class 5, m_n 3, d 100, b 40: f_pT 6.3 -> 6.5; f_HaT 5.3 -> 5.5; f_HbT 0.5 + 2.2136 + 4 = 6.714 -> 6.5
    // class 8, m_n 2, d 100, b 20, sqrt(2)^3 = 2.82843: f_pT 5.9 x 2.82843 = 16.69 -> 17;
    //   f_HaT 4.9 x 2.82843 = 13.86 -> 14; f_HbT (0.5 + 1.5652 + 4) 2.82843 = 17.16 -> 17
    // class 3, m_n 1, d 20, b 5, sqrt(2)^-2 = 0.5: f_pT 5.42 x 0.5 = 2.71 -> 2.7;
    //   f_HaT 4.42 x 0.5 = 2.21 -> 2.2; f_HbT (0.2236 + 0.7826 + 4) 0.5 = 2.503 -> 2.5
    let cases = [
        ((6, 4.0, 100.0, 15.0), (9.5, 8.0, 8.5)),
        ((5, 3.0, 100.0, 40.0), (6.5, 5.5, 6.5)),
        ((8, 2.0, 100.0, 20.0), (17.0, 14.0, 17.0)),
        ((3, 1.0, 20.0, 5.0), (2.7, 2.2, 2.5)),
    ];
    for ((grade, m, d, b), (fp, fha, fhb)) in cases {
        let got = montecarlo::iso1328_tolerances(grade, m, d, b);
        println!("class {grade}, m {m}, d {d}, b {b}: {got:?}");
        assert!((got.0 - fp).abs() < 1e-9, "f_pT {got:?}");
        assert!((got.1 - fha).abs() < 1e-9, "f_HalphaT {got:?}");
        assert!((got.2 - fhb).abs() < 1e-9, "f_HbetaT {got:?}");
    }
    // Through the shipped study: both Kubo members at class 6 -> sigma = T/3, cut at +-T.
    let s = study::load(&studies_dir().join("tolerance_kubo.toml")).unwrap();
    let plan = s.monte_carlo.as_ref().unwrap();
    assert_eq!(plan.tolerances.len(), 2);
    for t in &plan.tolerances {
        assert!((t.single_pitch_m - 9.5e-6).abs() < 1e-15);
        assert!((t.profile_slope_m - 8.0e-6).abs() < 1e-15);
        assert!((t.helix_slope_m - 8.5e-6).abs() < 1e-15);
        assert!((t.reference_diameter_m - 0.1).abs() < 1e-12);
    }
    let p = plan
        .parameters
        .iter()
        .find(|p| p.label == "meshes[0].ldp.gear.lead.slope_m")
        .unwrap();
    assert_eq!(
        p.distribution,
        montecarlo::Distribution::Normal {
            mean: 0.0,
            standard_deviation: 8.5e-6 / 3.0,
            min: -8.5e-6,
            max: 8.5e-6
        }
    );
    assert_eq!(s.variants.len(), 32);
    // Every drawn slope lies within its tolerance.
    for smp in &plan.samples {
        for (par, x) in plan.parameters.iter().zip(&smp.values) {
            if let montecarlo::Distribution::Normal { min, max, .. } = par.distribution {
                assert!((min..=max).contains(x), "{} = {x}", par.label);
            }
        }
    }
}

fn bad(body: &str) -> String {
    let path = studies_dir().join("bad_mc_for_test.toml");
    let text = format!(
        "base = \"../kubo.toml\"\nremove = [\"meshes[0].mesh_stiffness_n_per_m\"]\n[set]\n\"meshes[0].ste\" = {{ kind = \"ldp\" }}\n{body}"
    );
    match study::parse(&text, &path) {
        Ok(_) => panic!("expected an error for:\n{body}"),
        Err(e) => {
            let m = e.to_string();
            println!("{m}");
            assert!(m.contains("bad_mc_for_test.toml"), "names the file: {m}");
            m
        }
    }
}

#[test]
fn bad_monte_carlo_input_names_file_and_field() {
    let scatter = |extra: &str| {
        format!("[monte_carlo]\nsamples = 2\nseed = 1\n[[monte_carlo.scatter]]\n{extra}\n")
    };
    let m = bad(&scatter(
        "field = \"meshes[0].ldp.misalignment_m\"\ndistribution = \"normal\"\nmean = 0.0\nstandard_deviation = -1e-6",
    ));
    assert!(
        m.contains("monte_carlo.scatter[0].standard_deviation") && m.contains("> 0"),
        "{m}"
    );
    let m = bad(&scatter(
        "field = \"meshes[0].ldp.misalignment_m\"\ndistribution = \"uniform\"\nmin = 2e-6\nmax = 1e-6",
    ));
    assert!(
        m.contains("monte_carlo.scatter[0].min") && m.contains("below max"),
        "{m}"
    );
    // A misspelt field: with a mean it reaches the case's own check of unknown keys...
    let m = bad(&scatter(
        "field = \"meshes[0].ldp.misalignmen_m\"\ndistribution = \"normal\"\nmean = 0.0\nstandard_deviation = 1e-6",
    ));
    assert!(
        m.contains("monte_carlo.scatter[0].field") && m.contains("misalignmen_m"),
        "{m}"
    );
    // ... without one there is no nominal to take.
    let m = bad(&scatter(
        "field = \"meshes[0].ldp.misalignmen_m\"\ndistribution = \"normal\"\nstandard_deviation = 1e-6",
    ));
    assert!(
        m.contains("monte_carlo.scatter[0].mean") && m.contains("misalignmen_m"),
        "{m}"
    );
    let m = bad("[monte_carlo]\nsamples = 0\nseed = 1\n[[monte_carlo.iso1328]]\nmember = \"meshes[0].ldp.pinion\"\naccuracy_grade = 6\n");
    assert!(m.contains("monte_carlo.samples"), "{m}");
    let m = bad("[monte_carlo]\nsamples = 2\nseed = 1\n[[monte_carlo.iso1328]]\nmember = \"meshes[0].ldp.pinion\"\naccuracy_grade = 12\n");
    assert!(m.contains("monte_carlo.iso1328[0].accuracy_grade"), "{m}");
    let m = bad("[monte_carlo]\nsamples = 2\nseed = 1\n[[monte_carlo.iso1328]]\nmember = \"meshes[0].ldp.pinon\"\naccuracy_grade = 6\n");
    assert!(
        m.contains("monte_carlo.iso1328[0].member") && m.contains("pinon"),
        "{m}"
    );
    let m = bad("[monte_carlo]\nsamples = 2\nseed = 1\nsample = 3\n");
    assert!(m.contains("unknown field `sample`"), "misspelt key: {m}");
    let m = bad("[monte_carlo]\nsamples = 2\nseed = 1\n");
    assert!(m.contains("at least one"), "{m}");
    // Spacing errors are drawn per tooth for the whole member, not one tooth of it.
    let m = bad(&scatter(
        "field = \"meshes[0].ldp.pinion.spacing_errors_m[0]\"\ndistribution = \"uniform\"\nmin = 0.0\nmax = 1e-6",
    ));
    assert!(
        m.contains("monte_carlo.scatter[0].field") && m.contains("one value drawn per tooth"),
        "{m}"
    );
    let m = bad(&format!(
        "{}[[regression]]\nx = \"misalignment_um\"\n",
        scatter("field = \"meshes[0].ldp.misalignment_m\"\ndistribution = \"uniform\"\nmin = 0.0\nmax = 1e-6\nlabel = \"misalignment_m\"")
    ));
    assert!(
        m.contains("regression[0].x") && m.contains("misalignment_um"),
        "{m}"
    );
    // Both kinds of study at once.
    let m = bad(&format!(
        "{}[[vary]]\nfield = \"meshes[0].damping_ratio\"\nvalues = [0.1]\n",
        scatter("field = \"meshes[0].ldp.misalignment_m\"\ndistribution = \"uniform\"\nmin = 0.0\nmax = 1e-6")
    ));
    assert!(m.contains("not both"), "{m}");
    // An LDP field on a mesh whose STE is not from the LDP would change nothing.
    let path = studies_dir().join("bad_mc_for_test.toml");
    let e = study::parse(
        &format!(
            "base = \"../kubo.toml\"\n{}",
            scatter("field = \"meshes[0].ldp.misalignment_m\"\ndistribution = \"uniform\"\nmin = 0.0\nmax = 1e-6")
        ),
        &path,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("bad_mc_for_test.toml") && e.contains("kind = \"ldp\""),
        "{e}"
    );
    // A drawn value the case refuses names the entry, the sample and the field.
    let m = bad(&scatter(
        "field = \"meshes[0].damping_ratio\"\ndistribution = \"uniform\"\nmin = -0.2\nmax = -0.1",
    ));
    assert!(
        m.contains("monte_carlo.scatter[0].field")
            && m.contains("sample 1")
            && m.contains("damping_ratio"),
        "{m}"
    );
}

/// The percentile intervals' ranks cover the percentile with about 95 % probability: the exact
/// binomial coverage P(x(r) <= x_q < x(s)) = sum_{i=r}^{s-1} C(n, i) q^i (1-q)^(n-i), summed here
/// in logs, whatever the distribution of the values.
#[test]
fn percentile_intervals_cover_ninety_five_per_cent() {
    let ln_choose = |n: usize, i: usize| -> f64 {
        (1..=n).map(|k| (k as f64).ln()).sum::<f64>()
            - (1..=i).map(|k| (k as f64).ln()).sum::<f64>()
            - (1..=n - i).map(|k| (k as f64).ln()).sum::<f64>()
    };
    for n in [80usize, 120, 200, 400, 1000] {
        for q in [0.05, 0.5, 0.95] {
            let (r, s) = montecarlo::percentile_interval_ranks(n, q);
            assert!(r >= 1 && s as usize <= n, "n {n} q {q}: ranks {r} {s}");
            let coverage: f64 = (r as usize..s as usize)
                .map(|i| {
                    (ln_choose(n, i) + i as f64 * q.ln() + (n - i) as f64 * (1.0 - q).ln()).exp()
                })
                .sum();
            println!("n {n} q {q}: ranks {r}..{s}, coverage {coverage:.4}");
            assert!(
                (0.93..0.975).contains(&coverage),
                "n {n} q {q}: coverage {coverage}"
            );
        }
    }
    // Too few samples to bound P5 from below: the end is left empty.
    assert!(montecarlo::percentile_interval_ranks(72, 0.05).0 < 1);
    assert!(montecarlo::percentile_interval_ranks(74, 0.05).0 >= 1);
}

/// Tooth spacing errors drawn per tooth from ISO 1328-1 f_pT (cases/studies/spacing_kubo.toml):
/// the per-tooth values recomputed in the test from the sample seed (ChaCha8, Normal with
/// sigma = f_pT / (3 sqrt 2), the slopes drawn first), every single pitch deviation within
/// f_pT, written into the sample's case, the same bits from two runs and from a sample rerun
/// alone.
#[test]
fn spacing_errors_are_drawn_per_tooth_and_reproducible() {
    use rand_chacha::rand_core::SeedableRng;
    use rand_distr::Distribution as _;
    let path = studies_dir().join("spacing_kubo.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("samples = 8\n", "samples = 3\n")
        .replace("speed_start_rpm = 9000.0", "speed_start_rpm = 10000.0")
        .replace("speed_stop_rpm = 11500.0", "speed_stop_rpm = 11000.0");
    let a = study::parse(&text, &path).unwrap();
    let plan = a.monte_carlo.as_ref().unwrap();
    // Per member: profile slope, helix slope, spacing errors.
    assert_eq!(plan.parameters.len(), 6);
    // As the code forms them: the rounded tolerance in um times 1e-6.
    let f_pt = 9.5 * 1e-6;
    for s in &plan.samples {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s.seed);
        for (k, p) in plan.parameters.iter().enumerate() {
            if k % 3 < 2 {
                // A slope: N(0, T/3) cut at +-T (redrawn until inside).
                let t = if k % 3 == 0 { 8.0 * 1e-6 } else { 8.5 * 1e-6 };
                let d = rand_distr::Normal::new(0.0, t / 3.0).unwrap();
                let v = loop {
                    let v: f64 = d.sample(&mut rng);
                    if v.abs() <= t {
                        break v;
                    }
                };
                assert_eq!(v, s.values[k], "sample {} parameter {k}", s.number);
                continue;
            }
            assert_eq!(
                p.fields[0],
                format!(
                    "{}.spacing_errors_m",
                    if k < 3 {
                        "meshes[0].ldp.pinion"
                    } else {
                        "meshes[0].ldp.gear"
                    }
                )
            );
            let d = rand_distr::Normal::new(0.0, f_pt / (3.0 * std::f64::consts::SQRT_2)).unwrap();
            let gear = loop {
                let e: Vec<f64> = (0..25).map(|_| d.sample(&mut rng)).collect();
                let worst = (0..25)
                    .map(|i| (e[i] - e[(i + 24) % 25]).abs())
                    .fold(0.0, f64::max);
                if worst <= f_pt {
                    break e;
                }
            };
            assert_eq!(gear, s.tooth_values[k], "sample {} parameter {k}", s.number);
            let worst = (0..25)
                .map(|i| (gear[i] - gear[(i + 24) % 25]).abs())
                .fold(0.0, f64::max);
            assert_eq!(worst, s.values[k]);
            // The drawn errors are in the sample's case.
            let v = a.variants.iter().find(|v| v.label == s.label).unwrap();
            let member = if k < 3 {
                &v.case.case().meshes[0].ldp.as_ref().unwrap().pinion
            } else {
                &v.case.case().meshes[0].ldp.as_ref().unwrap().gear
            };
            assert_eq!(member.spacing_errors_m.as_ref(), Some(&gear));
        }
    }
    let b = study::parse(&text, &path).unwrap();
    assert_eq!(a.monte_carlo, b.monte_carlo);
    let (ra, rb) = (run(&a), run(&b));
    for s in &plan.samples {
        assert_eq!(fingerprint(&ra, &s.label), fingerprint(&rb, &s.label));
    }
    let one = montecarlo::only_sample(&a, 2).unwrap();
    assert_eq!(
        fingerprint(&run(&one), "sample=2"),
        fingerprint(&ra, "sample=2")
    );
    // The spacing errors reach the dynamics: another seed, another max DSLR.
    let m: Vec<f64> = ra
        .variants
        .iter()
        .map(|v| v.summary.meshes[0].max_dslr)
        .collect();
    println!("spacing_kubo, 3 samples at 10 000-11 000 rpm: max DSLR {m:?}");
    assert!(m[0] != m[1] && m[1] != m[2]);
}
