//! A study file: the run config every run of a study starts from, plus its `[study]` table
//! ([`StudyConfig`]: levels, seeds, arms, report choices). The study wraps the run config: the run
//! records know nothing of studies, so `learner train` given a study file refuses its `[study]`
//! table as an unknown field.

use std::path::Path;

use anyhow::Context;

use crate::records::config::RunConfig;
use crate::study::config::StudyConfig;

/// The name of the study's table in a study file.
const STUDY_TABLE: &str = "study";

/// A parsed study file.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyFile {
    /// The run config of the file without its `[study]` table: the base of every run. Its `name`
    /// is the study's folder under the runs directory.
    pub base: RunConfig,
    /// The `[study]` table (its defaults when the file has none: levels 0, 10, 50, 200 × seeds
    /// 1–5, no arms).
    pub study: StudyConfig,
}

impl StudyFile {
    /// Parses a study file; `source_name` names it in errors, which name the field.
    pub fn from_toml_str(text: &str, source_name: &str) -> anyhow::Result<Self> {
        let context = || format!("config {source_name}");
        let mut table: toml::Table = toml::from_str(text).with_context(context)?;
        let study = match table.remove(STUDY_TABLE) {
            Some(value) => value
                .try_into::<StudyConfig>()
                .context("table `study`")
                .with_context(context)?,
            None => StudyConfig::default(),
        };
        study
            .validate()
            .map_err(|(name, reason)| anyhow::anyhow!("field `{name}`: {reason}"))
            .with_context(context)?;
        let rest = toml::to_string(&table).context("the run part as TOML")?;
        let base = RunConfig::from_toml_str(&rest, source_name)?;
        Ok(Self { base, study })
    }

    /// Reads and parses a study file.
    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config {}", path.display()))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The file as TOML, `[study]` included (written to the study folder as `study.toml`).
    pub fn to_toml_string(&self) -> String {
        let mut table = toml::Table::try_from(&self.base).expect("a run config always serialises");
        let study = toml::Table::try_from(&self.study).expect("a study table always serialises");
        table.insert(STUDY_TABLE.into(), toml::Value::Table(study));
        toml::to_string(&table).expect("a study file always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_table_is_taken_apart_from_the_run_config_and_both_round_trip() {
        let text = "name = \"s\"\n[sac]\nbatch_size = 64\n[study]\nseeds = [3]\n";
        let file = StudyFile::from_toml_str(text, "s.toml").unwrap();
        assert_eq!(file.base.name, "s");
        assert_eq!(file.base.sac.batch_size, 64);
        assert_eq!(file.study.seeds, [3]);
        assert_eq!(
            file.study.demo_episodes,
            StudyConfig::default().demo_episodes
        );
        let again = StudyFile::from_toml_str(&file.to_toml_string(), "again").unwrap();
        assert_eq!(again, file);
        let plain = StudyFile::from_toml_str("name = \"p\"", "p.toml").unwrap();
        assert_eq!(plain.study, StudyConfig::default());
    }

    #[test]
    fn errors_name_the_file_and_the_field_on_either_side() {
        let bad_study = StudyFile::from_toml_str("name = \"s\"\n[study]\nseeds = []\n", "a.toml");
        let text = format!("{:#}", bad_study.unwrap_err());
        assert!(
            text.contains("a.toml") && text.contains("study.seeds"),
            "{text}"
        );
        let typo = StudyFile::from_toml_str("name = \"s\"\n[study]\nseedz = [1]\n", "b.toml");
        let text = format!("{:#}", typo.unwrap_err());
        assert!(text.contains("b.toml") && text.contains("seedz"), "{text}");
        let bad_run = StudyFile::from_toml_str("name = \"s\"\n[sac]\nbatch_size = 0\n", "c.toml");
        let text = format!("{:#}", bad_run.unwrap_err());
        assert!(
            text.contains("c.toml") && text.contains("sac.batch_size"),
            "{text}"
        );
        let train = RunConfig::from_toml_str("name = \"s\"\n[study]\nseeds = [1]\n", "d.toml");
        let text = format!("{:#}", train.unwrap_err());
        assert!(
            text.contains("study"),
            "a run config refuses a study table: {text}"
        );
    }
}
