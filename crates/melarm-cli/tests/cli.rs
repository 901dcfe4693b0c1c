//! The command line: exit codes, refusal before simulating, a failed
//! transfer that keeps its log, and the quick core queries.
use std::path::PathBuf;
use std::process::Command;

use melarm_cli::cli_main;
use melarm_core::{Arm, Joints, Side, Vec3};

mod common;
use common::{run_bin, run_bin_stdin};

fn args(v: &[&str]) -> Vec<String> {
    std::iter::once("melarm")
        .chain(v.iter().copied())
        .map(String::from)
        .collect()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("melarm-sim-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn unreachable_goal_is_refused_with_exit_2_before_simulating() {
    let out = tmp("refuse");
    let o = out.to_str().unwrap();
    // Too far forward for the arms.
    assert_eq!(
        cli_main(args(&[
            "transfer",
            "--goal",
            "0,1.2,-1.25",
            "--out",
            o,
            "--quiet"
        ])),
        2
    );
    // Below the table.
    assert_eq!(
        cli_main(args(&[
            "transfer",
            "--goal",
            "0,0.6,-1.5",
            "--out",
            o,
            "--quiet"
        ])),
        2
    );
    // Invalid values and bad usage.
    assert_eq!(
        cli_main(args(&[
            "transfer",
            "--box-mass",
            "-1",
            "--out",
            o,
            "--quiet"
        ])),
        2
    );
    assert_eq!(cli_main(args(&["transfer", "--goal", "1,2", "--quiet"])), 2);
    assert_eq!(
        cli_main(args(&["transfer", "--slave", "telepathy", "--quiet"])),
        2
    );
    // Nothing was simulated and nothing was written (regression: a refused
    // goal used to leave a header-only log.csv behind).
    assert!(!out.join("summary.json").exists());
    assert!(!out.join("log.csv").exists());
}

#[test]
fn a_refused_calibration_error_writes_no_file() {
    // 5 cm of calibration error (seed 0: 4.5 cm along the box's x axis)
    // would carry the slave's search past the face: refused before
    // simulating, exit 2, nothing written.
    let out = tmp("refuse-calibration");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
            .args(["transfer", "--out", out.to_str().unwrap(), "--quiet"])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&["--calibration-error", "0.05"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("search cannot find the box face"), "{err}");
    assert!(!out.join("log.csv").exists());
    assert!(!out.join("summary.json").exists());
    assert!(!out.exists());
    // The planning margin is checked too, in degrees.
    for bad in ["-1", "45", "nan"] {
        let o = run(&["--plan-margin", bad]);
        assert_eq!(o.status.code(), Some(2), "--plan-margin {bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--plan-margin"), "{err}");
    }
    assert!(!out.exists());
}

#[test]
fn unreachable_goal_is_an_error_of_the_library_too() {
    // Beyond reach: refused as such, before the path is walked.
    let cfg = melarm_sim::TransferConfig {
        goal: [0.0, 1.2, -1.25],
        ..Default::default()
    };
    let e = melarm_sim::simulate_transfer(&cfg).unwrap_err();
    assert!(
        matches!(e, melarm_sim::SimError::GoalOutOfReach { arm: "right", .. }),
        "{e}"
    );
    assert_eq!(melarm_cli::sim_exit_code(&e), 2);
    // Within reach, but a joint limit binds on the way (lifted 15 cm and
    // drawn in, the wrist comes too close to the shoulder for joint 4).
    let cfg = melarm_sim::TransferConfig {
        goal: [0.0, 0.3, -1.1],
        ..Default::default()
    };
    let e = melarm_sim::simulate_transfer(&cfg).unwrap_err();
    assert!(
        matches!(
            e,
            melarm_sim::SimError::GoalUnreachable {
                cause: melarm_core::Error::JointLimit { .. },
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(melarm_cli::sim_exit_code(&e), 2);
}

#[test]
fn failed_transfer_stops_safely_keeps_its_log_and_exits_1() {
    let out = tmp("fail");
    let o = out.to_str().unwrap();
    // A 2 cm calibration error with no correction squeezes the box until
    // the slave's wrist actuator saturates, in the middle of the transfer.
    let code = cli_main(args(&[
        "transfer",
        "--slave",
        "open-loop",
        "--calibration-error",
        "0.02",
        "--duration",
        "7",
        "--out",
        o,
        "--quiet",
    ]));
    assert_eq!(code, 1);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["success"], false);
    assert_eq!(summary["failure"]["kind"], "torque_saturation");
    assert!(
        summary["failure_reason"]
            .as_str()
            .unwrap()
            .contains("torque saturation")
    );
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let mut lines = log.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,phase,q_right_1"));
    let names: Vec<&str> = header.split(',').collect();
    let n_cols = names.len();
    let mut rows = 0;
    for l in lines {
        let vals: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(vals.len(), n_cols);
        // Only the slave's force estimate (and its condition) may be NaN:
        // while nothing is held or the estimate is ill-conditioned.
        for (n, v) in names.iter().zip(&vals) {
            assert!(
                v.is_finite() || n.starts_with("force_"),
                "NaN in column {n}"
            );
        }
        rows += 1;
    }
    assert_eq!(rows as u64, summary["log_rows"].as_u64().unwrap());
    // It ran into the transfer phase (2) and stopped there.
    assert_eq!(summary["phase_reached"], "transfer");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn core_queries_answer() {
    assert_eq!(cli_main(args(&["fk", "0,0,0,0,0,0,0", "--json"])), 0);
    assert_eq!(
        cli_main(args(&[
            "fk",
            "30,-10,20,30,0,0,0",
            "--deg",
            "--arm",
            "left"
        ])),
        0
    );
    assert_eq!(cli_main(args(&["ik", "-0.2,0.45,-1.25", "--json"])), 0);
    assert_eq!(
        cli_main(args(&[
            "torques",
            "0.3,-0.2,0.1,0.5,0,0,0",
            "--force",
            "0,0,-49"
        ])),
        0
    );
    // Out of reach.
    assert_eq!(cli_main(args(&["ik", "0,0,-3"])), 2);
    assert_eq!(cli_main(args(&["--help"])), 0);
}

const L_STREAM: &str = r#"{"t": 0.0, "position": [0.0, 0.40, -1.20]}
{"t": 2.0, "position": [0.0, 0.52, -1.20]}

{"t": 5.5, "position": [0.0, 1.50, -1.20]}
{"t": 6.0, "position": [0.08, 0.52, -1.20]}
{"t": 8.5, "position": [0.08, 0.52, -1.25]}
"#;

fn read_summary(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn log_rows(out: &std::path::Path) -> usize {
    std::fs::read_to_string(out.join("log.csv"))
        .unwrap()
        .lines()
        .count()
        - 1
}

#[test]
fn teleop_follows_a_stream_file_and_logs_the_refused_target() {
    let out = tmp("teleop");
    let file = out.with_extension("jsonl");
    std::fs::write(&file, L_STREAM).unwrap();
    let code = cli_main(args(&[
        "teleop",
        "--targets",
        file.to_str().unwrap(),
        "--calibration-error",
        "0.005",
        "--sensor-noise",
        "0.5",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    let s = read_summary(&out);
    assert_eq!(code, 0, "{s:#}");
    assert_eq!(s["master"], "teleop");
    assert_eq!(s["goal"], serde_json::json!([0.08, 0.52, -1.25]));
    let events = s["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0]["target"], serde_json::json!([0.0, 1.5, -1.2]));
    assert_eq!(log_rows(&out), s["log_rows"].as_u64().unwrap() as usize);
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&file);
}

#[test]
fn teleop_stops_safely_at_a_malformed_line_and_keeps_its_log() {
    // A file is checked whole before the run: a bad fifth line is refused
    // before anything is simulated or written.
    let out = tmp("teleop-bad");
    let file = out.with_extension("jsonl");
    let bad = L_STREAM.replace(
        r#"{"t": 6.0, "position": [0.08, 0.52, -1.20]}"#,
        r#"{"t": 6.0, "position": [0.08, 0.52]}"#,
    );
    std::fs::write(&file, &bad).unwrap();
    let o = out.to_str().unwrap();
    let f = file.to_str().unwrap();
    let (code, _, err) = run_bin(&["teleop", "--targets", f, "--out", o, "--quiet"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&format!("{f}, line 5:")), "{err}");
    assert!(!out.exists());
    // On standard input the lines come as the run goes: the run stops
    // safely at the bad line and keeps every row up to the stop.
    let (code, _, err) = run_bin_stdin(
        &["teleop", "--targets", "-", "--quiet", "--out", o],
        bad.as_bytes(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("standard input, line 5:"), "{err}");
    let s = read_summary(&out);
    assert_eq!(s["failure"]["kind"], "teleop_input");
    assert_eq!(s["failure"]["line"], 5);
    assert!(s["failure_reason"].as_str().unwrap().contains("line 5"));
    // It ran into the transfer and kept every row up to the stop.
    assert_eq!(s["phase_reached"], "transfer");
    assert!(log_rows(&out) > 100);
    assert_eq!(log_rows(&out), s["log_rows"].as_u64().unwrap() as usize);
    // A stream that is bad from its first line is refused before anything
    // is written.
    let _ = std::fs::remove_dir_all(&out);
    std::fs::write(&file, "{\"t\": 0}\n").unwrap();
    assert_eq!(
        cli_main(args(&["teleop", "--targets", f, "--out", o, "--quiet"])),
        2
    );
    assert!(!out.exists());
    // A missing file cannot be read: an I/O error.
    let (code, _, err) = run_bin(&[
        "teleop",
        "--targets",
        "/nonexistent/x.jsonl",
        "--out",
        o,
        "--quiet",
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("cannot read /nonexistent/x.jsonl"), "{err}");
    assert!(!err.contains("cannot write"), "{err}");
    let _ = std::fs::remove_file(&file);
}

#[test]
fn teleop_reads_standard_input() {
    let out = tmp("teleop-stdin");
    let (code, _, err) = run_bin_stdin(
        &["teleop", "--targets", "-", "--quiet", "--out", out.to_str().unwrap()],
        b"{\"t\": 0.0, \"position\": [0.0, 0.40, -1.22]}\n{\"t\": 2.0, \"position\": [0.0, 0.40, -1.25]}\n",
    );
    let s = read_summary(&out);
    assert_eq!(code, 0, "{err}\n{s:#}");
    assert_eq!(s["goal"], serde_json::json!([0.0, 0.4, -1.25]));
    let _ = std::fs::remove_dir_all(&out);
}

/// Runs the built `melarm` binary and parses its JSON output.
fn cli_json(args: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .flat_map(|x| match x.as_array() {
            Some(a) => a.iter().map(|y| y.as_f64().unwrap()).collect::<Vec<_>>(),
            None => vec![x.as_f64().unwrap()],
        })
        .collect()
}

#[test]
fn cli_fk_ik_and_torques_equal_the_library_for_both_arms_and_units() {
    use melarm_core::{
        Arm, Side, Swivel, Target, Vec3, fk, gravity_torques, ik, mirror_rotation, transfer::Grasp,
    };
    let q = [0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1];
    for (side, name) in [(Side::Right, "right"), (Side::Left, "left")] {
        let arm = Arm::melarm(side);
        let qj = melarm_core::Joints::from(q);
        let pose = fk(&arm, &qj).unwrap();
        for deg in [false, true] {
            let shown: Vec<String> = q
                .iter()
                .map(|v| if deg { v.to_degrees() } else { *v }.to_string())
                .collect();
            let mut a = vec!["fk", shown.join(",").leak(), "--arm", name, "--json"];
            if deg {
                a.push("--deg");
            }
            let j = cli_json(&a);
            let hand = floats(&j["hand"]);
            for (h, p) in hand.iter().zip(pose.hand.iter()) {
                assert!((h - p).abs() < 1e-12, "{name} deg={deg}");
            }
            let mut a = vec!["torques", shown.join(",").leak(), "--arm", name, "--json"];
            if deg {
                a.push("--deg");
            }
            let j = cli_json(&a);
            let g = gravity_torques(&arm, &qj).unwrap();
            for (k, v) in floats(&j["gravity_nm"]).iter().enumerate() {
                assert!(
                    (v - g[k]).abs() < 1e-9 * g.amax().max(1.0),
                    "{name} deg={deg}"
                );
            }
        }
        // ik: the point of the transfer's grasp, pitch 45 degrees.
        let p = if side == Side::Right {
            Vec3::new(-0.2, 0.45, -1.25)
        } else {
            Vec3::new(0.2, 0.45, -1.25)
        };
        let mut k = Grasp::pointing(0.4, 45f64.to_radians()).right_hand_in_box;
        if side == Side::Left {
            k = mirror_rotation(&k);
        }
        let sol = ik(&arm, Target::Hand, &p, &k, Swivel::LOWEST_FEASIBLE).unwrap();
        let point = format!("{},{},{}", p.x, p.y, p.z);
        for deg in [false, true] {
            let mut a = vec!["ik", point.as_str(), "--arm", name, "--json", "--all"];
            if deg {
                a.push("--deg");
            }
            let j = cli_json(&a);
            for (i, v) in floats(&j["q_rad"]).iter().enumerate() {
                assert!((v - sol.q[i]).abs() < 1e-12, "{name} deg={deg}");
            }
            for (i, v) in floats(&j["q_deg"]).iter().enumerate() {
                assert!((v - sol.q[i].to_degrees()).abs() < 1e-9, "{name} deg={deg}");
            }
            let sets =
                melarm_core::feasible_swivels(&arm, Target::Hand, &p, Some(&k), 0.0).unwrap();
            let arcs = floats(&j["feasible_swivels_rad"]);
            assert_eq!(arcs.len(), 2 * sets.union.len());
            assert_eq!(j["solutions"].as_array().unwrap().len(), 8);
        }
    }
    // The text form of --all answers too.
    assert_eq!(
        cli_main(args(&["ik", "-0.2,0.45,-1.25", "--all", "--deg"])),
        0
    );
}

/// Every number of a message has at most four significant digits (and
/// the message is short).
fn assert_short_numbers(msg: &str) {
    assert!(msg.len() < 400, "{} chars: {msg}", msg.len());
    for word in msg.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e')) {
        let mantissa = word.split('e').next().unwrap_or("");
        let digits: String = mantissa
            .chars()
            .filter(char::is_ascii_digit)
            .collect::<String>()
            .trim_start_matches('0')
            .to_string();
        assert!(digits.len() <= 4, "{word:?} in {msg}");
    }
}

#[test]
fn ik_reports_its_own_errors() {
    // Out of reach: the distance and the reach, not a refused "goal".
    let (code, _, err) = run_bin(&["ik", "10,10,10"]);
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("goal") && !err.contains("path"), "{err}");
    assert!(
        err.contains("out of reach") && err.contains("17.32 m") && err.contains("1.18 m"),
        "{err}"
    );
    assert_short_numbers(&err);
    // A joint out of its range at every swivel.
    for (point, joint) in [("0,0,0", "joint 1"), ("0.2,0.3,-0.9", "joint 4")] {
        let (code, _, err) = run_bin(&["ik", point]);
        assert_eq!(code, 2, "{err}");
        assert!(!err.contains("goal"), "{err}");
        assert!(
            err.contains(joint) && err.contains("at every swivel"),
            "{point}: {err}"
        );
        assert_short_numbers(&err);
    }
    // Every joint alone has feasible swivels, but not all together: the
    // swivel where the arm comes closest.
    let (code, _, err) = run_bin(&["ik", "0.758,-0.099,-0.833"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no swivel keeps all seven joints")
            && err.contains("at swivel -1.331 rad")
            && err.contains("joint 1 would be at"),
        "{err}"
    );
    assert_short_numbers(&err);
    // The library's variant carries the core's error and the swivel.
    let e = melarm_cli::ToolError::Ik {
        arm: "right",
        x: 10.0,
        y: 10.0,
        z: 10.0,
        cause: melarm_core::Error::Unreachable {
            distance: 17.323105957073633,
            min: 0.07999999999999996,
            max: 1.1800000000000002,
        },
        swivel: None,
    };
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("(10, 10, 10) m"), "{e}");
}

#[test]
fn ik_refuses_a_pitch_beyond_90_degrees() {
    for pitch in ["1e300", "inf", "NaN", "90.5", "-91"] {
        let (code, _, err) = run_bin(&["ik", "-0.2,0.45,-1.25", "--pitch", pitch]);
        assert_eq!(code, 2, "{pitch}: {err}");
        assert!(err.contains("--pitch"), "{err}");
        assert!(err.len() < 120, "{err}");
    }
    for pitch in ["90", "-90", "0"] {
        // Accepted (answered or refused by the kinematics, not the check).
        let (_, _, err) = run_bin(&["ik", "-0.2,0.45,-1.25", "--pitch", pitch]);
        assert!(!err.contains("--pitch"), "{pitch}: {err}");
    }
}

#[test]
fn a_goal_beyond_reach_says_so_first() {
    let out = tmp("far");
    let o = out.to_str().unwrap();
    let (code, _, err) = run_bin(&["transfer", "--goal", "5,5,5", "--out", o, "--quiet"]);
    assert_eq!(code, 2, "{err}");
    // The goal, its distance from each shoulder, and the reach; no joint
    // limit "3 mm from the start".
    assert!(
        err.contains("goal (5, 5, 5) m refused: out of reach of the right arm"),
        "{err}"
    );
    assert!(
        err.contains("8.436 m from the right shoulder")
            && err.contains("8.897 m from the left")
            && err.contains("reaches only 1.18 m"),
        "{err}"
    );
    assert!(!err.contains("joint"), "{err}");
    assert_short_numbers(&err);
    // A goal of 1e300 m: still a short message, with finite distances.
    let (code, _, err) = run_bin(&["transfer", "--goal", "0,1e300,-1.25", "--out", o]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.len() < 400 && err.contains("1e300 m from the right shoulder"),
        "{err}"
    );
    let (code, _, err) = run_bin(&["transfer", "--goal", "0,0.6,-1e300", "--out", o]);
    assert_eq!(code, 2, "{err}");
    assert!(err.len() < 120 && err.contains("-1e300"), "{err}");
    assert!(!out.join("log.csv").exists());
    // The library: the fields keep full precision (the ideal robot, so
    // that the arm's reach is Table 1's, not its believed model's).
    let cfg = melarm_sim::TransferConfig {
        goal: [5.0, 5.0, 5.0],
        ..melarm_sim::TransferConfig::ideal()
    };
    match melarm_sim::check_goal(&cfg).unwrap_err() {
        melarm_sim::SimError::GoalOutOfReach {
            arm,
            distance_m,
            reach_m,
            min_reach_m,
            right_shoulder_m,
            left_shoulder_m,
            ..
        } => {
            assert_eq!(arm, "right");
            assert!((reach_m - 1.18).abs() < 1e-12 && (min_reach_m - 0.08).abs() < 1e-12);
            assert!(distance_m > 8.5 && distance_m < 8.6);
            let r = (4.6f64 * 4.6 + 25.0 + 25.0).sqrt();
            let l = (5.4f64 * 5.4 + 25.0 + 25.0).sqrt();
            assert!((right_shoulder_m - r).abs() < 1e-12, "{right_shoulder_m}");
            assert!((left_shoulder_m - l).abs() < 1e-12, "{left_shoulder_m}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn invalid_values_name_the_option_typed() {
    for (flag, value) in [
        ("--sensor-noise", "-1"),
        ("--calibration-error", "-0.5"),
        ("--box-mass", "0"),
        ("--duration", "-3"),
    ] {
        let (code, _, err) = run_bin(&["transfer", flag, value, "--quiet"]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(flag), "{flag}: {err}");
        assert!(!err.contains("sensors.torque_noise"), "{err}");
    }
    let dir = tmp("flags");
    std::fs::create_dir_all(&dir).unwrap();
    let stream = dir.join("targets.jsonl");
    std::fs::write(&stream, L_STREAM).unwrap();
    let (code, _, err) = run_bin(&[
        "teleop",
        "--targets",
        stream.to_str().unwrap(),
        "--sensor-noise",
        "-1",
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--sensor-noise"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
    let (code, _, err) = run_bin(&[
        "transfer",
        "--sensor-noise",
        "1e300",
        "--box-mass",
        "-1e300",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--box-mass") && err.len() < 120, "{err}");
    let (code, _, err) = run_bin(&["figures", "--sensor-noise=-1", "--out", "/nonexistent/x"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--sensor-noise"), "{err}");
}

#[test]
fn fk_text_shows_the_hand_rotation() {
    let (code, out, err) = run_bin(&["fk", "0.3,-0.2,0.1,0.5,0.2,0.1,-0.1"]);
    assert_eq!(code, 0, "{err}");
    let arm = melarm_core::Arm::melarm(melarm_core::Side::Right);
    let q = melarm_core::Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]);
    let k = melarm_core::fk(&arm, &q).unwrap().hand_rotation;
    let lines: Vec<&str> = out.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.contains("hand rotation"))
        .unwrap_or_else(|| panic!("{out}"));
    for r in 0..3 {
        let row: Vec<f64> = lines[at + 1 + r]
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(row.len(), 3, "{out}");
        for c in 0..3 {
            assert!((row[c] - k[(r, c)]).abs() < 1e-4, "{out}");
        }
    }
}

#[test]
fn a_closed_stdout_does_not_panic_the_report() {
    // Regression: `melarm transfer | head -1` panicked in the report's
    // println! once the pipe closed.
    let out = tmp("pipe");
    exits_0_into_a_closed_pipe(&["transfer", "--out", out.to_str().unwrap()]);
    assert!(out.join("summary.json").exists());
}

/// Runs the binary with its stdout's read end closed before it writes,
/// and checks that it exits 0 without a panic.
fn exits_0_into_a_closed_pipe(a: &[&str]) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(a)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(o.status.code(), Some(0), "{err}");
}

#[test]
fn export_writes_the_library_text_to_a_file_or_stdout() {
    use melarm_sim::TransferConfig;
    use melarm_sim::export::{ArmSelection, ExportOptions, mjcf, urdf};
    let cfg = TransferConfig::default();
    let out = tmp("export");
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join("melarm.urdf");
    let f = file.to_str().unwrap();
    assert_eq!(cli_main(args(&["export", "urdf", "--scene", "-o", f])), 0);
    let opts = ExportOptions {
        scene: true,
        ..ExportOptions::default()
    };
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        urdf(&cfg, &opts).unwrap()
    );
    let (code, stdout, _) = run_bin(&["export", "mjcf", "--arm", "left"]);
    assert_eq!(code, 0);
    let opts = ExportOptions {
        arms: ArmSelection::Left,
        ..ExportOptions::default()
    };
    assert_eq!(stdout, mjcf(&cfg, &opts).unwrap());
    // Bad usage, and a file that cannot be written.
    assert_eq!(cli_main(args(&["export", "sdf"])), 2);
    assert_eq!(cli_main(args(&["export", "urdf", "--arm", "middle"])), 2);
    let missing = out.join("no-such-dir").join("x.urdf");
    assert_eq!(
        cli_main(args(&["export", "urdf", "-o", missing.to_str().unwrap()])),
        3
    );
}

#[test]
fn export_to_a_closed_stdout_does_not_panic() {
    exits_0_into_a_closed_pipe(&["export", "mjcf", "--scene"]);
}

#[test]
fn grip_slip_from_the_command_line_exits_1_and_keeps_the_log() {
    let out = tmp("slip");
    let o = Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(["transfer", "--box-mass", "45", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["failure"]["kind"], "grip_slip");
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let header = log.lines().next().unwrap();
    assert!(header.contains("slip_left") && header.contains("sat_right_1"));
    assert!(log.lines().count() > 100);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_goal_through_the_table_exits_2_and_writes_nothing() {
    let out = tmp("table");
    let o = Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(["transfer", "--goal", "0,0.6,-1.40", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.join("log.csv").exists() && !out.join("summary.json").exists());
}

#[test]
fn mujoco_from_the_binary_says_where_it_runs() {
    // The binary has no Python: the MuJoCo engine runs from the Python
    // package, and the refusal says how, before anything is written.
    let out = std::env::temp_dir().join("melarm-cli-engine-mujoco");
    let _ = std::fs::remove_dir_all(&out);
    let (code, _, err) = run_bin(&[
        "transfer",
        "--engine",
        "mujoco",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the mujoco engine is not available"), "{err}");
    assert!(err.contains("pip install 'melarm[mujoco]'"), "{err}");
    assert!(
        err.contains("python -m melarm transfer --engine mujoco"),
        "{err}"
    );
    assert!(!out.join("summary.json").exists());
    // An engine it does not know is clap's to refuse, naming the two.
    let (code, _, err) = run_bin(&["transfer", "--engine", "bullet"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("rapier") && err.contains("mujoco"), "{err}");
}

/// melarm's own URDF export, both arms, written to a fresh file.
fn exported_urdf(name: &str) -> PathBuf {
    let d = tmp(name);
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("melarm.urdf");
    let (code, _, err) = run_bin(&["export", "urdf", "-o", f.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    f
}

#[test]
fn ik_fk_and_torques_of_a_urdf_arm_are_the_library_s() {
    let f = exported_urdf("urdf-ik");
    let file = f.to_str().unwrap();
    // From the shoulder to the hand the export is Table 1's arm: the same
    // answers as without --urdf.
    let shoulder = [
        "--urdf",
        file,
        "--base",
        "right_shoulder",
        "--tip",
        "right_hand",
    ];
    let mut a = vec!["ik", "-0.2,0.45,-1.25", "--json", "--all"];
    let plain = cli_json(&a);
    a.extend(shoulder);
    let loaded = cli_json(&a);
    assert_eq!(plain["q_rad"], loaded["q_rad"]);
    assert_eq!(loaded["urdf"].as_str(), Some(file));
    // From the torso, the shoulder sits at the mount, 0.4 m along x: a
    // chain arm whose point is the shoulder frame's plus the mount.
    let torso = ["--urdf", file, "--base", "torso", "--tip", "right_hand"];
    // The hand hanging straight down (the tool frame parallel to the base's).
    let mut b = vec!["ik", "0.3,0.2,-1.4", "--json", "--rpy", "0,0,0"];
    b.extend(torso);
    let chain = cli_json(&b);
    let q = floats(&chain["q_rad"]);
    let arm = Arm::melarm(Side::Right);
    let pose = melarm_core::fk(&arm, &Joints::from_row_slice(&q)).unwrap();
    assert!(
        (pose.hand - Vec3::new(-0.1, 0.2, -1.4)).norm() < 1e-9,
        "{:?}",
        pose.hand
    );
    assert!((pose.hand_rotation - melarm_core::Mat3::identity()).amax() < 1e-9);
    let mut c = vec!["fk", "0.3,-0.2,0.1,0.5,0.2,0.1,-0.1", "--json"];
    c.extend(torso);
    let fk = cli_json(&c);
    let want = melarm_core::fk(&arm, &Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])).unwrap();
    let got = floats(&fk["hand"]);
    assert!((got[0] - 0.4 - want.hand.x).abs() < 1e-12 && (got[2] - want.hand.z).abs() < 1e-12);
    let mut d = vec!["torques", "0.3,-0.2,0.1,0.5,0.2,0.1,-0.1", "--json"];
    d.extend(torso);
    let tau = floats(&cli_json(&d)["gravity_nm"]);
    let g =
        melarm_core::gravity_torques(&arm, &Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]))
            .unwrap();
    for i in 0..7 {
        assert!(
            (tau[i] - g[i]).abs() < 1e-9,
            "joint {}: {} vs {}",
            i + 1,
            tau[i],
            g[i]
        );
    }
}

#[test]
fn a_urdf_that_cannot_be_read_or_is_not_an_srs_arm_is_named() {
    let (code, _, err) = run_bin(&["ik", "0.5,0.1,0.6", "--urdf", "/nonexistent/arm.urdf"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("cannot read URDF file /nonexistent/arm.urdf"),
        "{err}"
    );
    // The export with the elbow moved 1 mm sideways off the upper arm.
    let f = exported_urdf("urdf-bad");
    let text = std::fs::read_to_string(&f).unwrap();
    let moved = text.replacen(
        r#"<origin xyz="0 0 -0.63" rpy="0 0 0"/>"#,
        r#"<origin xyz="0.001 0 -0.63" rpy="0 0 0"/>"#,
        1,
    );
    assert_ne!(
        moved, text,
        "the export's elbow origin is not where the test looks"
    );
    std::fs::write(&f, moved).unwrap();
    let (code, _, err) = run_bin(&[
        "fk",
        "0,0,0,0,0,0,0",
        "--urdf",
        f.to_str().unwrap(),
        "--base",
        "right_shoulder",
        "--tip",
        "right_hand",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("not a spherical-revolute-spherical arm") && err.contains("right_joint"),
        "{err}"
    );
    // --base without --urdf is a usage error.
    let (code, _, _) = run_bin(&["ik", "0.5,0.1,0.6", "--base", "x"]);
    assert_eq!(code, 2);
}
