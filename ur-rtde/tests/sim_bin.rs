//! The `ur-rtde-sim` binary's command line: `--help` is a success, a bad argument a usage error.

use std::process::Command;

fn sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ur-rtde-sim"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn help_exits_zero_with_the_usage_on_stdout() {
    for flag in ["--help", "-h"] {
        let out = sim(&[flag]);
        assert_eq!(out.status.code(), Some(0), "{flag}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.starts_with("usage: ur-rtde-sim"), "{text}");
        assert!(out.stderr.is_empty());
    }
}

#[test]
fn bad_arguments_are_usage_errors() {
    for args in [
        &["--bogus"][..],
        &["--rtde-port", "70000"],
        &["--duration", "-1"],
        &["--host"],
    ] {
        let out = sim(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.contains("usage:"),
            "{err}"
        );
    }
}

#[test]
fn a_non_loopback_host_needs_allow_remote() {
    let out = sim(&["--host", "0.0.0.0", "--duration", "0.2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--allow-remote"));
    let out = sim(&[
        "--host",
        "0.0.0.0",
        "--allow-remote",
        "--rtde-port",
        "0",
        "--dashboard-port",
        "0",
        "--script-port",
        "0",
        "--duration",
        "0.2",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("RTDE 0.0.0.0:"));
}
