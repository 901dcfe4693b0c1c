//! The run options are declared once (`melarm_sim::RUN_OPTIONS`): every
//! surface offers what the declaration says, and nothing else. The Python
//! keywords and stubs are checked by `python/tests/test_run_options.py`.

mod common;

use common::run_bin;
use melarm_cli::campaign::CampaignSpec;
use melarm_sim::options::{OptionKind, surface};
use melarm_sim::{RUN_OPTIONS, RunOption};

/// The long flags a command's `--help` lists.
fn flags(command: &str) -> Vec<String> {
    let (code, out, err) = run_bin(&[command, "--help"]);
    assert_eq!(code, 0, "{err}");
    out.lines()
        .map(str::trim_start)
        // An option's own line starts with its flag; the wrapped lines of
        // a description may name other flags.
        .filter(|l| l.starts_with('-'))
        .filter_map(|l| l.split([' ', ',']).find(|w| w.starts_with("--")))
        .map(str::to_string)
        .filter(|f| f != "--help")
        .collect()
}

fn sample(o: &RunOption) -> serde_json::Value {
    match o.kind {
        OptionKind::Law => "open-loop".into(),
        OptionKind::Engine => "rapier".into(),
        OptionKind::Point => serde_json::json!([0.0, 0.6, -1.25]),
        OptionKind::Flag => true.into(),
        // A multiple of the control rates.
        OptionKind::Number { .. } if o.name == "physics_hz" => 960.0.into(),
        // Below half the 50 ms control tick.
        OptionKind::Number { .. } if o.name == "control_jitter" => 0.01.into(),
        OptionKind::Number { .. } | OptionKind::Seed => 0.1.into(),
        OptionKind::Push => serde_json::json!([[1.0, 1.5, 0.0, 0.0, -100.0]]),
    }
}

#[test]
fn each_command_offers_the_declared_run_options() {
    for (command, bit, own) in [
        ("transfer", surface::TRANSFER, &["--out", "--quiet"][..]),
        (
            "teleop",
            surface::TELEOP,
            &["--targets", "--realtime", "--out", "--quiet"][..],
        ),
        (
            "compare",
            surface::COMPARE,
            &[
                "--seeds",
                "--tuning-seeds",
                "--sweep",
                "--guard-octaves",
                "--box-mass-range",
                "--speed-range",
                "--fixed-goal",
                "--first-seed",
                "--laws",
                "--threads",
                "--out",
                "--quiet",
            ][..],
        ),
    ] {
        let mut got = flags(command);
        got.retain(|f| !own.contains(&f.as_str()));
        let want: Vec<String> = RUN_OPTIONS
            .iter()
            .filter(|o| o.on(bit))
            .map(RunOption::flag)
            .collect();
        assert_eq!(got, want, "melarm {command}");
    }
}

#[test]
fn every_transfer_option_is_a_python_keyword_and_a_campaign_parameter() {
    for f in flags("transfer") {
        if ["--out", "--quiet"].contains(&f.as_str()) {
            continue;
        }
        let o = RUN_OPTIONS
            .iter()
            .find(|o| o.flag() == f)
            .unwrap_or_else(|| panic!("{f} is not declared"));
        assert!(o.on(surface::PYTHON), "{f} is not a Python keyword");
        // The seed of a campaign run is its own, from the spec's `seeds`;
        // pushes are a list per run, not a parameter to grid over.
        assert!(
            o.on(surface::CAMPAIGN) || o.name == "seed" || o.name == "push",
            "{f}"
        );
    }
    for o in RUN_OPTIONS.iter().filter(|o| o.on(surface::CAMPAIGN)) {
        let spec = serde_json::json!({ "base": { o.name: sample(o) } });
        let s = CampaignSpec::from_value(&spec).unwrap_or_else(|e| panic!("{}: {e}", o.name));
        let run = s.run(0).unwrap();
        assert!(run.args.contains(&o.flag()), "{}: {:?}", o.name, run.args);
    }
    let seed = serde_json::json!({ "base": { "seed": 3 } });
    assert!(CampaignSpec::from_value(&seed).is_err());
}

#[test]
fn a_bad_value_is_named_by_the_flag_typed() {
    let (code, _, err) = run_bin(&["transfer", "--plan-margin", "50", "--quiet"]);
    assert_eq!(code, 2);
    assert!(err.contains("--plan-margin"), "{err}");
    let (code, _, err) = run_bin(&["transfer", "--sensor-noise", "-1", "--quiet"]);
    assert_eq!(code, 2);
    assert!(err.contains("--sensor-noise"), "{err}");
}

#[test]
fn push_repeats_and_a_bad_push_is_named_by_its_flag() {
    let d = std::env::temp_dir().join(format!("melarm-push-{}", std::process::id()));
    let out = d.to_str().unwrap();
    let (code, _, err) = run_bin(&[
        "transfer",
        "--ideal",
        "--push",
        "5,5.025,0,0,-50",
        "--push",
        "6,6.1,10,-2.5,0",
        "--out",
        out,
        "--quiet",
    ]);
    assert!(code == 0 || code == 1, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let push = &summary["config"]["push"];
    assert_eq!(push.as_array().unwrap().len(), 2, "{push}");
    assert_eq!(push[1]["force"], serde_json::json!([10.0, -2.5, 0.0]));
    let _ = std::fs::remove_dir_all(&d);
    for bad in [
        "1,2,3",
        "1,2,3,4,5,6",
        "2,1,0,0,0",
        "-1,1,0,0,0",
        "0,1,nan,0,0",
        "a,1,0,0,0",
    ] {
        let (code, _, err) = run_bin(&["transfer", "--push", bad, "--quiet"]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("--push"), "{bad}: {err}");
    }
    let mut nine = vec!["transfer", "--quiet"];
    for _ in 0..9 {
        nine.extend(["--push", "0,1,0,0,1"]);
    }
    let (code, _, err) = run_bin(&nine);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--push") && err.contains('8'), "{err}");
}
