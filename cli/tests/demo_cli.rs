//! `copaint demo` end to end with a small budget: the report files and their shape.

use std::process::Command;

#[test]
fn demo_with_a_small_budget_writes_the_report_and_pictures() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let res = Command::new(env!("CARGO_BIN_EXE_copaint"))
        .args([
            "demo",
            "--participants",
            "2",
            "--budget",
            "7",
            "--seed",
            "4",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(
        res.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&res.stderr)
    );
    assert!(
        stdout.contains("| P1 |") && stdout.contains("| P2 |"),
        "{stdout}"
    );

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let parts = report["participants"].as_array().unwrap();
    assert_eq!(parts.len(), 2);
    for p in parts {
        assert!(p["id"].is_string() && p["height_m"].as_f64().unwrap() > 1.0);
        let its = p["iterations"].as_array().unwrap();
        assert_eq!(its.len(), 7, "one entry per tested parameter set");
        assert!(
            its[0]["answer"].is_null(),
            "the first set has no answer of its own"
        );
        for it in &its[1..] {
            let a = it["answer"].as_str().unwrap();
            assert!(["better", "same", "worse"].contains(&a), "{a}");
        }
        for it in its {
            let th = it["theta"].as_array().unwrap();
            let lo = [0.02, 0.3, 1.0];
            let hi = [0.1, 0.7, 1.5];
            for (k, v) in th.iter().enumerate() {
                let v = v.as_f64().unwrap();
                assert!(
                    v >= lo[k] - 1e-12 && v <= hi[k] + 1e-12,
                    "θ outside the paper's box: {th:?}"
                );
            }
            assert!(it["feasible"].is_boolean());
            let f = it["painted_fraction"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&f));
        }
        assert_eq!(p["theta_star"].as_array().unwrap().len(), 3);
        assert!(p["lambda_x"].as_f64().unwrap() <= 1.0);
        assert!(p["lambda_z"].as_f64().unwrap() <= 1.0);
        for t in ["static", "optimized"] {
            let s = &p["xi"][t];
            assert!(
                s["mean"].as_f64().unwrap() > 0.0 && s["std"].as_f64().unwrap() > 0.0,
                "{s}"
            );
            assert!(s["max"].as_f64().unwrap() >= s["mean"].as_f64().unwrap());
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("## P1") && md.contains("## P2") && md.contains("λ_x"),
        "{md}"
    );
    for pic in [
        "PBO_iterations",
        "lateral_ergonomics",
        "Gaussians_z",
        "robot_trajectory",
    ] {
        for ext in ["svg", "png"] {
            let f = out.join(format!("{pic}.{ext}"));
            assert!(
                std::fs::metadata(&f)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                f.display()
            );
        }
    }
}

#[test]
fn demo_rejects_bad_arguments() {
    let res = Command::new(env!("CARGO_BIN_EXE_copaint"))
        .args(["demo", "--participants", "0"])
        .output()
        .unwrap();
    assert!(!res.status.success());
    assert!(String::from_utf8_lossy(&res.stderr).contains("--participants"));
}
