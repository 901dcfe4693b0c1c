//! `melarm figures`: the figure data are checked, not just produced.

use melarm_core::{Side, Swivel, Vec3, ik_wrist, within_limits};
use melarm_sim::figures::{
    FIG5_WRISTS, FiguresConfig, joint4_sweep, lowest_elbow_cases, mode_runs, transfer_rows,
    workspace, wrist_of, write_figures,
};
use melarm_sim::sim_arm_model;

#[test]
fn workspace_points_satisfy_the_limits_and_fk() {
    let ws = workspace(3000, 7);
    assert!(ws.right.len() > 50, "{} points", ws.right.len());
    assert_eq!(ws.right.len(), ws.left.len());
    for (side, pts) in [(Side::Right, &ws.right), (Side::Left, &ws.left)] {
        let arm = sim_arm_model(side);
        for (p, q) in pts {
            assert!((wrist_of(side, q).unwrap() - p).norm() < 1e-9);
            let j = melarm_core::Joints::from([q[0], q[1], q[2], q[3], 0.0, 0.0, 0.0]);
            assert!(within_limits(&arm, &j));
        }
    }
    // The left arm's region is the mirror image of the right arm's.
    for ((pr, _), (pl, _)) in ws.right.iter().zip(&ws.left) {
        assert!((melarm_core::mirror_vector(pr) - pl).norm() < 1e-12);
    }
    assert!(ws.volume > 0.3 && ws.volume < 2.0 && ws.volume_error < 0.2 * ws.volume);
}

#[test]
fn fig5_lowest_elbow_is_lowest_and_the_feasible_one_is_feasible() {
    let cases = lowest_elbow_cases(&FIG5_WRISTS).unwrap();
    let arm = sim_arm_model(Side::Right);
    let mut swivelled = 0;
    for c in &cases {
        let lowest_z = c.circle.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        assert!(c.lowest.z <= lowest_z + 1e-12);
        match (&c.violation, &c.feasible) {
            (None, None) => {}
            (Some(_), Some((e, phi))) => {
                swivelled += 1;
                assert!(*phi != 0.0);
                let sol = ik_wrist(&arm, &c.wrist, Swivel::Angle(*phi)).unwrap();
                assert!((sol.elbow - e).norm() < 1e-9);
                assert!(e.z > c.lowest.z, "the feasible elbow is higher");
            }
            (v, f) => panic!("unexpected case {v:?} {f:?}"),
        }
    }
    assert!(swivelled >= 2, "Fig 5 shows the lowest feasible elbow");
    let _ = Vec3::zeros();
}

#[test]
fn fig8_theory_matches_the_sensor_within_two_percent() {
    let s = joint4_sweep(&FiguresConfig::default()).unwrap();
    assert!(s.t.len() > 200);
    let range = s.theory_range();
    assert!(range > 100.0, "the sweep covers joint 4's range: {range}");
    let rms = s.rms_difference();
    assert!(rms < 0.02 * range, "RMS {rms} N m over {range} N m");
    // The noise is really on: readings are not the theory.
    assert!(rms > 0.1);
}

#[test]
fn fig11_force_shrinks_under_secant_and_secant_beats_open_loop() {
    let runs = mode_runs(&FiguresConfig::default()).unwrap();
    let rms: Vec<f64> = runs
        .iter()
        .map(|(_, o)| o.summary.internal_force_rms_n)
        .collect();
    assert!(
        rms[0] < rms[1] / 3.0,
        "secant {} vs open-loop {}",
        rms[0],
        rms[1]
    );
    let r = transfer_rows(&runs[0].1);
    let n = r.len() / 4;
    let mean = |s: &[melarm_sim::figures::TransferRow]| {
        s.iter().map(|x| x.force.norm()).sum::<f64>() / s.len() as f64
    };
    let (first, last) = (mean(&r[..n]), mean(&r[r.len() - n..]));
    assert!(last < 0.5 * first, "secant force {first} N -> {last} N");
}

#[test]
fn every_figure_file_is_written_and_non_trivial() {
    let dir = std::env::temp_dir().join(format!("melarm-figures-{}", std::process::id()));
    let cfg = FiguresConfig {
        out: dir.clone(),
        workspace_samples: 2000,
        ..FiguresConfig::default()
    };
    let reports = write_figures(&cfg).unwrap();
    let names: Vec<&str> = reports.iter().map(|r| r.name).collect();
    assert_eq!(
        names,
        [
            "fig3_workspace",
            "fig5_lowest_elbow",
            "fig8_joint4_sensor",
            "fig11_correction",
            "internal_force"
        ]
    );
    for r in &reports {
        assert!(!r.line.is_empty() && !r.line.contains("NaN"), "{}", r.line);
        for f in &r.files {
            let text = std::fs::read_to_string(f).unwrap();
            assert!(text.len() > 2000, "{} is too small", f.display());
            if f.extension().is_some_and(|e| e == "svg") {
                assert!(
                    text.starts_with("<svg") && text.contains("<text"),
                    "{}",
                    f.display()
                );
            } else {
                assert!(text.lines().count() > 10 && !text.contains("NaN"));
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
