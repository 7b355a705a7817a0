//! `copaint pbo`: a whole init/ask/tell loop through the binary, and the error cases that
//! must leave the state file byte-identical.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn copaint(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_copaint"))
        .args(args)
        .output()
        .expect("running copaint")
}

fn ok_json(args: &[&str]) -> Value {
    let out = copaint(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn fails(args: &[&str]) -> String {
    let out = copaint(args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs `copaint` once the lock this test process held is gone from every copy of it. A child
/// that another test forks while this process holds a lock inherits the descriptor until it
/// execs (flock locks belong to the open file), so for a moment after `drop` the binary can
/// still find the lock held "by process" this one: run again, a bounded number of times, while
/// that is the only reason it failed. Any other failure is returned at once.
fn unlocked(args: &[&str]) -> Output {
    let ours = format!("in use by process {}", std::process::id());
    for _ in 0..1000 {
        let out = copaint(args);
        if !String::from_utf8_lossy(&out.stderr).contains(&ours) {
            return out;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    panic!("{args:?}: the lock stayed held by copies of this process's descriptor for 1000 tries");
}

fn init(path: &Path, budget: &str) {
    let p = path.to_str().unwrap();
    let out = copaint(&[
        "pbo",
        "init",
        "--state",
        p,
        "--budget",
        budget,
        "--initial",
        "4",
        "--seed",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn f(t: &[f64]) -> f64 {
    ((t[0] - 0.05) / 0.08).powi(2) + ((t[1] - 0.6) / 0.4).powi(2) + ((t[2] - 1.1) / 0.5).powi(2)
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn whole_loop_with_paper_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let p = path.to_str().unwrap();
    init(&path, "8");
    let st = ok_json(&["pbo", "status", "--state", p, "--json"]);
    assert_eq!(st["names"], serde_json::json!(["tau", "ks", "km"]));
    assert_eq!(
        st["bounds"],
        serde_json::json!([[0.02, 0.1], [0.3, 0.7], [1.0, 1.5]])
    );
    assert_eq!(st["budget"], 8);
    assert_eq!(st["delta"], 0.5);
    let (lo, hi) = ([0.02, 0.3, 1.0], [0.1, 0.7, 1.5]);
    let mut best_f = f64::INFINITY;
    for k in 2..=8 {
        let q = ok_json(&["pbo", "ask", "--state", p, "--json"]);
        assert_eq!(q["iteration"], k);
        assert_eq!(q["done"], false);
        assert_eq!(q["phase"], if k <= 4 { "initial" } else { "active" });
        let cand = floats(&q["candidate"]);
        let inc = floats(&q["incumbent"]);
        assert!(cand
            .iter()
            .zip(lo.iter().zip(&hi))
            .all(|(c, (l, h))| c >= l && c <= h));
        // A second ask repeats the same query.
        assert_eq!(ok_json(&["pbo", "ask", "--state", p, "--json"]), q);
        let answer = if f(&cand) < f(&inc) - 1e-4 {
            "better"
        } else {
            "worse"
        };
        best_f = best_f.min(f(&inc)).min(if answer == "better" {
            f(&cand)
        } else {
            f64::INFINITY
        });
        let out = copaint(&["pbo", "tell", "--state", p, answer]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let b = ok_json(&["pbo", "best", "--state", p, "--json"]);
    assert_eq!(b["answers"], 7);
    assert_eq!(b["names"], serde_json::json!(["tau", "ks", "km"]));
    assert!((f(&floats(&b["best"])) - best_f).abs() < 1e-12);
    let done = ok_json(&["pbo", "ask", "--state", p, "--json"]);
    assert_eq!(done["done"], true);
    assert_eq!(done["incumbent"], Value::Null);
    // tell after the budget: error, nothing written.
    let before = std::fs::read(&path).unwrap();
    let err = fails(&["pbo", "tell", "--state", p, "better"]);
    assert!(err.contains("budget"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let st = ok_json(&["pbo", "status", "--state", p, "--json"]);
    assert_eq!(st["done"], true);
    assert_eq!(st["history"].as_array().unwrap().len(), 7);
}

#[test]
fn infeasible_answer_never_becomes_best() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let p = path.to_str().unwrap();
    init(&path, "6");
    let q = ok_json(&["pbo", "ask", "--state", p, "--json"]);
    let out = copaint(&["pbo", "tell", "--state", p, "better", "--infeasible"]);
    assert!(out.status.success());
    let b = ok_json(&["pbo", "best", "--state", p, "--json"]);
    assert_eq!(b["best"], q["incumbent"]);
    let st = ok_json(&["pbo", "status", "--state", p, "--json"]);
    assert_eq!(st["history"][0]["feasible"], false);
}

#[test]
fn errors_leave_the_state_file_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let p = path.to_str().unwrap();
    // Unknown state file: error, nothing created.
    let err = fails(&["pbo", "tell", "--state", p, "better"]);
    assert!(err.contains("no such state file"), "{err}");
    assert!(!path.exists());
    init(&path, "6");
    // Tell without a pending ask.
    let fresh = std::fs::read(&path).unwrap();
    let err = fails(&["pbo", "tell", "--state", p, "worse"]);
    assert!(err.contains("ask first"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), fresh);
    // init never overwrites.
    let err = fails(&["pbo", "init", "--state", p]);
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), fresh);
    ok_json(&["pbo", "ask", "--state", p, "--json"]);
    let good = std::fs::read(&path).unwrap();
    let text = String::from_utf8(good.clone()).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated",
            good[..good.len() / 2].to_vec(),
            "corrupted or truncated",
        ),
        (
            "corrupted",
            b"{\"format_version\": 1, \"names\": [}".to_vec(),
            "corrupted or truncated",
        ),
        (
            "other version",
            text.replacen("\"format_version\": 1", "\"format_version\": 7", 1)
                .into_bytes(),
            "format_version",
        ),
        (
            "other glis version",
            {
                let mut v: Value = serde_json::from_str(&text).unwrap();
                v["glis"]["format_version"] = 9.into();
                serde_json::to_vec(&v).unwrap()
            },
            "format_version 9",
        ),
    ];
    for (what, bytes, expect) in cases {
        std::fs::write(&path, &bytes).unwrap();
        let err = fails(&["pbo", "tell", "--state", p, "better"]);
        assert!(
            err.contains(expect) && err.contains("s.json"),
            "{what}: {err}"
        );
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "{what}: file changed");
    }
    // The good state still works.
    std::fs::write(&path, &good).unwrap();
    let out = copaint(&["pbo", "tell", "--state", p, "same"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn init_rejects_bad_bounds_and_names() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let p = path.to_str().unwrap();
    let err = fails(&["pbo", "init", "--state", p, "--bounds", "1:0"]);
    assert!(err.contains("coordinate 0"), "{err}");
    let err = fails(&[
        "pbo", "init", "--state", p, "--bounds", "0:1,x:2", "--names", "a,b",
    ]);
    assert!(err.contains("item 2"), "{err}");
    let err = fails(&["pbo", "init", "--state", p, "--names", "a,b"]);
    assert!(err.contains("--names"), "{err}");
    assert!(!path.exists());
    let out = copaint(&[
        "pbo", "init", "--state", p, "--bounds", "-1:1,0:2", "--names", "a,b",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A second writer while the state file is locked gets "in use by process N" and changes
/// nothing; `tell --iteration K` refuses an answer meant for another query; what `ask`
/// prints is what `--theta` accepts.
#[test]
fn concurrent_and_misdirected_answers_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let p = path.to_str().unwrap();
    init(&path, "6");
    let q = ok_json(&["pbo", "ask", "--state", p, "--json"]);
    let k = q["iteration"].as_u64().unwrap();
    let before = std::fs::read(&path).unwrap();
    let held = copaint::files::Lock::acquire(&path).unwrap();
    let err = fails(&["pbo", "tell", "--state", p, "better"]);
    assert!(
        err.contains(&format!("in use by process {}", std::process::id())),
        "{err}"
    );
    drop(held);
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let other = (k + 1).to_string();
    let out = unlocked(&["pbo", "tell", "--state", p, "--iteration", &other, "better"]);
    assert!(!out.status.success(), "a misdirected answer should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("the pending query is iteration {k}")),
        "{err}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let out = unlocked(&[
        "pbo",
        "tell",
        "--state",
        p,
        "--iteration",
        &k.to_string(),
        "better",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The text of `ask` carries θ as `--theta` takes it.
    let out = copaint(&["pbo", "ask", "--state", p]);
    let text = String::from_utf8_lossy(&out.stdout);
    let theta = text
        .split("test   ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap();
    let th = copaint::theta::parse(theta).unwrap();
    let q = ok_json(&["pbo", "ask", "--state", p, "--json"]);
    assert_eq!(
        copaint::theta::to_array(th).to_vec(),
        floats(&q["candidate"])
    );
}

/// Runs `pbo init` with `extra` and returns its stdout, the state's glis settings and what
/// `pbo status` (text and JSON) says of the restart.
fn init_restart(dir: &Path, name: &str, extra: &[&str]) -> (String, Value, String, Value) {
    let path = dir.join(name);
    let p = path.to_str().unwrap();
    let out = copaint(&[&["pbo", "init", "--state", p][..], extra].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let state: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let text = copaint(&["pbo", "status", "--state", p]);
    let st = ok_json(&["pbo", "status", "--state", p, "--json"]);
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        state["glis"]["settings"].clone(),
        String::from_utf8_lossy(&text.stdout).into_owned(),
        st["restart"].clone(),
    )
}

/// From 4 bounds on glis restarts along the coordinate lines by default, and init and status
/// say so; `--restart-from-dim off` keeps the paper's configuration; 3-D is unchanged.
#[test]
fn init_and_status_report_the_restart_rule() {
    let dir = tempfile::tempdir().unwrap();
    let four = ["--bounds", "0:1,0:1,0:1,0:1", "--names", "a,b,c,d"];
    let coord = "coordinate restart (from 4 dimensions)";
    let (out, settings, text, json) = init_restart(dir.path(), "4d.json", &four);
    assert!(out.contains(coord), "{out}");
    assert!(text.contains(&format!("restart: {coord}")), "{text}");
    assert_eq!(json["rule"], "coordinates");
    assert_eq!(json["from_dim"], 4);
    assert_eq!(json["description"], coord);
    assert_eq!(settings["restart_from_dim"], 4);

    let off = [&four[..], &["--restart-from-dim", "off"]].concat();
    let (out, settings, text, json) = init_restart(dir.path(), "off.json", &off);
    for s in [&out, &text] {
        assert!(
            s.contains("restart: none (the paper's configuration"),
            "{s}"
        );
    }
    assert_eq!(json["rule"], "none");
    assert!(json["from_dim"].is_null());
    assert!(settings.get("restart_from_dim").is_none(), "{settings}");

    let (out, settings, text, json) = init_restart(dir.path(), "3d.json", &[]);
    for s in [&out, &text] {
        assert!(
            s.contains("restart: none (the paper's configuration"),
            "{s}"
        );
    }
    assert_eq!(json["rule"], "none");
    assert_eq!(json["from_dim"], 4);
    assert_eq!(settings["restart_from_dim"], 4);

    let (out, _, _, json) = init_restart(dir.path(), "3d2.json", &["--restart-from-dim", "2"]);
    assert!(
        out.contains("coordinate restart (from 2 dimensions)"),
        "{out}"
    );
    assert_eq!(json["rule"], "coordinates");
}

/// `--restart-from-dim 0` (glis's `restart_from_dim: Some(0)`) is refused by name, before a
/// state file exists.
#[test]
fn init_refuses_restart_from_dim_zero() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("zero.json");
    for bad in ["0", "x"] {
        let err = fails(&[
            "pbo",
            "init",
            "--state",
            path.to_str().unwrap(),
            "--restart-from-dim",
            bad,
        ]);
        assert!(err.contains("--restart-from-dim"), "{err}");
        assert!(err.contains("≥ 1 or `off`"), "{err}");
    }
    assert!(!path.exists());
}
