//! The streamed sweep (issue 11 item 4): the points go to the CSV writers as the sweep makes
//! them (`sweep::run_streamed` with `output::sweep::SweepWriter`) instead of being held until
//! `write_sweep`. Checked here: the streamed files hold, row by row, the values of the
//! in-memory result in the files' order (first branch ascending, then the next, whatever
//! order the walks made them in), they are the same bytes as `write_sweep` of the held result,
//! the compact records give the held result's summaries, a failure in the middle of a sweep
//! leaves no file, and a missing clearance value is written as empty cells.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use gearsim::output::sweep::{write_sweep, SweepLayout, SweepWriter};
use gearsim::output::{read_csv, Cell};
use gearsim::sweep::{
    self, Direction, PointOrder, PointSink, PointStatus, SpeedResult, SweepError, SweepOptions,
    SweepResult,
};
use gearsim::{case, Model};

fn load(name: &str) -> (Model, SweepOptions) {
    let loaded = case::load(Path::new(&format!("cases/{name}.toml"))).expect("shipped case");
    let model = Model::from_case(&loaded).expect("model");
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    (model, opts)
}

/// The case's speed range swept at `n` equally spaced speeds.
fn respace(opts: &mut SweepOptions, n: usize) {
    let (lo, hi) = (
        opts.speeds_rpm[0],
        opts.speeds_rpm[opts.speeds_rpm.len() - 1],
    );
    opts.speeds_rpm = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearsim_stream_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The stepped sweep of `opts` streamed into `dir`.
fn streamed(model: &Model, opts: &SweepOptions, dir: &Path) -> sweep::StreamedSweep {
    let branches: Vec<(Direction, usize)> = sweep::branch_directions(model, opts)
        .into_iter()
        .map(|d| (d, opts.speeds_rpm.len()))
        .collect();
    let writer = SweepWriter::new(dir, SweepLayout::of_model(model, 0), &branches);
    let s = sweep::run_streamed(model, opts, &|| {}, &writer).expect("streamed sweep");
    writer.finish(&s.result).expect("finish");
    s
}

fn num(c: &Cell) -> f64 {
    match c {
        Cell::Num(v) => *v,
        Cell::Text(t) => panic!("expected a number, found {t:?}"),
    }
}

fn text(c: &Cell) -> String {
    match c {
        Cell::Num(v) => v.to_string(),
        Cell::Text(t) => t.clone(),
    }
}

/// dslr.csv of `dir` against the held result: one row per point, the branches in the
/// result's order, each in ascending speed, with the point's direction, status, and DSLR
/// (bit for bit, the CSV numbers round-trip).
fn check_dslr_rows(dir: &Path, held: &SweepResult) {
    let t = read_csv(dir.join("dslr.csv")).expect("dslr.csv");
    let col = |n: &str| t.column_index(n).unwrap_or_else(|| panic!("column {n}"));
    let mesh = &held.mesh_names[0];
    let (speed, dir_c, status, dmax, dmin) = (
        col("speed_rpm"),
        col("direction"),
        col("status"),
        col(&format!("{mesh}_dslr_max")),
        col(&format!("{mesh}_dslr_min")),
    );
    let points: Vec<(Direction, &SpeedResult)> = held
        .branches
        .iter()
        .flat_map(|b| b.points.iter().map(move |p| (b.direction, p)))
        .collect();
    assert_eq!(t.rows().len(), points.len());
    let mut with_values = 0;
    for (row, (d, p)) in t.rows().iter().zip(&points) {
        assert_eq!(num(&row[speed]).to_bits(), p.speed_rpm.to_bits());
        assert_eq!(text(&row[dir_c]), d.name());
        assert_eq!(text(&row[status]), p.status().name());
        if let Some(v) = p.values() {
            with_values += 1;
            assert_eq!(num(&row[dmax]).to_bits(), v.meshes[0].dslr_max.to_bits());
            assert_eq!(num(&row[dmin]).to_bits(), v.meshes[0].dslr_min.to_bits());
        }
    }
    assert!(
        with_values > points.len() / 2,
        "{with_values} points with values"
    );
}

/// Every file of `a` has the same bytes in `b`, and `b` has no other file.
fn same_files(a: &Path, b: &Path) {
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b));
    for n in names(a) {
        let (x, y) = (
            std::fs::read(a.join(&n)).unwrap(),
            std::fs::read(b.join(&n)).unwrap(),
        );
        assert!(
            x == y,
            "{n} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn streamed_files_hold_the_held_results_in_file_order() {
    let (model, mut opts) = load("kubo");
    opts.continuation.enabled = false;
    opts.time_history_speeds_rpm = vec![11_000.0];
    // Both orders of the two walks: a first branch made descending goes through a spool too.
    for (tag, directions) in [
        ("up_down", vec![Direction::Up, Direction::Down]),
        ("down_up", vec![Direction::Down, Direction::Up]),
    ] {
        opts.directions = directions;
        let held = sweep::run(&model, &opts).expect("held sweep");
        let a = temp_dir(&format!("held_{tag}"));
        write_sweep(&a, &held).expect("write_sweep");
        let b = temp_dir(&format!("streamed_{tag}"));
        let s = streamed(&model, &opts, &b);
        check_dslr_rows(&b, &held);
        same_files(&a, &b);
        // The streamed result keeps no point, only records, and the time histories.
        assert!(s.result.branches.is_empty());
        assert_eq!(s.result.time_histories.len(), held.time_histories.len());
        assert_eq!(s.result.time_histories.len(), 2);
        for (x, y) in s.result.time_histories.iter().zip(&held.time_histories) {
            assert_eq!(x.direction, y.direction);
            assert_eq!(x.mesh_force_n, y.mesh_force_n);
        }
        // The records give the held result's summaries: per branch the largest DSLR (which
        // dslr.csv also gives) and the counts by status.
        assert_eq!(s.branches.len(), held.branches.len());
        for (r, b) in s.branches.iter().zip(&held.branches) {
            assert_eq!(r.direction, b.direction);
            assert_eq!(r.max_dslr(0), b.max_dslr(0));
            let from_file = b
                .points
                .iter()
                .filter(|p| p.status() == PointStatus::Converged)
                .map(|p| p.values().unwrap().meshes[0].dslr_max)
                .fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(r.max_dslr(0).unwrap().1, from_file);
            for st in [PointStatus::Converged, PointStatus::Unstable] {
                let n = |k: usize| (k, st);
                assert_eq!(
                    n(r.points.iter().filter(|p| p.status == st).count()),
                    n(b.points.iter().filter(|p| p.status() == st).count())
                );
            }
        }
        let _ = std::fs::remove_dir_all(&a);
        let _ = std::fs::remove_dir_all(&b);
    }
}

/// A traced sweep streams its grid points after its walks: the same files as the held one.
#[test]
fn streamed_traced_sweep_writes_the_held_files() {
    let (model, opts) = load("kubo");
    assert!(opts.continuation.enabled);
    let held = sweep::run(&model, &opts).expect("held sweep");
    let a = temp_dir("traced_held");
    write_sweep(&a, &held).expect("write_sweep");
    let b = temp_dir("traced_streamed");
    let s = streamed(&model, &opts, &b);
    assert_eq!(s.result.curves.len(), held.curves.len());
    check_dslr_rows(&b, &held);
    same_files(&a, &b);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A sink that passes the points on to a writer and records the order they came in.
struct Recording<'w> {
    writer: &'w SweepWriter,
    run_down: Mutex<Option<PointOrder>>,
    arrivals: Mutex<Vec<(Direction, f64)>>,
}

impl PointSink for Recording<'_> {
    fn begin(&self, harmonics: usize, run_down: PointOrder) -> Result<(), SweepError> {
        *self.run_down.lock().unwrap() = Some(run_down);
        self.writer.begin(harmonics, run_down)
    }
    fn point(&self, direction: Direction, point: &SpeedResult) -> Result<(), SweepError> {
        self.arrivals
            .lock()
            .unwrap()
            .push((direction, point.speed_rpm));
        self.writer.point(direction, point)
    }
}

/// A long traced sweep (2 144 speeds: three chunks of grid points) hands its points over a
/// chunk at a time, the run-down in ascending speed as announced, both walks side by side
/// (made whole first, every run-up point would come before the first run-down point), and
/// writes the held sweep's files, time histories and records.
#[test]
fn long_traced_sweep_streams_its_grid_a_chunk_at_a_time() {
    let (model, mut opts) = load("kubo");
    assert!(opts.continuation.enabled);
    let n = 2144;
    respace(&mut opts, n);
    opts.time_history_speeds_rpm = vec![11_000.0];
    let held = sweep::run(&model, &opts).expect("held sweep");
    let a = temp_dir("long_traced_held");
    write_sweep(&a, &held).expect("write_sweep");
    let b = temp_dir("long_traced_streamed");
    let branches: Vec<(Direction, usize)> = sweep::branch_directions(&model, &opts)
        .into_iter()
        .map(|d| (d, n))
        .collect();
    let writer = SweepWriter::new(&b, SweepLayout::of_model(&model, 0), &branches);
    let sink = Recording {
        writer: &writer,
        run_down: Mutex::new(None),
        arrivals: Mutex::new(Vec::new()),
    };
    let s = sweep::run_streamed(&model, &opts, &|| {}, &sink).expect("streamed sweep");
    let run_down = *sink.run_down.lock().unwrap();
    let arrivals = sink.arrivals.into_inner().unwrap();
    writer.finish(&s.result).expect("finish");
    check_dslr_rows(&b, &held);
    same_files(&a, &b);
    assert_eq!(run_down, Some(PointOrder::Ascending));
    assert_eq!(arrivals.len(), 2 * n);
    for d in [Direction::Up, Direction::Down] {
        let speeds: Vec<f64> = (arrivals.iter())
            .filter(|(x, _)| *x == d)
            .map(|p| p.1)
            .collect();
        assert_eq!(speeds, opts.speeds_rpm, "{} in ascending speed", d.name());
    }
    let switches = arrivals.windows(2).filter(|w| w[0].0 != w[1].0).count();
    assert!(switches >= 5, "{switches} switches between the walks");
    assert!(s.result.branches.is_empty());
    assert_eq!(s.result.time_histories.len(), held.time_histories.len());
    for (x, y) in s.result.time_histories.iter().zip(&held.time_histories) {
        assert_eq!(x.direction, y.direction);
        assert_eq!(x.mesh_force_n, y.mesh_force_n);
    }
    for (r, h) in s.branches.iter().zip(&held.branches) {
        assert_eq!(r.direction, h.direction);
        assert_eq!(r.max_dslr(0), h.max_dslr(0));
        assert_eq!(r.peak_dslr, h.peak_dslr);
        assert_eq!(r.points.len(), n);
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A plain rotor's long sweep (3 000 speeds, no mesh: the linear path) hands its points over
/// a chunk at a time: the first point reaches the sink before the last speed is solved (made
/// whole first, all 3 000 progress ticks would come before it), and the files are the held
/// sweep's.
#[test]
fn long_plain_rotor_sweep_streams_a_chunk_at_a_time() {
    let (model, mut opts) = load("plain_rotor");
    assert!(model.meshes.is_empty());
    let n = 3000;
    respace(&mut opts, n);
    let held = sweep::run(&model, &opts).expect("held sweep");
    let a = temp_dir("long_plain_held");
    write_sweep(&a, &held).expect("write_sweep");
    let b = temp_dir("long_plain_streamed");
    let branches = [(Direction::Independent, n)];
    let writer = SweepWriter::new(&b, SweepLayout::of_model(&model, 0), &branches);
    let ticks = AtomicUsize::new(0);
    let ticks_at_first = AtomicUsize::new(usize::MAX);
    struct First<'w> {
        writer: &'w SweepWriter,
        ticks: &'w AtomicUsize,
        ticks_at_first: &'w AtomicUsize,
    }
    impl PointSink for First<'_> {
        fn begin(&self, harmonics: usize, run_down: PointOrder) -> Result<(), SweepError> {
            self.writer.begin(harmonics, run_down)
        }
        fn point(&self, direction: Direction, point: &SpeedResult) -> Result<(), SweepError> {
            let now = self.ticks.load(Ordering::SeqCst);
            let _ = self.ticks_at_first.compare_exchange(
                usize::MAX,
                now,
                Ordering::SeqCst,
                Ordering::SeqCst,
            );
            self.writer.point(direction, point)
        }
    }
    let sink = First {
        writer: &writer,
        ticks: &ticks,
        ticks_at_first: &ticks_at_first,
    };
    let progress = || {
        ticks.fetch_add(1, Ordering::SeqCst);
    };
    let s = sweep::run_streamed(&model, &opts, &progress, &sink).expect("streamed sweep");
    writer.finish(&s.result).expect("finish");
    same_files(&a, &b);
    let first = ticks_at_first.load(Ordering::SeqCst);
    assert!(
        first < n,
        "the first point came after {first} of {n} solves"
    );
    assert_eq!(ticks.load(Ordering::SeqCst), n);
    assert!(s.result.branches.is_empty());
    assert_eq!(s.branches.len(), 1);
    assert_eq!(s.branches[0].points.len(), n);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A sink that passes the points on to a writer and fails at the `fail_at`-th one.
struct Failing<'w> {
    writer: &'w SweepWriter,
    seen: AtomicUsize,
    fail_at: usize,
}

impl PointSink for Failing<'_> {
    fn begin(&self, harmonics: usize, run_down: PointOrder) -> Result<(), SweepError> {
        self.writer.begin(harmonics, run_down)
    }
    fn point(&self, direction: Direction, point: &SpeedResult) -> Result<(), SweepError> {
        if self.seen.fetch_add(1, Ordering::SeqCst) == self.fail_at {
            return Err(SweepError::Sink("disk full (test)".into()));
        }
        self.writer.point(direction, point)
    }
}

#[test]
fn a_failure_in_the_middle_of_a_sweep_leaves_no_file() {
    let (model, mut opts) = load("kubo");
    opts.continuation.enabled = false;
    let dir = temp_dir("failing");
    let branches: Vec<(Direction, usize)> = opts
        .directions
        .iter()
        .map(|&d| (d, opts.speeds_rpm.len()))
        .collect();
    assert_eq!(branches.len(), 2);
    let writer = SweepWriter::new(&dir, SweepLayout::of_model(&model, 0), &branches);
    let sink = Failing {
        writer: &writer,
        seen: AtomicUsize::new(0),
        // Both walks have written rows (to the files and to the run-down's spool) by then.
        fail_at: opts.speeds_rpm.len(),
    };
    let err = sweep::run_streamed(&model, &opts, &|| {}, &sink).expect_err("the sink fails");
    assert!(err.to_string().contains("disk full"), "{err}");
    // Rows were written before the failure: the partial files are there until the writer
    // is dropped.
    let count = || std::fs::read_dir(&dir).unwrap().count();
    assert!(count() > 0, "the writer wrote nothing before the failure");
    drop(writer);
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bearing in clearance without a contact value at a point gets empty cells, as every
/// missing value; the other points keep theirs.
#[test]
fn a_missing_clearance_value_is_written_as_empty_cells() {
    let (model, mut opts) = load("clearance");
    opts.continuation.enabled = false;
    opts.time_history_speeds_rpm.clear();
    let mut held = sweep::run(&model, &opts).expect("sweep");
    let b = model
        .bearings
        .iter()
        .position(|b| b.clearance.is_some())
        .expect("a bearing in clearance");
    // A later point than the first one with values (which gives the file's columns).
    let branch = &mut held.branches[0];
    let k = (1..branch.points.len())
        .rev()
        .find(|&k| branch.points[k].values().is_some())
        .expect("a point with values");
    let speed = branch.points[k].speed_rpm;
    match &mut branch.points[k].outcome {
        sweep::PointOutcome::Periodic { values, .. } => values.bearings[b].clearance = None,
        _ => unreachable!(),
    }
    let dir = temp_dir("clearance");
    write_sweep(&dir, &held).expect("write");
    let t = read_csv(dir.join("bearing_contact.csv")).expect("bearing_contact.csv");
    let name = &model.bearings[b].name;
    let cols: Vec<usize> = [
        "contact_fraction",
        "max_eccentricity_m",
        "max_radial_force_n",
    ]
    .iter()
    .map(|c| t.column_index(&format!("{name}_{c}")).expect("column"))
    .collect();
    let speed_c = t.column_index("speed_rpm").unwrap();
    let direction = t.column_index("direction").unwrap();
    let status = t.column_index("status").unwrap();
    let first = held.branches[0].direction.name();
    let mut checked = 0;
    for row in t.rows() {
        let is_k = num(&row[speed_c]) == speed && text(&row[direction]) == first;
        for &c in &cols {
            if is_k {
                assert_eq!(text(&row[c]), "", "missing value at {speed} rpm");
            } else if text(&row[status]) == "converged" {
                assert!(matches!(row[c], Cell::Num(_)), "{:?}", row[c]);
            }
        }
        checked += usize::from(is_k);
    }
    assert_eq!(checked, 1);
    let _ = std::fs::remove_dir_all(&dir);
}
