//! Integration tests: the binary's exit codes and messages.

use std::process::Command;

fn stiffact(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_stiffact"))
        .args(args)
        .output()
        .expect("the stiffact binary runs")
}

#[test]
fn unknown_subcommand_is_a_usage_error() {
    let out = stiffact(&["frobnicate"]);
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn design_on_a_missing_file_names_the_file_and_exits_2() {
    let out = stiffact(&["design", "no/such/file.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("no/such/file.toml"), "stderr: {err}");
}

#[test]
fn study_with_malformed_vary_is_a_clear_error() {
    let out = stiffact(&[
        "study",
        "geometries/prototype.toml",
        "--vary",
        "spring.arm_width_mm=1:2",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("FROM:TO:N"), "stderr: {err}");
}
