//! The sections of the report, in page order: model drawing, case data, modes, sweep,
//! load distribution, study.

use super::drawing;
use super::html::{mm, num, Document, HtmlTable};
use super::ReportInput;
use crate::case::{Case, SteSource};
use crate::output::sweep as sweep_plots;
use crate::output::{LinePlot, OutputError};
use crate::sweep::{PointStatus, SweepResult};

/// Plot size in the page, px.
const PLOT_W: u32 = 1000;
const PLOT_H: u32 = 560;

pub(super) fn build(input: &ReportInput<'_>) -> Result<String, OutputError> {
    let case = input.case.case();
    let title = if case.title.is_empty() {
        format!("gearsim report: {}", input.case.name())
    } else {
        format!("gearsim report: {}", case.title)
    };
    let mut doc = Document::new(&title);
    doc.paragraph(&format!(
        "Case file {} ({} shaft(s), {} node(s), {} dof, {} mesh(es)). Units: SI, lengths in the \
         tables in mm, speeds of the driver shaft in rpm.",
        input.case.path().display(),
        case.shafts.len(),
        input.model.dofs.len() / crate::model::DOF_PER_NODE,
        input.model.dofs.len(),
        case.meshes.len()
    ));
    model_section(&mut doc, input);
    case_section(&mut doc, input);
    if let Some(m) = input.modes {
        modes_section(&mut doc, m);
    }
    if let Some(s) = input.sweep {
        sweep_section(&mut doc, s, input.sweep_time_s)?;
    }
    if !input.ldp.is_empty() {
        ldp_section(&mut doc, input)?;
    }
    if let Some(s) = input.study {
        study_section(&mut doc, s)?;
    }
    Ok(doc.finish())
}

fn model_section(doc: &mut Document, input: &ReportInput<'_>) {
    let case = input.case.case();
    doc.section("model", "Model");
    let side = drawing::side_view(case, input.model);
    doc.figure(
        &side.svg,
        &format!(
            "Side view to scale ({} px per m). Shafts in lanes (their distance apart is not to \
             scale), shifted axially so that meshing gears line up; gears are face width x pitch \
             diameter, bearings B1, B2 ... as listed below, node numbers under each shaft.",
            num(side.scale_px_per_m, 4)
        ),
    );
    let end = drawing::end_view(case, input.model);
    doc.figure(
        &end.svg,
        &format!(
            "End view to scale ({} px per m), seen from +z: pitch circles (solid), base circles \
             (dashed), each mesh's line of action between the base-circle tangent points (red), \
             pitch point (open circle).",
            num(end.scale_px_per_m, 4)
        ),
    );
    let mut notes = side.notes;
    notes.extend(end.notes);
    doc.list(&notes);
    let tags: Vec<String> = case
        .bearings
        .iter()
        .enumerate()
        .map(|(i, b)| {
            format!(
                "B{}: {} (shaft {}, node {})",
                i + 1,
                b.name,
                b.shaft,
                b.node
            )
        })
        .collect();
    doc.list(&tags);
}

fn ste_kind(s: &SteSource) -> String {
    match s {
        SteSource::Rectangular {
            peak_to_peak_m,
            contact_ratio,
        } => format!(
            "rectangular, {} um p-p, contact ratio {}",
            num(peak_to_peak_m * 1e6, 4),
            num(*contact_ratio, 4)
        ),
        SteSource::Fourier { cos_m, .. } => format!("Fourier, {} harmonics", cos_m.len()),
        SteSource::Table { file, .. } => format!("table {}", file.display()),
        SteSource::Ldp => "load distribution (ldp)".into(),
        SteSource::None => "none".into(),
    }
}

/// Lower-case name of a unit-like enum from its Debug form.
fn lower(v: impl std::fmt::Debug) -> String {
    format!("{v:?}").to_lowercase()
}

fn case_section(doc: &mut Document, input: &ReportInput<'_>) {
    let case: &Case = input.case.case();
    let model = input.model;
    doc.section("case", "Case data");
    let mut t = HtmlTable::new(
        "Materials",
        [
            "name",
            "E (GPa)",
            "G (GPa)",
            "density (kg/m^3)",
            "viscous damping beta (s)",
            "loss factor eta (-)",
        ],
    );
    for m in &case.materials {
        t.row([
            m.name.clone(),
            num(m.youngs_modulus_pa / 1e9, 4),
            num(m.shear_modulus() / 1e9, 4),
            num(m.density_kg_per_m3, 4),
            num(m.viscous_damping_s, 3),
            num(m.loss_factor, 3),
        ]);
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Shafts and segments",
        [
            "shaft",
            "segment (nodes)",
            "length (mm)",
            "outer diameter (mm)",
            "inner diameter (mm)",
            "material",
            "axial load (N)",
        ],
    );
    for s in &case.shafts {
        if s.segments.is_empty() {
            t.row([
                s.name.clone(),
                "single node (rigid body)".into(),
                "0".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
            ]);
        }
        for (i, g) in s.segments.iter().enumerate() {
            t.row([
                s.name.clone(),
                format!("{i} ({i}-{})", i + 1),
                mm(g.length_m),
                mm(g.outer_diameter_m),
                mm(g.inner_diameter_m),
                g.material.clone(),
                num(g.axial_load_n, 4),
            ]);
        }
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Shaft positions and speeds",
        [
            "shaft",
            "x (mm)",
            "y (mm)",
            "nodes",
            "length (mm)",
            "speed ratio to the driver (-)",
        ],
    );
    for (i, s) in case.shafts.iter().enumerate() {
        t.row([
            s.name.clone(),
            mm(s.position_m[0]),
            mm(s.position_m[1]),
            s.node_count().to_string(),
            mm(s.segments.iter().map(|g| g.length_m).sum()),
            model
                .shafts
                .get(i)
                .map_or("-".into(), |m| num(m.speed_ratio, 5)),
        ]);
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Bearings",
        [
            "tag",
            "name",
            "shaft",
            "node",
            "kxx (N/m)",
            "kyy (N/m)",
            "kxy (N/m)",
            "kyx (N/m)",
            "cxx (N s/m)",
            "cyy (N s/m)",
            "kzz (N/m)",
            "tilt (N m/rad)",
            "torsion (N m/rad)",
        ],
    );
    for (i, b) in case.bearings.iter().enumerate() {
        t.row([
            format!("B{}", i + 1),
            b.name.clone(),
            b.shaft.clone(),
            b.node.to_string(),
            num(b.kxx_n_per_m, 4),
            num(b.kyy_n_per_m, 4),
            num(b.kxy_n_per_m, 4),
            num(b.kyx_n_per_m, 4),
            num(b.cxx_n_s_per_m, 4),
            num(b.cyy_n_s_per_m, 4),
            num(b.kzz_n_per_m, 4),
            num(b.tilt_stiffness_n_m_per_rad, 4),
            num(b.torsional_stiffness_n_m_per_rad, 4),
        ]);
    }
    doc.table(&t);
    let opt = |v: Option<f64>, f: fn(f64) -> String| v.map_or("-".to_string(), f);
    let mut t = HtmlTable::new(
        "Disks",
        [
            "name",
            "shaft",
            "node",
            "outer diameter (mm)",
            "inner diameter (mm)",
            "thickness (mm)",
            "mass (kg)",
            "polar inertia (kg m^2)",
        ],
    );
    for d in &case.disks {
        t.row([
            d.name.clone(),
            d.shaft.clone(),
            d.node.to_string(),
            opt(d.outer_diameter_m, mm),
            opt(d.inner_diameter_m, mm),
            opt(d.thickness_m, mm),
            opt(d.mass_kg, |v| num(v, 4)),
            opt(d.polar_inertia_kg_m2, |v| num(v, 4)),
        ]);
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Lumped inertias",
        [
            "name",
            "shaft",
            "node",
            "polar inertia (kg m^2)",
            "mass (kg)",
            "diametral inertia (kg m^2)",
        ],
    );
    for j in &case.inertias {
        t.row([
            j.name.clone(),
            j.shaft.clone(),
            j.node.to_string(),
            num(j.polar_inertia_kg_m2, 4),
            num(j.mass_kg, 4),
            num(j.diametral_inertia_kg_m2, 4),
        ]);
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Gears",
        [
            "name",
            "shaft",
            "node",
            "teeth",
            "pitch diameter (mm)",
            "base diameter (mm)",
            "pressure angle (deg)",
            "face width (mm)",
            "polar inertia in the model (kg m^2)",
            "eccentricity (um)",
            "unbalance (kg m)",
        ],
    );
    for (i, g) in case.gears.iter().enumerate() {
        let rb = model.gears.get(i).map_or(f64::NAN, |m| m.base_radius_m);
        t.row([
            g.name.clone(),
            g.shaft.clone(),
            g.node.to_string(),
            g.teeth.to_string(),
            mm(g.pitch_diameter_m),
            mm(2.0 * rb),
            num(
                (2.0 * rb / g.pitch_diameter_m)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees(),
                4,
            ),
            mm(g.face_width_m),
            model
                .gears
                .get(i)
                .map_or("-".into(), |m| num(m.polar_inertia_kg_m2, 4)),
            num(g.eccentricity_m * 1e6, 4),
            num(g.unbalance_kg_m, 4),
        ]);
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Meshes",
        [
            "name",
            "driver",
            "driven",
            "centre distance (mm)",
            "mean stiffness k_h (N/m)",
            "damping ratio (-)",
            "damping c_m (N s/m)",
            "backlash 2b (um)",
            "static load W (N)",
            "line of action (deg from x)",
            "mesh phase (cycles)",
            "STE",
        ],
    );
    for (i, m) in case.meshes.iter().enumerate() {
        let mm_ = model.meshes.get(i);
        let (a, given) = drawing::centre_distance(case, i);
        t.row([
            format!("{}{}", m.name, if m.internal { " (internal)" } else { "" }),
            m.driver.clone(),
            m.driven.clone(),
            format!("{}{}", mm(a), if given { "" } else { " (standard)" }),
            mm_.map_or("-".into(), |x| num(x.stiffness_n_per_m, 4)),
            num(m.damping_ratio, 3),
            mm_.map_or("-".into(), |x| num(x.damping_n_s_per_m, 4)),
            num(m.backlash_m * 1e6, 4),
            num(m.static_load_n, 5),
            num(m.line_of_action_deg, 4),
            mm_.map_or("-".into(), |x| num(x.mesh_phase, 4)),
            ste_kind(&m.ste),
        ]);
    }
    doc.table(&t);
    let a = &case.analysis;
    let c = &a.continuation;
    let mut t = HtmlTable::new("Analysis settings", ["setting", "value"]);
    for (k, v) in [
        ("speed start (rpm)", num(a.speed_start_rpm, 6)),
        ("speed stop (rpm)", num(a.speed_stop_rpm, 6)),
        ("speed step (rpm)", num(a.speed_step_rpm, 6)),
        ("speed points", a.speeds_rpm().len().to_string()),
        ("harmonics", a.harmonics.to_string()),
        ("sweep", lower(a.sweep)),
        ("method", lower(a.method)),
        ("tolerance (-)", num(a.tolerance, 3)),
        ("max iterations", a.max_iterations.to_string()),
        (
            "continuation",
            if c.enabled { "arclength" } else { "stepped" }.to_string(),
        ),
        ("stability", lower(c.stability)),
        ("longest period traced", c.max_period.to_string()),
        ("modes reported", a.modes.to_string()),
    ] {
        t.row([k.to_string(), v]);
    }
    doc.table(&t);
}

fn modes_section(doc: &mut Document, m: &crate::modal::ModalResult) {
    doc.section("modes", "Natural frequencies");
    let rigid: Vec<String> = m
        .rigid_modes
        .iter()
        .map(|r| format!("rigid-body mode: {}", r.description))
        .collect();
    doc.list(&rigid);
    let mut t = HtmlTable::new(
        "Modes of the linear model (mesh at its mean stiffness), at rest",
        [
            "mode",
            "frequency (Hz)",
            "damping ratio (-)",
            "character",
            "torsion energy (-)",
            "lateral (-)",
            "axial (-)",
            "mesh (-)",
        ],
    );
    for x in &m.modes {
        t.row([
            x.number.to_string(),
            num(x.frequency_hz, 6),
            num(x.damping_ratio, 3),
            x.energy.character().to_string(),
            num(x.energy.torsion, 3),
            num(x.energy.lateral, 3),
            num(x.energy.axial, 3),
            num(x.energy.mesh, 3),
        ]);
    }
    doc.table(&t);
    let mut t = HtmlTable::new(
        "Interference: driver speeds where a mesh-frequency harmonic meets a natural frequency",
        [
            "mode",
            "frequency (Hz)",
            "mesh",
            "harmonic",
            "driver speed (rpm)",
        ],
    );
    for i in &m.interference {
        t.row([
            i.mode.to_string(),
            num(i.frequency_hz, 6),
            i.mesh.clone(),
            i.harmonic.to_string(),
            num(i.speed_rpm, 6),
        ]);
    }
    if t.is_empty() {
        doc.paragraph(
            "No harmonic of a mesh frequency meets a natural frequency in the speed range.",
        );
    }
    doc.table(&t);
}

/// Put a plot into the page, or say why it has nothing to draw.
fn plot(doc: &mut Document, p: &LinePlot, caption: &str) -> Result<(), OutputError> {
    match p.to_svg_string(PLOT_W, PLOT_H) {
        Ok(svg) => doc.figure(&svg, caption),
        Err(OutputError::NoData { reason, .. }) => {
            doc.paragraph(&format!("{caption}: nothing to draw ({reason})."))
        }
        Err(e) => return Err(e),
    }
    Ok(())
}

fn sweep_section(
    doc: &mut Document,
    s: &SweepResult,
    time_s: Option<f64>,
) -> Result<(), OutputError> {
    doc.section("sweep", "Speed sweep");
    let mut t = HtmlTable::new(
        "Convergence and stability per branch",
        [
            "branch",
            "points",
            "converged, stable (-)",
            "unstable (-)",
            "not periodic (-)",
            "not converged (-)",
            "period-n, n > 1 (-)",
            "iterations (-)",
        ],
    );
    for b in &s.branches {
        let count = |st: PointStatus| b.points.iter().filter(|p| p.status() == st).count();
        t.row([
            format!("{} sweep", b.direction.name()),
            b.points.len().to_string(),
            count(PointStatus::Converged).to_string(),
            count(PointStatus::Unstable).to_string(),
            count(PointStatus::NotPeriodic).to_string(),
            count(PointStatus::NotConverged).to_string(),
            b.points
                .iter()
                .filter(|p| p.period().is_some_and(|n| n > 1))
                .count()
                .to_string(),
            b.points
                .iter()
                .map(|p| p.iterations)
                .sum::<usize>()
                .to_string(),
        ]);
    }
    doc.table(&t);
    let mut facts = Vec::new();
    if let Some(t) = time_s {
        facts.push(format!("solved in {} s (wall clock)", num(t, 3)));
    }
    facts.push(format!(
        "{} harmonics of the fundamental ({} per driver revolution)",
        s.harmonics,
        num(s.fundamental_per_driver_rev, 4)
    ));
    if let Some(m) = &s.stability_model {
        facts.push(format!(
            "stability by {} on {} elastic mode(s) and {} static correction(s)",
            m.method, m.modes_kept, m.attachments
        ));
    }
    if !s.curves.is_empty() {
        facts.push(format!(
            "{} solution curve(s) traced by arclength continuation",
            s.curves.len()
        ));
    }
    for b in &s.bifurcations {
        let mut fact = format!(
            "{} at {} rpm (period {})",
            b.kind.name().replace('_', " "),
            num(b.speed_rpm, 6),
            b.period
        );
        if let Some((re, im)) = b.doubtful_multiplier() {
            let multiplier = if im == 0.0 {
                num(re, 4)
            } else {
                let sign = if im < 0.0 { "-" } else { "+" };
                format!("{} {sign} {}i", num(re, 4), num(im.abs(), 4))
            };
            fact.push_str(&format!(
                ": its Floquet multiplier nearest +1 is {multiplier}, so the harmonic balance \
                 and the stability analysis disagree here (most often too few harmonics)"
            ));
        }
        facts.push(fact);
    }
    for j in &s.jumps {
        facts.push(format!(
            "{} sweep jumps at {} rpm ({}) to {} at {} rpm",
            j.direction.name(),
            num(j.jump.from_speed_rpm, 6),
            j.jump.cause.replace('_', " "),
            j.jump
                .to_curve
                .map_or("no stable periodic motion".to_string(), |c| format!(
                    "curve {c}"
                )),
            num(j.jump.to_speed_rpm, 6)
        ));
    }
    doc.list(&facts);

    let mut peaks = HtmlTable::new(
        "Largest DSLR per branch and mesh",
        ["branch", "mesh", "max DSLR (-)", "at driver speed (rpm)"],
    );
    for b in &s.branches {
        for (j, m) in s.mesh_names.iter().enumerate() {
            let (sp, d) = b.max_dslr(j).unwrap_or((f64::NAN, f64::NAN));
            peaks.row([
                format!("{} sweep", b.direction.name()),
                m.clone(),
                num(d, 4),
                num(sp, 6),
            ]);
        }
    }
    doc.table(&peaks);

    for (j, m) in s.mesh_names.iter().enumerate() {
        plot(
            doc,
            &sweep_plots::dslr_plot(s, j, format!("DSLR, mesh {m}")),
            &format!(
                "Dynamic-to-static load ratio of mesh {m}: max and min over a period of the \
                 stable periodic solutions, up sweep solid, down sweep dashed; unstable \
                 solutions grey dashed, bifurcations marked, and the time integration's values \
                 where no stable periodic motion exists; 0 = tooth separation, below 0 = \
                 back-side impact. The same plot as dslr_{m}.svg of `gearsim sweep`."
            ),
        )?;
        plot(
            doc,
            &sweep_plots::dte_plot(s, j, format!("Dynamic transmission error, mesh {m}")),
            &format!("Dynamic transmission error (peak-to-peak) of mesh {m} per branch."),
        )?;
    }
    if let Some((panels, n)) =
        sweep_plots::bearing_force_panels(s, "Dynamic bearing forces".to_string())
    {
        let svg = panels.to_svg_string(PLOT_W, sweep_plots::bearing_force_panels_height_px(n))?;
        doc.figure(
            &svg,
            "Dynamic bearing force amplitude, one panel per bearing with its own scale.",
        );
    }
    Ok(())
}

fn ldp_section(doc: &mut Document, input: &ReportInput<'_>) -> Result<(), OutputError> {
    doc.section("ste", "Load distribution: STE and mesh stiffness");
    for (mesh, r) in input.ldp {
        doc.heading(&format!("Mesh {mesh}"));
        let mut t = HtmlTable::new(
            format!("Summary per load, mesh {mesh}"),
            [
                "load (N)",
                "STE p-p (um)",
                "unloaded TE p-p (um)",
                "contact ratio (-)",
                "operating pressure angle (deg)",
                "mean secant stiffness (N/m)",
                "min stiffness (N/m)",
                "max stiffness (N/m)",
            ],
        );
        for lc in &r.load_cases {
            let s = &lc.summary;
            t.row([
                num(s.load_n, 5),
                num(s.ste_peak_to_peak_m * 1e6, 4),
                num(s.unloaded_te_peak_to_peak_m * 1e6, 4),
                num(s.contact_ratio, 4),
                num(s.operating_pressure_angle_rad.to_degrees(), 4),
                num(s.mean_mesh_stiffness_secant_n_per_m, 4),
                num(s.min_mesh_stiffness_secant_n_per_m, 4),
                num(s.max_mesh_stiffness_secant_n_per_m, 4),
            ]);
        }
        doc.table(&t);
        let (ste, k) = crate::output::ste::ste_and_stiffness_plots(mesh, r);
        plot(
            doc,
            &ste,
            &format!(
                "Loaded static transmission error of mesh {mesh} over the mesh cycle, per load."
            ),
        )?;
        plot(
            doc,
            &k,
            &format!("Secant mesh stiffness of mesh {mesh} over the mesh cycle, per load."),
        )?;
    }
    Ok(())
}

fn study_section(doc: &mut Document, s: &crate::study::StudyResult) -> Result<(), OutputError> {
    doc.section("study", "Parameter study");
    doc.paragraph(&format!(
        "Study {}: {} variant(s) of the case above (drawn and tabulated as the first variant), \
         varying {}.",
        s.name,
        s.variants.len(),
        s.parameters.join(", ")
    ));
    let mut t = HtmlTable::new(
        "Variants",
        [
            "variant",
            "mesh",
            "max DSLR (-)",
            "at driver speed (rpm)",
            "min DSLR (-)",
            "mean mesh stiffness (N/m)",
            "max bearing dynamic force (N)",
            "not converged points (-)",
            "unstable points (-)",
        ],
    );
    for v in &s.variants {
        for m in &v.summary.meshes {
            t.row([
                v.label.clone(),
                m.name.clone(),
                num(m.max_dslr, 4),
                num(m.max_dslr_speed_rpm, 6),
                num(m.min_dslr, 4),
                num(m.mean_mesh_stiffness_n_per_m, 4),
                num(v.summary.max_bearing_dynamic_force_n, 4),
                v.summary.not_converged_points.to_string(),
                v.summary.unstable_points.to_string(),
            ]);
        }
    }
    doc.table(&t);
    let mesh_names = s
        .variants
        .first()
        .map(|v| v.sweep.mesh_names.clone())
        .unwrap_or_default();
    for (j, m) in mesh_names.iter().enumerate() {
        let p =
            crate::output::study::max_dslr_overlay(s, j, format!("Max DSLR per variant, mesh {m}"));
        plot(
            doc,
            &p,
            &format!("Largest DSLR of mesh {m} over speed, one colour per variant, down sweeps dashed (the study's dslr_max plot)."),
        )?;
    }
    Ok(())
}
