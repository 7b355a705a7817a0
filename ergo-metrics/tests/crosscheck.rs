//! Our numbers against independent implementations: the `ckmeans` PyPI package (partitions),
//! scikit-learn (k-means inertia) and numpy (λ_x, λ_z, ξ from the paper's formulas), written
//! once into `fixtures/crosscheck.json` by `fixtures/make_fixture.py`. Equal to 1e-12 relative.

use ergo_metrics::{
    ckmeans, question_trends, two_means, Answer, HandSample, Report, Settings, StudyReport, Subject,
};
use serde_json::Value;

const FIXTURE: &str = include_str!("fixtures/crosscheck.json");

fn fixture() -> Value {
    serde_json::from_str(FIXTURE).unwrap()
}

#[track_caller]
fn close(ours: f64, expected: &Value, what: &str) {
    let e = expected
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {expected}"));
    let tol = 1e-12 * ours.abs().max(e.abs()).max(1e-300);
    assert!(
        (ours - e).abs() <= tol,
        "{what}: ours {ours:e}, expected {e:e}, rel {:e}",
        (ours - e).abs() / e.abs()
    );
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn partitions_match_the_ckmeans_package_and_sklearn() {
    let f = fixture();
    for case in f["kmeans"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let x = floats(&case["values"]);
        for k in [2usize, 3, 4] {
            let want = case["ckmeans"][k.to_string()].as_array().unwrap();
            let got = ckmeans(&x, k).unwrap();
            assert_eq!(got.clusters.len(), want.len(), "{name} k={k}");
            for (c, w) in got.clusters.iter().zip(want) {
                let what = format!("{name} k={k}");
                assert_eq!(c.size as u64, w["size"].as_u64().unwrap(), "{what} size");
                close(c.mean, &w["mean"], &format!("{what} mean"));
                close(c.wcss, &w["wcss"], &format!("{what} wcss"));
                close(c.std(0).unwrap(), &w["std"], &format!("{what} std"));
                close(c.min, &w["min"], &format!("{what} min"));
                close(c.max, &w["max"], &format!("{what} max"));
            }
            if k == 2 {
                let exact = two_means(&x).unwrap();
                assert_eq!(exact, got, "{name}: two_means differs from ckmeans(2)");
                // scikit-learn found the same optimum on these data sets.
                close(
                    exact.wcss,
                    &case["sklearn_k2"]["inertia"],
                    &format!("{name} sklearn"),
                );
                let mut sizes: Vec<u64> = exact.clusters.iter().map(|c| c.size as u64).collect();
                sizes.sort_unstable();
                let want: Vec<u64> = case["sklearn_k2"]["sizes"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap())
                    .collect();
                assert_eq!(sizes, want, "{name} sklearn sizes");
            }
        }
    }
}

fn samples(v: &Value) -> Vec<HandSample> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let r = floats(r);
            HandSample::new(r[0], [r[1], r[2], r[3]])
        })
        .collect()
}

fn subject(p: &Value) -> Subject {
    Subject::new(p["height_m"].as_f64().unwrap())
        .with_base_height(p["base_height_m"].as_f64().unwrap())
}

#[test]
fn reports_match_numpy_with_both_ddofs() {
    let f = fixture();
    for p in f["participants"].as_array().unwrap() {
        let id = p["id"].as_str().unwrap();
        let (s, o) = (samples(&p["static"]), samples(&p["optimized"]));
        for e in p["expected"].as_array().unwrap() {
            let ddof = e["ddof"].as_u64().unwrap() as u32;
            let r = Report::compute(&s, &o, &subject(p), &Settings { ddof }).unwrap();
            let w = |k: &str| format!("{id} ddof={ddof} {k}");
            assert_eq!(r.ddof, ddof);
            close(r.lambda_x, &e["lambda_x"], &w("lambda_x"));
            close(r.lambda_z, &e["lambda_z"], &w("lambda_z"));
            close(r.x_static.std, &e["x_static_std"], &w("x_static_std"));
            for (ours, key) in [
                (r.xi.static_, "xi_static"),
                (r.xi.optimized, "xi_optimized"),
            ] {
                close(ours.mean, &e[key]["mean"], &w(key));
                close(ours.std, &e[key]["std"], &w(key));
                close(ours.max, &e[key]["max"], &w(key));
                close(
                    ours.frac_at_or_above_1,
                    &e[key]["frac_at_or_above_1"],
                    &w(key),
                );
            }
            for (c, ec) in r.clusters.iter().zip(e["clusters"].as_array().unwrap()) {
                assert_eq!(c.size as u64, ec["size"].as_u64().unwrap(), "{}", w("size"));
                close(c.mean, &ec["mean"], &w("cluster mean"));
                close(c.std, &ec["std"], &w("cluster std"));
                close(c.wcss, &ec["wcss"], &w("cluster wcss"));
            }
            let lx = e["lambda_x"].as_f64().unwrap();
            let lz = e["lambda_z"].as_f64().unwrap();
            let above = e["xi_optimized"]["frac_at_or_above_1"].as_f64().unwrap();
            assert_eq!(r.lateral_improved, lx > 0.0);
            assert_eq!(r.overhead_improved, lz > 0.0 && above == 0.0);
        }
    }
}

#[test]
fn study_batch_equals_the_per_participant_reports() {
    let f = fixture();
    let people: Vec<ergo_metrics::Participant> = f["participants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| ergo_metrics::Participant {
            id: p["id"].as_str().unwrap().into(),
            subject: subject(p),
            static_samples: samples(&p["static"]),
            optimized_samples: samples(&p["optimized"]),
        })
        .collect();
    let study = StudyReport::compute(&people, &Settings::default()).unwrap();
    for (pr, p) in study
        .participants
        .iter()
        .zip(f["participants"].as_array().unwrap())
    {
        close(
            pr.report.lambda_x,
            &p["expected"][0]["lambda_x"],
            "study lambda_x",
        );
        close(
            pr.report.lambda_z,
            &p["expected"][0]["lambda_z"],
            "study lambda_z",
        );
    }
    // P2 has its optimised hand above the shoulder at times, P5 too.
    assert_eq!(study.summary.above_shoulder_optimized, 2);
    let json = serde_json::to_value(&study).unwrap();
    assert!(json["participants"][0]["xi"]["static"]["frac_at_or_above_1"].is_number());
    assert_eq!(json["participants"][0]["id"], "P1");
    let back: StudyReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, study);
}

#[test]
fn questionnaire_matches_numpy() {
    let f = fixture();
    let q = &f["questionnaire"];
    let answers: Vec<Answer> = serde_json::from_value(q["answers"].clone()).unwrap();
    let t = question_trends(
        &answers,
        q["questions"].as_u64().unwrap() as usize,
        q["iterations"].as_u64().unwrap() as usize,
    )
    .unwrap();
    assert_eq!(t.participants.len(), 6);
    for (qi, row) in q["trends"].as_array().unwrap().iter().enumerate() {
        for (k, e) in row.as_array().unwrap().iter().enumerate() {
            let p = t.points[qi][k];
            assert_eq!(p.answered as u64, e["answered"].as_u64().unwrap());
            assert_eq!(p.answered + p.missing, 6);
            match p.mean {
                Some(m) => close(m, &e["mean"], "mean"),
                None => assert!(e["mean"].is_null()),
            }
            match p.sem {
                Some(s) => close(s, &e["sem"], "sem"),
                None => assert!(e["sem"].is_null()),
            }
        }
    }
}
