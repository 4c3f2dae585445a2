//! The run folder `runs/<name>/` and the artefacts in it:
//!
//! | file | what |
//! |---|---|
//! | `config.toml` | the run config as used (resume reads it back) |
//! | `demos/demos.bin` | the expert demonstrations (`common::demos` format) |
//! | `pretrain_policy.csv`, `pretrain_critic.csv` | BC loss curves: epoch, train, validation |
//! | `metrics.csv` | online training: updates, env steps, losses, α, staleness, rates |
//! | `training.csv` | one row per training episode: its mean reward and the mean reward of all online steps so far (`crate::records::training_csv`) |
//! | `eval.csv` | one row per evaluation episode: snapshot, controller, case, gain % (written when the round completes) |
//! | `evaluation/step_<N>.series` | per-step farm powers and yaws of every episode of the round at step N (`crate::records::series`) |
//! | `learning_curve.png` | mean evaluation gain per snapshot, with the reference controllers |
//! | `checkpoints/step_<N>/` | learner checkpoint + `run_state.toml`; `checkpoints/latest` names the newest (step 0: after pretraining) |

use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use anyhow::Context;
use common::csv_rows::{self, RowWriter};
use serde::Serialize;

/// Paths of one run's artefacts.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The folder `root`, created with its sub-folders if absent.
    pub fn create(root: &Path) -> anyhow::Result<Self> {
        for sub in ["", "demos", "checkpoints"] {
            let dir = root.join(sub);
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create run folder {}", dir.display()))?;
        }
        Ok(Self { root: root.into() })
    }

    /// An existing run folder (for `--resume`).
    pub fn open(root: &Path) -> anyhow::Result<Self> {
        anyhow::ensure!(
            root.join("config.toml").is_file(),
            "{} is not a run folder (no config.toml)",
            root.display()
        );
        Self::create(root)
    }

    /// The folder itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `config.toml`.
    pub fn config(&self) -> PathBuf {
        self.root.join("config.toml")
    }

    /// `demos/demos.bin`.
    pub fn demos(&self) -> PathBuf {
        self.root.join("demos").join("demos.bin")
    }

    /// `demos/dagger_round_<k>.bin`: the labelled episodes of DAgger round `round` (from 1).
    pub fn dagger_labels(&self, round: u64) -> PathBuf {
        self.root
            .join("demos")
            .join(format!("dagger_round_{round}.bin"))
    }

    /// A CSV artefact, e.g. `metrics.csv`.
    pub fn csv(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    /// `evaluation/step_<N>.series`: the per-step series of the round at step `env_steps`.
    pub fn series(&self, env_steps: u64) -> PathBuf {
        self.root
            .join("evaluation")
            .join(format!("step_{env_steps}.series"))
    }

    /// `learning_curve.png`.
    pub fn learning_curve(&self) -> PathBuf {
        self.root.join("learning_curve.png")
    }

    /// The checkpoint folder of step `env_steps`.
    pub fn checkpoint(&self, env_steps: u64) -> PathBuf {
        self.root
            .join("checkpoints")
            .join(format!("step_{env_steps}"))
    }

    /// Records `dir` as the newest checkpoint (written after the checkpoint is complete, so a
    /// crash mid-save leaves the previous one in force).
    pub fn mark_latest(&self, dir: &Path) -> anyhow::Result<()> {
        let name = dir.file_name().context("checkpoint folder name")?;
        let marker = self.root.join("checkpoints").join("latest");
        let tmp = marker.with_extension("tmp");
        std::fs::write(&tmp, name.to_string_lossy().as_bytes())?;
        std::fs::rename(&tmp, &marker)?;
        Ok(())
    }

    /// The newest complete checkpoint, if any.
    pub fn latest_checkpoint(&self) -> anyhow::Result<Option<PathBuf>> {
        let marker = self.root.join("checkpoints").join("latest");
        match std::fs::read_to_string(&marker) {
            Ok(name) => Ok(Some(self.root.join("checkpoints").join(name.trim()))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("reading {}", marker.display())),
        }
    }
}

/// An append-only CSV file of rows `R`; the header (from `R`) is written when the file is new and
/// checked when it is not, so a resumed run never mixes formats in one file. A file an older
/// build wrote with the first columns of today's header (a format that grew columns at its end)
/// is brought up to today's first: its rows get empty values in the new columns.
#[derive(Debug)]
pub struct CsvLog<R> {
    out: RowWriter<BufWriter<File>>,
    row: PhantomData<R>,
}

impl<R: Serialize + Default> CsvLog<R> {
    /// Opens `path` for appending (a resumed run continues its files).
    pub fn append(path: &Path) -> anyhow::Result<Self> {
        let header = csv_rows::columns_of::<R>();
        let exists = path.is_file() && std::fs::metadata(path)?.len() > 0;
        if exists {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let found = text.lines().next().unwrap_or_default();
            let wanted = header.join(",");
            let grown = wanted.starts_with(&format!("{found},"));
            anyhow::ensure!(
                found == wanted || grown,
                "{}: the columns are `{found}`, this build writes `{wanted}`",
                path.display(),
            );
            if grown {
                widen(path, &text, &header)?;
            }
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        let target = path.display().to_string();
        let out = if exists {
            RowWriter::headerless(BufWriter::new(file), &target)
        } else {
            // Flushed at once: a run without rows (no evaluation rounds) still has its header.
            let mut out = RowWriter::new(BufWriter::new(file), &target, &header)?;
            out.flush()?;
            out
        };
        Ok(Self {
            out,
            row: PhantomData,
        })
    }

    /// Writes one row and flushes it.
    pub fn row(&mut self, row: &R) -> anyhow::Result<()> {
        self.out.row(row)?;
        self.out.flush()?;
        Ok(())
    }
}

/// Rewrites the CSV file `path` (its contents `text`) under `header`, whose first columns are
/// the file's: every row gets empty values in the columns it lacks.
fn widen(path: &Path, text: &str, header: &[String]) -> anyhow::Result<()> {
    let mut reader = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let old_columns = reader.headers()?.len();
    let mut out = csv::Writer::from_writer(Vec::new());
    out.write_record(header)?;
    for record in reader.records() {
        let mut fields: Vec<String> = record?.iter().map(str::to_string).collect();
        fields.resize(header.len().max(old_columns), String::new());
        out.write_record(&fields)?;
    }
    let bytes = out.into_inner().map_err(|e| e.into_error())?;
    let staged = path.with_extension("csv.widening");
    std::fs::write(&staged, bytes).with_context(|| format!("writing {}", staged.display()))?;
    std::fs::rename(&staged, path).with_context(|| format!("replacing {}", path.display()))?;
    tracing::info!(file = %path.display(), "written by an older build: new columns added, empty in its rows");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::pretrain_csv::PretrainRow;

    #[test]
    fn latest_checkpoint_follows_the_marker() {
        let root = tempfile::tempdir().unwrap();
        let run = RunDir::create(root.path()).unwrap();
        assert!(run.latest_checkpoint().unwrap().is_none());
        let dir = run.checkpoint(500);
        std::fs::create_dir_all(&dir).unwrap();
        run.mark_latest(&dir).unwrap();
        assert_eq!(run.latest_checkpoint().unwrap(), Some(dir));
    }

    #[test]
    fn csv_logs_write_the_header_once_and_refuse_other_formats() {
        let root = tempfile::tempdir().unwrap();
        let run = RunDir::create(root.path()).unwrap();
        let row = |epoch, train_loss| PretrainRow {
            epoch,
            train_loss,
            validation_loss: 0.5,
        };
        let mut log = CsvLog::append(&run.csv("m.csv")).unwrap();
        log.row(&row(1, 2.0)).unwrap();
        drop(log);
        let mut again = CsvLog::append(&run.csv("m.csv")).unwrap();
        again.row(&row(2, 1.0 / 3.0)).unwrap();
        let text = std::fs::read_to_string(run.csv("m.csv")).unwrap();
        assert_eq!(
            text,
            "epoch,train_loss,validation_loss\n1,2.000000,0.500000\n2,0.333333,0.500000\n"
        );
        std::fs::write(run.csv("old.csv"), "epoch,loss\n1,2\n").unwrap();
        let err = CsvLog::<PretrainRow>::append(&run.csv("old.csv")).unwrap_err();
        assert!(
            err.to_string().contains("the columns are `epoch,loss`"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(run.csv("old.csv")).unwrap(),
            "epoch,loss\n1,2\n"
        );
    }

    #[test]
    fn a_file_with_the_first_columns_of_todays_header_is_widened_and_continued() {
        let root = tempfile::tempdir().unwrap();
        let run = RunDir::create(root.path()).unwrap();
        let path = run.csv("grown.csv");
        std::fs::write(&path, "epoch,train_loss\n1,2.5\n2,1.5\n").unwrap();
        let mut log = CsvLog::<PretrainRow>::append(&path).unwrap();
        log.row(&PretrainRow {
            epoch: 3,
            train_loss: 1.0,
            validation_loss: 0.5,
        })
        .unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "epoch,train_loss,validation_loss\n1,2.5,\n2,1.5,\n3,1.000000,0.500000\n"
        );
    }
}
