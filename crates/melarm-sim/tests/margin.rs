//! The planning margin: the default plan keeps it, with room, on every
//! joint of both arms at every path sample, and with a 5 mm calibration
//! error and 0.5 N m of torque noise the secant slave carries the box on
//! held-out seeds (release mode: `cargo test --release`).
use melarm_core::transfer::{BoxPose, DualArm, Grasp, grasp_targets};
use melarm_core::{Mat3, Side, Swivel, Target, Vec3, ik};
use melarm_sim::{
    DEFAULT_PLAN_MARGIN, SlaveMode, TransferConfig, path_clearance, sim_arm_model,
    simulate_transfer,
};

/// How far inside its limits every joint stays along the default path,
/// at least (measured: 7.41 deg, joint 4 at the lifted start).
const ROOM: f64 = 7.0 * std::f64::consts::PI / 180.0;

#[test]
fn the_default_plan_keeps_the_margin_on_every_joint_at_every_sample() {
    // The ideal robot: the planner's models are then the simulated arms,
    // which this walk uses.
    let cfg = TransferConfig::ideal();
    assert_eq!(cfg.plan_margin, DEFAULT_PLAN_MARGIN);
    // The path walked here independently of the planner: lift, carry,
    // lower, every 2 mm, both hands at the lowest feasible elbow with the
    // margin (no calibration error: the slave's expected path is the true
    // one).
    let l = &cfg.layout;
    let grasp = Grasp::pointing(l.box_size[0], l.grasp_pitch);
    let arms = DualArm::with_separation(l.shoulder_separation);
    let shoulder = Vec3::new(0.5 * l.shoulder_separation, 0.0, 0.0);
    let start = Vec3::new(l.box_start[0], l.box_start[1], l.resting_z());
    let goal = Vec3::from(cfg.goal);
    let lift = Vec3::new(0.0, 0.0, l.lift_height);
    let waypoints = [start, start + lift, goal + lift, goal];
    let models = [sim_arm_model(Side::Right), sim_arm_model(Side::Left)];
    let mut least = [[f64::INFINITY; 7]; 2];
    let mut samples = 0;
    for w in waypoints.windows(2) {
        let n = ((w[1] - w[0]).norm() / 0.002).ceil().max(1.0) as usize;
        for k in 0..=n {
            let c = w[0] + (w[1] - w[0]) * (k as f64 / n as f64);
            let pose = BoxPose {
                center: c - shoulder,
                rotation: Mat3::identity(),
            };
            let t = grasp_targets(&arms, &grasp, &pose);
            let targets = [
                (t.right_position, t.right_rotation),
                (t.left_position, t.left_rotation),
            ];
            for (a, (arm, (p, r))) in models.iter().zip(targets).enumerate() {
                let margin = Swivel::LowestFeasible {
                    margin: cfg.plan_margin,
                };
                let q = ik(arm, Target::Hand, &p, &r, margin)
                    .unwrap_or_else(|e| panic!("arm {a} at {c:?}: {e}"))
                    .q;
                let lim = arm.limits().unwrap();
                for j in 0..7 {
                    let room = (q[j] - lim.lower[j]).min(lim.upper[j] - q[j]);
                    assert!(
                        room >= cfg.plan_margin,
                        "arm {a} joint {} at {c:?}: {room} rad",
                        j + 1
                    );
                    least[a][j] = least[a][j].min(room);
                }
            }
            samples += 1;
        }
    }
    assert!(samples > 150, "{samples}");
    for (a, arm) in least.iter().enumerate() {
        eprintln!(
            "{} arm, least distance to a limit along the path (deg): {:?}",
            ["right", "left"][a],
            arm.map(|v| (v.to_degrees() * 100.0).round() / 100.0)
        );
        for (j, v) in arm.iter().enumerate() {
            assert!(
                *v >= ROOM,
                "arm {a} joint {}: {} deg",
                j + 1,
                v.to_degrees()
            );
        }
    }
    // The planner reports the same (its pre-grasp poses keep more).
    let planned = path_clearance(&cfg).unwrap();
    for (p, w) in planned.iter().flatten().zip(least.iter().flatten()) {
        assert!((p - w).abs() < 1e-9, "{p} vs {w}");
    }
    // Through the slave's believed geometry, with the held-out seeds' 5 mm
    // errors, the expected path keeps the margin too.
    for seed in 100..120 {
        let c = TransferConfig {
            calibration_error: 0.005,
            seed,
            ..TransferConfig::default()
        };
        let cl = path_clearance(&c).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        for v in cl.iter().flatten() {
            assert!(
                *v >= 6f64.to_radians(),
                "seed {seed}: {} deg",
                v.to_degrees()
            );
        }
    }
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "20 transfers: run in release mode (cargo test --release)"
)]
fn secant_carries_the_box_on_19_of_20_held_out_seeds() {
    let base = TransferConfig {
        calibration_error: 0.005,
        sensors: melarm_sim::SensorConfig {
            torque_noise: 0.5,
            ..Default::default()
        },
        ..TransferConfig::default()
    };
    assert_eq!(base.slave.mode, SlaveMode::Secant);
    let results: Vec<(u64, Result<bool, String>, String)> = std::thread::scope(|s| {
        let runs: Vec<_> = (100..120u64)
            .map(|seed| {
                s.spawn(move || {
                    let cfg = TransferConfig { seed, ..base };
                    match simulate_transfer(&cfg) {
                        Ok(o) => (
                            seed,
                            Ok(o.summary.success),
                            format!("{:?}", o.summary.failure_reason),
                        ),
                        Err(e) => (seed, Err(e.to_string()), String::new()),
                    }
                })
            })
            .collect();
        runs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut ok = 0;
    for (seed, r, why) in &results {
        match r {
            Ok(true) => ok += 1,
            Ok(false) => eprintln!("seed {seed}: failed: {why}"),
            Err(e) => panic!("seed {seed} refused: {e}"),
        }
    }
    eprintln!("secant, 5 mm, 0.5 N m: {ok} of 20 held-out seeds succeed");
    assert!(ok >= 19, "{ok} of 20");
    // And the default run.
    let d = simulate_transfer(&TransferConfig::default()).unwrap();
    assert!(d.summary.success, "{:?}", d.summary.failure_reason);
}
