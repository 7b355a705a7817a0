//! The command line's edges: every duration flag has a range, a closed pipe ends quietly,
//! outputs are checked before a robot moves, metrics that are not numbers are errors, and
//! the exit codes tell usage (2), input (3) and run-time (4) failures apart.

use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_copaint");

fn copaint(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn huge_nan_and_infinite_durations_are_range_errors_not_panics() {
    for (args, flag) in [
        (vec!["sim", "--duration", "1e300"], "--duration"),
        (vec!["sim", "--duration", "NaN"], "--duration"),
        (
            vec![
                "robot",
                "status",
                "--host",
                "127.0.0.1",
                "--timeout",
                "1e300",
            ],
            "--timeout",
        ),
        (
            vec!["robot", "status", "--host", "127.0.0.1", "--timeout", "inf"],
            "--timeout",
        ),
    ] {
        let o = copaint(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{args:?}: {e}");
        assert!(e.contains(flag) && e.contains("must be in"), "{e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}

/// `copaint … | head`: the reader is gone before copaint writes; it ends with 0, silently.
#[test]
fn a_closed_pipe_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("s.json");
    assert!(
        copaint(&["pbo", "init", "--state", state.to_str().unwrap()])
            .status
            .success()
    );
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(BIN)
        .args(["pbo", "status", "--state", state.to_str().unwrap()])
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
}

/// An output that cannot be written is refused before the simulator starts: nothing ran.
#[test]
fn robot_run_checks_its_outputs_before_the_robot_moves() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let demo = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/c_shape_demo.csv");
    let o = Command::new(BIN)
        .args(["dmp", "learn", "--basis", "20", "--demo"])
        .arg(&demo)
        .arg("-o")
        .arg(&model)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let missing = dir.path().join("no/such/folder/traj.csv");
    for flag in ["-o", "--hand-out"] {
        let o = Command::new(BIN)
            .args(["robot", "run", "--sim", "--lockstep", "--model"])
            .arg(&model)
            .args(["--theta", "0.1,0.5,1.2", "--hand", "csv:", flag])
            .arg(&missing)
            .output()
            .unwrap();
        // (`csv:` without a file is a usage error of its own: exit 2.)
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let hand = demo.to_str().unwrap();
        let o = Command::new(BIN)
            .args(["robot", "run", "--sim", "--lockstep", "--model"])
            .arg(&model)
            .args([
                "--theta",
                "0.1,0.5,1.2",
                "--hand",
                &format!("csv:{hand}"),
                flag,
            ])
            .arg(&missing)
            .output()
            .unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{e}");
        assert!(e.contains("does not exist"), "{e}");
        assert!(
            !e.contains("moving to the start pose"),
            "the robot moved: {e}"
        );
        assert!(o.stdout.is_empty(), "a run happened");
    }
}

/// Hand positions so large that σ overflows give an error, not `lambda_x = NaN %`.
#[test]
fn metrics_that_are_not_numbers_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("t,x,y,z\n");
    for k in 0..40 {
        let x = if k % 2 == 0 { 1e200 } else { -1e200 };
        text.push_str(&format!("{k},{x},0,{}\n", 1.0 + 0.01 * k as f64));
    }
    let s = dir.path().join("static.csv");
    std::fs::write(&s, &text).unwrap();
    let o = copaint(&[
        "metrics",
        "--static",
        s.to_str().unwrap(),
        "--optimized",
        s.to_str().unwrap(),
        "--height",
        "1.8",
    ]);
    let e = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{e}\n{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(e.contains("not finite") && e.contains("static.csv"), "{e}");
}

/// An error is printed once (no cause repeated), and `RUST_LOG` shows what a run does.
#[test]
fn errors_are_printed_once_and_tracing_is_opt_in() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.json");
    let o = copaint(&[
        "dmp",
        "check",
        "--model",
        missing.to_str().unwrap(),
        "--theta",
        "0.1,0.5,1.2",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    let model = dir.path().join("m.json");
    let demo = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/c_shape_demo.csv");
    assert!(Command::new(BIN)
        .args(["dmp", "learn", "--basis", "20", "--demo"])
        .arg(&demo)
        .arg("-o")
        .arg(&model)
        .status()
        .unwrap()
        .success());
    let run = |log: Option<&str>| {
        let mut c = Command::new(BIN);
        c.args(["robot", "run", "--sim", "--lockstep", "--model"])
            .arg(&model)
            .args(["--theta", "0.1,0.5,1.2", "--hand", "virtual"]);
        c.env_remove("RUST_LOG");
        if let Some(l) = log {
            c.env("RUST_LOG", l);
        }
        c.output().unwrap()
    };
    let quiet = run(None);
    assert!(quiet.status.success(), "{}", stderr(&quiet));
    assert!(!stderr(&quiet).contains("control program uploaded"));
    let logged = run(Some("copaint=info"));
    let e = stderr(&logged);
    assert!(
        e.contains("control program uploaded") && e.contains("run done"),
        "{e}"
    );
}
