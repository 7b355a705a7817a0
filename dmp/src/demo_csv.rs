//! The demonstration loader: `t,x,y,z,qx,qy,qz,qw` CSV files (header first, columns found by
//! name in any order, extra columns ignored), with errors that name the file, line and column.

use crate::{Demonstration, DmpError};
use std::path::Path;

/// The required columns, in the order of [`Demonstration::from_xyzw`]'s arguments.
const COLUMNS: [&str; 8] = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"];

impl Demonstration {
    /// Reads a demonstration from a CSV file with the header `t,x,y,z,qx,qy,qz,qw` (seconds,
    /// metres, unit quaternion scalar last).
    ///
    /// Columns are found by name, in any order; extra columns are ignored; blank lines are
    /// skipped. Every rejection names the file, the line (the header is line 1) and the
    /// column; time must strictly increase and quaternions be of norm `1 ± 1e-6`, as in
    /// [`Demonstration::from_xyzw`].
    ///
    /// # Examples
    /// ```
    /// use dmps::Demonstration;
    /// let demo = Demonstration::from_csv_path("tests/data/c_shape_demo_100hz.csv")?;
    /// assert_eq!(demo.len(), 801);
    /// assert!((demo.duration_s() - 8.0).abs() < 1e-12);
    /// let missing = Demonstration::from_csv_path("no/such/file.csv").unwrap_err();
    /// assert!(missing.to_string().starts_with("cannot read no/such/file.csv"));
    /// # Ok::<(), dmps::DmpError>(())
    /// ```
    pub fn from_csv_path(path: impl AsRef<Path>) -> Result<Self, DmpError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| DmpError::Io {
            file: file.clone(),
            kind: e.kind(),
            message: e.to_string(),
        })?;
        parse(&text, &file)
    }

    /// Reads a demonstration from CSV text (see [`Demonstration::from_csv_path`]); errors
    /// name the input `CSV text`.
    ///
    /// # Examples
    /// ```
    /// use dmps::Demonstration;
    /// let text = "t,x,y,z,qx,qy,qz,qw,note\n\
    ///             0.0,0.5,0,0.4,0,0,0,1,start\n\
    ///             0.1,0.6,0,0.4,0,0,0,1,\n\
    ///             0.2,0.7,0,0.4,0,0,0,1,end\n";
    /// let demo = Demonstration::from_csv_str(text)?;
    /// assert_eq!(demo.positions()[2].x, 0.7);
    /// let bad = Demonstration::from_csv_str(&text.replace("0.6,", "0.6e,")).unwrap_err();
    /// assert_eq!(
    ///     bad.to_string(),
    ///     "CSV text: line 3, column 2 (`x`): `0.6e` is not a finite number"
    /// );
    /// # Ok::<(), dmps::DmpError>(())
    /// ```
    pub fn from_csv_str(text: &str) -> Result<Self, DmpError> {
        parse(text, "CSV text")
    }
}

fn parse(text: &str, file: &str) -> Result<Demonstration, DmpError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let header = lines
        .next()
        .map(|(_, l)| l.trim_start_matches('\u{feff}'))
        .unwrap_or("");
    let index = column_indices(header, file)?;
    let needed = index.iter().max().map_or(0, |m| m + 1);
    let (mut t, mut p, mut q, mut line_of) = (vec![], vec![], vec![], vec![]);
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() < needed {
            return Err(DmpError::CsvShortRow {
                file: file.to_owned(),
                line,
                found: fields.len(),
                needed,
            });
        }
        let mut v = [0.0; 8];
        for ((out, &column), &i) in v.iter_mut().zip(&COLUMNS).zip(&index) {
            let field = fields[i];
            *out = field
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| DmpError::CsvNotANumber {
                    file: file.to_owned(),
                    line,
                    column,
                    column_number: i + 1,
                    value: field.to_owned(),
                })?;
        }
        t.push(v[0]);
        p.push([v[1], v[2], v[3]]);
        q.push([v[4], v[5], v[6], v[7]]);
        line_of.push(line);
    }
    if t.len() < Demonstration::MIN_SAMPLES {
        return Err(DmpError::CsvTooFewRows {
            file: file.to_owned(),
            rows: t.len(),
            required: Demonstration::MIN_SAMPLES,
        });
    }
    Demonstration::from_xyzw(&t, &p, &q).map_err(|e| {
        let at = match &e {
            DmpError::NonIncreasingTime { index, .. } => Some((*index, "t")),
            DmpError::NonUnitQuaternion { index, .. } => Some((*index, "qx,qy,qz,qw")),
            _ => None,
        };
        match at.and_then(|(i, column)| line_of.get(i).map(|&line| (line, column))) {
            Some((line, column)) => DmpError::CsvInvalidSample {
                file: file.to_owned(),
                line,
                column,
                reason: Box::new(e),
            },
            None => e,
        }
    })
}

/// Position (0-based) of each required column in the header.
fn column_indices(header: &str, file: &str) -> Result<[usize; 8], DmpError> {
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut index = [0; 8];
    for (slot, &column) in index.iter_mut().zip(&COLUMNS) {
        let mut found = names.iter().enumerate().filter(|(_, n)| **n == column);
        let Some((first, _)) = found.next() else {
            return Err(DmpError::CsvMissingColumn {
                file: file.to_owned(),
                column,
            });
        };
        if let Some((second, _)) = found.next() {
            return Err(DmpError::CsvDuplicateColumn {
                file: file.to_owned(),
                column,
                first: first + 1,
                second: second + 1,
            });
        }
        *slot = first;
    }
    Ok(index)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "t,x,y,z,qx,qy,qz,qw\n\
                        0.0,0,0,0,0,0,0,1\n\
                        0.1,0,0,0,0,0,0,1\n\
                        0.2,0,0,0,0,0,0,1\n\
                        0.3,0,0,0,0,0,0,1\n";

    fn err(text: &str) -> DmpError {
        Demonstration::from_csv_str(text).unwrap_err()
    }

    #[test]
    fn reads_columns_by_name_with_extras_blank_lines_and_crlf() {
        let text = "\u{feff}speed, qw ,qx,qy,qz,t,x,y,z\r\n\
                    9,1,0,0,0,0.0,1,2,3\r\n\
                    \r\n\
                    9,1,0,0,0,0.5,4,5,6\r\n\
                    9,0.8,0,0,0.6,1.0,7,8,9,extra\r\n";
        let d = Demonstration::from_csv_str(text).unwrap();
        assert_eq!(d.times(), &[0.0, 0.5, 1.0]);
        assert_eq!(d.positions()[1].y, 5.0);
        assert!((d.orientations()[2].k - 0.6).abs() < 1e-15);
        assert_eq!(Demonstration::from_csv_str(GOOD).unwrap().len(), 4);
    }

    #[test]
    fn missing_column() {
        let e = err(&GOOD.replace("qw", "w"));
        assert_eq!(
            e,
            DmpError::CsvMissingColumn {
                file: "CSV text".into(),
                column: "qw"
            }
        );
        assert!(matches!(
            err(""),
            DmpError::CsvMissingColumn { column: "t", .. }
        ));
    }

    #[test]
    fn duplicate_column() {
        let e = err(&GOOD.replacen("qw", "qw,y", 1));
        assert!(matches!(
            e,
            DmpError::CsvDuplicateColumn {
                column: "y",
                first: 3,
                second: 9,
                ..
            }
        ));
    }

    #[test]
    fn short_row() {
        let e = err(&GOOD.replace("0.2,0,0,0,0,0,0,1", "0.2,0,0,0,0,0,0"));
        assert!(matches!(
            e,
            DmpError::CsvShortRow {
                line: 4,
                found: 7,
                needed: 8,
                ..
            }
        ));
    }

    #[test]
    fn not_a_number_names_line_and_column() {
        let e = err(&GOOD.replace("0.1,0,0,0,0,0,0,1", "0.1,0,zero,0,0,0,0,1"));
        assert!(matches!(
            &e,
            DmpError::CsvNotANumber { line: 3, column: "y", column_number: 3, value, .. } if value == "zero"
        ));
        // non-finite numbers are rejected where they are, too
        let e = err(&GOOD.replace("0.3,0,0,0,0,0,0,1", "0.3,0,0,0,0,0,0,NaN"));
        assert!(matches!(
            e,
            DmpError::CsvNotANumber {
                line: 5,
                column: "qw",
                column_number: 8,
                ..
            }
        ));
        let e = err(&GOOD.replace("0.1,0,0", "0.1,,0"));
        assert!(matches!(
            e,
            DmpError::CsvNotANumber {
                line: 3,
                column: "x",
                ..
            }
        ));
    }

    #[test]
    fn invalid_samples_name_their_line() {
        // blank line 3: the bad sample is on line 5
        let text = GOOD.replace("0.1,0,0,0,0,0,0,1\n", "0.1,0,0,0,0,0,0,1\n\n");
        let e = err(&text.replace("0.2,", "0.05,"));
        assert!(matches!(
            &e,
            DmpError::CsvInvalidSample { line: 5, column: "t", reason, .. }
                if matches!(**reason, DmpError::NonIncreasingTime { index: 2, .. })
        ));
        assert!(e
            .to_string()
            .starts_with("CSV text: line 5, column `t`: time is not"));
        let e = err(&GOOD.replace("0.3,0,0,0,0,0,0,1", "0.3,0,0,0,0,0,0,1.1"));
        assert!(matches!(
            &e,
            DmpError::CsvInvalidSample { line: 5, column: "qx,qy,qz,qw", reason, .. }
                if matches!(**reason, DmpError::NonUnitQuaternion { index: 3, .. })
        ));
    }

    #[test]
    fn too_few_rows() {
        let text: String = GOOD.lines().take(3).map(|l| format!("{l}\n")).collect();
        assert!(matches!(
            err(&text),
            DmpError::CsvTooFewRows {
                rows: 2,
                required: 3,
                ..
            }
        ));
    }

    #[test]
    fn unreadable_file() {
        let e = Demonstration::from_csv_path("surely/not/here.csv").unwrap_err();
        assert!(matches!(
            e,
            DmpError::Io {
                kind: std::io::ErrorKind::NotFound,
                ..
            }
        ));
    }
}
