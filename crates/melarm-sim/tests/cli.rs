//! The command line: exit codes, refusal before simulating, a failed
//! transfer that keeps its log, and the quick core queries.
use std::path::PathBuf;

use melarm_sim::cli_main;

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
fn unreachable_goal_is_an_error_of_the_library_too() {
    let cfg = melarm_sim::TransferConfig {
        goal: [0.0, 1.2, -1.25],
        ..Default::default()
    };
    let e = melarm_sim::simulate_transfer(&cfg).unwrap_err();
    assert!(
        matches!(
            e,
            melarm_sim::SimError::GoalUnreachable { arm: "right", .. }
        ),
        "{e}"
    );
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn failed_transfer_stops_safely_keeps_its_log_and_exits_1() {
    let out = tmp("fail");
    let o = out.to_str().unwrap();
    // A 3 cm calibration error with no correction squeezes the box past the
    // internal-force limit.
    let code = cli_main(args(&[
        "transfer",
        "--slave",
        "open-loop",
        "--calibration-error",
        "0.03",
        "--out",
        o,
        "--quiet",
    ]));
    assert_eq!(code, 1);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["success"], false);
    assert_eq!(summary["failure"]["kind"], "internal_force_limit");
    assert!(
        summary["failure_reason"]
            .as_str()
            .unwrap()
            .contains("internal force")
    );
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let mut lines = log.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,phase,q_right_1"));
    let n_cols = header.split(',').count();
    let mut rows = 0;
    for l in lines {
        let vals: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(vals.len(), n_cols);
        assert!(vals.iter().all(|v| v.is_finite()), "NaN in the log");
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
    let out = tmp("teleop-bad");
    let file = out.with_extension("jsonl");
    let bad = L_STREAM.replace(
        r#"{"t": 6.0, "position": [0.08, 0.52, -1.20]}"#,
        r#"{"t": 6.0, "position": [0.08, 0.52]}"#,
    );
    std::fs::write(&file, bad).unwrap();
    let o = out.to_str().unwrap();
    let f = file.to_str().unwrap();
    assert_eq!(
        cli_main(args(&["teleop", "--targets", f, "--out", o, "--quiet"])),
        2
    );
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
    // A missing file is an I/O error.
    assert_eq!(
        cli_main(args(&[
            "teleop",
            "--targets",
            "/nonexistent/x.jsonl",
            "--out",
            o,
            "--quiet"
        ])),
        3
    );
    let _ = std::fs::remove_file(&file);
}

#[test]
fn teleop_reads_standard_input() {
    use std::io::Write;
    let out = tmp("teleop-stdin");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(["teleop", "--targets", "-", "--quiet", "--out"])
        .arg(&out)
        .stdin(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"{\"t\": 0.0, \"position\": [0.0, 0.40, -1.22]}\n{\"t\": 2.0, \"position\": [0.0, 0.40, -1.25]}\n")
        .unwrap();
    let status = child.wait().unwrap();
    let s = read_summary(&out);
    assert!(status.success(), "{s:#}");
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
