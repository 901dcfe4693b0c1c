//! `melarm figures`: the figure data are checked, not just produced.

use melarm_cli::figures::{
    FIG5_WRISTS, FiguresConfig, carry_span, joint4_sweep, lowest_elbow_cases, mode_runs,
    transfer_rows, workspace, workspace_slices, wrist_of, write_figures,
};
use melarm_core::{Side, Swivel, Vec3, ik_wrist, within_limits};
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
fn fig3_regions_are_the_reachable_cells_and_their_outline() {
    let sep = 0.8;
    let slices = workspace_slices(0.04, sep).unwrap();
    assert_eq!(slices.len(), 3);
    for s in &slices {
        let arm = sim_arm_model(s.side);
        let mut inside = 0;
        for j in 0..s.v.len() {
            for i in 0..s.u.len() {
                // The plane: x through the shoulder (sagittal) or y = 0 (front).
                let p = s.point(i, j);
                if s.view == "sagittal" {
                    assert_eq!(p.x, s.shoulder.x);
                } else {
                    assert_eq!(p.y, 0.0);
                }
                let sol = ik_wrist(&arm, &(p - s.shoulder), Swivel::LOWEST_FEASIBLE);
                assert_eq!(sol.is_ok(), s.is_reachable(i, j), "{} {p:?}", s.view);
                if let Ok(sol) = sol {
                    inside += 1;
                    let a = sol.angles;
                    let q = melarm_core::Joints::from([a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0]);
                    assert!(within_limits(&arm, &q));
                }
            }
        }
        assert!(inside > 50, "{} {:?}: {inside} cells", s.view, s.side);
        // The fill covers exactly the reachable cells.
        let filled: f64 = s
            .fill_rects()
            .iter()
            .map(|[a, b]| (b.0 - a.0) * (b.1 - a.1))
            .sum();
        assert!((filled - s.area()).abs() < 1e-9, "{filled} vs {}", s.area());
        // Every outline segment is a cell edge with a reachable cell on
        // exactly one side.
        let outline = s.outline();
        assert!(outline.len() > 10);
        let cell = |u: f64, v: f64| {
            let i = ((u - s.u[0]) / s.step).round();
            let j = ((v - s.v[0]) / s.step).round();
            i >= 0.0 && j >= 0.0 && s.is_reachable(i as usize, j as usize)
        };
        let h = 0.5 * s.step;
        for [a, b] in &outline {
            let (mu, mv) = (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
            let (l, r) = if a.1 == b.1 {
                // Horizontal: cells below and above the middle of the segment
                // (a run's middle may fall on a cell edge: step off it).
                let mu = a.0 + h;
                (cell(mu, mv - h), cell(mu, mv + h))
            } else {
                let mv = a.1 + h;
                (cell(mu - h, mv), cell(mu + h, mv))
            };
            assert_ne!(l, r, "{} segment {a:?}-{b:?}", s.view);
        }
    }
    // The left arm's front region is the mirror image of the right arm's.
    let (r, l) = (&slices[1], &slices[2]);
    assert_eq!(r.reachable.len(), l.reachable.len());
    for j in 0..r.v.len() {
        for i in 0..r.u.len() {
            let m = r.u.len() - 1 - i;
            assert_eq!(r.is_reachable(i, j), l.is_reachable(m, j));
        }
    }
    assert!(workspace_slices(0.0, sep).is_err() && workspace_slices(f64::NAN, sep).is_err());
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
    // The README quotes the figure: it is the code's.
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let readme = text.split_whitespace().collect::<Vec<_>>().join(" ");
    let quoted = format!(
        "RMS difference {:.1}% of the torque's range",
        100.0 * rms / range
    );
    assert!(readme.contains(&quoted), "the README should say `{quoted}`");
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
    let mean = |s: &[melarm_cli::figures::TransferRow]| {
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
    let text = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    // Fig 5: a legend entry per target, the marks explained, the frame named.
    let fig5 = text("fig5_lowest_elbow.svg");
    let cases = lowest_elbow_cases(&FIG5_WRISTS).unwrap();
    for (k, c) in cases.iter().enumerate() {
        let entry = format!(
            "target {}: wrist ({:.2}, {:.2}, {:.2}) m",
            k + 1,
            c.wrist.x,
            c.wrist.y,
            c.wrist.z
        );
        assert!(fig5.contains(&entry), "fig5 lacks {entry:?}");
    }
    let broken = cases.iter().filter(|c| c.violation.is_some()).count();
    assert!(broken >= 2);
    assert_eq!(fig5.matches("lowest elbow breaks joint").count(), broken);
    for entry in [
        "shoulder (origin of S)",
        "wrist target",
        "lowest elbow breaks a Table 1 limit",
        "lowest feasible elbow",
        "right shoulder frame S",
    ] {
        assert!(fig5.contains(entry), "fig5 lacks {entry:?}");
    }
    // Fig 3: the views name their frame and plane; the grid CSV is the
    // regions drawn, every reachable cell reachable by the IK.
    let fig3 = text("fig3_workspace.svg");
    for entry in [
        "sagittal plane x = +0.40 m, robot frame R",
        "front plane y = 0",
        "R (m)",
    ] {
        assert!(fig3.contains(entry), "fig3 lacks {entry:?}");
    }
    let grid = text("fig3_workspace_grid.csv");
    let mut lines = grid.lines();
    assert_eq!(lines.next(), Some("view,arm,x,y,z,reachable"));
    let slices = workspace_slices(cfg.workspace_grid, 0.8).unwrap();
    let mut n = 0;
    let mut reachable = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let side = if f[1] == "right" {
            Side::Right
        } else {
            Side::Left
        };
        let p = Vec3::new(
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
            f[4].parse().unwrap(),
        );
        let shoulder = Vec3::new(if side == Side::Right { 0.4 } else { -0.4 }, 0.0, 0.0);
        if f[5] == "1" {
            reachable += 1;
            // Only every 7th is solved again: the grid test above checks all.
            if reachable % 7 == 0 {
                let arm = sim_arm_model(side);
                assert!(
                    ik_wrist(&arm, &(p - shoulder), Swivel::LOWEST_FEASIBLE).is_ok(),
                    "{l}"
                );
            }
        }
        n += 1;
    }
    let cells: usize = slices.iter().map(|s| s.reachable.len()).sum();
    let inside: usize = slices
        .iter()
        .map(|s| s.reachable.iter().filter(|r| **r).count())
        .sum();
    assert_eq!((n, reachable), (cells, inside));
    // The internal force has its CSV: t and |f| per slave mode.
    let internal = text("internal_force.csv");
    let mut lines = internal.lines();
    assert_eq!(lines.next(), Some("mode,t,internal_force_n"));
    let mut modes = std::collections::BTreeSet::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), 3, "{l}");
        modes.insert(f[0].to_string());
        let (t, v): (f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
        assert!(t > 0.0 && v.is_finite() && v >= 0.0, "{l}");
    }
    assert_eq!(modes.len(), 3, "{modes:?}");
    // Fig 11 and the internal force: the legend beside the data (its text
    // right of every plot), the lift's end and the set-down's start
    // marked.
    for (name, plots_width) in [
        ("fig11_correction.svg", 1100.0),
        ("internal_force.svg", 800.0),
    ] {
        let svg = text(name);
        for mark in ["lift ends", "set-down starts"] {
            assert!(svg.contains(mark), "{name} lacks {mark:?}");
        }
        for law in ["secant slave", "open-loop slave", "admittance slave"] {
            let x = text_x(&svg, law).unwrap_or_else(|| panic!("{name} lacks {law:?}"));
            assert!(
                x > plots_width,
                "{name}: {law:?} at x = {x}, over the plots"
            );
        }
    }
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

/// The x of the SVG `<text>` element whose content is `content`.
fn text_x(svg: &str, content: &str) -> Option<f64> {
    // plotters writes a text's content on a line of its own.
    let end = svg
        .find(&format!(">{content}</text>"))
        .or_else(|| svg.find(&format!(">\n{content}\n</text>")))?;
    let start = svg[..end].rfind("<text")?;
    let tag = &svg[start..end];
    let x = tag.split("x=\"").nth(1)?.split('"').next()?;
    x.parse().ok()
}

#[test]
fn the_carry_lies_inside_the_transfer_for_every_law() {
    let runs = mode_runs(&FiguresConfig::default()).unwrap();
    for (mode, out) in &runs {
        let (lift_end, set_down) = carry_span(out).unwrap();
        let rows = transfer_rows(out);
        let (t0, t1) = (rows[0].t, rows[rows.len() - 1].t);
        assert!(
            t0 < lift_end && lift_end < set_down && set_down < t1,
            "{mode:?}: {t0} < {lift_end} < {set_down} < {t1}"
        );
    }
}
