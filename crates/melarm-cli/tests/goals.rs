//! `melarm goals`: the map of accepted box goals agrees with `check_goal`
//! cell by cell, and its files say what it found.

use melarm_cli::cli_main;
use melarm_cli::goals::{GoalMapConfig, GoalVerdict, goal_map, write_goal_map};
use melarm_sim::{SimError, TransferConfig, check_goal};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("melarm-goals-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn check(goal: [f64; 3]) -> Result<(), SimError> {
    check_goal(&TransferConfig {
        goal,
        ..TransferConfig::default()
    })
}

#[test]
fn default_goal_is_accepted_and_every_cell_agrees_with_check_goal() {
    let map = goal_map(&GoalMapConfig::default()).unwrap();
    assert_eq!(
        (map.xs.len(), map.ys.len(), map.zs.len()),
        (17, 18, 8),
        "x -0.40..0.40, y 0.15..1.00, z -1.25..-0.90 every 0.05 m"
    );
    assert_eq!(map.cells.len(), 17 * 18 * 8);
    assert!(
        (map.zs[0] - (-1.25)).abs() < 1e-12,
        "from the resting height"
    );
    // The default goal is a grid point, and accepted.
    let g = map.nearest([0.0, 0.6, -1.25]).unwrap();
    assert!(
        (g.goal[0] - 0.0).abs() < 1e-9
            && (g.goal[1] - 0.6).abs() < 1e-9
            && (g.goal[2] + 1.25).abs() < 1e-9,
        "{:?}",
        g.goal
    );
    assert_eq!(g.verdict, GoalVerdict::Accepted);
    // Every cell is what check_goal says of its goal.
    for c in &map.cells {
        let r = check(c.goal);
        assert_eq!(c.verdict.is_accepted(), r.is_ok(), "{:?}: {:?}", c.goal, r);
        assert_eq!(GoalVerdict::from_check(r).unwrap(), c.verdict);
        if !c.verdict.is_accepted() {
            assert!(c.verdict.arm().is_some(), "{:?} names no arm", c.goal);
        }
    }
    // Cell indexing: x fastest, then y, then z.
    let c = map.cell(3, 5, 2).unwrap();
    assert_eq!(c.goal, [map.xs[3], map.ys[5], map.zs[2]]);
    assert!(map.cell(17, 0, 0).is_none());
    // The accepted region is small and holds the default goal. With the
    // hands pitched 35 deg down it is a band through the start: |x| <=
    // 0.25, from y 0.15 at the resting height up to y 1.0 at z -1.05 (2
    // deg margin; at 45 deg it was |x| <= 0.2, y 0.4-0.75, z <= -1.15, and
    // no goal kept the margin).
    let acc = map.accepted();
    assert!(acc > 20 && acc < 300, "{acc} accepted");
    let [x, y, z] = map.accepted_ranges().unwrap();
    assert!(x[0] >= -0.3 && x[1] <= 0.3, "{x:?}");
    assert!(y[0] >= 0.15 && y[1] <= 1.0, "{y:?}");
    assert!(z[0] == map.zs[0] && z[1] <= -1.0, "{z:?}");
    // Refused goals name the binding joint where a limit binds.
    assert!(
        map.cells
            .iter()
            .any(|c| matches!(c.verdict, GoalVerdict::JointLimit { joint: 1..=7, .. }))
    );
    let line = map.summary_line();
    assert!(
        line.contains(&format!("{acc} of 2448 goals accepted")),
        "{line}"
    );
    // The README quotes the count and the x range: they are the code's.
    let readme = readme_words();
    for quoted in [
        format!("accepts {acc} of the 2,448 box-centre goals"),
        format!("{acc} of its 2,448 grid points"),
        format!("# {acc} {} {}", x[0], x[1]),
        format!("assert ok.sum() == {acc}"),
    ] {
        assert!(readme.contains(&quoted), "the README should say `{quoted}`");
    }
}

/// The README with every run of white space made one space (a quoted
/// phrase may be wrapped over lines).
fn readme_words() -> String {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn a_goal_far_forward_is_refused() {
    let cfg = GoalMapConfig {
        x: [0.0, 0.0],
        y: [0.6, 1.2],
        z: Some([-1.25, -1.25]),
        ..GoalMapConfig::default()
    };
    let map = goal_map(&cfg).unwrap();
    assert_eq!(map.cells.len(), 13);
    let far = map.nearest([0.0, 1.2, -1.25]).unwrap();
    assert!((far.goal[1] - 1.2).abs() < 1e-9);
    assert!(!far.verdict.is_accepted(), "{:?}", far.verdict);
    assert!(far.verdict.arm().is_some());
    assert!(check([0.0, 1.2, -1.25]).is_err());
    assert!(map.cells[0].verdict.is_accepted(), "y = 0.6 is accepted");
}

#[test]
fn bad_grids_are_refused() {
    for step in [0.0, -0.05, f64::NAN, 1e-4] {
        let cfg = GoalMapConfig {
            step,
            ..GoalMapConfig::default()
        };
        assert!(
            matches!(
                goal_map(&cfg),
                Err(melarm_cli::ToolError::Sim(
                    SimError::InvalidParameter { .. }
                ))
            ),
            "step {step}"
        );
    }
    let cfg = GoalMapConfig {
        x: [0.4, -0.4],
        ..GoalMapConfig::default()
    };
    assert!(matches!(
        goal_map(&cfg),
        Err(melarm_cli::ToolError::Sim(SimError::InvalidParameter {
            name: "x",
            ..
        }))
    ));
}

#[test]
fn csv_has_one_row_per_cell_and_the_svg_is_drawn() {
    let map = goal_map(&GoalMapConfig::default()).unwrap();
    let dir = tmp("files");
    let files = write_goal_map(&map, &dir).unwrap();
    assert_eq!(files, [dir.join("goals.svg"), dir.join("goals.csv")]);
    let csv = std::fs::read_to_string(dir.join("goals.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("x,y,z,accepted,reason,arm,joint"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), map.cells.len());
    for (r, c) in rows.iter().zip(&map.cells) {
        assert_eq!(r.len(), 7, "{r:?}");
        for (field, g) in r.iter().zip(c.goal) {
            assert!((field.parse::<f64>().unwrap() - g).abs() < 1e-4);
        }
        assert_eq!(r[3], if c.verdict.is_accepted() { "1" } else { "0" });
        assert_eq!(r[4], c.verdict.reason());
        assert_eq!(r[5], c.verdict.arm().unwrap_or(""));
        assert_eq!(
            r[6],
            c.verdict.joint().map_or(String::new(), |j| j.to_string())
        );
    }
    let svg = std::fs::read_to_string(dir.join("goals.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.len() > 50_000,
        "{}",
        svg.len()
    );
    assert!(svg.matches("<rect").count() >= map.cells.len());
    for text in [
        "accepted",
        "refused: joint 4 binds",
        "pale: the left arm binds",
        "default goal",
        "robot frame R",
        "z = -1.25 m",
        "z = -0.90 m",
    ] {
        assert!(svg.contains(text), "goals.svg lacks {text:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_goals_writes_both_files() {
    let dir = tmp("cli");
    let args = ["melarm", "goals", "--out", dir.to_str().unwrap()].map(String::from);
    assert_eq!(cli_main(args), 0);
    assert!(dir.join("goals.csv").is_file() && dir.join("goals.svg").is_file());
    let bad = [
        "melarm",
        "goals",
        "--step",
        "0",
        "--out",
        dir.to_str().unwrap(),
    ]
    .map(String::from);
    assert_eq!(cli_main(bad), 2);
    std::fs::remove_dir_all(&dir).ok();
}
