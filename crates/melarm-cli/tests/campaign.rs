//! `melarm campaign`: a malformed or too large spec refused before
//! anything is written, a campaign that resumes without running anything
//! twice, a run that replays alone through `melarm transfer`, refused runs
//! counted apart, and Ctrl-C saying how to resume.
use std::path::{Path, PathBuf};

use melarm_cli::campaign::RunResult;

mod common;
use common::run_bin as melarm;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("melarm-campaign-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn results(out: &Path) -> Vec<RunResult> {
    std::fs::read_to_string(out.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_malformed_spec_exits_2_naming_the_key_and_writes_nothing() {
    let d = tmp("bad");
    // Each names its key; TOML errors give their line and column; NaN is
    // named, not `null`.
    for (spec, want) in [
        ("bsae = { box_mass = 5.0 }\n", "bsae"),
        ("base = { box_mass = -5.0 }\n", "base.box_mass"),
        ("grid = {}\n", "grid"),
        ("grid = { box_mass = [] }\n", "grid.box_mass"),
        (
            "random = { box_mass = { uniform = [-1.0, 5.0] } }\n",
            "random.box_mass",
        ),
        (
            "seeds = 2\nbase = { box_mass = }\n",
            "not TOML: line 2, column",
        ),
        (
            "base = { box_mass = nan }\n",
            "campaign spec, base.box_mass: nan is not a valid value for base.box_mass: give a \
             finite number",
        ),
    ] {
        let path = d.join("spec.toml");
        std::fs::write(&path, spec).unwrap();
        let out = d.join("out");
        let (code, _, err) = melarm(&[
            "campaign",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{spec}: {err}");
        assert!(err.contains(want), "{spec}: {err}");
        assert!(!out.exists(), "{spec}: wrote {}", out.display());
    }
    let path = d.join("spec.yaml");
    std::fs::write(&path, "seeds: 2\n").unwrap();
    assert_eq!(melarm(&["campaign", path.to_str().unwrap()]).0, 2);
}

#[test]
fn a_campaign_resumes_and_its_runs_replay_alone() {
    let d = tmp("run");
    let spec = d.join("spec.json");
    std::fs::write(
        &spec,
        r#"{"grid": {"slave": ["secant", "open-loop"]}, "random": {"box_mass": {"uniform": [8.0, 12.0]}}, "seeds": 2}"#,
    )
    .unwrap();
    let out = d.join("out");
    let (o, s) = (out.to_str().unwrap(), spec.to_str().unwrap());
    let (code, stdout, err) = melarm(&["campaign", s, "--out", o, "--jobs", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("4 runs: 0 done before, 4 now"), "{stdout}");
    for f in ["spec.json", "runs.jsonl", "report.csv", "campaign.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let first = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    let runs = results(&out);
    let mut idx: Vec<_> = runs.iter().map(|r| r.index).collect();
    idx.sort_unstable();
    assert_eq!(idx, [0, 1, 2, 3]);
    // Rerun: nothing is run twice.
    let (code, stdout, _) = melarm(&["campaign", s, "--out", o]);
    assert_eq!(code, 0);
    assert!(stdout.contains("4 runs: 4 done before, 0 now"), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(out.join("runs.jsonl")).unwrap(),
        first
    );
    let report = std::fs::read_to_string(out.join("report.csv")).unwrap();
    assert!(
        report.starts_with("parameter,value,slave,runs,refused,successes"),
        "{report}"
    );
    // Replay one run through its own command line.
    let r = runs.iter().find(|r| r.index == 3).unwrap();
    let replay = d.join("replay");
    let mut args: Vec<&str> = r.command.split(' ').skip(1).collect();
    let rp = replay.to_str().unwrap();
    args.extend(["--out", rp, "--quiet"]);
    let (code, _, err) = melarm(&args);
    assert!(code == 0 || code == 1, "{err}");
    let mut summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(replay.join("summary.json")).unwrap())
            .unwrap();
    let m = summary.as_object_mut().unwrap();
    for k in ["wall_time_s", "real_time_factor", "config"] {
        m.remove(k);
    }
    assert_eq!(Some(&summary), r.summary.as_ref());
    // Another spec into the same directory is refused.
    std::fs::write(&spec, r#"{"seeds": 3}"#).unwrap();
    let (code, _, err) = melarm(&["campaign", s, "--out", o]);
    assert_eq!(code, 2);
    assert!(err.contains("another campaign"), "{err}");
}

/// Runs `melarm campaign` on a TOML spec into `d/out`.
fn campaign_toml(d: &Path, spec: &str, more: &[&str]) -> (i32, String, String) {
    let path = d.join("spec.toml");
    std::fs::write(&path, spec).unwrap();
    let out = d.join("out");
    let mut args = vec![
        "campaign",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(more);
    melarm(&args)
}

#[test]
fn a_campaign_above_the_maximum_is_refused_at_once_naming_the_count() {
    let d = tmp("huge");
    let six = "[0.0, 0.001, 0.002, 0.003, 0.004, 0.005]";
    let grid = format!(
        "grid = {{ calibration_error = {six}, sensor_noise = {six}, sensor_bias = {six} }}\n"
    );
    for (spec, want) in [
        // Once 7 GB and ten minutes without a line written.
        (
            format!("{grid}seeds = 1000000\n"),
            "216 grid point(s) x 1000000 seeds = 216000000 runs, more than the 1000000",
        ),
        // The old documented maximum.
        (
            "seeds = 100000000\n".to_string(),
            "1 grid point(s) x 100000000 seeds = 100000000 runs",
        ),
    ] {
        let (code, _, err) = campaign_toml(&d, &spec, &[]);
        assert_eq!(code, 2, "{spec}: {err}");
        assert!(err.contains(want), "{err}");
        assert!(err.contains("seeds = { first = 0, count = "), "{err}");
        assert!(!d.join("out").exists());
    }
    // At the maximum, a spec is not refused for its size (here for its
    // first run's planning margin, which only the run check sees), one run
    // more and it is.
    let margin = "grid = { plan_margin = [50.0, 2.0] }\n";
    let (code, _, err) = campaign_toml(&d, &format!("{margin}seeds = 500000\n"), &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("grid.plan_margin"), "{err}");
    assert!(!err.contains("more than the"), "{err}");
    let (code, _, err) = campaign_toml(&d, &format!("{margin}seeds = 500001\n"), &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("= 1000002 runs, more than the 1000000"),
        "{err}"
    );
}

#[test]
fn refused_runs_are_counted_apart_listed_and_warned_about() {
    let d = tmp("refused");
    let spec = "grid = { goal = [[0.0, 0.6, -1.25], [5.0, 5.0, 5.0]] }\nseeds = 2\n";
    let (code, stdout, err) = campaign_toml(&d, spec, &["--jobs", "2"]);
    assert_eq!(code, 0, "{err}");
    let out = d.join("out");
    // Warned before the runs start, with where they are listed.
    assert!(err.contains("2 of 4 runs refused before starting"), "{err}");
    assert!(err.contains("refused.csv"), "{err}");
    assert!(
        stdout.contains("2 refused before starting (not in the success rates"),
        "{stdout}"
    );
    // runs.jsonl: the refused runs as refused, with their reason.
    let runs = results(&out);
    assert_eq!(runs.len(), 4);
    let refused: Vec<&RunResult> = runs.iter().filter(|r| r.refused).collect();
    assert_eq!(refused.len(), 2);
    assert!(
        refused
            .iter()
            .all(|r| r.index >= 2 && r.summary.is_none() && r.error.is_some())
    );
    // refused.csv: one line each.
    let csv = std::fs::read_to_string(out.join("refused.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "index,seed,id,reason,command");
    assert_eq!(lines.len(), 3, "{csv}");
    assert!(lines[1].starts_with("2,0,"), "{csv}");
    assert!(lines[2].starts_with("3,1,"), "{csv}");
    assert!(lines[1].contains("--goal 5,5,5"), "{csv}");
    // report.csv: the refused goal's row has no rate; the other's is over
    // the runs that ran.
    let report = std::fs::read_to_string(out.join("report.csv")).unwrap();
    let rows: Vec<Vec<&str>> = report.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0][..7],
        [
            "parameter",
            "value",
            "slave",
            "runs",
            "refused",
            "successes",
            "success_rate"
        ]
    );
    let row = |goal: &str| rows.iter().find(|r| r[1] == goal).unwrap();
    let good = row("0 0.6 -1.25");
    assert_eq!((good[3], good[4]), ("2", "0"));
    let ok: f64 = good[5].parse().unwrap();
    assert_eq!(good[6].parse::<f64>().unwrap(), ok / 2.0);
    let bad = row("5 5 5");
    assert_eq!((bad[3], bad[4], bad[5]), ("0", "2", "0"));
    assert_eq!(bad[6], "NaN");
    // A resume runs nothing again, refused runs included.
    let (code, stdout, err) = campaign_toml(&d, spec, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("4 runs: 4 done before, 0 now"), "{stdout}");
    assert!(!err.contains("refused before starting"), "{err}");
}

#[test]
fn ctrl_c_stops_after_the_runs_under_way_and_says_how_to_resume() {
    let d = tmp("sigint");
    let spec = d.join("spec.toml");
    std::fs::write(&spec, "seeds = 40\n").unwrap();
    let out = d.join("out");
    let (s, o) = (spec.to_str().unwrap(), out.to_str().unwrap());
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args(["campaign", s, "--out", o, "--jobs", "1", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once the first run is written, Ctrl-C.
    let runs = out.join("runs.jsonl");
    while std::fs::read_to_string(&runs).map_or(true, |t| !t.contains('\n')) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the campaign ended early"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let finished = results(&out).len();
    assert!(finished < 40, "{finished}");
    assert!(
        err.contains(&format!("interrupted: {finished} of 40 runs finished")),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "to resume, run the same command again (`melarm campaign {s} --out {}`)",
            out.display()
        )),
        "{err}"
    );
}
