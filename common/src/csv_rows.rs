//! CSV files as rows of serde structs: the one way the workspace reads and writes CSV.
//!
//! A file format is a row struct deriving `Serialize` (and `Deserialize`, `Default` where it is
//! read); its header is what the [`csv`] crate writes for it ([`columns`]), so names and order are
//! never kept in step by hand. Column names may hold `{}`: a row with repeated groups (one per
//! turbine, say) gets `{}` replaced by the group's index, `0, 1, …` for each name in turn.
//!
//! Files may carry metadata in comment lines starting with `#` (kept, with their line numbers,
//! in [`Rows::comments`]); blank lines are skipped and fields are trimmed. Reading by name
//! ([`parse_named`]) ignores columns the row struct does not have; [`parse_exact`] wants the header
//! as given and fills the row by position. Every error names the source, the line and the field.

use std::collections::HashMap;
use std::fmt::Display;
use std::io::Write;
use std::path::Path;

use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The message of [`finite`]'s error (recognised when errors are worded).
const NOT_FINITE: &str = "not a finite number";

/// A read, parse or write error of a CSV file, naming where it happened.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file could not be read.
    #[error("{source_name}: cannot read: {error}")]
    Read {
        /// The file name.
        source_name: String,
        /// The underlying I/O error.
        error: std::io::Error,
    },
    /// A line or field is malformed.
    #[error("{source_name}: line {line}, field `{field}`: {reason}")]
    Field {
        /// The file name (or another label of the text's origin).
        source_name: String,
        /// The 1-based line number.
        line: u64,
        /// The column name, `header` for the header line or `row` for a whole row.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The file could not be written, or a row does not fit its header.
    #[error("{target}: cannot write: {error}")]
    Write {
        /// The file name (or another label of the destination).
        target: String,
        /// The underlying error.
        error: csv::Error,
    },
}

/// One data row and the 1-based line it starts on.
#[derive(Debug, Clone, PartialEq)]
pub struct Row<R> {
    /// The 1-based line number in the file.
    pub line: u64,
    /// The parsed row.
    pub value: R,
}

/// A parsed CSV text: its comment lines and its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Rows<R> {
    /// The comment lines (without the leading `#`, trimmed), with their 1-based line numbers.
    pub comments: Vec<(u64, String)>,
    /// The data rows, in file order.
    pub rows: Vec<Row<R>>,
}

/// The header of `row`'s format: the names the csv crate writes for it, with every `{}` numbered
/// by how often the same name came before. Fails only for rows no header can describe (a struct
/// holding a sequence); group repeated columns as a sequence of structs instead.
pub fn columns<R: Serialize>(row: &R) -> Result<Vec<String>, csv::Error> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.serialize(row)?;
    let bytes = writer.into_inner().map_err(|e| e.into_error())?;
    let header = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(bytes.as_slice())
        .records()
        .next()
        .transpose()?
        .unwrap_or_default();
    let mut seen: HashMap<&str, usize> = HashMap::new();
    Ok(header
        .iter()
        .map(|name| {
            if !name.contains("{}") {
                return name.to_string();
            }
            let index = seen.entry(name).or_default();
            *index += 1;
            name.replace("{}", &(*index - 1).to_string())
        })
        .collect())
}

/// The header of a format whose rows have no repeated groups.
pub fn columns_of<R: Serialize + Default>() -> Vec<String> {
    columns(&R::default()).expect("a row struct of scalar fields has a header")
}

/// Parses `text` into rows of `R`, matching columns by name: every field of `R` must be in the
/// header, other columns are ignored. `source_name` labels errors.
pub fn parse_named<R>(source_name: &str, text: &str) -> Result<Rows<R>, CsvError>
where
    R: DeserializeOwned + Serialize + Default,
{
    parse(source_name, text, &columns_of::<R>(), Match::ByName)
}

/// Parses `text` into rows of `R`, which must have exactly the columns `header`, in that order;
/// rows are filled by position (for formats with repeated groups). `source_name` labels errors.
pub fn parse_exact<R: DeserializeOwned>(
    source_name: &str,
    text: &str,
    header: &[String],
) -> Result<Rows<R>, CsvError> {
    parse(source_name, text, header, Match::Exact)
}

/// Reads a file and parses it with [`parse_named`].
pub fn read_named<R>(path: &Path) -> Result<Rows<R>, CsvError>
where
    R: DeserializeOwned + Serialize + Default,
{
    let source_name = path.display().to_string();
    parse_named(&source_name, &read_text(path)?)
}

/// Reads the columns `names` of `text` as finite numbers, one vector per row in the order of
/// `names`, ignoring other columns: for formats whose column names are numbered (one per turbine).
/// `source_name` labels errors.
pub fn parse_numbers(
    source_name: &str,
    text: &str,
    names: &[String],
) -> Result<Rows<Vec<f64>>, CsvError> {
    let table = parse::<HashMap<String, String>>(source_name, text, names, Match::ByName)?;
    let rows = table
        .rows
        .into_iter()
        .map(|row| {
            let value = names
                .iter()
                .map(|name| {
                    let raw = row.value.get(name).map_or("", String::as_str);
                    raw.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| CsvError::Field {
                            source_name: source_name.to_string(),
                            line: row.line,
                            field: name.clone(),
                            reason: format!("`{raw}` is {NOT_FINITE}"),
                        })
                })
                .collect::<Result<Vec<f64>, _>>()?;
            Ok(Row {
                line: row.line,
                value,
            })
        })
        .collect::<Result<Vec<_>, CsvError>>()?;
    Ok(Rows {
        comments: table.comments,
        rows,
    })
}

/// Reads a file and parses it with [`parse_numbers`].
pub fn read_numbers(path: &Path, names: &[String]) -> Result<Rows<Vec<f64>>, CsvError> {
    parse_numbers(&path.display().to_string(), &read_text(path)?, names)
}

/// The text of `path`, with an error naming it.
pub fn read_text(path: &Path) -> Result<String, CsvError> {
    std::fs::read_to_string(path).map_err(|error| CsvError::Read {
        source_name: path.display().to_string(),
        error,
    })
}

/// How a file's header is matched against the expected columns.
#[derive(Clone, Copy, PartialEq)]
enum Match {
    ByName,
    Exact,
}

fn parse<R: DeserializeOwned>(
    source_name: &str,
    text: &str,
    expected: &[String],
    matching: Match,
) -> Result<Rows<R>, CsvError> {
    let error = |line: u64, field: &str, reason: String| CsvError::Field {
        source_name: source_name.to_string(),
        line,
        field: field.to_string(),
        reason,
    };
    let comments: Vec<(u64, String)> = (1..)
        .zip(text.lines())
        .filter_map(|(line, raw)| Some((line, raw.trim().strip_prefix('#')?.trim().to_string())))
        .collect();
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    // The reader's record positions may point at the blank or comment lines before a record.
    let line_of = |position: Option<&csv::Position>| {
        let mut byte = position.map_or(0, |p| p.byte() as usize).min(text.len());
        while let Some(rest) = text.get(byte..).filter(|r| !r.is_empty()) {
            let (first, _) = rest.split_once('\n').unwrap_or((rest, ""));
            let skipped = first.trim();
            if !(skipped.is_empty() || skipped.starts_with('#')) || first.len() == rest.len() {
                break;
            }
            byte += first.len() + 1;
        }
        text.as_bytes()[..byte]
            .iter()
            .filter(|b| **b == b'\n')
            .count() as u64
            + 1
    };
    let wrap = |e: csv::Error| worded(source_name, line_of(e.position()), e);
    let header = reader.headers().map_err(wrap)?.clone();
    let header_line = line_of(header.position());
    if header.is_empty() {
        let last = text.lines().count().max(1) as u64;
        return Err(error(last, "header", "no header line".into()));
    }
    match matching {
        Match::ByName => {
            if let Some(missing) = expected.iter().find(|c| !header.iter().any(|h| h == *c)) {
                let reason = format!("missing column `{missing}`");
                return Err(error(header_line, "header", reason));
            }
        }
        Match::Exact => {
            if !header.iter().eq(expected.iter().map(String::as_str)) {
                let reason = format!(
                    "the columns are `{}`, expected `{}`",
                    header.iter().collect::<Vec<_>>().join(","),
                    expected.join(",")
                );
                return Err(error(header_line, "header", reason));
            }
        }
    }
    let names = (matching == Match::ByName).then_some(&header);
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(wrap)?;
        let line = line_of(record.position());
        let value = record.deserialize(names).map_err(|e| match e.kind() {
            csv::ErrorKind::Deserialize { err, .. } => {
                // Errors raised by `deserialize_with` functions carry no field index: the
                // one that is not finite is the first expected column holding such a number.
                let index = err.field().map(|i| i as usize).or_else(|| {
                    (0..record.len()).find(|&i| {
                        let named = header
                            .get(i)
                            .is_some_and(|h| expected.iter().any(|c| c == h));
                        let value = record[i].parse::<f64>();
                        named && value.is_ok_and(|v| !v.is_finite())
                    })
                });
                let field = index.and_then(|i| header.get(i)).unwrap_or("row");
                let raw = index.and_then(|i| record.get(i)).unwrap_or("");
                error(line, field, reason(raw, err.kind()))
            }
            _ => worded(source_name, line, e),
        })?;
        rows.push(Row { line, value });
    }
    Ok(Rows { comments, rows })
}

/// A csv reader error as a [`CsvError`] naming the line.
fn worded(source_name: &str, line: u64, e: csv::Error) -> CsvError {
    let (field, reason) = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => (
            "row",
            format!("{len} fields where the header has {expected_len}"),
        ),
        csv::ErrorKind::Utf8 { .. } => ("row", "not valid UTF-8".to_string()),
        other => ("row", format!("{other:?}")),
    };
    CsvError::Field {
        source_name: source_name.to_string(),
        line,
        field: field.to_string(),
        reason,
    }
}

/// Why field text `raw` did not become a value.
fn reason(raw: &str, kind: &csv::DeserializeErrorKind) -> String {
    match kind {
        csv::DeserializeErrorKind::ParseFloat(_) => format!("`{raw}` is {NOT_FINITE}"),
        csv::DeserializeErrorKind::Message(m) if m == NOT_FINITE => format!("`{raw}` is {m}"),
        csv::DeserializeErrorKind::ParseInt(_) => format!("`{raw}` is not an integer"),
        other => format!("`{raw}`: {other}"),
    }
}

/// Writes rows of one format after its header; every row must have the header's width.
#[derive(Debug)]
pub struct RowWriter<W: Write> {
    out: csv::Writer<W>,
    target: String,
}

impl<W: Write> RowWriter<W> {
    /// Writes `header` to `out`; `target` names the destination in errors.
    pub fn new(out: W, target: &str, header: &[String]) -> Result<Self, CsvError> {
        let mut writer = Self::headerless(out, target);
        writer
            .out
            .write_record(header)
            .map_err(|e| writer.fail(e))?;
        Ok(writer)
    }

    /// A writer that adds to rows already under a header (an appended file).
    pub fn headerless(out: W, target: &str) -> Self {
        Self {
            out: csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(out),
            target: target.to_string(),
        }
    }

    /// Writes one row.
    pub fn row<R: Serialize>(&mut self, row: &R) -> Result<(), CsvError> {
        self.out.serialize(row).map_err(|e| self.fail(e))
    }

    /// Writes out what is buffered.
    pub fn flush(&mut self) -> Result<(), CsvError> {
        self.out.flush().map_err(|e| self.fail(e.into()))
    }

    /// Flushes and returns the destination.
    pub fn into_inner(self) -> Result<W, CsvError> {
        let target = self.target;
        self.out.into_inner().map_err(|e| CsvError::Write {
            target,
            error: e.into_error().into(),
        })
    }

    fn fail(&self, error: csv::Error) -> CsvError {
        CsvError::Write {
            target: self.target.clone(),
            error,
        }
    }
}

/// Numbers written with `D` digits after the point (`{:.D}`):
/// `#[serde(serialize_with = "Decimals::<3>::serialize")]`.
pub struct Decimals<const D: usize>;

impl<const D: usize> Decimals<D> {
    /// `serialize_with` for an `f64` field.
    pub fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(&format_args!("{value:.prec$}", prec = D))
    }

    /// `serialize_with` for an `Option<f64>` field: empty when `None`.
    pub fn serialize_option<S: Serializer>(
        value: &Option<f64>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        match value {
            Some(v) => Self::serialize(v, serializer),
            None => serializer.serialize_none(),
        }
    }
}

/// `serialize_with` for a value written as Rust displays it (`10`, not `10.0`).
pub fn display<T: Display, S: Serializer>(value: &T, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.collect_str(value)
}

/// `deserialize_with` for a number that must be finite (`NaN` and `inf` are refused).
pub fn finite<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    let value = f64::deserialize(deserializer)?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(D::Error::custom(NOT_FINITE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
    struct Pair {
        #[serde(deserialize_with = "finite", serialize_with = "display")]
        a: f64,
        #[serde(
            deserialize_with = "finite",
            serialize_with = "Decimals::<2>::serialize"
        )]
        b: f64,
    }

    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    struct Turbine {
        #[serde(rename = "power_{}_w", serialize_with = "display")]
        power_w: f64,
        #[serde(rename = "yaw_{}_deg", serialize_with = "display")]
        yaw_deg: f64,
    }

    #[test]
    fn reads_named_columns_and_keeps_comments() {
        let text = "# meta = 1\nb,a,label\n2.5,1,x\n\n4 , 3,y\n";
        let parsed: Rows<Pair> = parse_named("t.csv", text).unwrap();
        assert_eq!(parsed.comments, vec![(1, "meta = 1".to_string())]);
        assert_eq!(parsed.rows[0].value, Pair { a: 1.0, b: 2.5 });
        assert_eq!(parsed.rows[1].line, 5);
        assert_eq!(parsed.rows[1].value, Pair { a: 3.0, b: 4.0 });
    }

    #[test]
    fn errors_name_line_and_field() {
        let message = |text: &str| parse_named::<Pair>("t.csv", text).unwrap_err().to_string();
        assert_eq!(
            message("a,b\n1,2\n1,zz\n"),
            "t.csv: line 3, field `b`: `zz` is not a finite number"
        );
        assert_eq!(
            message("a\n1\n"),
            "t.csv: line 1, field `header`: missing column `b`"
        );
        assert!(message("a,b\n1\n").contains("line 2, field `row`"));
        let nan = message("a,b\nNaN,1\n");
        assert!(
            nan.contains("field `a`: `NaN` is not a finite number"),
            "{nan}"
        );
        assert!(message("# only a comment\n").contains("no header line"));
    }

    #[test]
    fn headers_come_from_the_row_and_number_repeated_groups() {
        assert_eq!(columns_of::<Pair>(), ["a", "b"]);
        let row = (
            Pair {
                a: 10.0,
                b: 1.0 / 3.0,
            },
            vec![Turbine::default(); 2],
        );
        let header = columns(&row).unwrap();
        assert_eq!(
            header,
            ["a", "b", "power_0_w", "yaw_0_deg", "power_1_w", "yaw_1_deg"]
        );
        let mut writer = RowWriter::new(Vec::new(), "memory", &header).unwrap();
        writer.row(&row).unwrap();
        let text = String::from_utf8(writer.into_inner().unwrap()).unwrap();
        assert_eq!(
            text,
            "a,b,power_0_w,yaw_0_deg,power_1_w,yaw_1_deg\n10,0.33,0,0,0,0\n"
        );
        let back: Rows<(Pair, Vec<Turbine>)> = parse_exact("t.csv", &text, &header).unwrap();
        assert_eq!(back.rows[0].value.1.len(), 2);
        assert_eq!(back.rows[0].value.0.b, 0.33);
        let yaws = ["yaw_1_deg".to_string(), "a".to_string()];
        let numbers = parse_numbers("t.csv", &text, &yaws).unwrap();
        assert_eq!(numbers.rows[0].value, [0.0, 10.0]);
        let bad = parse_numbers("t.csv", "a,yaw_1_deg\n1,x\n", &yaws).unwrap_err();
        assert!(
            bad.to_string()
                .contains("line 2, field `yaw_1_deg`: `x` is not"),
            "{bad}"
        );
        let err = parse_exact::<(Pair, Vec<Turbine>)>("t.csv", &text, &header[..4]).unwrap_err();
        assert!(err.to_string().contains("line 1, field `header`"), "{err}");
    }
}
