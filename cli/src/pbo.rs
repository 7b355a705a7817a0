//! The state file of `copaint pbo`: GLISp driven one answer at a time, as JSON
//! `{"format_version": 1, "names": [...], "glis": <glis state>}`, written atomically after
//! every command that changes it; a command that fails leaves the file byte-identical.

use crate::error::{Error, Result};
use glis::{Bounds, Glisp};
use serde_json::{json, Value};
use std::path::Path;

/// Version of the state file.
pub const STATE_FORMAT_VERSION: u64 = 1;

/// An optimiser with its parameter names, as stored in the state file.
pub struct PboState {
    /// The parameters' names.
    pub names: Vec<String>,
    /// The optimiser.
    pub glisp: Glisp,
}

/// Parses `LO:HI,LO:HI,...`.
///
/// # Examples
/// ```
/// let b = copaint::pbo::parse_bounds("0.02:0.1,0.3:0.7")?;
/// assert_eq!(b.dim(), 2);
/// assert!(copaint::pbo::parse_bounds("1:x").is_err());
/// # Ok::<(), copaint::Error>(())
/// ```
pub fn parse_bounds(s: &str) -> Result<Bounds> {
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    for (i, item) in s.split(',').enumerate() {
        let bad =
            |why: String| Error::invalid("--bounds", s, format!("item {} `{item}`: {why}", i + 1));
        let (a, b) = item
            .split_once(':')
            .ok_or_else(|| bad("is not LO:HI".into()))?;
        let parse = |v: &str, what: &str| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("{what} `{v}` is not a number")))
        };
        lo.push(parse(a, "LO")?);
        hi.push(parse(b, "HI")?);
    }
    Bounds::new(lo, hi).map_err(|e| Error::glis("--bounds", e))
}

impl PboState {
    /// Writes the state file atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let doc = json!({
            "format_version": STATE_FORMAT_VERSION,
            "names": self.names,
            "glis": self.glisp.state(),
        });
        let mut bytes = serde_json::to_vec_pretty(&doc)
            .map_err(|e| Error::Runtime(format!("serialising the state: {e}")))?;
        bytes.push(b'\n');
        crate::files::write_atomic(path, &bytes)
    }

    /// Reads a state file; every error names the file and the field.
    pub fn load(path: &Path) -> Result<PboState> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(Error::file(
                    path,
                    0,
                    format!(
                        "no such state file (create it with `copaint pbo init --state {}`)",
                        path.display()
                    ),
                ))
            }
            Err(e) => return Err(Error::io("reading", path, e)),
        };
        let doc: Value = serde_json::from_str(&text).map_err(|e| {
            Error::file(
                path,
                e.line() as u64,
                format!(
                    "column {}: not a valid state file (corrupted or truncated?): {e}",
                    e.column()
                ),
            )
        })?;
        let field = |why: String| Error::file(path, 0, why);
        let version = doc
            .get("format_version")
            .and_then(Value::as_u64)
            .ok_or_else(|| field("field `format_version` missing or not an integer".into()))?;
        if version != STATE_FORMAT_VERSION {
            return Err(field(format!(
                "field `format_version` is {version}, this copaint reads version {STATE_FORMAT_VERSION}"
            )));
        }
        let names: Vec<String> = doc
            .get("names")
            .cloned()
            .map(serde_json::from_value)
            .transpose()
            .map_err(|e| field(format!("field `names`: {e}")))?
            .ok_or_else(|| field("field `names` missing".into()))?;
        let inner = doc
            .get("glis")
            .cloned()
            .ok_or_else(|| field("field `glis` missing".into()))?;
        let glisp = Glisp::from_value(inner)
            .map_err(|e| Error::glis(format!("{}: field `glis`", path.display()), e))?;
        if names.len() != glisp.bounds().dim() {
            return Err(field(format!(
                "field `names` has {} entries for {} parameters",
                names.len(),
                glisp.bounds().dim()
            )));
        }
        Ok(PboState { names, glisp })
    }
}
