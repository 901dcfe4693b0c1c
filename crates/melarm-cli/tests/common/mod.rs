//! Helpers shared by the command-line tests.

/// Runs the built `melarm` binary: (exit code, stdout, stderr).
pub fn run_bin(a: &[&str]) -> (i32, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(a)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
