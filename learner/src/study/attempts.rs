//! The study's attempts file, `study_runs.csv`: one row per attempt of a run (its start, wall time
//! and outcome), appended as each attempt ends and read back by the report for the study's wall
//! time.

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

/// One attempt of a run, as `study_runs.csv` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// Run folder name.
    pub run: String,
    /// Start, seconds since the Unix epoch.
    pub started_unix_s: u64,
    /// Wall time of the attempt, s.
    pub wall_s: f64,
    /// `finished`, `interrupted` or `failed (<status>)`.
    pub outcome: String,
}

/// Appends `attempts` to the study's `study_runs.csv`, holding an exclusive lock on the file while
/// it writes: `learner study --run N` processes of one study (the emitted cluster jobs, or runs
/// started by hand beside the study) may end at the same time.
pub fn record_attempts(path: &Path, attempts: &[Attempt]) -> anyhow::Result<()> {
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    file.lock()
        .with_context(|| format!("locking {}", path.display()))?;
    // Under the lock, so that of two writers only the first writes the header.
    let empty = file.metadata()?.len() == 0;
    let mut writer = csv::WriterBuilder::new()
        .has_headers(empty)
        .from_writer(&file);
    for attempt in attempts {
        writer.serialize(attempt)?;
    }
    writer.flush()?;
    drop(writer);
    file.unlock()
        .with_context(|| format!("unlocking {}", path.display()))
}

/// Every attempt recorded in `study_runs.csv` (none if the file is absent).
pub fn read_attempts(path: &Path) -> anyhow::Result<Vec<Attempt>> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    reader
        .deserialize()
        .map(|row| row.with_context(|| format!("{}: a malformed row", path.display())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attempts_append_and_read_back() {
        let dir_tmp = tempfile::tempdir().unwrap();
        let dir = dir_tmp.path().to_path_buf();
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study_runs.csv");
        let first = Attempt {
            run: "0-s1".into(),
            started_unix_s: 10,
            wall_s: 2.5,
            outcome: "interrupted".into(),
        };
        record_attempts(&path, std::slice::from_ref(&first)).unwrap();
        let second = Attempt {
            outcome: "finished".into(),
            ..first.clone()
        };
        record_attempts(&path, std::slice::from_ref(&second)).unwrap();
        assert_eq!(read_attempts(&path).unwrap(), vec![first, second]);
    }

    #[test]
    fn attempts_of_processes_that_end_together_keep_one_header_and_every_row() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("study_runs.csv");
        let writers: Vec<_> = (0..8)
            .map(|i| {
                let path = path.clone();
                std::thread::spawn(move || {
                    let attempt = Attempt {
                        run: format!("safe-50-s{i}"),
                        started_unix_s: i,
                        wall_s: 1.0,
                        outcome: "finished".into(),
                    };
                    record_attempts(&path, &vec![attempt; 50]).unwrap();
                })
            })
            .collect();
        for writer in writers {
            writer.join().unwrap();
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.matches("run,started_unix_s").count(), 1, "{text}");
        assert_eq!(read_attempts(&path).unwrap().len(), 8 * 50);
    }
}
