//! Output folders that hold either the complete results of one run or the previous ones.
//!
//! A run writes into a staging folder inside the output folder (`.partial-<pid>/`) under a
//! lock (`.gearsim.lock`, holding the pid: a second run into the same folder is refused while
//! the first is alive). [`OutputFolder::commit`] moves every file into place (a rename each)
//! and writes `manifest_<command>.toml` (command, case file and hash, version, status, files).
//! A run that fails, or is interrupted by an error or a panic, leaves the folder as it was: the
//! staging folder and the lock go with it. Files of the same command's previous run that this
//! run did not write again are removed at commit, so the folder never mixes two runs of one
//! command; other commands' results (sweep and modes share `out/<case>/`) stay.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::OutputError;

/// Name of the lock file in an output folder.
const LOCK: &str = ".gearsim.lock";

/// What a run was, for its manifest.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// Command name (`sweep`, `modes`, `ste`, `simulate`, `study`).
    pub command: String,
    /// Command line as given.
    pub arguments: Vec<String>,
    /// Input file (case or study).
    pub input_file: PathBuf,
    /// Text of the input file (hashed into the manifest).
    pub input_text: String,
}

/// Whether a run's results are whole.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Every result computed.
    Complete,
    /// The run finished but some points have no result (not converged); exit code 2.
    Incomplete,
}

impl RunStatus {
    /// Name in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            RunStatus::Complete => "complete",
            RunStatus::Incomplete => "incomplete",
        }
    }
}

/// An output folder being written; see the module documentation.
#[derive(Debug)]
pub struct OutputFolder {
    dir: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
    done: bool,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Whether process `pid` is running (Linux /proc; elsewhere a lock is taken as held).
fn process_alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    Path::new("/proc").join(pid.to_string()).exists()
}

impl OutputFolder {
    /// Take the folder `dir` (created if missing) for a run: refuses a path that is a file,
    /// and a folder another live gearsim run is writing.
    pub fn begin(dir: &Path) -> Result<Self, OutputError> {
        if dir.exists() && !dir.is_dir() {
            return Err(OutputError::Folder {
                path: dir.to_path_buf(),
                reason: "is a file, not a folder: give --out a folder (it is created if missing)"
                    .into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let lock = dir.join(LOCK);
        let pid = std::process::id();
        let mut attempt = 0;
        loop {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&lock)
            {
                Ok(mut f) => {
                    write!(f, "{pid}").map_err(io_err(&lock))?;
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt == 0 => {
                    let holder = std::fs::read_to_string(&lock)
                        .ok()
                        .and_then(|s| s.trim().parse::<u32>().ok());
                    match holder {
                        Some(other) if other != pid && process_alive(other) => {
                            return Err(OutputError::Folder {
                                path: dir.to_path_buf(),
                                reason: format!(
                                    "another gearsim run (pid {other}) is writing into this folder (lock {}); wait for it or choose another --out",
                                    lock.display()
                                ),
                            });
                        }
                        // A stale lock of a run that was killed: taken over, with the
                        // staging folder that run left (its partial tables and spools).
                        _ => {
                            if let Some(other) = holder {
                                let _ =
                                    std::fs::remove_dir_all(dir.join(format!(".partial-{other}")));
                            }
                            let _ = std::fs::remove_file(&lock);
                            attempt += 1;
                        }
                    }
                }
                Err(e) => return Err(io_err(&lock)(e)),
            }
        }
        let staging = dir.join(format!(".partial-{pid}"));
        if staging.exists() {
            let _ = std::fs::remove_dir_all(&staging);
        }
        let folder = OutputFolder {
            dir: dir.to_path_buf(),
            staging,
            lock,
            done: false,
        };
        std::fs::create_dir_all(&folder.staging).map_err(io_err(&folder.staging))?;
        Ok(folder)
    }

    /// Where the run writes its files (the staging folder).
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The final folder.
    pub fn final_dir(&self) -> &Path {
        &self.dir
    }

    /// Move the staged files into place and write the manifest; returns the final paths of
    /// the files (manifest last).
    pub fn commit(
        mut self,
        record: &RunRecord,
        status: RunStatus,
        staged: &[PathBuf],
    ) -> Result<Vec<PathBuf>, OutputError> {
        let mut relative: Vec<PathBuf> = Vec::new();
        for f in staged {
            let rel = f.strip_prefix(&self.staging).unwrap_or(f).to_path_buf();
            if !relative.contains(&rel) {
                relative.push(rel);
            }
        }
        let manifest = self.dir.join(format!("manifest_{}.toml", record.command));
        // The previous run of this command: its files that this run does not replace go.
        let previous = previous_files(&manifest);
        for rel in &relative {
            let from = self.staging.join(rel);
            let to = self.dir.join(rel);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(io_err(parent))?;
            }
            std::fs::rename(&from, &to).map_err(io_err(&to))?;
        }
        for old in previous.iter().filter(|p| !relative.contains(p)) {
            let path = self.dir.join(old);
            // Only plain files inside the folder named by our own manifest.
            if old.is_relative() && !old.starts_with("..") && path.is_file() {
                let _ = std::fs::remove_file(path);
            }
        }
        let text = manifest_text(record, status, &relative);
        let tmp = self.staging.join("manifest.tmp");
        std::fs::write(&tmp, text).map_err(io_err(&tmp))?;
        std::fs::rename(&tmp, &manifest).map_err(io_err(&manifest))?;
        self.done = true;
        self.cleanup();
        let mut out: Vec<PathBuf> = relative.iter().map(|r| self.dir.join(r)).collect();
        out.push(manifest);
        Ok(out)
    }

    fn cleanup(&self) {
        let _ = std::fs::remove_dir_all(&self.staging);
        let _ = std::fs::remove_file(&self.lock);
    }
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        if !self.done {
            self.cleanup();
        }
    }
}

fn manifest_text(record: &RunRecord, status: RunStatus, files: &[PathBuf]) -> String {
    let mut t = toml::Table::new();
    t.insert("command".into(), record.command.clone().into());
    t.insert(
        "arguments".into(),
        toml::Value::Array(record.arguments.iter().map(|a| a.clone().into()).collect()),
    );
    t.insert(
        "input_file".into(),
        record.input_file.display().to_string().into(),
    );
    t.insert(
        "input_fnv1a64".into(),
        format!("{:016x}", crate::input::fnv1a(&record.input_text)).into(),
    );
    t.insert("gearsim_version".into(), env!("CARGO_PKG_VERSION").into());
    t.insert("status".into(), status.name().into());
    t.insert(
        "files".into(),
        toml::Value::Array(
            files
                .iter()
                .map(|f| f.display().to_string().into())
                .collect(),
        ),
    );
    format!(
        "# Written by gearsim when the run finished; the files below are this run's.\n{}",
        toml::to_string(&t).unwrap_or_default()
    )
}

fn previous_files(manifest: &Path) -> Vec<PathBuf> {
    let Ok(text) = std::fs::read_to_string(manifest) else {
        return Vec::new();
    };
    let Ok(t) = toml::from_str::<toml::Table>(&text) else {
        return Vec::new();
    };
    t.get("files")
        .and_then(|f| f.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(PathBuf::from))
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record() -> RunRecord {
        RunRecord {
            command: "sweep".into(),
            arguments: vec!["gearsim".into(), "sweep".into()],
            input_file: "case.toml".into(),
            input_text: "a = 1".into(),
        }
    }

    #[test]
    fn a_failed_run_leaves_the_previous_results_and_a_commit_replaces_them() {
        let dir = std::env::temp_dir().join(format!("gearsim_folder_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // First run: two files.
        let f = OutputFolder::begin(&dir).unwrap();
        let a = f.path().join("a.csv");
        let b = f.path().join("b.csv");
        std::fs::write(&a, "1").unwrap();
        std::fs::write(&b, "1").unwrap();
        let files = f.commit(&record(), RunStatus::Complete, &[a, b]).unwrap();
        assert_eq!(files.len(), 3);
        // A run that fails half-way (dropped): nothing changes, no staging, no lock.
        {
            let f = OutputFolder::begin(&dir).unwrap();
            std::fs::write(f.path().join("a.csv"), "half").unwrap();
        }
        assert_eq!(std::fs::read_to_string(dir.join("a.csv")).unwrap(), "1");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left.len(), 3, "{left:?}");
        // A second run into a folder held by a live run is refused.
        let f = OutputFolder::begin(&dir).unwrap();
        std::fs::write(dir.join(LOCK), "1").unwrap(); // pid 1 is alive (init)
        assert!(OutputFolder::begin(&dir).is_err());
        std::fs::write(dir.join(LOCK), std::process::id().to_string()).unwrap();
        // Second run writes only a.csv: b.csv of the previous run goes.
        let a = f.path().join("a.csv");
        std::fs::write(&a, "2").unwrap();
        f.commit(&record(), RunStatus::Incomplete, &[a]).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("a.csv")).unwrap(), "2");
        assert!(!dir.join("b.csv").exists());
        let m = std::fs::read_to_string(dir.join("manifest_sweep.toml")).unwrap();
        assert!(m.contains("status = \"incomplete\""), "{m}");
        assert!(!dir.join(LOCK).exists());
        // A file as the folder is refused in words.
        let file = dir.join("a.csv");
        let e = OutputFolder::begin(&file).unwrap_err().to_string();
        assert!(e.contains("is a file, not a folder"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A run killed mid-sweep leaves its lock and its staging folder (streamed tables and
    /// spools); the next run takes the stale lock over and removes that folder.
    #[test]
    fn a_stale_lock_is_taken_over_and_the_dead_runs_staging_removed() {
        let dir = std::env::temp_dir().join(format!("gearsim_stale_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // A pid far above any pid_max: no such process.
        let dead = 999_999_999u32;
        let staging = dir.join(format!(".partial-{dead}"));
        std::fs::create_dir_all(&staging).unwrap();
        std::fs::write(staging.join("dslr.csv.down.partial"), "rows").unwrap();
        std::fs::write(dir.join(LOCK), dead.to_string()).unwrap();
        let f = OutputFolder::begin(&dir).unwrap();
        assert!(!staging.exists(), "the dead run's staging folder is left");
        drop(f);
        assert!(!dir.join(LOCK).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
