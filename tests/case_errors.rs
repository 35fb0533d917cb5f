//! Bad input gets a clear error: the file, the line (and column, for syntax errors), the field
//! path and what is wrong. And no input, however mangled, makes the reader panic.
//!
//! Each test edits one line of a small valid case (`BASE`) and checks the error's Display
//! string: `file:line:column: message` for syntax / type / unknown-field errors (serde), and
//! `file:line: field.path: message` for physical and referential errors (`Case::validate`).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use gearsim::case::{self, LoadedCase};
use gearsim::error::CaseError;

const FILE: &str = "cases/bad_case.toml";

/// A small valid case: two shafts, four bearings, a disk, an inertia, two gears, one mesh.
const BASE: &str = r#"title = "error-test base case"

[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0

[[shafts]]
name = "pinion_shaft"
[[shafts.segments]]
length_m = 0.1
outer_diameter_m = 0.03
material = "steel"
[[shafts.segments]]
length_m = 0.1
outer_diameter_m = 0.03
inner_diameter_m = 0.01
material = "steel"

[[shafts]]
name = "gear_shaft"
position_m = [0.15, 0.0]
[[shafts.segments]]
length_m = 0.2
outer_diameter_m = 0.04
material = "steel"

[[bearings]]
name = "b1"
shaft = "pinion_shaft"
node = 0
kxx_n_per_m = 1e9
kyy_n_per_m = 1e9

[[bearings]]
name = "b2"
shaft = "pinion_shaft"
node = 2
kxx_n_per_m = 1e9
kyy_n_per_m = 1e9

[[bearings]]
name = "b3"
shaft = "gear_shaft"
node = 0
kxx_n_per_m = 1e9
kyy_n_per_m = 1e9

[[bearings]]
name = "b4"
shaft = "gear_shaft"
node = 1
kxx_n_per_m = 1e9
kyy_n_per_m = 1e9

[[disks]]
name = "flywheel"
shaft = "gear_shaft"
node = 1
outer_diameter_m = 0.2
thickness_m = 0.02
density_kg_per_m3 = 7850.0

[[inertias]]
name = "motor"
shaft = "pinion_shaft"
node = 0
polar_inertia_kg_m2 = 0.01

[[gears]]
name = "pinion"
shaft = "pinion_shaft"
node = 1
teeth = 20
pitch_diameter_m = 0.1
pressure_angle_deg = 20.0
face_width_m = 0.02
density_kg_per_m3 = 7850.0

[[gears]]
name = "gear"
shaft = "gear_shaft"
node = 0
teeth = 40
pitch_diameter_m = 0.2
pressure_angle_deg = 20.0
face_width_m = 0.02
density_kg_per_m3 = 7850.0

[[meshes]]
name = "pair"
driver = "pinion"
driven = "gear"
mesh_stiffness_n_per_m = 2e8
damping_ratio = 0.05
backlash_m = 1e-4
static_load_n = 1000.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 1e-6
contact_ratio = 1.5

[analysis]
speed_start_rpm = 1000.0
speed_stop_rpm = 5000.0
speed_step_rpm = 100.0
"#;

fn parse(text: &str) -> Result<LoadedCase, CaseError> {
    case::parse(text, Path::new(FILE))
}

/// 1-based line of the `nth` (0-based) line of `text` that equals `line` after trimming.
fn line_of(text: &str, line: &str, nth: usize) -> usize {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == line)
        .nth(nth)
        .unwrap_or_else(|| panic!("line {line:?} not in the case"))
        .0
        + 1
}

/// Replace the `nth` occurrence of the whole line `from` by `to` (which may hold several lines
/// or be empty to delete it).
fn edit(from: &str, nth: usize, to: &str) -> String {
    let mut count = 0;
    let mut out = String::new();
    let mut hit = false;
    for l in BASE.lines() {
        if l.trim() == from {
            if count == nth {
                hit = true;
                if !to.is_empty() {
                    out.push_str(to);
                    out.push('\n');
                }
                count += 1;
                continue;
            }
            count += 1;
        }
        out.push_str(l);
        out.push('\n');
    }
    assert!(hit, "line {from:?} (occurrence {nth}) not in BASE");
    out
}

/// A validation error: must be `Invalid` with this field, at this line, and its Display must
/// read `FILE:line: field: ...phrase...`.
fn assert_invalid(text: &str, field: &str, line: usize, phrase: &str) {
    let err = match parse(text) {
        Ok(_) => panic!("expected an error at {field}, the case was accepted"),
        Err(e) => e,
    };
    let shown = err.to_string();
    match &err {
        CaseError::Invalid {
            field: f, line: l, ..
        } => {
            assert_eq!(f, field, "wrong field in: {shown}");
            assert_eq!(*l, Some(line), "wrong line in: {shown}");
        }
        other => panic!("expected CaseError::Invalid, got {other:?}"),
    }
    let prefix = format!("{FILE}:{line}: {field}: ");
    assert!(
        shown.starts_with(&prefix),
        "{shown:?} should start with {prefix:?}"
    );
    assert!(shown.contains(phrase), "{shown:?} should say {phrase:?}");
}

/// A syntax / type error from the TOML reader: must be `Syntax` at this line, Display
/// `FILE:line:column: ...` naming `field`, saying `phrase`.
fn assert_syntax(text: &str, line: usize, field: &str, phrase: &str) {
    let err = match parse(text) {
        Ok(_) => panic!("expected a syntax error, the case was accepted"),
        Err(e) => e,
    };
    let shown = err.to_string();
    let CaseError::Syntax {
        line: l, column, ..
    } = &err
    else {
        panic!("expected CaseError::Syntax, got {err:?}")
    };
    assert_eq!(*l, line, "wrong line in: {shown}");
    assert!(*column >= 1, "no column in: {shown}");
    let prefix = format!("{FILE}:{line}:{column}: ");
    assert!(
        shown.starts_with(&prefix),
        "{shown:?} should start with {prefix:?}"
    );
    assert!(shown.contains(field), "{shown:?} should name {field:?}");
    assert!(shown.contains(phrase), "{shown:?} should say {phrase:?}");
}

#[test]
fn base_case_is_valid() {
    let loaded = parse(BASE).unwrap_or_else(|e| panic!("{e}"));
    gearsim::model::Model::from_case(&loaded).unwrap_or_else(|e| panic!("{e}"));
}

/// A validated case changes only through `edit`, which validates again: a bad edit names the
/// file and the field but no line (the edited value is not in the file), and a case built in
/// code is validated by `LoadedCase::new` with the bare field error.
#[test]
fn an_edit_is_validated_again() {
    let loaded = parse(BASE).unwrap_or_else(|e| panic!("{e}"));
    let err = loaded
        .clone()
        .edit(|c| c.meshes[0].damping_ratio = -0.1)
        .unwrap_err();
    match &err {
        CaseError::Invalid { line, field, .. } => {
            assert_eq!(*line, None);
            assert_eq!(field, "meshes[0].damping_ratio");
        }
        other => panic!("expected an invalid-field error, got {other:?}"),
    }
    assert_eq!(
        err.to_string(),
        format!("{FILE}: meshes[0].damping_ratio: must be zero or positive, got -0.1")
    );
    let edited = loaded
        .clone()
        .edit(|c| c.meshes[0].damping_ratio = 0.08)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(edited.case().meshes[0].damping_ratio, 0.08);
    assert_eq!(edited.path(), Path::new(FILE));
    assert_eq!(edited.text(), BASE);
    gearsim::model::Model::from_case(&edited).unwrap_or_else(|e| panic!("{e}"));
    let mut case = loaded.into_case();
    case.analysis.harmonics = 0;
    let err = LoadedCase::new(case, FILE, "").unwrap_err();
    assert_eq!(err.path, "analysis.harmonics");
    assert_eq!(
        err.to_string(),
        "analysis.harmonics: must lie in 1..=200, got 0"
    );
}

/// The command line edits only the analysis settings (`edit_analysis`), which are checked
/// again on their own: the same error, named by the same field, as the whole case's check
/// gives for the same edit, and the same accepted case.
#[test]
fn an_edit_of_the_analysis_is_checked_as_the_whole_case_would_be() {
    let loaded = parse(BASE).unwrap_or_else(|e| panic!("{e}"));
    type AnalysisEdit = fn(&mut gearsim::case::Analysis);
    let bad_edits: [(&str, AnalysisEdit); 4] = [
        ("analysis.harmonics", |a| a.harmonics = 0),
        ("analysis.speed_step_rpm", |a| a.speed_step_rpm = -5.0),
        ("analysis.speed_stop_rpm", |a| a.speed_stop_rpm = f64::NAN),
        ("analysis.continuation.min_step", |a| {
            a.continuation.min_step = -1.0
        }),
    ];
    for (field, edit) in bad_edits {
        let whole = loaded
            .clone()
            .edit(|c| edit(&mut c.analysis))
            .unwrap_err()
            .to_string();
        let alone = loaded.clone().edit_analysis(edit).unwrap_err().to_string();
        assert_eq!(alone, whole);
        assert!(alone.starts_with(&format!("{FILE}: {field}: ")), "{alone}");
    }
    let five = loaded
        .clone()
        .edit_analysis(|a| a.harmonics = 5)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(five.case().analysis.harmonics, 5);
    five.case().validate().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(five.text(), BASE);
}

#[test]
fn io_error_names_the_file() {
    let err = case::load(Path::new("no/such/case.toml")).unwrap_err();
    let shown = err.to_string();
    assert!(
        shown.starts_with("no/such/case.toml: cannot read"),
        "{shown}"
    );
}

// --- syntax, unknown fields, missing fields, wrong types (serde: line and column) -----------

#[test]
fn misspelt_field_is_an_error_with_line_and_column() {
    let text = edit("length_m = 0.2", 0, "lenght_m = 0.2");
    assert_syntax(
        &text,
        line_of(&text, "lenght_m = 0.2", 0),
        "lenght_m",
        "unknown field",
    );
}

#[test]
fn unknown_field_in_a_bearing_is_an_error() {
    let text = edit("kyy_n_per_m = 1e9", 2, "kyy_n_per_m = 1e9\nkzz = 1e8");
    let err = parse(&text).unwrap_err().to_string();
    assert!(err.contains("unknown field `kzz`"), "{err}");
    // The message lists what is allowed, so the user can see the right spelling.
    assert!(err.contains("kzz_n_per_m"), "{err}");
    assert_syntax(
        &text,
        line_of(&text, "kzz = 1e8", 0),
        "kzz",
        "unknown field",
    );
}

#[test]
fn misspelt_table_is_an_error() {
    let text = edit("[[inertias]]", 0, "[[inertia]]");
    assert_syntax(
        &text,
        line_of(&text, "[[inertia]]", 0),
        "inertia",
        "unknown field",
    );
}

#[test]
fn unknown_ste_kind_is_an_error() {
    let text = edit("kind = \"rectangular\"", 0, "kind = \"square\"");
    let err = parse(&text).unwrap_err();
    let shown = err.to_string();
    assert!(matches!(err, CaseError::Syntax { .. }), "{shown}");
    assert!(shown.contains("square"), "{shown}");
    assert!(shown.contains("rectangular"), "{shown}");
}

#[test]
fn missing_required_field_is_an_error() {
    // Delete the second bearing's kxx: serde names the missing field and points at its table.
    let text = edit("kxx_n_per_m = 1e9", 1, "");
    let err = parse(&text).unwrap_err();
    let shown = err.to_string();
    let CaseError::Syntax { line, .. } = err else {
        panic!("expected a syntax error, got {shown}")
    };
    assert!(shown.contains("missing field `kxx_n_per_m`"), "{shown}");
    assert!(shown.starts_with(&format!("{FILE}:{line}:")), "{shown}");
    // toml points at the bearing's table: its header or one of its lines.
    let header = line_of(&text, "[[bearings]]", 1);
    let next = line_of(&text, "[[bearings]]", 2);
    assert!(
        (header..next).contains(&line),
        "line {line} is not in the second bearing ({header}..{next}): {shown}"
    );
}

#[test]
fn missing_analysis_table_is_an_error() {
    let text = BASE.split("[analysis]").next().unwrap().to_string();
    let shown = parse(&text).unwrap_err().to_string();
    assert!(shown.contains("missing field `analysis`"), "{shown}");
    assert!(shown.starts_with(FILE), "{shown}");
}

#[test]
fn wrong_type_is_an_error() {
    let text = edit("teeth = 40", 0, "teeth = \"forty\"");
    assert_syntax(
        &text,
        line_of(&text, "teeth = \"forty\"", 0),
        "",
        "invalid type",
    );
    let text = edit("teeth = 40", 0, "teeth = 40.5");
    assert_syntax(&text, line_of(&text, "teeth = 40.5", 0), "", "invalid type");
    let text = edit("node = 0", 0, "node = -1");
    assert_syntax(&text, line_of(&text, "node = -1", 0), "", "");
    let text = edit("position_m = [0.15, 0.0]", 0, "position_m = 0.15");
    assert_syntax(
        &text,
        line_of(&text, "position_m = 0.15", 0),
        "",
        "invalid type",
    );
}

#[test]
fn toml_syntax_error_has_line_and_column() {
    let text = edit("damping_ratio = 0.05", 0, "damping_ratio = = 0.05");
    assert_syntax(&text, line_of(&text, "damping_ratio = = 0.05", 0), "", "");
    let text = edit("[[gears]]", 1, "[[gears]");
    assert_syntax(&text, line_of(&text, "[[gears]", 0), "", "");
}

// --- references ---------------------------------------------------------------------------

#[test]
fn mesh_naming_a_missing_gear() {
    let text = edit("driver = \"pinion\"", 0, "driver = \"pinon\"");
    assert_invalid(
        &text,
        "meshes[0].driver",
        line_of(&text, "driver = \"pinon\"", 0),
        "gear \"pinon\" is not defined",
    );
    let text = edit("driven = \"gear\"", 0, "driven = \"wheel\"");
    assert_invalid(
        &text,
        "meshes[0].driven",
        line_of(&text, "driven = \"wheel\"", 0),
        "gear \"wheel\" is not defined",
    );
}

#[test]
fn gear_meshing_with_itself_or_on_its_own_shaft() {
    let text = edit("driven = \"gear\"", 0, "driven = \"pinion\"");
    assert_invalid(
        &text,
        "meshes[0].driven",
        line_of(&text, "driven = \"pinion\"", 0),
        "cannot mesh with itself",
    );
}

#[test]
fn element_on_a_missing_shaft() {
    let text = edit("shaft = \"gear_shaft\"", 2, "shaft = \"gear_shft\"");
    // The third "gear_shaft" reference is the disk's.
    assert_invalid(
        &text,
        "disks[0].shaft",
        line_of(&text, "shaft = \"gear_shft\"", 0),
        "shaft \"gear_shft\" is not defined",
    );
}

#[test]
fn node_index_past_the_end_of_its_shaft() {
    // The pinion shaft has 2 segments: nodes 0..=2.
    let text = edit("node = 2", 0, "node = 3");
    assert_invalid(
        &text,
        "bearings[1].node",
        line_of(&text, "node = 3", 0),
        "node 3 is past the end of shaft \"pinion_shaft\", which has nodes 0..=2",
    );
    // The gear shaft has one segment: nodes 0..=1. The gear's is the 4th "node = 0" line
    // (after bearings b1, b3 and the motor inertia).
    let text = edit("node = 0", 3, "node = 7");
    assert_invalid(
        &text,
        "gears[1].node",
        line_of(&text, "node = 7", 0),
        "past the end",
    );
}

#[test]
fn material_referenced_but_not_defined() {
    let text = edit("material = \"steel\"", 2, "material = \"stainless\"");
    assert_invalid(
        &text,
        "shafts[1].segments[0].material",
        line_of(&text, "material = \"stainless\"", 0),
        "material \"stainless\" is not defined",
    );
}

#[test]
fn duplicate_names() {
    let text = edit("name = \"b3\"", 0, "name = \"b1\"");
    assert_invalid(
        &text,
        "bearings[2].name",
        line_of(&text, "name = \"b1\"", 1),
        "\"b1\" is defined twice",
    );
    let text = edit("name = \"gear\"", 0, "name = \"pinion\"");
    assert_invalid(
        &text,
        "gears[1].name",
        line_of(&text, "name = \"pinion\"", 1),
        "defined twice",
    );
    let text = edit("name = \"gear_shaft\"", 0, "name = \"pinion_shaft\"");
    assert_invalid(
        &text,
        "shafts[1].name",
        line_of(&text, "name = \"pinion_shaft\"", 1),
        "defined twice",
    );
}

// --- physical values ----------------------------------------------------------------------

#[test]
fn negative_or_zero_lengths() {
    for bad in ["-0.1", "0.0"] {
        let line = format!("length_m = {bad}");
        let text = edit("length_m = 0.2", 0, &line);
        assert_invalid(
            &text,
            "shafts[1].segments[0].length_m",
            line_of(&text, &line, 0),
            "must be a positive number",
        );
    }
}

#[test]
fn negative_or_zero_diameters() {
    for bad in ["-0.03", "0.0"] {
        let line = format!("outer_diameter_m = {bad}");
        let text = edit("outer_diameter_m = 0.03", 1, &line);
        assert_invalid(
            &text,
            "shafts[0].segments[1].outer_diameter_m",
            line_of(&text, &line, 0),
            "must be a positive number",
        );
    }
    let text = edit("pitch_diameter_m = 0.2", 0, "pitch_diameter_m = 0.0");
    assert_invalid(
        &text,
        "gears[1].pitch_diameter_m",
        line_of(&text, "pitch_diameter_m = 0.0", 0),
        "must be a positive number",
    );
    let text = edit("outer_diameter_m = 0.2", 0, "outer_diameter_m = -0.2");
    assert_invalid(
        &text,
        "disks[0].outer_diameter_m",
        line_of(&text, "outer_diameter_m = -0.2", 0),
        "must be a positive number",
    );
}

#[test]
fn negative_or_zero_densities() {
    let text = edit(
        "density_kg_per_m3 = 7850.0",
        0,
        "density_kg_per_m3 = -7850.0",
    );
    assert_invalid(
        &text,
        "materials[0].density_kg_per_m3",
        line_of(&text, "density_kg_per_m3 = -7850.0", 0),
        "must be a positive number",
    );
    // The disk's density is the second density line.
    let text = edit("density_kg_per_m3 = 7850.0", 1, "density_kg_per_m3 = 0.0");
    assert_invalid(
        &text,
        "disks[0].density_kg_per_m3",
        line_of(&text, "density_kg_per_m3 = 0.0", 0),
        "must be a positive number",
    );
    let text = edit("density_kg_per_m3 = 7850.0", 3, "density_kg_per_m3 = 0.0");
    assert_invalid(
        &text,
        "gears[1].density_kg_per_m3",
        line_of(&text, "density_kg_per_m3 = 0.0", 0),
        "must be a positive number",
    );
}

#[test]
fn negative_or_zero_stiffnesses() {
    let text = edit("kxx_n_per_m = 1e9", 3, "kxx_n_per_m = 0.0");
    assert_invalid(
        &text,
        "bearings[3].kxx_n_per_m",
        line_of(&text, "kxx_n_per_m = 0.0", 0),
        "must be a positive number",
    );
    let text = edit("kyy_n_per_m = 1e9", 0, "kyy_n_per_m = -1e9");
    assert_invalid(
        &text,
        "bearings[0].kyy_n_per_m",
        line_of(&text, "kyy_n_per_m = -1e9", 0),
        "must be a positive number",
    );
    let text = edit(
        "mesh_stiffness_n_per_m = 2e8",
        0,
        "mesh_stiffness_n_per_m = -2e8",
    );
    assert_invalid(
        &text,
        "meshes[0].mesh_stiffness_n_per_m",
        line_of(&text, "mesh_stiffness_n_per_m = -2e8", 0),
        "must be a positive number",
    );
    let text = edit("youngs_modulus_pa = 2.06e11", 0, "youngs_modulus_pa = 0.0");
    assert_invalid(
        &text,
        "materials[0].youngs_modulus_pa",
        line_of(&text, "youngs_modulus_pa = 0.0", 0),
        "must be a positive number",
    );
    // Optional springs may be zero but not negative.
    let text = edit(
        "kyy_n_per_m = 1e9",
        1,
        "kyy_n_per_m = 1e9\nkzz_n_per_m = -5.0",
    );
    assert_invalid(
        &text,
        "bearings[1].kzz_n_per_m",
        line_of(&text, "kzz_n_per_m = -5.0", 0),
        "must be zero or positive",
    );
}

#[test]
fn not_a_number_is_refused() {
    let text = edit("static_load_n = 1000.0", 0, "static_load_n = nan");
    assert_invalid(
        &text,
        "meshes[0].static_load_n",
        line_of(&text, "static_load_n = nan", 0),
        "got NaN",
    );
    let text = edit("damping_ratio = 0.05", 0, "damping_ratio = inf");
    assert_invalid(
        &text,
        "meshes[0].damping_ratio",
        line_of(&text, "damping_ratio = inf", 0),
        "got inf",
    );
}

#[test]
fn inner_diameter_not_less_than_outer() {
    for bad in ["0.03", "0.05"] {
        let line = format!("inner_diameter_m = {bad}");
        let text = edit("inner_diameter_m = 0.01", 0, &line);
        assert_invalid(
            &text,
            "shafts[0].segments[1].inner_diameter_m",
            line_of(&text, &line, 0),
            "must be less than the outer diameter",
        );
    }
}

#[test]
fn contact_ratio_below_one() {
    let text = edit("contact_ratio = 1.5", 0, "contact_ratio = 0.9");
    assert_invalid(
        &text,
        "meshes[0].ste.contact_ratio",
        line_of(&text, "contact_ratio = 0.9", 0),
        "is below 1",
    );
}

#[test]
fn empty_speed_range() {
    let text = edit("speed_stop_rpm = 5000.0", 0, "speed_stop_rpm = 500.0");
    assert_invalid(
        &text,
        "analysis.speed_stop_rpm",
        line_of(&text, "speed_stop_rpm = 500.0", 0),
        "the speed range is empty",
    );
    let text = edit("speed_step_rpm = 100.0", 0, "speed_step_rpm = 0.0");
    assert_invalid(
        &text,
        "analysis.speed_step_rpm",
        line_of(&text, "speed_step_rpm = 0.0", 0),
        "must be a positive number",
    );
    let text = edit("speed_start_rpm = 1000.0", 0, "speed_start_rpm = -10.0");
    assert_invalid(
        &text,
        "analysis.speed_start_rpm",
        line_of(&text, "speed_start_rpm = -10.0", 0),
        "must be a positive number",
    );
}

#[test]
fn no_meshes_is_a_plain_rotor() {
    // An empty top-level array (top-level keys go before the first table): since issue 13 a
    // case without meshes is a plain rotor (docs/case-format.md, "Plain rotors").
    let start = BASE.find("[[meshes]]").unwrap();
    let end = BASE.find("[analysis]").unwrap();
    let text = format!("meshes = []\n{}{}", &BASE[..start], &BASE[end..]);
    let loaded = parse(&text).unwrap();
    assert!(loaded.case().meshes.is_empty());
}

// --- never a panic ---------------------------------------------------------------------------

/// A small deterministic generator (64-bit LCG, Knuth's constants), so the fuzz cases are the
/// same on every run and a failure can be replayed from its seed.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Replace the `which`-th number on a line (an integer or float literal) by `by`.
fn replace_number(line: &str, which: usize, by: &str) -> Option<String> {
    let bytes = line.as_bytes();
    let mut spans = Vec::new();
    // Only look after the first '=' (keys such as "density_kg_per_m3" hold digits).
    let mut i = line.find('=')? + 1;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_digit() || (c == b'-' && i + 1 < bytes.len() && bytes[i + 1].is_ascii_digit())
        {
            let s = i;
            i += 1;
            while i < bytes.len()
                && (bytes[i].is_ascii_digit()
                    || matches!(bytes[i], b'.' | b'e' | b'E' | b'+' | b'-' | b'_'))
            {
                i += 1;
            }
            spans.push((s, i));
        } else if c == b'"' || c == b'#' {
            // Skip strings and comments.
            if c == b'#' {
                break;
            }
            i += 1;
            while i < bytes.len() && bytes[i] != b'"' {
                i += 1;
            }
            i += 1;
        } else {
            i += 1;
        }
    }
    let (s, e) = *spans.get(which % spans.len().max(1))?;
    Some(format!("{}{}{}", &line[..s], by, &line[e..]))
}

fn mutate(base: &str, rng: &mut Lcg) -> String {
    let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
    let edits = 1 + rng.below(3);
    for _ in 0..edits {
        let n = lines.len();
        match rng.below(4) {
            0 => {
                lines.remove(rng.below(n));
            }
            1 => {
                let i = rng.below(n);
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            _ => {
                // Change a number on some line that has one.
                let by = [
                    "-1",
                    "0",
                    "nan",
                    "1e300",
                    "-0.0",
                    "inf",
                    "1e-300",
                    "3",
                    "99999999999",
                ][rng.below(9)];
                for _ in 0..50 {
                    let i = rng.below(n);
                    if let Some(l) = replace_number(&lines[i], rng.below(4), by) {
                        lines[i] = l;
                        break;
                    }
                }
            }
        }
    }
    lines.join("\n") + "\n"
}

/// Parse (and, when the case is valid, assemble and run the modal analysis of) `text`,
/// returning a panic message if anything panicked.
fn panics(text: &str, name: &str, deep: bool) -> Option<String> {
    let r = catch_unwind(AssertUnwindSafe(|| {
        if let Ok(loaded) = case::parse(text, Path::new(name)) {
            if let Ok(model) = gearsim::model::Model::from_case(&loaded) {
                if deep {
                    let _ = gearsim::modal::analyse(&model, 8);
                }
            }
        }
    }));
    r.err().map(|e| {
        e.downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "panic".into())
    })
}

#[test]
fn random_mutations_of_kubo_never_panic() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/kubo.toml");
    let kubo = std::fs::read_to_string(&path).unwrap();
    let mut rng = Lcg(0x6765_6172_7369_6d);
    let (mut ok, mut err) = (0, 0);
    let mut failures = Vec::new();
    for k in 0..300 {
        let text = mutate(&kubo, &mut rng);
        // Every 10th valid mutation also goes through the modal analysis (84-dof eigenproblem,
        // a few ms); all go through parse, validate and assembly.
        if let Some(msg) = panics(&text, "kubo_mutated.toml", k % 10 == 0) {
            failures.push(format!("mutation {k}: {msg}\n----\n{text}"));
        }
        match case::parse(&text, &path) {
            Ok(_) => ok += 1,
            Err(e) => {
                // Every error names the file.
                assert!(e.to_string().contains("kubo.toml"), "{e}");
                err += 1
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of 300 mutations panicked; first:\n{}",
        failures.len(),
        failures[0]
    );
    // The mutations exercise both outcomes.
    assert!(ok > 10 && err > 10, "ok {ok}, err {err}");
}

#[test]
fn random_mutations_of_the_base_case_never_panic() {
    let mut rng = Lcg(12345);
    for k in 0..300 {
        let text = mutate(BASE, &mut rng);
        if let Some(msg) = panics(&text, FILE, true) {
            panic!("mutation {k} panicked: {msg}\n----\n{text}");
        }
    }
}

#[test]
fn degenerate_texts_never_panic() {
    for text in [
        "",
        "\n",
        "[[",
        "title = ",
        "[analysis]",
        "\u{feff}title = \"bom\"",
        "title = \"\u{00e9}\u{00e8}\"\n[[materials]]\nname = \"\u{00e9}\"",
        &BASE.replace('\n', "\r\n"),
        &BASE[..BASE.len() / 2],
        &BASE.replace("[[", "["),
        &BASE.replace(" = ", " = ["),
    ] {
        assert!(panics(text, FILE, true).is_none(), "panicked on {text:?}");
    }
}

/// Issue 12: magnitudes no gear system has are named input errors, not solver failures later;
/// small but real values (an STE of 1e-10 m) pass.
#[test]
fn implausible_magnitudes_are_named_and_small_real_values_pass() {
    let text = edit("outer_diameter_m = 0.03", 0, "outer_diameter_m = 1e-300");
    assert_invalid(
        &text,
        "shafts[0].segments[0].outer_diameter_m",
        line_of(&text, "outer_diameter_m = 1e-300", 0),
        "outside the range of a gear system",
    );
    let text = edit(
        "mesh_stiffness_n_per_m = 2e8",
        0,
        "mesh_stiffness_n_per_m = 1e300",
    );
    assert_invalid(
        &text,
        "meshes[0].mesh_stiffness_n_per_m",
        line_of(&text, "mesh_stiffness_n_per_m = 1e300", 0),
        "outside the range of a gear system",
    );
    let text = edit("backlash_m = 1e-4", 0, "backlash_m = 0.5");
    assert_invalid(
        &text,
        "meshes[0].backlash_m",
        line_of(&text, "backlash_m = 0.5", 0),
        "above 0.01 m",
    );
    let text = edit("peak_to_peak_m = 1e-6", 0, "peak_to_peak_m = 1e-10");
    parse(&text).expect("an STE of 1e-10 m is small, not wrong");
}

/// Issue 12: a compression above the shaft's Euler load buckles it.
#[test]
fn axial_load_above_the_euler_load_is_refused() {
    let text = edit(
        "outer_diameter_m = 0.03",
        0,
        "outer_diameter_m = 0.03\naxial_load_n = -1e9",
    );
    assert_invalid(
        &text,
        "shafts[0].segments[0].axial_load_n",
        line_of(&text, "axial_load_n = -1e9", 0),
        "Euler buckling load",
    );
    let text = edit(
        "outer_diameter_m = 0.03",
        0,
        "outer_diameter_m = 0.03\naxial_load_n = -1000.0",
    );
    parse(&text).expect("1 kN compression on a 30 mm shaft is fine");
}
