//! Python bindings of `glis` (module `glis_rs`): the GLISp / C-GLISp ask/tell optimiser with
//! bounds, settings, a resumable JSON state (the file `copaint pbo` reads and writes), and
//! `minimize` on synthetic preferences. Every Rust error is raised as `glis_rs.GlispError` (a
//! `ValueError`) with the Rust message.

use glis::{Answer, Bounds, Glisp, Preference, Settings};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyString};

type Out1<'py> = Bound<'py, PyArray1<f64>>;
use std::collections::HashMap;

pyo3::create_exception!(
    glis_rs,
    GlispError,
    PyValueError,
    "A rejection by glis (bad bounds or setting, misuse of ask/tell, a state file it cannot \
     read); the message is the Rust one."
);

/// Version of the state file `{"format_version", "names", "glis"}` that `copaint pbo` writes.
const STATE_FORMAT_VERSION: u64 = 1;

fn to_py(e: glis::GlispError) -> PyErr {
    GlispError::new_err(e.to_string())
}

fn error(msg: String) -> PyErr {
    GlispError::new_err(msg)
}

/// Settings over the defaults from keyword options (the field names of `glis::Settings`).
fn settings(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Settings> {
    let mut m = match serde_json::to_value(Settings::default()) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => return Err(error("settings do not serialise to a JSON object".into())),
    };
    if let Some(kwargs) = kwargs {
        let dumps = py.import("json")?.getattr("dumps")?;
        let strict = [("allow_nan", false)].into_py_dict(py)?;
        for (key, value) in kwargs.iter() {
            let key: String = key.extract()?;
            // each value on its own, so that a NaN or a value JSON cannot hold names its key
            let text: String = dumps
                .call((value,), Some(&strict))
                .and_then(|t| t.extract())
                .map_err(|e| error(format!("setting `{key}`: {e}")))?;
            let value: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| error(format!("setting `{key}`: {e}")))?;
            if !m.contains_key(&key) {
                let known: Vec<&str> = m.keys().map(String::as_str).collect();
                return Err(error(format!(
                    "unknown setting `{key}`; the settings are {}",
                    known.join(", ")
                )));
            }
            m.insert(key, value);
        }
    }
    serde_json::from_value(serde_json::Value::Object(m))
        .map_err(|e| error(format!("settings: {e}")))
}

fn to_python<'py, T: serde::Serialize + ?Sized>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| error(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `"better" | "same" | "worse"` (any case) or −1 / 0 / +1 (π(candidate, incumbent), the
/// reference glis package's convention: −1 means the candidate is better).
fn preference(pref: &Bound<'_, PyAny>) -> PyResult<Preference> {
    if pref.is_instance_of::<PyString>() {
        let s = pref.extract::<String>()?.to_ascii_lowercase();
        return match s.as_str() {
            "better" => Ok(Preference::Better),
            "same" => Ok(Preference::Same),
            "worse" => Ok(Preference::Worse),
            _ => Err(error(format!(
                "preference `{s}`: expected \"better\", \"same\" or \"worse\" (or -1, 0, 1)"
            ))),
        };
    }
    if pref.is_instance_of::<pyo3::types::PyBool>() {
        return Err(error(
            "preference must be \"better\", \"same\", \"worse\" or -1, 0, 1, not a bool".into(),
        ));
    }
    let v: f64 = pref.extract().map_err(|_| {
        error("preference must be \"better\", \"same\", \"worse\" or -1, 0, 1".into())
    })?;
    match v {
        -1.0 => Ok(Preference::Better),
        0.0 => Ok(Preference::Same),
        1.0 => Ok(Preference::Worse),
        _ => Err(error(format!(
            "preference {v}: expected -1 (candidate better), 0 (as good) or 1 (worse)"
        ))),
    }
}

/// GLISp / C-GLISp preference-based optimiser with an ask/tell interface.
///
/// `GLISp(bounds, names=None, **settings)`: `bounds` = `(lower, upper)` (two sequences of the
/// same length, as in the reference glis package); `names` the parameters' names (written to
/// the state file; default `x1, x2, …`); settings by their glis names: `budget` (N = 15
/// tested sets, N − 1 answers), `initial` (N̄, default 2n), `delta_e` (0.5), `seed` (0),
/// `epsilon`, `lambda`, `sigma`, `rbf`, `recalibrate`, `threads`, `pso`, `linear`, …;
/// `restart_from_dim` (default 4): from that many dimensions on the coordinate restart
/// (`glis::Restart::COORDINATES`) is used unless `restart` or `diversify` is given;
/// `restart_from_dim=None` keeps the paper's configuration in every dimension.
#[pyclass(name = "GLISp", module = "glis_rs")]
struct PyGlisp {
    opt: Glisp,
    names: Vec<String>,
}

impl PyGlisp {
    fn query(&mut self) -> PyResult<glis::Query> {
        self.opt.ask().map_err(to_py)
    }
}

#[pymethods]
impl PyGlisp {
    #[new]
    #[pyo3(signature = (bounds, names=None, **settings_given))]
    fn new(
        py: Python<'_>,
        bounds: (Vec<f64>, Vec<f64>),
        names: Option<Vec<String>>,
        settings_given: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let b = Bounds::new(bounds.0, bounds.1).map_err(to_py)?;
        let names = match names {
            Some(n) if n.len() != b.dim() || n.iter().any(String::is_empty) => {
                return Err(error(format!(
                    "names: {} names for {} bounds (none may be empty)",
                    n.len(),
                    b.dim()
                )))
            }
            Some(n) => n,
            None => (1..=b.dim()).map(|i| format!("x{i}")).collect(),
        };
        let opt = Glisp::new(b, settings(py, settings_given)?).map_err(to_py)?;
        Ok(Self { opt, names })
    }

    /// The next parameters to test (the candidate); compare them with `incumbent`. Asking
    /// again before `tell` returns the same candidate.
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.query()?;
        Ok(PyArray1::from_vec(py, q.candidate))
    }

    /// Answers the pending query: `pref` is "better" / "same" / "worse" (the candidate
    /// compared with the incumbent) or −1 / 0 / 1; `feasible=False` labels the candidate
    /// infeasible (it never becomes the best; C-GLISp steers away from it), `satisfactory`
    /// likewise. On error nothing changes.
    #[pyo3(signature = (pref, feasible=true, satisfactory=true))]
    fn tell(
        &mut self,
        pref: &Bound<'_, PyAny>,
        feasible: bool,
        satisfactory: bool,
    ) -> PyResult<()> {
        let answer = Answer {
            preference: preference(pref)?,
            feasible: Some(feasible),
            satisfactory: Some(satisfactory),
        };
        self.opt.tell(answer).map_err(to_py)
    }

    /// The reference glis package's start: asks the first query and returns
    /// `(xbest, x)` = (incumbent θ_1, candidate θ_2).
    fn initialize<'py>(&mut self, py: Python<'py>) -> PyResult<(Out1<'py>, Out1<'py>)> {
        let q = self.query()?;
        Ok((
            PyArray1::from_vec(py, q.incumbent),
            PyArray1::from_vec(py, q.candidate),
        ))
    }

    /// The reference glis package's step: `tell(pref, feasible, satisfactory)`, then returns
    /// the next candidate (`ask()`), or the best when the budget is used up.
    #[pyo3(signature = (pref, feasible=true, satisfactory=true))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        pref: &Bound<'_, PyAny>,
        feasible: bool,
        satisfactory: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.tell(pref, feasible, satisfactory)?;
        if self.opt.is_done() {
            return self
                .best(py)
                .ok_or_else(|| error("no sample after the last answer".into()));
        }
        self.ask(py)
    }

    /// Labels θ_1 (the first incumbent, never a candidate) infeasible, while the first query
    /// is pending (e.g. its run was stopped).
    fn mark_incumbent_infeasible(&mut self) -> PyResult<()> {
        self.opt.mark_incumbent_infeasible().map_err(to_py)
    }

    /// The incumbent θ* of the pending query (None when no query is pending).
    #[getter]
    fn incumbent<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        if !self.opt.is_pending() {
            return Ok(None);
        }
        let q = self.query()?;
        Ok(Some(PyArray1::from_vec(py, q.incumbent)))
    }

    /// Number of the pending (or next) candidate among the tested sets, 2..=N.
    #[getter]
    fn iteration(&self) -> usize {
        let n = self.opt.samples().len();
        if self.opt.is_pending() {
            n
        } else {
            // the first ask draws θ_1 and θ_2
            (n + 1).max(2)
        }
    }

    /// Where the pending candidate comes from: "initial" (Latin hypercube) or "active"
    /// (minimiser of the acquisition); None when no query is pending.
    #[getter]
    fn phase(&mut self) -> PyResult<Option<&'static str>> {
        if !self.opt.is_pending() {
            return Ok(None);
        }
        Ok(Some(match self.query()?.phase {
            glis::Phase::Initial => "initial",
            glis::Phase::Active => "active",
        }))
    }

    /// The recalibrations of ε so far: a list of dicts (as glis records them).
    #[getter]
    fn recalibrations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.opt.recalibrations())
    }

    /// θ*, the best tested parameters (None before the first ask).
    #[getter]
    fn best<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.opt.best().map(|b| PyArray1::from_slice(py, b))
    }

    /// θ*, as the reference package names it.
    #[getter]
    fn xbest<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.best(py)
    }

    /// Whether all N − 1 answers have been given.
    #[getter]
    fn is_done(&self) -> bool {
        self.opt.is_done()
    }

    /// Whether a query has been asked and not answered.
    #[getter]
    fn is_pending(&self) -> bool {
        self.opt.is_pending()
    }

    /// The parameters' names.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// The tested parameter sets, (k, n).
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.opt.samples().iter().map(|s| s.theta.clone()).collect();
        if rows.is_empty() {
            let n = self.opt.bounds().dim();
            return Ok(PyArray2::zeros(py, [0, n], false));
        }
        PyArray2::from_vec2(py, &rows).map_err(|e| error(e.to_string()))
    }

    /// The answered queries: a list of dicts (iteration, candidate, incumbent, preference,
    /// feasible, satisfactory, best after the answer).
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.opt.history())
    }

    /// The settings as a dict.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.opt.settings())
    }

    /// The RBF shape parameter ε now.
    #[getter]
    fn epsilon(&self) -> f64 {
        self.opt.epsilon()
    }

    /// The whole state as the JSON file `copaint pbo` reads and writes,
    /// `{"format_version": 1, "names": [...], "glis": <glis state>}`. Loading it with
    /// `from_json` after any ask or tell continues bit-identically.
    fn to_json(&self) -> PyResult<String> {
        let doc = serde_json::json!({
            "format_version": STATE_FORMAT_VERSION,
            "names": self.names,
            "glis": self.opt.state(),
        });
        let mut text = serde_json::to_string_pretty(&doc).map_err(|e| error(e.to_string()))?;
        text.push('\n');
        Ok(text)
    }

    /// Restores from `to_json`'s text (or a `copaint pbo` state file's content). A bare glis
    /// state (without `names`) is accepted too.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let doc: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            error(format!(
                "state JSON, line {}, column {}: {e}",
                e.line(),
                e.column()
            ))
        })?;
        let Some(inner) = doc.get("glis").cloned() else {
            let opt = Glisp::from_value(doc).map_err(to_py)?;
            let names = (1..=opt.bounds().dim()).map(|i| format!("x{i}")).collect();
            return Ok(Self { opt, names });
        };
        match doc.get("format_version").and_then(serde_json::Value::as_u64) {
            Some(STATE_FORMAT_VERSION) => {}
            Some(version) => {
                return Err(error(format!(
                    "field `format_version` is {version}, this build reads version {STATE_FORMAT_VERSION}"
                )))
            }
            None => {
                return Err(error(
                    "field `format_version` missing or not an integer".into(),
                ))
            }
        }
        let names: Vec<String> = doc
            .get("names")
            .cloned()
            .map(serde_json::from_value)
            .transpose()
            .map_err(|e| error(format!("field `names`: {e}")))?
            .ok_or_else(|| error("field `names` missing".into()))?;
        let opt = Glisp::from_value(inner).map_err(|e| error(format!("field `glis`: {e}")))?;
        if names.len() != opt.bounds().dim() {
            return Err(error(format!(
                "field `names` has {} entries for {} parameters",
                names.len(),
                opt.bounds().dim()
            )));
        }
        Ok(Self { opt, names })
    }

    /// Writes `to_json()` to `path`.
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        std::fs::write(&path, self.to_json()?)
            .map_err(|e| PyOSError::new_err(format!("cannot write {}: {e}", path.display())))
    }

    /// Reads a state file (`save`'s or `copaint pbo`'s).
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
        Self::from_json(&text).map_err(|e| error(format!("{}: {}", path.display(), e)))
    }

    /// Runs the rest of the budget on synthetic preferences from `f` (lower is better:
    /// "better" if f(candidate) < f(incumbent) − tol, "worse" if > f(incumbent) + tol, else
    /// "same"); `f` is called once per tested set. A non-finite f value labels that set
    /// infeasible. Returns `(xbest, f(xbest))`.
    #[pyo3(signature = (f, tol=1e-4))]
    fn minimize<'py>(
        &mut self,
        py: Python<'py>,
        f: &Bound<'py, PyAny>,
        tol: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let mut cache: HashMap<Vec<u64>, f64> = HashMap::new();
        let mut value = |x: &[f64]| -> PyResult<f64> {
            let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
            if let Some(v) = cache.get(&key) {
                return Ok(*v);
            }
            let v: f64 = f.call1((PyArray1::from_slice(py, x),))?.extract()?;
            cache.insert(key, v);
            Ok(v)
        };
        while !self.opt.is_done() {
            let q = self.query()?;
            let (fc, fi) = (value(&q.candidate)?, value(&q.incumbent)?);
            let feasible = fc.is_finite();
            if !fi.is_finite() && self.opt.answers().is_empty() {
                // θ_1, never a candidate, is labelled through its own call
                self.opt.mark_incumbent_infeasible().map_err(to_py)?;
            }
            let pref = match (feasible, fi.is_finite()) {
                (false, _) => Preference::Worse,
                // a feasible set after an infeasible incumbent is better (as `copaint` tells it)
                (true, false) => Preference::Better,
                (true, true) => Preference::from_values(fc, fi, tol),
            };
            self.opt
                .tell(Answer {
                    preference: pref,
                    feasible: Some(feasible),
                    satisfactory: None,
                })
                .map_err(to_py)?;
        }
        let best = self
            .opt
            .best()
            .map(<[f64]>::to_vec)
            .ok_or_else(|| error("no sample: the budget allows no query".into()))?;
        let fb = value(&best)?;
        Ok((PyArray1::from_vec(py, best), fb))
    }

    fn __repr__(&self) -> String {
        format!(
            "GLISp(names={:?}, budget={}, tested={}, answers={})",
            self.names,
            self.opt.settings().budget,
            self.opt.samples().len(),
            self.opt.answers().len()
        )
    }
}

/// `GLISp(bounds, **settings).minimize(f, tol)`: minimises `f` over the box on synthetic
/// preferences and returns `(xbest, f(xbest))`.
#[pyfunction]
#[pyo3(signature = (f, bounds, tol=1e-4, **settings_given))]
fn minimize<'py>(
    py: Python<'py>,
    f: &Bound<'py, PyAny>,
    bounds: (Vec<f64>, Vec<f64>),
    tol: f64,
    settings_given: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
    let mut opt = PyGlisp::new(py, bounds, None, settings_given)?;
    opt.minimize(py, f, tol)
}

/// Preference-based global optimisation (GLISp / C-GLISp) in Rust (the `glis` crate).
#[pymodule]
fn glis_rs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGlisp>()?;
    m.add_function(wrap_pyfunction!(minimize, m)?)?;
    m.add("GlispError", m.py().get_type::<GlispError>())?;
    m.add("STATE_FORMAT_VERSION", STATE_FORMAT_VERSION)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
