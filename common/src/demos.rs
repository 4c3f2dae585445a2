//! Demonstration datasets: expert episodes that the environment writes and behaviour cloning reads.
//!
//! An episode is a sequence of steps `(s_t, a_t, r_t, s_{t+1}, truncated_t)`, held in memory as
//! [`Transitions`] rows. Within an episode `s_{t+1}` of one step is `s_t` of the next. The last step
//! of an episode is either *truncated* (a time limit ended it: the value of `s_{T+1}` still counts,
//! so learners bootstrap from it) or, when its flag is false, *terminal* (nothing follows). Steps
//! before the last have `truncated = false`.
//!
//! The file stores the truncation flags only: reading sets the `terminal` column by that rule
//! ([`Transitions::close_episode`]), and writing refuses an episode whose `terminal` column the rule
//! would not give back, so that a round trip returns exactly what was written.
//!
//! # File format, version 1 (all numbers little-endian)
//! ```text
//! magic           8 bytes   "WFDEMOS\0"
//! format_version  u32       1
//! obs_dim         u32
//! act_dim         u32
//! then episodes until the end of the file, each:
//!   steps         u64       n ≥ 1
//!   obs           f32       n × obs_dim   (row t is s_t)
//!   actions       f32       n × act_dim
//!   rewards       f32       n
//!   next_obs      f32       n × obs_dim
//!   truncated     u8        n             (0 or 1)
//! ```
//! Episodes are self-delimiting, so a writer can append them as they finish ([`DemoWriter`]).

use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use crate::transitions::Transitions;

/// First bytes of every demonstration file.
pub const DEMOS_MAGIC: &[u8; 8] = b"WFDEMOS\0";
/// The format version this crate writes and reads.
pub const DEMOS_FORMAT_VERSION: u32 = 1;
const HEADER_BYTES: usize = 20;

/// Why a demonstration file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The file could not be opened, read or written.
    #[error("demonstration file {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: std::io::Error,
    },
    /// The bytes are not a valid demonstration file.
    #[error("demonstration file {path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong and where (episode index, field).
        reason: String,
    },
}

/// Why an episode cannot go into a file of `obs_dim` / `act_dim`, if it cannot.
fn append_error(episode: &Transitions, obs_dim: usize, act_dim: usize) -> Option<String> {
    if (episode.obs_dim, episode.act_dim) != (obs_dim, act_dim) {
        return Some(format!(
            "episode has obs/act dims {}/{}, the file {obs_dim}/{act_dim}",
            episode.obs_dim, episode.act_dim
        ));
    }
    if episode.is_empty() {
        return Some("episode has no steps".into());
    }
    if let Err(error) = episode.check() {
        return Some(error.to_string());
    }
    let last = episode.len() - 1;
    let implied = |row: usize| {
        if row == last {
            1.0 - episode.truncated[last]
        } else {
            0.0
        }
    };
    let row = (0..=last).find(|&row| episode.terminal[row] != implied(row))?;
    Some(format!(
        "terminal flag of step {row} is {}, but the format marks only an untruncated last step \
         terminal (close the episode first)",
        episode.terminal[row]
    ))
}

/// A whole dataset: dimensions and episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub act_dim: usize,
    /// The episodes, in the order written, each with the set's dimensions.
    pub episodes: Vec<Transitions>,
}

impl DemoSet {
    /// Total steps over all episodes.
    pub fn steps(&self) -> usize {
        self.episodes.iter().map(Transitions::len).sum()
    }

    /// Writes the whole set to `path` (replacing it).
    pub fn write(&self, path: &Path) -> Result<(), DemoError> {
        let mut writer = DemoWriter::create(path, self.obs_dim, self.act_dim)?;
        for episode in &self.episodes {
            writer.append(episode)?;
        }
        writer.finish()
    }

    /// Reads a file written by [`DemoSet::write`] or [`DemoWriter`].
    pub fn read(path: &Path) -> Result<Self, DemoError> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|error| DemoError::Io {
                path: path.into(),
                error,
            })?;
        parse(&bytes, path)
    }
}

/// Writes episodes one at a time as they finish.
#[derive(Debug)]
pub struct DemoWriter {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
    obs_dim: usize,
    act_dim: usize,
}

impl DemoWriter {
    /// Creates (or truncates) `path` and writes the header.
    pub fn create(path: &Path, obs_dim: usize, act_dim: usize) -> Result<Self, DemoError> {
        let io = |error| DemoError::Io {
            path: path.into(),
            error,
        };
        let mut out = BufWriter::new(std::fs::File::create(path).map_err(io)?);
        let mut header = Vec::with_capacity(HEADER_BYTES);
        header.extend_from_slice(DEMOS_MAGIC);
        for v in [DEMOS_FORMAT_VERSION, obs_dim as u32, act_dim as u32] {
            header.extend_from_slice(&v.to_le_bytes());
        }
        out.write_all(&header).map_err(io)?;
        Ok(Self {
            path: path.into(),
            out,
            obs_dim,
            act_dim,
        })
    }

    /// Appends one episode; its columns must match the header's dimensions.
    pub fn append(&mut self, episode: &Transitions) -> Result<(), DemoError> {
        if let Some(reason) = append_error(episode, self.obs_dim, self.act_dim) {
            return Err(DemoError::Format {
                path: self.path.clone(),
                reason: format!("cannot append: {reason}"),
            });
        }
        let mut buf = Vec::new();
        buf.extend_from_slice(&(episode.len() as u64).to_le_bytes());
        for column in [
            &episode.obs,
            &episode.actions,
            &episode.rewards,
            &episode.next_obs,
        ] {
            column
                .iter()
                .for_each(|v| buf.extend_from_slice(&v.to_le_bytes()));
        }
        buf.extend(episode.truncated.iter().map(|&t| u8::from(t > 0.5)));
        self.out.write_all(&buf).map_err(|error| DemoError::Io {
            path: self.path.clone(),
            error,
        })
    }

    /// Flushes everything to disk.
    pub fn finish(mut self) -> Result<(), DemoError> {
        self.out.flush().map_err(|error| DemoError::Io {
            path: self.path.clone(),
            error,
        })
    }
}

/// Decodes the bytes of the demonstration file at `path` (named in every error).
fn parse(bytes: &[u8], path: &Path) -> Result<DemoSet, DemoError> {
    let bad = |reason: String| DemoError::Format {
        path: path.into(),
        reason,
    };
    if bytes.len() < HEADER_BYTES || &bytes[..8] != DEMOS_MAGIC {
        return Err(bad(
            "not a demonstration file (magic \"WFDEMOS\" missing or header short)".into(),
        ));
    }
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    let version = word(8);
    if version != DEMOS_FORMAT_VERSION {
        return Err(bad(format!(
            "format version {version}, this build reads {DEMOS_FORMAT_VERSION}"
        )));
    }
    let (obs_dim, act_dim) = (word(12) as usize, word(16) as usize);
    if obs_dim == 0 || act_dim == 0 {
        return Err(bad(format!(
            "header: obs_dim {obs_dim} and act_dim {act_dim} must be positive"
        )));
    }
    let mut set = DemoSet {
        obs_dim,
        act_dim,
        episodes: Vec::new(),
    };
    let mut pos = HEADER_BYTES;
    while pos < bytes.len() {
        let index = set.episodes.len();
        let mut take = |n: usize, field: &str| -> Result<&[u8], DemoError> {
            let end = pos.checked_add(n).filter(|&e| e <= bytes.len());
            let end = end.ok_or_else(|| {
                bad(format!(
                    "episode {index}: {field} truncated (file ends early)"
                ))
            })?;
            let slice = &bytes[pos..end];
            pos = end;
            Ok(slice)
        };
        let steps =
            u64::from_le_bytes(take(8, "step count")?.try_into().expect("8 bytes")) as usize;
        if steps == 0 || steps > bytes.len() {
            return Err(bad(format!(
                "episode {index}: implausible step count {steps}"
            )));
        }
        let floats = |raw: &[u8]| -> Vec<f32> {
            raw.chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect()
        };
        let obs = floats(take(4 * steps * obs_dim, "obs")?);
        let actions = floats(take(4 * steps * act_dim, "actions")?);
        let rewards = floats(take(4 * steps, "rewards")?);
        let next_obs = floats(take(4 * steps * obs_dim, "next_obs")?);
        let flags = take(steps, "truncated")?;
        if let Some(t) = flags.iter().position(|&f| f > 1) {
            return Err(bad(format!(
                "episode {index}: truncated flag of step {t} is {}, not 0 or 1",
                flags[t]
            )));
        }
        let mut episode = Transitions {
            obs_dim,
            act_dim,
            obs,
            actions,
            rewards,
            next_obs,
            terminal: vec![0.0; steps],
            truncated: flags.iter().map(|&f| f32::from(f)).collect(),
        };
        episode.close_episode();
        episode
            .check()
            .map_err(|error| bad(format!("episode {index}: {error}")))?;
        set.episodes.push(episode);
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transitions::StepEnd;

    fn sample_set() -> DemoSet {
        let mut episodes = Vec::new();
        for e in 0..3 {
            let mut ep = Transitions::new(3, 2);
            for t in 0..(4 + e) {
                let s = [t as f32, e as f32, 0.5];
                let s_next = [t as f32 + 1.0, e as f32, 0.5];
                ep.push(
                    &s,
                    &[0.1 * t as f32, -0.2],
                    t as f32 * 0.01,
                    &s_next,
                    StepEnd::time_limit(t == 3 + e),
                );
            }
            episodes.push(ep);
        }
        DemoSet {
            obs_dim: 3,
            act_dim: 2,
            episodes,
        }
    }

    #[test]
    fn round_trip_keeps_episode_boundaries() {
        let path_dir = tempfile::tempdir().unwrap();
        let path = path_dir.path().join("demos-rt.bin");
        sample_set().write(&path).unwrap();
        let back = DemoSet::read(&path).unwrap();
        assert_eq!(back, sample_set());
        assert_eq!(
            back.episodes
                .iter()
                .map(Transitions::len)
                .collect::<Vec<_>>(),
            [4, 5, 6]
        );
        assert_eq!(back.steps(), 15);
    }

    #[test]
    fn bad_files_give_clear_errors() {
        let path_dir = tempfile::tempdir().unwrap();
        let path = path_dir.path().join("demos-bad.bin");
        sample_set().write(&path).unwrap();
        let good = std::fs::read(&path).unwrap();
        let read_err = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            DemoSet::read(&path).unwrap_err().to_string()
        };
        let err = read_err(&good[..good.len() - 2]);
        assert!(
            err.contains("episode 2") && err.contains("truncated"),
            "{err}"
        );
        assert!(err.contains(&path.display().to_string()), "{err}");
        assert!(read_err(b"hello world, not demos").contains("magic"));
        let mut v2 = good.clone();
        v2[8] = 2;
        assert!(read_err(&v2).contains("format version 2"));
        let mut flag = good.clone();
        let last = flag.len() - 1;
        flag[last] = 7;
        assert!(read_err(&flag).contains("truncated flag of step 5 is 7"));

        let mut writer = DemoWriter::create(&path, 3, 2).unwrap();
        let mut bad = sample_set().episodes[0].clone();
        bad.actions.pop();
        let err = writer.append(&bad).unwrap_err().to_string();
        assert!(err.contains("actions has 7 values, expected 8"), "{err}");
        let wider = Transitions::new(4, 2);
        let err = writer.append(&wider).unwrap_err().to_string();
        assert!(err.contains("obs/act dims 4/2, the file 3/2"), "{err}");
    }

    #[test]
    fn an_untruncated_end_reads_back_terminal_and_other_terminal_flags_are_refused() {
        let path_dir = tempfile::tempdir().unwrap();
        let path = path_dir.path().join("demos-end.bin");
        let mut ended = Transitions::new(1, 1);
        ended.push(&[0.0], &[0.1], 1.0, &[1.0], StepEnd::Continues);
        ended.push(&[1.0], &[0.2], 2.0, &[2.0], StepEnd::Terminal);
        let set = DemoSet {
            obs_dim: 1,
            act_dim: 1,
            episodes: vec![ended.clone()],
        };
        set.write(&path).unwrap();
        let back = DemoSet::read(&path).unwrap();
        assert_eq!(back.episodes[0].terminal, [0.0, 1.0]);
        assert_eq!(back, set);

        let mut writer = DemoWriter::create(&path, 1, 1).unwrap();
        let mut open_end = ended.clone();
        open_end.terminal[1] = 0.0;
        let err = writer.append(&open_end).unwrap_err().to_string();
        assert!(err.contains("terminal flag of step 1 is 0"), "{err}");
        let mut early = ended;
        early.terminal[0] = 1.0;
        let err = writer.append(&early).unwrap_err().to_string();
        assert!(err.contains("terminal flag of step 0 is 1"), "{err}");
    }
}
