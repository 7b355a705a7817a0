//! The one reader and writer of trajectory CSV files (`t,x,y,z,qx,qy,qz,qw`, header
//! required, extra columns ignored), with errors that name the file, line and column.
//!
//! Positions are metres in the robot base frame, quaternions unit and scalar last. A file may
//! hold only `t,x,y,z` (hand positions for the metrics) or only `t,qx,qy,qz,qw` (a hand
//! orientation trace that drives the DMP). Values are checked for being finite numbers here;
//! what they mean (increasing time, unit quaternions) is checked by the library that uses them.

use crate::error::{Error, Result};
use std::path::Path;

/// The columns of a trajectory file, each as long as `t`.
///
/// # Examples
/// ```
/// use copaint::trace::{parse_trajectory, Trajectory};
/// let t = parse_trajectory("h.csv".as_ref(), "t,x,y,z\n0,1,2,3\n".as_bytes())?;
/// assert_eq!(t.pos, Some(vec![[1.0, 2.0, 3.0]]));
/// assert!(parse_trajectory("h.csv".as_ref(), "t,x\n0,a\n".as_bytes()).is_err());
/// # Ok::<(), copaint::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Time stamps, seconds.
    pub t: Vec<f64>,
    /// Positions `[x, y, z]` (m), when the file has the three columns.
    pub pos: Option<Vec<[f64; 3]>>,
    /// Quaternions `[qx, qy, qz, qw]`, when the file has the four columns.
    pub quat: Option<Vec<[f64; 4]>>,
}

const POS: [&str; 3] = ["x", "y", "z"];
const QUAT: [&str; 4] = ["qx", "qy", "qz", "qw"];

/// Finds the indices of a group of columns: all present, none present, or an error naming the
/// missing ones.
fn group<const N: usize>(
    path: &Path,
    header: &csv::StringRecord,
    names: [&str; N],
) -> Result<Option<[usize; N]>> {
    let found: Vec<Option<usize>> = names
        .iter()
        .map(|n| header.iter().position(|h| h.trim() == *n))
        .collect();
    if found.iter().all(Option::is_none) {
        return Ok(None);
    }
    let missing: Vec<&str> = names
        .iter()
        .zip(&found)
        .filter(|(_, f)| f.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(Error::file(
            path,
            1,
            format!(
                "header has {} but lacks column(s) {}",
                names.join(","),
                missing.join(",")
            ),
        ));
    }
    let mut idx = [0usize; N];
    for (slot, f) in idx.iter_mut().zip(found) {
        *slot = f.unwrap_or_default();
    }
    Ok(Some(idx))
}

/// Reads a trajectory CSV. `t` is required; positions and quaternions are read when their
/// columns are all present. Every error names the file, the line and the column.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let file = std::fs::File::open(path).map_err(|e| Error::io("opening", path, e))?;
    parse_trajectory(path, file)
}

/// Reads a hand trace with positions (`t,x,y,z`) as the metrics' samples.
pub fn read_hand_positions(path: &Path) -> Result<Vec<ergo_metrics::HandSample>> {
    let traj = read_trajectory(path)?;
    let pos = traj
        .pos
        .ok_or_else(|| Error::file(path, 1, "a hand trace needs the columns x,y,z"))?;
    Ok(traj
        .t
        .iter()
        .zip(&pos)
        .map(|(&t, &p)| ergo_metrics::HandSample::new(t, p))
        .collect())
}

/// Parses trajectory CSV text from `reader`; `path` is only used in error messages.
pub fn parse_trajectory(path: &Path, reader: impl std::io::Read) -> Result<Trajectory> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let header = rdr
        .headers()
        .map_err(|e| Error::file(path, 1, format!("reading the header: {e}")))?
        .clone();
    let t_idx = header
        .iter()
        .position(|h| h == "t")
        .ok_or_else(|| Error::file(path, 1, "header has no column `t`"))?;
    let pos_idx = group(path, &header, POS)?;
    let quat_idx = group(path, &header, QUAT)?;
    let mut out = Trajectory {
        pos: pos_idx.map(|_| Vec::new()),
        quat: quat_idx.map(|_| Vec::new()),
        ..Trajectory::default()
    };
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, csv::Position::line);
            Error::file(path, line, e.to_string())
        })?;
        let line = rec.position().map_or(0, csv::Position::line);
        let field = |i: usize| -> Result<f64> {
            let name = header.get(i).unwrap_or("?");
            let at = |what: String| {
                Error::file(path, line, format!("column {} (`{name}`){what}", i + 1))
            };
            let raw = rec.get(i).ok_or_else(|| at(" is missing".into()))?;
            let v: f64 = raw
                .parse()
                .map_err(|_| at(format!(": {raw:?} is not a number")))?;
            if !v.is_finite() {
                return Err(at(format!(": {raw:?} is not finite")));
            }
            Ok(v)
        };
        out.t.push(field(t_idx)?);
        if let (Some(idx), Some(v)) = (pos_idx, out.pos.as_mut()) {
            v.push([field(idx[0])?, field(idx[1])?, field(idx[2])?]);
        }
        if let (Some(idx), Some(v)) = (quat_idx, out.quat.as_mut()) {
            v.push([
                field(idx[0])?,
                field(idx[1])?,
                field(idx[2])?,
                field(idx[3])?,
            ]);
        }
    }
    if out.t.is_empty() {
        return Err(Error::file(path, 0, "no data rows after the header"));
    }
    Ok(out)
}

/// The CSV text of `traj` with the columns it has (`t`, then `x,y,z`, then `qx,qy,qz,qw`),
/// full precision.
pub fn to_csv(traj: &Trajectory) -> Result<Vec<u8>> {
    use std::fmt::Write as _;
    let mut s = String::from("t");
    if traj.pos.is_some() {
        s.push_str(",x,y,z");
    }
    if traj.quat.is_some() {
        s.push_str(",qx,qy,qz,qw");
    }
    s.push('\n');
    for (k, t) in traj.t.iter().enumerate() {
        let _ = write!(s, "{t}");
        if let Some(p) = &traj.pos {
            let p = p
                .get(k)
                .ok_or_else(|| Error::invalid("trajectory", format!("row {k}"), "no position"))?;
            for v in p {
                let _ = write!(s, ",{v}");
            }
        }
        if let Some(q) = &traj.quat {
            let q = q
                .get(k)
                .ok_or_else(|| Error::invalid("trajectory", format!("row {k}"), "no quaternion"))?;
            for v in q {
                let _ = write!(s, ",{v}");
            }
        }
        s.push('\n');
    }
    Ok(s.into_bytes())
}

/// Writes a trajectory CSV atomically (see [`to_csv`]).
pub fn write_trajectory(path: &Path, traj: &Trajectory) -> Result<()> {
    crate::files::write_atomic(path, &to_csv(traj)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Trajectory> {
        parse_trajectory(Path::new("demo.csv"), text.as_bytes())
    }

    #[test]
    fn reads_full_rows_and_ignores_extra_columns() {
        let t =
            parse("t,x,y,z,qx,qy,qz,qw,vx\n0,1,2,3,0,0,0,1,9\n0.5,1.5,2,3,0,0,1,0,9\n").unwrap();
        assert_eq!(t.t, vec![0.0, 0.5]);
        assert_eq!(t.pos.unwrap()[1], [1.5, 2.0, 3.0]);
        assert_eq!(t.quat.unwrap()[1], [0.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn position_only_and_orientation_only_files() {
        let p = parse("t,x,y,z\n0,1,2,3\n").unwrap();
        assert!(p.quat.is_none() && p.pos.is_some());
        let q = parse("t,qx,qy,qz,qw\n0,0,0,0,1\n").unwrap();
        assert!(q.pos.is_none() && q.quat.is_some());
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse("t,x,y,z\n0,1,2,3\n0.1,1,abc,3\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("demo.csv:3") && e.contains("column 3") && e.contains("`y`"),
            "{e}"
        );
        let e = parse("t,x,y,z\n0,1,NaN,3\n").unwrap_err().to_string();
        assert!(e.contains("demo.csv:2") && e.contains("not finite"), "{e}");
        let e = parse("t,x,y\n0,1,2\n").unwrap_err().to_string();
        assert!(e.contains("lacks column(s) z"), "{e}");
        let e = parse("x,y,z\n1,2,3\n").unwrap_err().to_string();
        assert!(e.contains("no column `t`"), "{e}");
        let e = parse("t,x,y,z\n0,1,2\n").unwrap_err().to_string();
        assert!(e.contains("demo.csv:2"), "{e}");
        assert!(parse("t,x,y,z\n")
            .unwrap_err()
            .to_string()
            .contains("no data rows"));
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("traj.csv");
        let traj = Trajectory {
            t: vec![0.0, 0.002],
            pos: Some(vec![[0.1, 0.2, 0.3], [0.1 + 1e-17, 1.0 / 3.0, -0.5]]),
            quat: Some(vec![[0.0, 0.0, 0.0, 1.0], [0.6, 0.0, 0.0, 0.8]]),
        };
        write_trajectory(&path, &traj).unwrap();
        assert_eq!(read_trajectory(&path).unwrap(), traj);
    }
}
