//! `melarm teleop` as a user meets it, through the binary: one time base,
//! one line number, every line of a file checked before the run, refusals
//! that keep the move under way, empty streams, late targets, and live
//! standard input with `--realtime`.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;
use common::{run_bin, run_bin_stdin};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("melarm-teleop-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// Runs `melarm teleop --targets FILE` on `text`, with `extra` flags.
fn teleop_file(name: &str, text: &str, extra: &[&str]) -> (i32, String, String, PathBuf) {
    let out = tmp(name);
    let file = out.with_extension("jsonl");
    std::fs::write(&file, text).unwrap();
    let mut a = vec![
        "teleop",
        "--targets",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    let (code, o, e) = run_bin(&a);
    let _ = std::fs::remove_file(&file);
    (code, o, e, out)
}

/// Runs `melarm teleop --targets -` with `text` on standard input.
fn teleop_stdin(name: &str, text: &str) -> (i32, String, String, PathBuf) {
    let out = tmp(name);
    let (code, o, e) = run_bin_stdin(
        &[
            "teleop",
            "--targets",
            "-",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        text.as_bytes(),
    );
    (code, o, e, out)
}

#[test]
fn a_bad_line_is_named_by_one_line_number_and_its_source() {
    // A NaN on line 2 of standard input: one line number, the stream
    // called by its name, NaN called NaN.
    let (code, _, err, out) = teleop_stdin(
        "nan",
        "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\n{\"t\": 1, \"position\": [0, NaN, -1.2]}\n",
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("standard input, line 2:"), "{err}");
    assert!(
        err.contains("NaN and infinities are not valid JSON"),
        "{err}"
    );
    assert_eq!(err.matches("line").count(), 1, "{err}");
    assert!(!err.contains(" of -"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
    // Bad JSON in a file: the file's name and the line, serde's own "line
    // 1 column ..." dropped for a column.
    let (code, _, err, out) = teleop_file(
        "json",
        "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\n\n{\"t\": 1, \"position\": [0, 0.4 -1.2]}\n",
        &["--quiet"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(".jsonl, line 3: column"), "{err}");
    assert_eq!(err.matches("line").count(), 1, "{err}");
    assert!(!out.exists(), "refused before anything is written");
}

#[test]
fn every_line_of_a_file_is_checked_before_the_run() {
    // A reflection on the last line: refused before the approach, named
    // a reflection (not "rotation = 0").
    let (code, _, err, out) = teleop_file(
        "reflection",
        "{\"t\": 0, \"position\": [0, 0.45, -1.2]}\n\
         {\"t\": 3, \"position\": [0, 0.45, -1.2], \"rotation\": [[1,0,0],[0,1,0],[0,0,-1]]}\n",
        &["--quiet"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("line 2:"), "{err}");
    assert!(err.contains("is a reflection, not a rotation"), "{err}");
    assert!(err.contains("value -1"), "{err}");
    assert!(!out.exists(), "refused before anything is written");
    // A target past the run's duration: refused up front, not a timeout
    // 600 s later.
    let (code, _, err, out) = teleop_file(
        "late",
        "{\"t\": 0, \"position\": [0, 0.45, -1.2]}\n{\"t\": 1000, \"position\": [0, 0.45, -1.25]}\n",
        &["--quiet"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("line 2:") && err.contains("past the end of the run"),
        "{err}"
    );
    assert!(!out.exists());
    // One that fits the duration but not what is left after the grip is
    // refused at the grip, with the grip's time.
    let (code, _, err, out) = teleop_file(
        "late-after-grip",
        "{\"t\": 0, \"position\": [0, 0.45, -1.2]}\n{\"t\": 29, \"position\": [0, 0.45, -1.25]}\n",
        &["--quiet", "--duration", "30"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("after the grip is past the end of the run"),
        "{err}"
    );
    assert!(!summary(&out)["success"].as_bool().unwrap());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_refused_target_keeps_the_move_under_way_and_prints_the_stream_time() {
    // A far target (0.08, 0.52) accepted at 0 s, then at 0.5 s, halfway
    // there, one out of reach. The master goes on to the first: it is the
    // goal the summary measures, and the box is placed there.
    let (code, out_text, err, out) = teleop_file(
        "refusal",
        "{\"t\": 0.0, \"position\": [0.08, 0.52, -1.20]}\n\
         {\"t\": 0.5, \"position\": [0.0, 1.50, -1.20]}\n\
         {\"t\": 4.0, \"position\": [0.08, 0.52, -1.25]}\n",
        &[],
    );
    let s = summary(&out);
    assert_eq!(code, 0, "{err}\n{s:#}");
    assert_eq!(s["goal"], serde_json::json!([0.08, 0.52, -1.25]));
    let events = s["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    // The stream's time base, in the summary and on stderr.
    let after = events[0]["after_grip"].as_f64().unwrap();
    assert!((after - 0.5).abs() < 0.05, "{after}");
    assert!(
        events[0]["t"].as_f64().unwrap() > after + 1.0,
        "absolute time too"
    );
    assert!(err.contains("t = 0.5"), "{err}");
    assert!(err.contains("s after the grip"), "{err}");
    assert!(err.contains("keeping to the last accepted target"), "{err}");
    assert!(
        out_text.contains("1 streamed target(s) refused"),
        "{out_text}"
    );
    // The master kept moving after the refusal: the commanded centre went
    // on past where it was at 0.5 s.
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let names: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    let col = |n: &str| names.iter().position(|c| *c == n).unwrap();
    let (t, tx) = (col("t"), col("target_x"));
    let grip = s["grip_time_s"].as_f64();
    let rows: Vec<Vec<f64>> = log
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let refusal = events[0]["t"].as_f64().unwrap();
    let x_at = |time: f64| {
        rows.iter()
            .find(|r| r[t] >= time)
            .map_or(f64::NAN, |r| r[tx])
    };
    assert!(
        x_at(refusal + 1.0) > x_at(refusal) + 0.01,
        "the move stopped at the refusal (grip {grip:?})"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_empty_stream_warns_and_measures_nothing_it_did_not_carry() {
    let (code, stdout, err, out) = teleop_file("empty", "\n\n", &[]);
    assert!(err.contains("holds no targets"), "{err}");
    assert!(
        stdout.contains("internal force") && stdout.contains("n/a"),
        "{stdout}"
    );
    assert!(!stdout.contains("peak 0.0 N"), "{stdout}");
    assert!(code == 0 || code == 1, "{code}: {err}");
    let _ = std::fs::remove_dir_all(&out);
    let (_, _, err, out) = teleop_stdin("empty-stdin", "");
    assert!(err.contains("held no targets"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn realtime_takes_a_target_when_it_arrives_with_the_pipe_left_open() {
    // One line sent, the pipe left open: with --realtime the master moves
    // to it while the stream stays open (without it, the run would wait
    // for the next line to learn its time).
    let out = tmp("realtime");
    let mut child = Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(["teleop", "--targets", "-", "--realtime", "--quiet", "--out"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    stdin
        .write_all(b"{\"t\": 0, \"position\": [0.0, 0.45, -1.20]}\n")
        .unwrap();
    stdin.flush().unwrap();
    // Wait (without a time limit on the simulation's speed: the deadline
    // only ends a hung test) until the log shows the master commanding the
    // lifted box, while the stream is still open.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(300);
    let lifted = loop {
        let lifted = std::fs::read_to_string(out.join("log.csv"))
            .ok()
            .and_then(|log| {
                let names: Vec<String> = log.lines().next()?.split(',').map(String::from).collect();
                let tz = names.iter().position(|c| c == "target_z")?;
                let z: Vec<f64> = log
                    .lines()
                    .skip(1)
                    .filter_map(|l| l.split(',').nth(tz)?.parse().ok())
                    .collect();
                Some(z.iter().any(|&z| (z - -1.20).abs() < 1e-3))
            })
            .unwrap_or(false);
        if lifted || std::time::Instant::now() > deadline {
            break lifted;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    assert!(lifted, "the target did not take effect with the pipe open");
    drop(stdin);
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{err}");
    assert_eq!(summary(&out)["goal"], serde_json::json!([0.0, 0.45, -1.2]));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_physics_rate_the_task_rates_do_not_divide_names_the_value_typed() {
    let (code, _, err) = run_bin(&["transfer", "--physics-hz", "500", "--quiet"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("invalid value 500 for --physics-hz"), "{err}");
    assert!(
        err.contains("multiple of the sensing rate (120 Hz)"),
        "{err}"
    );
    assert!(!err.contains("120 for"), "{err}");
}

#[test]
fn quiet_silences_the_summary_not_the_reason_of_a_failure() {
    let out = tmp("quiet-fail");
    let (code, stdout, err) = run_bin(&[
        "transfer",
        "--box-mass",
        "40",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(stdout.is_empty(), "{stdout}");
    let reason = summary(&out)["failure_reason"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(err.contains("melarm transfer: FAILED"), "{err}");
    assert!(err.contains(&reason), "{err} / {reason}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_missing_campaign_spec_cannot_be_read() {
    let (code, _, err) = run_bin(&["campaign", "/nonexistent/spec.toml", "--out", "/tmp/x"]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("cannot read /nonexistent/spec.toml"), "{err}");
}

#[test]
fn printed_numbers_carry_no_minus_on_zero() {
    for a in [
        &["torques", "0,0,0,0,0,0,0"][..],
        &["torques", "0,0,0,0,0,0,0", "--force", "0,0,-10"],
        &["torques", "0,0,0,1.5,0,0,0", "--arm", "left"],
        &["fk", "0,0,0,0,0,0,0"],
        &["fk", "0,0,0,1.5,0,0,0", "--arm", "left"],
    ] {
        let (code, out, err) = run_bin(a);
        assert_eq!(code, 0, "{a:?}: {err}");
        assert!(!out.contains("-0.000"), "{a:?}:\n{out}");
    }
}
