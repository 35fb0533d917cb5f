//! Seeded mutation tier for bad input (issue 12, item 6).
//!
//! Every shipped case (`cases/*.toml`) and study (`cases/studies/*.toml`) is parsed into a TOML
//! table; every key path (leaves, tables, array elements such as
//! `shafts[0].segments[2].length_m`) is a mutation site. A fixed-seed xorshift64 generator picks
//! a few thousand mutations (delete, misspell, retype, zero, negative, NaN, inf, huge, tiny,
//! swapped speed range, missing reference, duplicate name, ...). Then:
//!
//! * Stage 1, every mutation: `case::parse` (or `study::parse`) must not panic or abort, and a
//!   rejection must name the mutated field (its key or full path).
//! * Stage 2, a PRNG sample of the accepted case mutations: model, a <= 5-point sweep, modal
//!   analysis and Campbell diagram, written with the crate's writers; no panic or abort, and no
//!   `NaN` / `inf` in any written file (errors are fine).
//!
//! Aborts (allocation failures, stack overflows) and hangs cannot be caught in-process, so the
//! test re-runs its own binary as child processes (env `GEARSIM_MUTATIONS_CHILD`), one mutation
//! after another; when a child dies or stops answering, the mutation it was on is recorded and a
//! new child carries on after it. All failures are collected, printed by category, and only
//! then asserted.
//!
//!     cargo test --release --test mutations -- --nocapture

use std::collections::{BTreeMap, HashSet};
use std::io::{BufRead, BufReader, Read, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use toml::Value;

/// Seed of the mutation generator: change it to explore other mutations.
const SEED: u64 = 0x5EED_6EA2_51D0_0012;
/// About this many mutations in stage 1.
const TARGET_MUTATIONS: usize = 3000;
/// Accepted case mutations run end to end in stage 2 (plus the unmutated seeds).
const STAGE2_SAMPLES: usize = 160;
/// Stage 1: a parse slower than this is reported.
const SLOW_PARSE_S: f64 = 1.0;
/// A child that says nothing for this long is killed and its mutation reported as a hang.
const STAGE1_HANG_S: u64 = 120;
const STAGE2_HANG_S: u64 = 300;
/// Stage 2: a run slower than this is reported as slow (not a hang).
const SLOW_RUN_S: f64 = 10.0;
/// Speed points of the stage-2 sweeps (at most).
const STAGE2_SPEEDS: usize = 5;

const CASES: [&str; 6] = [
    "cases/kubo.toml",
    "cases/lin.toml",
    "cases/munro.toml",
    "cases/light_pair.toml",
    "cases/three_branches.toml",
    "cases/varying_stiffness.toml",
];
const STUDY_DIR: &str = "cases/studies";

const CHILD_ENV: &str = "GEARSIM_MUTATIONS_CHILD";
const TAG: &str = "@@MUT";

// ---------------------------------------------------------------------------------------------
// PRNG

/// xorshift64: tiny, deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

// ---------------------------------------------------------------------------------------------
// Key paths and mutations

#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn path_string(p: &[Seg]) -> String {
    let mut s = String::new();
    for seg in p {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                if k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                {
                    s.push_str(k);
                } else {
                    s.push_str(&format!("\"{k}\""));
                }
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn last_key(p: &[Seg]) -> Option<&str> {
    p.iter().rev().find_map(|s| match s {
        Seg::Key(k) => Some(k.as_str()),
        Seg::Index(_) => None,
    })
}

#[derive(Clone, Debug)]
enum Op {
    Delete,
    Rename(String),
    Set(Value),
    /// Swap two keys of the table at the path.
    Swap(String, String),
}

#[derive(Clone, Debug)]
struct Mutation {
    id: usize,
    /// Seed file, relative to the crate root.
    file: String,
    study: bool,
    path: Vec<Seg>,
    kind: &'static str,
    op: Op,
}

impl Mutation {
    fn describe(&self) -> String {
        let what = match &self.op {
            Op::Delete => "deleted".to_string(),
            Op::Rename(k) => format!("renamed to `{k}`"),
            Op::Set(v) => {
                let mut t = match v {
                    Value::Float(f) => format!("{f:?}"),
                    other => other.to_string().replace('\n', " "),
                };
                if t.len() > 60 {
                    t.truncate(57);
                    t.push_str("...");
                }
                format!("= {t}")
            }
            Op::Swap(a, b) => format!("swapped {a} <-> {b}"),
        };
        format!(
            "#{} {} {} [{}] {}",
            self.id,
            self.file,
            path_string(&self.path),
            self.kind,
            what
        )
    }

    /// Strings any of which a rejection message must contain to name the field.
    fn field_names(&self) -> Vec<String> {
        let mut names = vec![path_string(&self.path)];
        if let Some(k) = last_key(&self.path) {
            names.push(k.to_string());
            // Study `set` keys are paths themselves: `"gears[0].mass_kg"`.
            if let Some(tail) = k.rsplit('.').next() {
                let tail = tail.split('[').next().unwrap_or(tail);
                if !tail.is_empty() {
                    names.push(tail.to_string());
                }
            }
        }
        // A bad value inside a study's `[[vary]]` entry is named by the entry (`vary[1]`).
        if self.study {
            if let (Some(Seg::Key(k)), Some(Seg::Index(i))) = (self.path.first(), self.path.get(1))
            {
                if k == "vary" && self.path.len() > 2 {
                    names.push(format!("vary[{i}]"));
                }
            }
        }
        match &self.op {
            Op::Rename(k) => names.push(k.clone()),
            Op::Swap(a, b) => {
                names.push(a.clone());
                names.push(b.clone());
            }
            _ => {}
        }
        names.retain(|n| !n.is_empty());
        names
    }
}

fn get_mut<'a>(root: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    let mut v = root;
    for seg in path {
        v = match (seg, v) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

fn apply(root: &Value, m: &Mutation) -> Option<Value> {
    let mut root = root.clone();
    match &m.op {
        Op::Set(v) => *get_mut(&mut root, &m.path)? = v.clone(),
        Op::Swap(a, b) => {
            let t = get_mut(&mut root, &m.path)?.as_table_mut()?;
            let va = t.remove(a)?;
            let vb = t.remove(b)?;
            t.insert(a.clone(), vb);
            t.insert(b.clone(), va);
        }
        Op::Delete | Op::Rename(_) => {
            let (last, parent) = m.path.split_last()?;
            let parent = get_mut(&mut root, parent)?;
            match (last, parent, &m.op) {
                (Seg::Key(k), Value::Table(t), Op::Delete) => {
                    t.remove(k)?;
                }
                (Seg::Key(k), Value::Table(t), Op::Rename(new)) => {
                    let v = t.remove(k)?;
                    t.insert(new.clone(), v);
                }
                (Seg::Index(i), Value::Array(a), Op::Delete) => {
                    if *i >= a.len() {
                        return None;
                    }
                    a.remove(*i);
                }
                _ => return None,
            }
        }
    }
    Some(root)
}

fn misspell(key: &str, rng: &mut Rng) -> String {
    let chars: Vec<char> = key.chars().collect();
    if chars.len() < 2 {
        return format!("{key}x");
    }
    for _ in 0..8 {
        let mut c = chars.clone();
        match rng.below(3) {
            0 => {
                let i = rng.below(c.len() - 1);
                c.swap(i, i + 1);
            }
            1 => {
                c.remove(rng.below(c.len()));
            }
            _ => {
                let i = rng.below(c.len());
                c.insert(i, c[i]);
            }
        }
        let s: String = c.into_iter().collect();
        if s != key && !s.is_empty() {
            return s;
        }
    }
    format!("{key}x")
}

/// Keys whose string value names another item (a missing name must be caught).
const REFERENCE_KEYS: [&str; 6] = ["shaft", "material", "driver", "driven", "base", "file"];

fn table_with(k: &str, v: Value) -> Value {
    let mut t = toml::Table::new();
    t.insert(k.to_string(), v);
    Value::Table(t)
}

/// All (kind, op) candidates at one node.
fn candidates(
    path: &[Seg],
    v: &Value,
    parent_array: Option<&Vec<Value>>,
    rng: &mut Rng,
) -> Vec<(&'static str, Op)> {
    use Value as V;
    let mut c: Vec<(&'static str, Op)> = Vec::new();
    let key = match path.last() {
        Some(Seg::Key(k)) => Some(k.clone()),
        _ => None,
    };
    c.push(("delete", Op::Delete));
    if let Some(k) = &key {
        c.push(("misspell", Op::Rename(misspell(k, rng))));
    }
    match v {
        V::Float(f) => {
            let f = *f;
            c.push(("string", Op::Set(V::String("abc".into()))));
            c.push(("bool", Op::Set(V::Boolean(true))));
            c.push(("array", Op::Set(V::Array(vec![V::Float(f)]))));
            c.push(("table", Op::Set(table_with("x", V::Float(f)))));
            c.push(("integer-for-float", Op::Set(V::Integer(f.round() as i64))));
            c.push(("zero", Op::Set(V::Float(0.0))));
            let neg = if f > 0.0 { -f } else { -1.0 };
            c.push(("negative", Op::Set(V::Float(neg))));
            c.push(("nan", Op::Set(V::Float(f64::NAN))));
            c.push(("inf", Op::Set(V::Float(f64::INFINITY))));
            c.push(("-inf", Op::Set(V::Float(f64::NEG_INFINITY))));
            c.push(("huge", Op::Set(V::Float(1e300))));
            c.push(("-huge", Op::Set(V::Float(-1e300))));
            c.push(("huge-int", Op::Set(V::Integer(i64::MAX))));
            c.push(("tiny", Op::Set(V::Float(1e-300))));
        }
        V::Integer(i) => {
            let i = *i;
            c.push(("string", Op::Set(V::String("abc".into()))));
            c.push(("bool", Op::Set(V::Boolean(true))));
            c.push(("array", Op::Set(V::Array(vec![V::Integer(i)]))));
            c.push(("float-for-integer", Op::Set(V::Float(i as f64 + 0.5))));
            c.push(("zero", Op::Set(V::Integer(0))));
            c.push(("one", Op::Set(V::Integer(1))));
            let neg = if i > 0 { -i } else { -1 };
            c.push(("negative", Op::Set(V::Integer(neg))));
            c.push(("huge-int", Op::Set(V::Integer(i64::MAX))));
            c.push(("big-int", Op::Set(V::Integer(1 << 40))));
            c.push(("huge", Op::Set(V::Float(1e300))));
            c.push(("nan", Op::Set(V::Float(f64::NAN))));
            c.push(("inf", Op::Set(V::Float(f64::INFINITY))));
        }
        V::String(s) => {
            c.push(("integer", Op::Set(V::Integer(42))));
            c.push(("bool", Op::Set(V::Boolean(false))));
            c.push(("empty-string", Op::Set(V::String(String::new()))));
            c.push(("array", Op::Set(V::Array(vec![V::String(s.clone())]))));
            c.push(("table", Op::Set(table_with("x", V::String(s.clone())))));
            let is_ref = key
                .as_deref()
                .map(|k| REFERENCE_KEYS.contains(&k))
                .unwrap_or(false);
            let kind = if is_ref {
                "missing-reference"
            } else {
                "bad-string"
            };
            c.push((kind, Op::Set(V::String("no_such_name".into()))));
            if key.as_deref() == Some("name") {
                // Same name as the first element of the same array of tables.
                if let Some(Seg::Index(idx)) = path.iter().rev().nth(1) {
                    if *idx > 0 {
                        if let Some(first) = parent_array
                            .and_then(|a| a.first())
                            .and_then(|t| t.get("name"))
                            .cloned()
                        {
                            c.push(("duplicate-name", Op::Set(first)));
                        }
                    }
                }
            }
        }
        V::Boolean(b) => {
            c.push(("string", Op::Set(V::String("yes".into()))));
            c.push(("integer", Op::Set(V::Integer(1))));
            c.push(("flip", Op::Set(V::Boolean(!b))));
        }
        V::Array(a) => {
            c.push(("empty-array", Op::Set(V::Array(Vec::new()))));
            c.push(("string", Op::Set(V::String("abc".into()))));
            if let Some(first) = a.first() {
                let mut longer = a.clone();
                longer.push(first.clone());
                c.push(("longer-array", Op::Set(V::Array(longer))));
                if !first.is_table() {
                    c.push(("nested-array", Op::Set(V::Array(vec![V::Array(a.clone())]))));
                }
            }
        }
        V::Table(t) => {
            c.push(("string", Op::Set(V::String("abc".into()))));
            c.push(("empty-table", Op::Set(V::Table(toml::Table::new()))));
            if t.contains_key("speed_start_rpm") && t.contains_key("speed_stop_rpm") {
                c.push((
                    "swap-speeds",
                    Op::Swap("speed_start_rpm".into(), "speed_stop_rpm".into()),
                ));
            }
        }
        V::Datetime(_) => {}
    }
    c
}

/// Every node below `v` (not `v` itself), depth first, with its parent array if any.
fn visit(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<(Vec<Seg>, Value, Option<Vec<Value>>)>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                path.push(Seg::Key(k.clone()));
                out.push((path.clone(), child.clone(), None));
                visit(child, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                out.push((path.clone(), child.clone(), Some(a.clone())));
                visit(child, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

struct Seed {
    file: String,
    study: bool,
    value: Value,
}

fn seeds() -> Vec<Seed> {
    let mut files: Vec<(String, bool)> = CASES.iter().map(|f| (f.to_string(), false)).collect();
    let mut studies: Vec<String> = std::fs::read_dir(STUDY_DIR)
        .expect("cases/studies")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().map(|x| x == "toml").unwrap_or(false))
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    studies.sort();
    files.extend(studies.into_iter().map(|f| (f, true)));
    files
        .into_iter()
        .map(|(file, study)| {
            let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
            let table: toml::Table =
                toml::from_str(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
            Seed {
                file,
                study,
                value: Value::Table(table),
            }
        })
        .collect()
}

/// The mutation list: the same for every process (fixed seed, shipped files only).
fn mutations(seeds: &[Seed]) -> Vec<Mutation> {
    let mut rng = Rng::new(SEED);
    let mut all: Vec<Vec<Mutation>> = Vec::new();
    let mut total = 0usize;
    for seed in seeds {
        let mut nodes = Vec::new();
        visit(&seed.value, &mut Vec::new(), &mut nodes);
        for (path, v, parent) in nodes {
            let cands = candidates(&path, &v, parent.as_ref(), &mut rng);
            total += cands.len();
            all.push(
                cands
                    .into_iter()
                    .map(|(kind, op)| Mutation {
                        id: 0,
                        file: seed.file.clone(),
                        study: seed.study,
                        path: path.clone(),
                        kind,
                        op,
                    })
                    .collect(),
            );
        }
    }
    // Keep each candidate with probability target / total, and at least one per node.
    let p = (TARGET_MUTATIONS as f64 / total.max(1) as f64).min(1.0);
    let mut chosen = Vec::new();
    for node in all {
        let n = node.len();
        let forced = rng.below(n);
        let mut picked = Vec::new();
        for (j, m) in node.into_iter().enumerate() {
            if rng.chance(p) || m.kind == "swap-speeds" {
                picked.push(m);
            } else if j == forced && picked.is_empty() {
                picked.push(m);
            }
        }
        chosen.extend(picked);
    }
    for (id, m) in chosen.iter_mut().enumerate() {
        m.id = id;
    }
    chosen
}

fn mutated_text(seeds: &[Seed], m: &Mutation) -> Option<String> {
    let seed = seeds.iter().find(|s| s.file == m.file)?;
    let v = apply(&seed.value, m)?;
    toml::to_string(&v).ok()
}

// ---------------------------------------------------------------------------------------------
// Child side: run mutations, one result line each

static PANIC_MESSAGE: Mutex<Option<String>> = Mutex::new(None);

fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "<non-string payload>".into());
        let loc = info
            .location()
            .map(|l| format!("{}:{}", l.file(), l.line()))
            .unwrap_or_default();
        *PANIC_MESSAGE.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{msg} at {loc}"));
    }));
}

fn take_panic() -> String {
    PANIC_MESSAGE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take()
        .unwrap_or_else(|| "<no message>".into())
}

fn one_line(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('\n', "\\n")
        .replace('\r', "")
}

fn unline(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => out.push('\n'),
                Some(o) => out.push(o),
                None => {}
            }
        } else {
            out.push(c);
        }
    }
    out
}

fn emit(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{TAG} {line}");
    let _ = out.flush();
}

/// Stage 1 verdicts.
const OK: &str = "OK";
const ERR_NAMED: &str = "ERR_NAMED";
const ERR_OTHER_FIELD: &str = "ERR_OTHER_FIELD";
const ERR_UNNAMED: &str = "ERR_UNNAMED";
const ERR_PARENT_ONLY: &str = "ERR_PARENT_ONLY";
const PANIC: &str = "PANIC";
const SKIP: &str = "SKIP";
/// Stage 2 verdicts (besides OK / PANIC).
const NONFINITE: &str = "NONFINITE";

fn stage1(seeds: &[Seed], m: &Mutation) -> (&'static str, String) {
    let Some(text) = mutated_text(seeds, m) else {
        return (SKIP, "mutation does not apply".into());
    };
    if m.study {
        // The study's own path anchors its relative `base`.
        let r = catch_unwind(AssertUnwindSafe(|| {
            gearsim::study::parse(&text, Path::new(&m.file))
        }));
        match r {
            Err(_) => (PANIC, take_panic()),
            Ok(Ok(_)) => (OK, String::new()),
            Ok(Err(e)) => {
                let msg = e.to_string();
                // A variant's error: judge the inner message (the vary fields are context).
                let (inner, field) = match &e {
                    gearsim::study::StudyError::Invalid { field, .. } => {
                        (msg.clone(), Some(field.clone()))
                    }
                    gearsim::study::StudyError::Variant { message, .. } => {
                        (message.clone(), leading_path(message))
                    }
                    _ => (msg.clone(), leading_path(strip_location(&msg))),
                };
                let named = m.field_names().iter().any(|n| msg.contains(n.as_str()));
                (verdict(m, named, &inner, field), msg)
            }
        }
    } else {
        let r = catch_unwind(AssertUnwindSafe(|| {
            gearsim::case::parse(&text, Path::new("cases/mutated.toml"))
        }));
        match r {
            Err(_) => (PANIC, take_panic()),
            Ok(Ok(_)) => (OK, String::new()),
            Ok(Err(e)) => {
                let msg = e.to_string();
                let field = match &e {
                    gearsim::error::CaseError::Invalid { field, .. } => Some(field.clone()),
                    _ => leading_path(strip_location(&msg)),
                };
                let named = m.field_names().iter().any(|n| msg.contains(n.as_str()));
                (verdict(m, named, &msg, field), msg)
            }
        }
    }
}

/// `named`: the message contains the mutated key or path. Otherwise `field` is the path the
/// error names (if any): an enclosing table of the mutated key, or another field.
fn verdict(m: &Mutation, named: bool, _inner: &str, field: Option<String>) -> &'static str {
    if named {
        return ERR_NAMED;
    }
    match field.filter(|f| !f.is_empty()) {
        Some(f) => {
            let full = path_string(&m.path);
            if full.starts_with(&f) && full[f.len()..].starts_with(['.', '[']) {
                ERR_PARENT_ONLY
            } else {
                ERR_OTHER_FIELD
            }
        }
        None => ERR_UNNAMED,
    }
}

/// The message after a leading `file:line:col: ` (any of the numbers optional).
fn strip_location(msg: &str) -> &str {
    for prefix in ["cases/mutated.toml", STUDY_DIR] {
        if msg.starts_with(prefix) {
            if let Some(j) = msg.find(": ") {
                return &msg[j + 2..];
            }
        }
    }
    msg
}

/// A leading field path `a[0].b.c: ` of a message, if any.
fn leading_path(msg: &str) -> Option<String> {
    let (head, _) = msg.split_once(": ")?;
    let ok = !head.is_empty()
        && head
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '[' | ']' | '"'))
        && head
            .chars()
            .next()
            .map(|c| c.is_ascii_alphabetic())
            .unwrap_or(false);
    ok.then(|| head.to_string())
}

/// Words `nan`, `inf`, `infinity` (any case) in a file, with a little context.
fn non_finite_tokens(path: &Path) -> Vec<String> {
    let Ok(bytes) = std::fs::read(path) else {
        return Vec::new();
    };
    let text = String::from_utf8_lossy(&bytes);
    let mut hits = Vec::new();
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_alphabetic() {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            let word = text[start..i].to_ascii_lowercase();
            let prev_ok =
                start == 0 || !(b[start - 1].is_ascii_alphanumeric() || b[start - 1] == b'_');
            if prev_ok && matches!(word.as_str(), "nan" | "inf" | "infinity") {
                let line = text[..start].matches('\n').count() + 1;
                let lo = text[..start]
                    .char_indices()
                    .rev()
                    .nth(30)
                    .map(|(k, _)| k)
                    .unwrap_or(0);
                let hi = (i + 30).min(text.len());
                let hi = (hi..=text.len())
                    .find(|&k| text.is_char_boundary(k))
                    .unwrap_or(text.len());
                hits.push(format!("line {line}: ...{}...", &text[lo..hi]));
            }
        } else {
            i += 1;
        }
    }
    hits
}

fn files_below(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                files_below(&p, out);
            } else {
                out.push(p);
            }
        }
    }
}

/// Stage 2: model, short sweep, modes, Campbell, writers; scan the files.
fn stage2(seeds: &[Seed], m: Option<&Mutation>, seed_file: &str) -> (&'static str, String) {
    let text = match m {
        Some(m) => match mutated_text(seeds, m) {
            Some(t) => t,
            None => return (SKIP, "mutation does not apply".into()),
        },
        None => match std::fs::read_to_string(seed_file) {
            Ok(t) => t,
            Err(e) => return (SKIP, e.to_string()),
        },
    };
    let dir = std::env::temp_dir().join(format!(
        "gearsim_mutations_{}_{}",
        std::process::id(),
        m.map(|m| m.id as i64).unwrap_or(-1)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let step = std::cell::Cell::new("parse");
    let notes = std::cell::RefCell::new(Vec::<String>::new());
    let r = catch_unwind(AssertUnwindSafe(|| {
        let loaded = match gearsim::case::parse(&text, Path::new("cases/mutated.toml")) {
            Ok(l) => l,
            Err(e) => {
                notes.borrow_mut().push(format!("rejected: {e}"));
                return;
            }
        };
        // Fewer speeds and no time histories keep stage 2 short; a coarser step of a valid
        // range stays valid, so the edit's re-validation is not expected to fail.
        let loaded = match loaded.edit(|c| {
            let a = &mut c.analysis;
            if a.speeds_rpm().len() > STAGE2_SPEEDS && a.speed_stop_rpm > a.speed_start_rpm {
                a.speed_step_rpm =
                    (a.speed_stop_rpm - a.speed_start_rpm) / (STAGE2_SPEEDS - 1) as f64;
            }
            a.time_history_speeds_rpm.clear();
        }) {
            Ok(l) => l,
            Err(e) => {
                notes
                    .borrow_mut()
                    .push(format!("shortened case rejected: {e}"));
                return;
            }
        };
        step.set("model");
        let model = match gearsim::model::Model::from_case(&loaded) {
            Ok(model) => model,
            Err(e) => {
                notes.borrow_mut().push(format!("model: {e}"));
                return;
            }
        };
        let a = loaded.case().analysis.clone();
        step.set("sweep");
        let mut opts = gearsim::sweep::SweepOptions::from_analysis(&a);
        opts.time_history_speeds_rpm.clear();
        if opts.speeds_rpm.len() > STAGE2_SPEEDS {
            opts.speeds_rpm.truncate(STAGE2_SPEEDS);
        }
        match gearsim::sweep::run(&model, &opts) {
            Ok(result) => {
                step.set("write_sweep");
                if let Err(e) = gearsim::output::sweep::write_sweep(&dir.join("sweep"), &result) {
                    notes.borrow_mut().push(format!("write_sweep: {e}"));
                }
            }
            Err(e) => notes.borrow_mut().push(format!("sweep: {e}")),
        }
        step.set("modal");
        let modal = gearsim::modal::analyse(&model, 12);
        step.set("campbell");
        let speeds = [
            a.speed_start_rpm,
            0.5 * (a.speed_start_rpm + a.speed_stop_rpm),
            a.speed_stop_rpm,
        ];
        let campbell = gearsim::modal::campbell(&model, &speeds, 12);
        match (modal, campbell) {
            (Ok(modal), Ok(campbell)) => {
                step.set("write_modes");
                if let Err(e) = gearsim::output::modes::write_modes(
                    &dir.join("modes"),
                    &model,
                    &modal,
                    &campbell,
                ) {
                    notes.borrow_mut().push(format!("write_modes: {e}"));
                }
            }
            (Err(e), _) => notes.borrow_mut().push(format!("modal: {e}")),
            (_, Err(e)) => notes.borrow_mut().push(format!("campbell: {e}")),
        }
    }));
    let result = match r {
        Err(_) => (PANIC, format!("in {}: {}", step.get(), take_panic())),
        Ok(()) => {
            let mut files = Vec::new();
            files_below(&dir, &mut files);
            files.sort();
            let mut bad = Vec::new();
            for f in &files {
                let hits = non_finite_tokens(f);
                if !hits.is_empty() {
                    let name = f.strip_prefix(&dir).unwrap_or(f).display().to_string();
                    bad.push(format!(
                        "{name}: {} token(s), first {}",
                        hits.len(),
                        hits[0]
                    ));
                }
            }
            let n = notes.borrow().join("; ");
            if bad.is_empty() {
                (OK, format!("{} files; {n}", files.len()))
            } else {
                (NONFINITE, format!("{} [{n}]", bad.join(" | ")))
            }
        }
    };
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// Child mode: `GEARSIM_MUTATIONS_CHILD = "<stage>:<id>,<id>,..."` (id -1: unmutated seed of
/// stage 2, `-1@file`).
fn child(spec: &str) {
    install_panic_hook();
    let seeds = seeds();
    let muts = mutations(&seeds);
    let (stage, ids) = spec.split_once(':').expect("stage:ids");
    for item in ids.split(',').filter(|s| !s.is_empty()) {
        emit(&format!("S {item}"));
        let t = Instant::now();
        let (status, msg) = if let Some(file) = item.strip_prefix("seed@") {
            stage2(&seeds, None, file)
        } else {
            let id: usize = item.parse().expect("id");
            let m = &muts[id];
            if stage == "1" {
                stage1(&seeds, m)
            } else {
                stage2(&seeds, Some(m), &m.file)
            }
        };
        emit(&format!(
            "R {item} {status} {:.4} {}",
            t.elapsed().as_secs_f64(),
            one_line(&msg)
        ));
    }
}

// ---------------------------------------------------------------------------------------------
// Parent side: supervise children, collect results

#[derive(Clone, Debug)]
struct Outcome {
    item: String,
    status: String,
    secs: f64,
    message: String,
}

/// First line of a dead child's stderr and the crate's frames of its backtrace.
fn stderr_summary(s: &str) -> String {
    let mut lines = s.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines.next().unwrap_or("<empty>").to_string();
    let frames: Vec<&str> = s
        .lines()
        .map(str::trim)
        .filter(|l| l.contains("gearsim::"))
        .take(4)
        .collect();
    if frames.is_empty() {
        first
    } else {
        format!("{first} | frames: {}", frames.join(" <- "))
    }
}

/// Run `items` of `stage` in child processes; a crash or hang is recorded against the item the
/// child was on and a new child resumes after it.
fn supervise(stage: &str, items: Vec<String>, hang_s: u64, rayon_threads: usize) -> Vec<Outcome> {
    let exe = std::env::current_exe().expect("current exe");
    let mut outcomes = Vec::new();
    let mut remaining: std::collections::VecDeque<String> = items.into();
    while !remaining.is_empty() {
        let list: Vec<String> = remaining.iter().cloned().collect();
        let mut child = Command::new(&exe)
            .args([
                "mutation_harness",
                "--exact",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, format!("{stage}:{}", list.join(",")))
            .env("RAYON_NUM_THREADS", rayon_threads.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn child");
        let stdout = child.stdout.take().unwrap();
        let mut stderr = child.stderr.take().unwrap();
        let err_thread = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        });
        let (tx, rx) = mpsc::channel::<String>();
        let out_thread = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut current: Option<(String, Instant)> = None;
        let spawned = Instant::now();
        let mut hung = false;
        loop {
            match rx.recv_timeout(Duration::from_secs(hang_s)) {
                Ok(line) => {
                    let Some(rest) = line.strip_prefix(TAG) else {
                        continue;
                    };
                    let rest = rest.trim_start();
                    if let Some(item) = rest.strip_prefix("S ") {
                        current = Some((item.to_string(), Instant::now()));
                    } else if let Some(r) = rest.strip_prefix("R ") {
                        let mut parts = r.splitn(4, ' ');
                        let item = parts.next().unwrap_or("").to_string();
                        let status = parts.next().unwrap_or("").to_string();
                        let secs = parts.next().unwrap_or("0").parse().unwrap_or(0.0);
                        let message = unline(parts.next().unwrap_or(""));
                        if remaining.front() == Some(&item) {
                            remaining.pop_front();
                        }
                        outcomes.push(Outcome {
                            item,
                            status,
                            secs,
                            message,
                        });
                        current = None;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    hung = true;
                    let _ = child.kill();
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        let status = child.wait().ok();
        let _ = out_thread.join();
        let err_text = err_thread.join().unwrap_or_default();
        if remaining.is_empty() {
            break;
        }
        // The child stopped before finishing: blame the item it was on (or the next one).
        let since = current
            .as_ref()
            .map(|(_, t)| t.elapsed())
            .unwrap_or_else(|| spawned.elapsed())
            .as_secs_f64();
        let item = current
            .map(|(i, _)| i)
            .unwrap_or_else(|| remaining.front().cloned().unwrap_or_default());
        let (kind, message) = if hung {
            ("HANG", format!("no answer for {hang_s} s, killed"))
        } else {
            let how = match status {
                Some(s) => {
                    #[cfg(unix)]
                    {
                        use std::os::unix::process::ExitStatusExt;
                        match s.signal() {
                            Some(sig) => format!("killed by signal {sig}"),
                            None => format!("exited with {s}"),
                        }
                    }
                    #[cfg(not(unix))]
                    {
                        format!("exited with {s}")
                    }
                }
                None => "unknown exit".into(),
            };
            (
                "ABORT",
                format!("{how}; stderr: {}", stderr_summary(&err_text)),
            )
        };
        outcomes.push(Outcome {
            item: item.clone(),
            status: kind.into(),
            secs: since,
            message,
        });
        while let Some(front) = remaining.pop_front() {
            if front == item {
                break;
            }
        }
    }
    outcomes
}

/// Split `items` over `workers` supervisors running in parallel.
fn supervise_parallel(
    stage: &str,
    items: Vec<String>,
    workers: usize,
    hang_s: u64,
    rayon_threads: usize,
) -> Vec<Outcome> {
    let workers = workers.max(1);
    let mut chunks: Vec<Vec<String>> = vec![Vec::new(); workers];
    for (i, it) in items.into_iter().enumerate() {
        chunks[i % workers].push(it);
    }
    let handles: Vec<_> = chunks
        .into_iter()
        .map(|c| {
            let stage = stage.to_string();
            std::thread::spawn(move || supervise(&stage, c, hang_s, rayon_threads))
        })
        .collect();
    handles
        .into_iter()
        .flat_map(|h| h.join().expect("supervisor"))
        .collect()
}

/// Group key of a message: the text after the `file:line:col:` prefix, digits folded.
fn pattern(msg: &str) -> String {
    let mut m = msg.to_string();
    for prefix in ["cases/mutated.toml", STUDY_DIR] {
        if let Some(i) = m.find(prefix) {
            if i == 0 {
                // Strip `file[:line[:col]]: `.
                if let Some(j) = m.find(": ") {
                    m = m[j + 2..].to_string();
                }
            }
        }
    }
    // A study variant's error: group by the inner message.
    if let Some(i) = m.find("variant \"") {
        if let Some(j) = m[i..].find("\": ") {
            m = format!("<study variant>: {}", &m[i + j + 3..]);
        }
    }
    let mut out = String::new();
    let mut last_digit = false;
    for c in m.chars() {
        if c.is_ascii_digit() {
            if !last_digit {
                out.push('#');
            }
            last_digit = true;
        } else {
            out.push(c);
            last_digit = false;
        }
    }
    if out.len() > 160 {
        let mut cut = 157;
        while !out.is_char_boundary(cut) {
            cut -= 1;
        }
        out.truncate(cut);
        out.push_str("...");
    }
    out
}

#[test]
fn mutation_harness() {
    if let Ok(spec) = std::env::var(CHILD_ENV) {
        child(&spec);
        return;
    }
    let t0 = Instant::now();
    let seeds = seeds();
    let muts = mutations(&seeds);
    let workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(2)
        .min(4);

    // Control: the re-serialised seeds must be accepted.
    let mut failures: BTreeMap<&'static str, Vec<String>> = BTreeMap::new();
    for s in &seeds {
        let text = toml::to_string(&s.value).unwrap();
        let ok = if s.study {
            gearsim::study::parse(&text, Path::new(&s.file))
                .map(|_| ())
                .map_err(|e| e.to_string())
        } else {
            gearsim::case::parse(&text, Path::new("cases/mutated.toml"))
                .map(|_| ())
                .map_err(|e| e.to_string())
        };
        if let Err(e) = ok {
            failures
                .entry("seed rejected (control)")
                .or_default()
                .push(format!("{}: {e}", s.file));
        }
    }

    // Stage 1.
    let t1 = Instant::now();
    let items: Vec<String> = muts.iter().map(|m| m.id.to_string()).collect();
    let mut out1 = supervise_parallel("1", items, workers, STAGE1_HANG_S, 1);
    out1.sort_by_key(|o| o.item.parse::<usize>().unwrap_or(usize::MAX));
    let stage1_s = t1.elapsed().as_secs_f64();

    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut unnamed: BTreeMap<String, Vec<&Mutation>> = BTreeMap::new();
    let mut other_field: BTreeMap<String, Vec<&Mutation>> = BTreeMap::new();
    let mut parent_only: BTreeMap<String, Vec<&Mutation>> = BTreeMap::new();
    let mut accepted_non_finite: Vec<&Mutation> = Vec::new();
    let mut accepted: Vec<&Mutation> = Vec::new();
    let mut seen = HashSet::new();
    for o in &out1 {
        let Ok(id) = o.item.parse::<usize>() else {
            continue;
        };
        seen.insert(id);
        let m = &muts[id];
        *counts.entry(o.status.clone()).or_default() += 1;
        match o.status.as_str() {
            OK => {
                let nf = matches!(&m.op, Op::Set(Value::Float(f)) if !f.is_finite());
                if nf {
                    accepted_non_finite.push(m);
                }
                accepted.push(m);
            }
            ERR_NAMED | SKIP => {}
            ERR_OTHER_FIELD => other_field.entry(pattern(&o.message)).or_default().push(m),
            ERR_UNNAMED => unnamed.entry(pattern(&o.message)).or_default().push(m),
            ERR_PARENT_ONLY => parent_only.entry(pattern(&o.message)).or_default().push(m),
            PANIC => failures.entry("stage 1 panic").or_default().push(format!(
                "{}\n      {}",
                m.describe(),
                o.message
            )),
            "ABORT" => failures.entry("stage 1 abort").or_default().push(format!(
                "{}\n      {}",
                m.describe(),
                o.message
            )),
            "HANG" => failures.entry("stage 1 hang").or_default().push(format!(
                "{}\n      {}",
                m.describe(),
                o.message
            )),
            other => failures
                .entry("harness")
                .or_default()
                .push(format!("{}: unknown status {other}", m.describe())),
        }
        // Timings are printed, never asserted (they depend on the machine's load); a child
        // that stops answering altogether is a hang and fails above.
        if o.secs > SLOW_PARSE_S && o.status != "HANG" && o.status != "ABORT" {
            println!(
                "slow parse (reported, not a failure): {} took {:.2} s",
                m.describe(),
                o.secs
            );
        }
    }
    if seen.len() != muts.len() {
        failures.entry("harness").or_default().push(format!(
            "stage 1 answered {} of {} mutations",
            seen.len(),
            muts.len()
        ));
    }
    for (cat, groups) in [
        ("rejection names no field", &unnamed),
        ("rejection names only an enclosing table", &parent_only),
    ] {
        for (pat, ms) in groups {
            let mut kinds: Vec<&str> = ms.iter().map(|m| m.kind).collect();
            kinds.sort();
            kinds.dedup();
            let examples: Vec<String> = ms
                .iter()
                .take(4)
                .map(|m| format!("{}:{}", short(&m.file), path_string(&m.path)))
                .collect();
            failures.entry(cat).or_default().push(format!(
                "{} x '{pat}'\n      kinds: {}\n      e.g. {}",
                ms.len(),
                kinds.join(", "),
                examples.join(", ")
            ));
        }
    }
    // docs/case-format.md: "Non-finite numbers (nan, inf) are refused wherever a number is read."
    for m in &accepted_non_finite {
        failures
            .entry("non-finite number accepted")
            .or_default()
            .push(m.describe());
    }
    if std::env::var_os("GEARSIM_MUTATIONS_VERBOSE").is_some() {
        println!("accepted mutations:");
        for m in &accepted {
            println!("  {}", m.describe());
        }
    }

    // Stage 2: a PRNG sample of accepted case mutations (non-finite ones first), plus the seeds.
    let t2 = Instant::now();
    let mut rng = Rng::new(SEED ^ 0xA5A5_A5A5);
    let mut pool: Vec<&Mutation> = accepted.iter().copied().filter(|m| !m.study).collect();
    let mut sample: Vec<&Mutation> = Vec::new();
    // Extreme values first (up to half the sample, PRNG order), then any accepted mutation.
    let extreme = |m: &Mutation| {
        matches!(&m.op, Op::Set(Value::Float(f)) if !f.is_finite())
            || matches!(
                m.kind,
                "huge"
                    | "-huge"
                    | "huge-int"
                    | "big-int"
                    | "tiny"
                    | "zero"
                    | "negative"
                    | "swap-speeds"
            )
    };
    let mut extremes: Vec<&Mutation> = pool.iter().copied().filter(|m| extreme(m)).collect();
    while sample.len() < STAGE2_SAMPLES / 2 && !extremes.is_empty() {
        let k = rng.below(extremes.len());
        let m = extremes.swap_remove(k);
        sample.push(m);
        pool.retain(|p| p.id != m.id);
    }
    while sample.len() < STAGE2_SAMPLES && !pool.is_empty() {
        let k = rng.below(pool.len());
        sample.push(pool.swap_remove(k));
    }
    sample.sort_by_key(|m| m.id);
    let mut items2: Vec<String> = CASES.iter().map(|f| format!("seed@{f}")).collect();
    items2.extend(sample.iter().map(|m| m.id.to_string()));
    let out2 = supervise_parallel("2", items2, workers, STAGE2_HANG_S, 1);
    let stage2_s = t2.elapsed().as_secs_f64();
    let mut counts2: BTreeMap<String, usize> = BTreeMap::new();
    let mut stage2_notes: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for o in &out2 {
        *counts2.entry(o.status.clone()).or_default() += 1;
        let what = match o.item.parse::<usize>() {
            Ok(id) => muts[id].describe(),
            Err(_) => format!("unmutated {}", o.item.trim_start_matches("seed@")),
        };
        let cat = match o.status.as_str() {
            OK => {
                for note in o.message.split("; ").skip(1).filter(|n| !n.is_empty()) {
                    stage2_notes
                        .entry(pattern(note))
                        .or_default()
                        .push(what.clone());
                }
                None
            }
            SKIP => None,
            PANIC => Some("stage 2 panic"),
            NONFINITE => Some("stage 2 NaN/inf in written file"),
            "ABORT" => Some("stage 2 abort"),
            "HANG" => Some("stage 2 hang"),
            _ => Some("harness"),
        };
        if let Some(cat) = cat {
            failures
                .entry(cat)
                .or_default()
                .push(format!("{what}\n      {}", o.message));
        }
        if o.secs > SLOW_RUN_S && o.status != "HANG" && o.status != "ABORT" {
            println!(
                "slow run (reported, not a failure): {what} took {:.1} s",
                o.secs
            );
        }
    }

    // Report.
    println!("\n=== mutation harness (seed {SEED:#x}) ===");
    println!(
        "stage 1: {} mutations of {} seed files in {:.1} s ({} workers): {:?}",
        muts.len(),
        seeds.len(),
        stage1_s,
        workers,
        counts
    );
    let slowest = out1.iter().map(|o| o.secs).fold(0.0, f64::max);
    println!("stage 1 slowest parse: {slowest:.3} s");
    println!(
        "stage 2: {} runs ({} accepted mutations, {} accepted non-finite in total) in {:.1} s: {:?}",
        out2.len(),
        sample.len(),
        accepted_non_finite.len(),
        stage2_s,
        counts2
    );
    let mut by_time: Vec<&Outcome> = out2.iter().collect();
    by_time.sort_by(|a, b| b.secs.total_cmp(&a.secs));
    println!("stage 2 slowest runs:");
    for o in by_time.iter().take(6) {
        let what = match o.item.parse::<usize>() {
            Ok(id) => muts[id].describe(),
            Err(_) => o.item.clone(),
        };
        println!("  {:.2} s {} {what}", o.secs, o.status);
    }
    if !stage2_notes.is_empty() {
        println!("stage 2 errors (allowed):");
        for (n, whats) in &stage2_notes {
            println!("  {} x {n}", whats.len());
            for w in whats.iter().take(3) {
                println!("      e.g. {w}");
            }
        }
    }
    if !other_field.is_empty() {
        println!("rejections naming another field than the mutated one (allowed):");
        for (pat, ms) in &other_field {
            let ex: Vec<String> = ms
                .iter()
                .take(2)
                .map(|m| format!("{}:{} [{}]", short(&m.file), path_string(&m.path), m.kind))
                .collect();
            println!("  {} x '{pat}' e.g. {}", ms.len(), ex.join(", "));
        }
    }
    let n_fail: usize = failures.values().map(|v| v.len()).sum();
    for (cat, list) in &failures {
        println!("--- FAILURE: {cat} ({}) ---", list.len());
        for f in list {
            println!("  {f}");
        }
    }
    println!(
        "total {:.1} s, {} failure entries",
        t0.elapsed().as_secs_f64(),
        n_fail
    );
    assert!(
        failures.is_empty(),
        "{n_fail} mutation failure entries in {} categories (see the output above)",
        failures.len()
    );
}

fn short(file: &str) -> &str {
    file.rsplit('/').next().unwrap_or(file)
}

/// The file scan finds non-finite tokens in CSV and SVG text and nothing else.
#[test]
fn non_finite_scan_finds_tokens() {
    let dir = std::env::temp_dir().join(format!("gearsim_mutations_scan_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        ("a.csv", "speed_rpm,dslr\n1000,NaN\n", 1),
        ("b.csv", "x,y\n1,-inf\n2,inf\n", 2),
        (
            "c.svg",
            "<path d=\"M 1 NaN L 2 3\"/><text>information infinite nano</text>",
            1,
        ),
        ("d.csv", "infinity_count,mean_n\n1,2.5e-3\n", 0),
        ("e.csv", "x\nInfinity\n", 1),
    ];
    for (name, text, expected) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        assert_eq!(non_finite_tokens(&p).len(), expected, "{name}: {text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
