//! `melarm compare`: the fair many-seed comparison of the slave laws runs,
//! writes its four files with the documented rows, is the same on any
//! number of threads, and refuses invalid options before running anything.
use std::path::{Path, PathBuf};

use melarm_cli::compare::{CompareOptions, RUNS_CSV_HEADER, compare, write_compare};
use melarm_sim::{SimError, SlaveMode};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("melarm-compare-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// 5 held-out seeds, 2 tuning seeds, a 3-point sweep.
fn small() -> CompareOptions {
    CompareOptions {
        seeds: 5,
        tuning_seeds: 2,
        sweep: 3,
        ..CompareOptions::default()
    }
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// Rows of a run CSV, checked against the header.
fn rows(path: &Path) -> Vec<Vec<String>> {
    let l = lines(path);
    assert_eq!(l[0], RUNS_CSV_HEADER);
    l[1..]
        .iter()
        .map(|r| r.split(',').map(String::from).collect::<Vec<_>>())
        .inspect(|r| assert_eq!(r.len(), 10, "{r:?}"))
        .collect()
}

#[test]
fn a_small_comparison_writes_four_files_with_the_expected_rows() {
    let opts = small();
    let report = compare(&opts).unwrap();
    let out = tmp("small");
    let files = write_compare(&report, &out).unwrap();
    let names: Vec<_> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["compare.csv", "tuning.csv", "compare.json", "compare.svg"]
    );
    // The header the docs give.
    assert_eq!(
        RUNS_CSV_HEADER,
        "law,factor,gain_m_per_n,seed,success,failure,internal_rms_n,internal_peak_n,\
         goal_error_m,tilt_max_deg"
    );
    // Held out: 3 laws x 5 seeds, seeds 1000-1004, sorted by law then seed.
    let held = rows(&out.join("compare.csv"));
    assert_eq!(held.len(), 15);
    assert_eq!(report.held_out_runs.len(), 15);
    for (k, law) in ["secant", "admittance", "open-loop"].iter().enumerate() {
        for s in 0..5 {
            let r = &held[5 * k + s];
            assert_eq!(r[0], *law);
            assert_eq!(r[3], (1000 + s).to_string());
            assert!(r[4] == "1" || r[4] == "0");
            assert_eq!(r[4] == "1", r[5].is_empty(), "{r:?}");
        }
    }
    // Tuning: 2 tuned laws x 3 factors x 2 seeds, plus open-loop on 2 seeds;
    // never a held-out seed.
    let tuning = rows(&out.join("tuning.csv"));
    assert_eq!(tuning.len(), 2 * 3 * 2 + 2);
    assert!(tuning.iter().all(|r| r[3] == "0" || r[3] == "1"));
    let factors: Vec<&str> = tuning
        .iter()
        .filter(|r| r[0] == "secant" && r[3] == "0")
        .map(|r| r[1].as_str())
        .collect();
    assert_eq!(factors, ["0.0625", "1", "16"]);

    // The summary: the chosen gain per law is one of its sweep points, with
    // the most successes there; the config is the default with the two
    // disturbances.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["config"]["calibration_error"], 0.005);
    assert_eq!(json["config"]["sensors"]["torque_noise"], 0.5);
    assert_eq!(
        json["procedure"]["sweep_factors"],
        serde_json::json!([0.0625, 1.0, 16.0])
    );
    let laws = json["laws"].as_array().unwrap();
    assert_eq!(laws.len(), 3);
    assert_eq!(laws[0]["law"], "secant");
    assert_eq!(laws[0]["parameter"], "slave.compliance");
    assert_eq!(laws[1]["parameter"], "slave.admittance_damping");
    assert_eq!(laws[2]["tuned"], false);
    for l in &report.laws {
        let chosen: Vec<_> = l.sweep.iter().filter(|p| p.chosen).collect();
        assert_eq!(chosen.len(), 1);
        assert_eq!(chosen[0].factor, l.chosen_factor);
        let best = l.sweep.iter().map(|p| p.tuning.successes).max().unwrap();
        assert_eq!(chosen[0].tuning.successes, best);
        assert_eq!(l.held_out.runs, 5);
        // Held-out statistics agree with the CSV's successful rows.
        let ok = held
            .iter()
            .filter(|r| r[0] == l.law.name() && r[4] == "1")
            .count();
        assert_eq!(l.held_out.successes, ok);
    }
    assert_eq!(
        report.laws[1].chosen_gain_m_per_n,
        1.0 / (20.0 * 40000.0 / report.laws[1].chosen_factor)
    );
    let svg = std::fs::read_to_string(out.join("compare.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<text") && svg.contains("admittance"));
    assert!(report.table().lines().count() >= 5);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let opts = |threads| CompareOptions {
        seeds: 2,
        tuning_seeds: 1,
        sweep: 1,
        laws: vec![SlaveMode::Admittance, SlaveMode::OpenLoop],
        threads,
        ..CompareOptions::default()
    };
    let a = compare(&opts(1)).unwrap();
    let b = compare(&opts(3)).unwrap();
    let csv = |r: &melarm_cli::CompareReport| {
        r.tuning_runs
            .iter()
            .chain(&r.held_out_runs)
            .map(|x| x.csv_row())
            .collect::<Vec<_>>()
    };
    assert_eq!(csv(&a), csv(&b));
    assert_eq!(
        serde_json::to_string(&a.laws).unwrap(),
        serde_json::to_string(&b.laws).unwrap()
    );
}

#[test]
fn invalid_options_are_refused_before_anything_runs() {
    let refused = |o: CompareOptions, name: &str| match compare(&o) {
        Err(melarm_cli::ToolError::Sim(SimError::InvalidParameter { name: n, .. })) => {
            assert_eq!(n, name)
        }
        other => panic!("{name}: {other:?}"),
    };
    refused(
        CompareOptions {
            seeds: 0,
            ..small()
        },
        "seeds",
    );
    refused(
        CompareOptions {
            tuning_seeds: 0,
            ..small()
        },
        "tuning_seeds",
    );
    refused(
        CompareOptions {
            sweep: 0,
            ..small()
        },
        "sweep",
    );
    let mut o = small();
    o.base.calibration_error = -0.001;
    refused(o, "calibration_error");
    let mut o = small();
    o.base.sensors.torque_noise = f64::NAN;
    refused(o, "sensors.torque_noise");
    refused(
        CompareOptions {
            first_seed: 1,
            ..small()
        },
        "first_seed",
    );
    refused(
        CompareOptions {
            first_seed: u64::MAX - 2,
            ..small()
        },
        "first_seed",
    );
    refused(
        CompareOptions {
            sweep_octaves: f64::INFINITY,
            ..small()
        },
        "sweep_octaves",
    );
    refused(
        CompareOptions {
            laws: vec![],
            ..small()
        },
        "laws",
    );
    refused(
        CompareOptions {
            laws: vec![SlaveMode::Secant, SlaveMode::User],
            ..small()
        },
        "laws",
    );
    refused(
        CompareOptions {
            laws: vec![SlaveMode::Secant, SlaveMode::Secant],
            ..small()
        },
        "laws",
    );
    refused(
        CompareOptions {
            threads: 1_000_000,
            ..small()
        },
        "threads",
    );
}

#[test]
fn the_binary_compares_and_refuses_bad_flags_with_exit_2() {
    let out = tmp("cli");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
        .args([
            "compare",
            "--seeds",
            "5",
            "--tuning-seeds",
            "2",
            "--sweep",
            "3",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for law in ["secant", "admittance", "open-loop"] {
        assert!(
            stdout.lines().any(|l| l.starts_with(law)),
            "{law}: {stdout}"
        );
    }
    assert!(stdout.contains("held-out seeds 1000-1004"), "{stdout}");
    assert_eq!(lines(&out.join("compare.csv")).len(), 1 + 15);
    assert_eq!(lines(&out.join("tuning.csv")).len(), 1 + 14);
    assert!(out.join("compare.json").is_file() && out.join("compare.svg").is_file());
    let _ = std::fs::remove_dir_all(&out);

    for (args, flag) in [
        (&["--seeds", "0"][..], "--seeds"),
        (
            &["--calibration-error", "-0.001"][..],
            "--calibration-error",
        ),
        (&["--sensor-noise", "-1"][..], "--sensor-noise"),
        (&["--box-mass", "0"][..], "--box-mass"),
        (&["--tuning-seeds", "2000"][..], "--first-seed"),
        (&["--laws", "secant,secant"][..], "--laws"),
    ] {
        let bad = tmp("cli-bad");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_melarm"))
            .arg("compare")
            .args(args)
            .arg("--out")
            .arg(&bad)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?}: {stderr}");
        assert!(!bad.exists(), "{args:?} wrote files");
    }
}
