//! What the binary tells the user: the human summary (`say!`), the extra detail of
//! `--verbose` (`detail!`), progress bars with ETA, the machine-readable `--json` summary and
//! the shared `start:stop:step` speed parser. One place decides where each goes:
//!
//! | flag        | summary lines | detail lines | progress bars       | JSON   | errors |
//! |-------------|---------------|--------------|---------------------|--------|--------|
//! | (none)      | stdout        | -            | stderr on a terminal| -      | stderr |
//! | `--verbose` | stdout        | stdout       | stderr on a terminal| -      | stderr |
//! | `--json`    | stderr        | stderr (-v)  | stderr on a terminal| stdout | stderr |
//! | `--quiet`   | -             | -            | -                   | stdout (with --json) | stderr |

use anyhow::{bail, Context, Result};
use std::sync::OnceLock;

/// The output settings of this run (set once in `main` from the global flags).
#[derive(Debug, Clone, Copy, Default)]
pub struct Console {
    pub quiet: bool,
    pub verbose: bool,
    pub json: bool,
}

static CONSOLE: OnceLock<Console> = OnceLock::new();
/// The subcommand being run, for the JSON error object of a run that fails.
static COMMAND: OnceLock<&'static str> = OnceLock::new();

pub fn init(console: Console, command: &'static str) {
    let _ = CONSOLE.set(console);
    let _ = COMMAND.set(command);
}

/// The subcommand being run (as `init` was told).
pub fn command() -> &'static str {
    COMMAND.get().copied().unwrap_or("")
}

pub fn get() -> Console {
    CONSOLE.get().copied().unwrap_or_default()
}

/// One summary line: stdout, or stderr when stdout carries the JSON, nothing with --quiet.
pub fn say_line(args: std::fmt::Arguments) {
    let c = get();
    if c.quiet {
        return;
    }
    if c.json {
        eprintln!("{args}");
    } else {
        println!("{args}");
    }
}

/// One detail line (--verbose only), where the summary lines go.
pub fn detail_line(args: std::fmt::Arguments) {
    if get().verbose {
        say_line(args);
    }
}

/// A summary line (see the module table).
macro_rules! say {
    ($($t:tt)*) => { $crate::console::say_line(format_args!($($t)*)) };
}
/// A `--verbose` line.
macro_rules! detail {
    ($($t:tt)*) => { $crate::console::detail_line(format_args!($($t)*)) };
}
pub(crate) use {detail, say};

/// Print the machine-readable summary on stdout (with --json only), one JSON object.
pub fn emit_json(value: serde_json::Value) {
    if get().json {
        println!("{value}");
    }
}

/// The JSON object of a run that stopped with an error (exit code 1).
pub fn emit_json_error(message: &str) {
    emit_json(serde_json::json!({
        "gearsim_version": env!("CARGO_PKG_VERSION"),
        "command": command(),
        "exit_status": 1,
        "status": "error",
        "error": message,
    }));
}

/// The fields every command's JSON summary starts with (docs/cli.md, "JSON summary").
pub fn json_head(
    case_name: &str,
    case_file: &std::path::Path,
    output_dir: &std::path::Path,
    files: &[std::path::PathBuf],
    solve_time_s: f64,
    incomplete: Option<&str>,
) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::json;
    let mut m = serde_json::Map::new();
    m.insert("gearsim_version".into(), json!(env!("CARGO_PKG_VERSION")));
    m.insert("command".into(), json!(command()));
    m.insert("case".into(), json!(case_name));
    m.insert("case_file".into(), json!(case_file.display().to_string()));
    m.insert("output_dir".into(), json!(output_dir.display().to_string()));
    m.insert(
        "files".into(),
        json!(files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()),
    );
    m.insert("solve_time_s".into(), json!(solve_time_s));
    m.insert(
        "exit_status".into(),
        json!(if incomplete.is_some() { 2 } else { 0 }),
    );
    m.insert(
        "status".into(),
        json!(if incomplete.is_some() {
            "incomplete"
        } else {
            "complete"
        }),
    );
    if let Some(why) = incomplete {
        m.insert("message".into(), json!(why));
    }
    m
}

/// A progress bar with elapsed time and ETA on a terminal; nothing when stderr is piped or
/// with --quiet. `len` counts `what` (speed points, periods, ...).
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if get().quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
        "{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed, ETA {{eta}}"
    )) {
        bar.set_style(style);
    }
    bar
}

/// Parse `start:stop:step` (rpm) for the option `option` (named in every error), at most
/// `max_points` speeds (counted before anything is allocated: a tiny step would ask for
/// billions).
pub fn parse_speed_range(option: &str, text: &str, max_points: usize) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        bail!("{option} {text:?}: expected start:stop:step in rpm, e.g. 4000:6000:100");
    }
    let mut v = [0.0f64; 3];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p
            .trim()
            .parse()
            .with_context(|| format!("{option} {text:?}: {p:?} is not a number"))?;
    }
    let [a, b, s] = v;
    if !(a.is_finite() && b.is_finite() && s.is_finite()) {
        bail!("{option} {text:?}: start, stop and step must be finite");
    }
    if a <= 0.0 {
        bail!("{option} {text:?}: the start speed must be > 0 rpm");
    }
    if b < a {
        bail!("{option} {text:?}: the stop speed {b} is below the start speed {a}");
    }
    if s <= 0.0 {
        bail!("{option} {text:?}: the step must be > 0 rpm");
    }
    let n = ((b - a) / s + 1e-9).floor() + 1.0;
    if n > max_points as f64 {
        bail!(
            "{option} {text:?}: gives {n:.3e} speeds, above the limit of {max_points}: use a larger step"
        );
    }
    Ok((0..n as usize).map(|i| a + i as f64 * s).collect())
}

/// A duration for people: "42 s", "3.5 min", "2.1 h".
pub fn human_duration(seconds: f64) -> String {
    if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else if seconds < 5400.0 {
        format!("{:.1} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_ranges_are_parsed_and_bad_ones_named() {
        assert_eq!(
            parse_speed_range("--speeds", "1000:1300:100", 10).unwrap(),
            vec![1000.0, 1100.0, 1200.0, 1300.0]
        );
        for (bad, says) in [
            ("1000:900:10", "below the start"),
            ("1000:2000:0", "step must be > 0"),
            ("1000:2000:-5", "step must be > 0"),
            ("a:2000:10", "is not a number"),
            ("1000:2000", "expected start:stop:step"),
            ("1:100000:1", "above the limit"),
        ] {
            let e = parse_speed_range("--speeds", bad, 1000)
                .unwrap_err()
                .to_string();
            assert!(e.contains("--speeds") && e.contains(says), "{bad}: {e}");
        }
    }
}
