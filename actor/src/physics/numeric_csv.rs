//! Numeric CSV files with named columns: the format of turbine tables, layout files and look-up
//! tables.
//!
//! A file is a header line of comma-separated column names, then one row of numbers per line. Lines
//! starting with `#` are comments (kept, in order, so that a format can carry metadata there);
//! blank lines are skipped. Only the columns a caller asks for are parsed; other columns (such as the
//! `region` label of `dtu10mw.csv`) are ignored. Every error names the source, the line and the field.

use std::path::Path;

/// A parse or read error of a numeric CSV file, naming where it happened.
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
        line: usize,
        /// The column name, or `header` for the header line.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// One parsed data row: its 1-based line number and the requested columns, in request order.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRow {
    /// The 1-based line number in the file.
    pub line: usize,
    /// The values of the requested columns, in the order they were requested.
    pub values: Vec<f64>,
}

/// A parsed numeric CSV text.
#[derive(Debug, Clone, PartialEq)]
pub struct NumericCsv {
    /// The comment lines (without the leading `#`, trimmed), with their 1-based line numbers.
    pub comments: Vec<(usize, String)>,
    /// The data rows.
    pub rows: Vec<CsvRow>,
}

impl NumericCsv {
    /// Reads and parses a file; see [`NumericCsv::parse`].
    pub fn read(path: &Path, columns: &[&str]) -> Result<Self, CsvError> {
        let source_name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|error| CsvError::Read {
            source_name: source_name.clone(),
            error,
        })?;
        Self::parse(&source_name, &text, columns)
    }

    /// Parses `text`, keeping the named `columns` (which must all be in the header) as finite
    /// numbers. `source_name` labels errors.
    pub fn parse(source_name: &str, text: &str, columns: &[&str]) -> Result<Self, CsvError> {
        let error = |line: usize, field: &str, reason: String| CsvError::Field {
            source_name: source_name.to_string(),
            line,
            field: field.to_string(),
            reason,
        };
        let mut comments = Vec::new();
        let mut header: Option<(usize, Vec<usize>)> = None;
        let mut rows = Vec::new();
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() {
                continue;
            }
            if let Some(comment) = trimmed.strip_prefix('#') {
                comments.push((line, comment.trim().to_string()));
                continue;
            }
            let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
            let Some((width, positions)) = &header else {
                let positions = columns
                    .iter()
                    .map(|name| {
                        fields.iter().position(|f| f == name).ok_or_else(|| {
                            error(line, "header", format!("missing column `{name}`"))
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                header = Some((fields.len(), positions));
                continue;
            };
            if fields.len() != *width {
                return Err(error(
                    line,
                    "row",
                    format!("{} fields where the header has {width}", fields.len()),
                ));
            }
            let values = positions
                .iter()
                .zip(columns)
                .map(|(&position, name)| {
                    let text = fields[position];
                    match text.parse::<f64>() {
                        Ok(value) if value.is_finite() => Ok(value),
                        _ => Err(error(
                            line,
                            name,
                            format!("`{text}` is not a finite number"),
                        )),
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            rows.push(CsvRow { line, values });
        }
        if header.is_none() {
            return Err(error(
                text.lines().count().max(1),
                "header",
                "no header line".into(),
            ));
        }
        Ok(Self { comments, rows })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_requested_columns_and_comments() {
        let text = "# meta = 1\nb,a,label\n2.5,1,x\n\n4,3,y\n";
        let csv = NumericCsv::parse("t.csv", text, &["a", "b"]).unwrap();
        assert_eq!(csv.comments, vec![(1, "meta = 1".to_string())]);
        assert_eq!(csv.rows[0].values, vec![1.0, 2.5]);
        assert_eq!(csv.rows[1].line, 5);
        assert_eq!(csv.rows[1].values, vec![3.0, 4.0]);
    }

    #[test]
    fn errors_name_line_and_field() {
        let bad = NumericCsv::parse("t.csv", "a,b\n1,2\n1,zz\n", &["a", "b"]).unwrap_err();
        assert_eq!(
            bad.to_string(),
            "t.csv: line 3, field `b`: `zz` is not a finite number"
        );
        let missing = NumericCsv::parse("t.csv", "a\n1\n", &["a", "b"]).unwrap_err();
        assert_eq!(
            missing.to_string(),
            "t.csv: line 1, field `header`: missing column `b`"
        );
        let short = NumericCsv::parse("t.csv", "a,b\n1\n", &["a"]).unwrap_err();
        assert!(short.to_string().contains("line 2"), "{short}");
        let nan = NumericCsv::parse("t.csv", "a\nNaN\n", &["a"]).unwrap_err();
        assert!(nan.to_string().contains("not a finite number"), "{nan}");
    }
}
