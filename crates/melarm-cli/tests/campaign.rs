//! `melarm campaign`: a malformed spec refused before anything is
//! written, a campaign that resumes without running anything twice, and a
//! run that replays alone through `melarm transfer`.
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
    for (spec, key) in [
        ("bsae = { box_mass = 5.0 }\n", "bsae"),
        ("base = { box_mass = -5.0 }\n", "base.box_mass"),
        ("grid = {}\n", "grid"),
        ("grid = { box_mass = [] }\n", "grid.box_mass"),
        (
            "random = { box_mass = { uniform = [-1.0, 5.0] } }\n",
            "random.box_mass",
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
        assert!(err.contains(key), "{spec}: {err}");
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
        report.starts_with("parameter,value,slave,runs,successes"),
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
