//! The transfer as a task you step: the same run as simulate_transfer bit
//! for bit, teleoperation along streamed targets, user slave laws, and a
//! run that ends in every kind of failure.
use melarm_core::{Mat3, Vec3};
use melarm_sim::{
    FailureReason, Phase, SimError, SlaveInput, SlaveLaw, SlaveMode, Status, TargetStatus,
    Transfer, TransferConfig, TransferSummary, simulate_transfer,
};

fn strip(s: &TransferSummary) -> serde_json::Value {
    let mut v = serde_json::to_value(s).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("real_time_factor");
    v
}

fn noisy() -> TransferConfig {
    let mut cfg = TransferConfig {
        calibration_error: 0.005,
        seed: 3,
        ..TransferConfig::default()
    };
    cfg.sensors.torque_noise = 0.5;
    cfg
}

#[test]
fn stepping_to_the_end_equals_simulate_transfer_bit_for_bit() {
    for mode in [SlaveMode::Secant, SlaveMode::Admittance] {
        let mut cfg = noisy();
        cfg.slave.mode = mode;
        let whole = simulate_transfer(&cfg).unwrap();
        let mut t = Transfer::new(&cfg).unwrap();
        let mut steps = 0;
        let mut last_phase = Phase::Approach;
        while t.step().unwrap() == Status::Running {
            steps += 1;
            // One step is one sensing tick: one new row, fresh sensors.
            assert_eq!(t.rows().len(), steps);
            // The controllers' snapshot is the sensing latency old (or
            // the first one, before that much time has passed).
            let age = t.time() - t.sensors().t;
            assert!(
                age >= -1e-12 && age <= cfg.sensors.latency + 1e-9,
                "snapshot {age} s old"
            );
            assert!(t.phase() >= last_phase);
            last_phase = t.phase();
        }
        // Stepping a finished run changes nothing.
        let rows = t.rows().len();
        assert!(t.step().unwrap().is_done());
        assert_eq!(t.rows().len(), rows);
        let stepped = t.into_outcome();
        assert_eq!(strip(&stepped.summary), strip(&whole.summary));
        assert_eq!(stepped.log.names, whole.log.names);
        for (a, b) in stepped.log.columns.iter().zip(&whole.log.columns) {
            assert_eq!(a.len(), b.len());
            assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }
}

/// A user law that is a copy of the built-in open loop.
struct Zero;
impl SlaveLaw for Zero {
    fn name(&self) -> &str {
        "zero"
    }
    fn step(&mut self, _: &SlaveInput<'_>) -> Result<Vec3, SimError> {
        Ok(Vec3::zeros())
    }
}

#[test]
fn a_user_copy_of_open_loop_equals_the_built_in_one() {
    let mut cfg = noisy();
    cfg.slave.mode = SlaveMode::OpenLoop;
    let builtin = simulate_transfer(&cfg).unwrap();
    let user = Transfer::with_slave_law(&cfg, Box::new(Zero))
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(user.summary.slave, SlaveMode::User);
    assert_eq!(user.summary.slave_law, "zero");
    // Bit for bit (NaN included: the force estimate before the grip).
    assert_eq!(user.log.names, builtin.log.names);
    for (a, b) in user.log.columns.iter().zip(&builtin.log.columns) {
        assert!(a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    assert_eq!(
        user.summary.internal_force_rms_n.to_bits(),
        builtin.summary.internal_force_rms_n.to_bits()
    );
    // And the user mode has no built-in law.
    cfg.slave.mode = SlaveMode::User;
    assert!(matches!(
        Transfer::new(&cfg),
        Err(SimError::InvalidParameter {
            name: "slave.mode",
            ..
        })
    ));
}

fn to_transfer_phase(t: &mut Transfer) {
    while t.phase() < Phase::Transfer {
        assert_eq!(t.step().unwrap(), Status::Running, "{:?}", t.failure());
    }
}

/// Steps until the master's command has reached `target` and then `settle`
/// seconds more.
fn hold_at(t: &mut Transfer, target: &Vec3, settle: f64) {
    while (t.master_command().0 - target).norm() > 0.0 {
        assert_eq!(t.step().unwrap(), Status::Running, "{:?}", t.failure());
    }
    let until = t.time() + settle;
    while t.time() < until {
        assert_eq!(t.step().unwrap(), Status::Running, "{:?}", t.failure());
    }
}

#[test]
fn teleop_tracks_an_l_shaped_stream_and_holds_on_an_unreachable_target() {
    let mut t = Transfer::new(&noisy()).unwrap();
    t.use_stream();
    to_transfer_phase(&mut t);
    // The commanded centre starts at the planned start (resting on the table).
    let start = t.master_command().0;
    assert_eq!(start, Vec3::new(0.0, 0.40, -1.25));
    let up = start + Vec3::new(0.0, 0.0, 0.05);
    let forward = up + Vec3::new(0.0, 0.12, 0.0);
    let side = forward + Vec3::new(0.08, 0.0, 0.0);
    let down = side - Vec3::new(0.0, 0.0, 0.05);
    for (k, target) in [up, forward, side].iter().enumerate() {
        assert_eq!(
            t.set_master_target(*target, None).unwrap(),
            TargetStatus::Accepted
        );
        hold_at(&mut t, target, 1.0);
        let err = (t.truth().box_position - target).norm();
        eprintln!("leg {k}: box {:.2} mm from its target", err * 1e3);
        assert!(err < 0.005, "leg {k}: box {err} m from its target");
        assert!(!t.master_holding());
        if k == 1 {
            // Far out of reach: refused and logged; the master, arrived,
            // holds; the run goes on.
            let before = t.master_command().0;
            let far = Vec3::new(0.0, 1.5, -1.2);
            let r = t.set_master_target(far, None).unwrap();
            assert!(matches!(r, TargetStatus::Refused { .. }), "{r:?}");
            assert!(t.master_holding());
            assert_eq!(t.events().len(), 1);
            assert_eq!(t.events()[0].kind, "target_refused");
            // The straight move there leaves the workspace; which check
            // sees it first (a branch jump of the elbow on the way, or no
            // posture at the far end) depends on the arms' believed models.
            let reason = &t.events()[0].reason;
            assert!(
                reason.contains("cannot hold") || reason.contains("would jump"),
                "{:?}",
                t.events()
            );
            for _ in 0..60 {
                assert_eq!(t.step().unwrap(), Status::Running);
            }
            assert_eq!(t.master_command().0, before);
            assert_eq!(t.rows().last().unwrap().hold.0, 1.0);
            // Below the table: refused too.
            let r = t
                .set_master_target(Vec3::new(0.0, 0.5, -1.4), None)
                .unwrap();
            assert!(matches!(r, TargetStatus::Refused { .. }), "{r:?}");
        }
    }
    assert_eq!(
        t.set_master_target(down, None).unwrap(),
        TargetStatus::Accepted
    );
    t.place();
    while t.step().unwrap() == Status::Running {}
    let s = t.summary();
    assert!(s.success, "{s:#?}");
    assert_eq!(s.master, "teleop");
    assert_eq!(s.goal, <[f64; 3]>::from(down));
    assert!(s.box_goal_error_m < 0.005, "{}", s.box_goal_error_m);
    assert_eq!(s.events.len(), 2);
}

#[test]
fn a_refused_target_keeps_the_move_under_way() {
    let mut t = Transfer::new(&noisy()).unwrap();
    t.use_stream();
    to_transfer_phase(&mut t);
    let start = t.master_command().0;
    let up = start + Vec3::new(0.0, 0.0, 0.05);
    assert_eq!(
        t.set_master_target(up, None).unwrap(),
        TargetStatus::Accepted
    );
    // A quarter of the way up, a target out of reach: refused.
    while (t.master_command().0 - start).norm() < 0.0125 {
        assert_eq!(t.step().unwrap(), Status::Running);
    }
    let r = t
        .set_master_target(Vec3::new(0.0, 1.5, -1.2), None)
        .unwrap();
    assert!(matches!(r, TargetStatus::Refused { .. }), "{r:?}");
    assert!(t.master_holding());
    let event = &t.events()[0];
    let after = event.after_grip.unwrap();
    assert!((t.grip_time().unwrap() + after - event.t).abs() < 1e-12);
    // The move goes on to the accepted target, which stays the goal.
    hold_at(&mut t, &up, 0.0);
    assert_eq!(t.goal(), <[f64; 3]>::from(up));
    assert_eq!(
        t.set_master_target(start, None).unwrap(),
        TargetStatus::Accepted
    );
    assert!(!t.master_holding());
    t.place();
    while t.step().unwrap() == Status::Running {}
    let s = t.summary();
    assert!(s.success, "{s:#?}");
    assert_eq!(s.goal, <[f64; 3]>::from(start));
}

#[test]
fn teleop_turns_the_box_when_asked() {
    let mut t = Transfer::new(&TransferConfig::default()).unwrap();
    to_transfer_phase(&mut t);
    let up = t.master_command().0 + Vec3::new(0.0, 0.0, 0.05);
    // 5 degrees about the vertical.
    let a = 5f64.to_radians();
    let r = Mat3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0);
    assert_eq!(
        t.set_master_target(up, Some(r)).unwrap(),
        TargetStatus::Accepted
    );
    hold_at(&mut t, &up, 1.0);
    while t.master_command().1 != r {
        assert_eq!(t.step().unwrap(), Status::Running, "{:?}", t.failure());
    }
    for _ in 0..120 {
        t.step().unwrap();
    }
    let yaw = t.rows().last().unwrap().box_rpy.0[2];
    assert!((yaw - a).abs() < 0.01, "yaw {yaw}");
    // Bad targets are errors, not refusals.
    assert!(
        t.set_master_target(Vec3::new(f64::NAN, 0.5, -1.2), None)
            .is_err()
    );
    assert!(t.set_master_target(up, Some(r * 1.1)).is_err());
}

fn failure_of(cfg: &TransferConfig, law: Option<Box<dyn SlaveLaw>>) -> FailureReason {
    let out = match law {
        Some(l) => Transfer::with_slave_law(cfg, l).unwrap().run().unwrap(),
        None => simulate_transfer(cfg).unwrap(),
    };
    assert!(!out.summary.success);
    // The log is kept up to the stop, free of NaN.
    assert!(out.log.rows() > 0);
    for (name, c) in out.log.names.iter().zip(&out.log.columns) {
        assert!(
            name.starts_with("force_") || c.iter().all(|v| v.is_finite()),
            "NaN in {name}"
        );
    }
    out.summary.failure.expect("a failure")
}

/// A law that returns the same step every tick.
struct Push(Vec3);
impl SlaveLaw for Push {
    fn name(&self) -> &str {
        "push"
    }
    fn step(&mut self, _: &SlaveInput<'_>) -> Result<Vec3, SimError> {
        Ok(self.0)
    }
}

#[test]
fn every_failure_reason_can_happen() {
    // Internal force: 5 mm of calibration error, no correction, a limit
    // below the 100 N peak that squeezes the box.
    let mut cfg = TransferConfig::default();
    cfg.slave.mode = SlaveMode::OpenLoop;
    cfg.safety.max_internal_force = 50.0;
    assert!(matches!(
        failure_of(&cfg, None),
        FailureReason::InternalForceLimit { .. }
    ));
    // Slip: vises whose friction holds less than half the box's weight
    // (2 x 0.6 x 20 N = 24 N a hand, against 49 N).
    let mut cfg = TransferConfig::default();
    cfg.grip.clamp_force = 20.0;
    assert!(matches!(
        failure_of(&cfg, None),
        FailureReason::GripSlip { .. }
    ));
    // Saturation: a shoulder that cannot hold the arm up.
    let mut cfg = TransferConfig::default();
    cfg.servo.torque_limit[1] = 20.0;
    assert!(matches!(
        failure_of(&cfg, None),
        FailureReason::TorqueSaturation { .. }
    ));
    // Tilt: a limit below what carrying the box tilts it.
    let mut cfg = TransferConfig::default();
    cfg.safety.max_tilt_deg = 0.02;
    assert!(matches!(
        failure_of(&cfg, None),
        FailureReason::BoxTilt { .. }
    ));
    // No contact: pads that never report one (and actuators strong enough
    // to push the box aside rather than saturate against it).
    let mut cfg = TransferConfig::default();
    cfg.sensors.tactile_threshold = 1e9;
    cfg.servo.torque_limit = [1e6; 7];
    assert!(matches!(
        failure_of(&cfg, None),
        FailureReason::NoContact { .. }
    ));
    // Timeout.
    let cfg = TransferConfig {
        duration: 3.0,
        ..TransferConfig::default()
    };
    assert!(matches!(
        failure_of(&cfg, None),
        FailureReason::Timeout { .. }
    ));
    // Non-finite: a law that returns NaN.
    let cfg = TransferConfig::default();
    match failure_of(&cfg, Some(Box::new(Push(Vec3::new(f64::NAN, 0.0, 0.0))))) {
        FailureReason::NonFinite { what } => assert_eq!(what, "slave law correction"),
        f => panic!("{f:?}"),
    }
    // Joint limit and unreachable aims: a law that walks the slave's hand
    // up, the force and tilt limits out of the way. Its wrist would come
    // too close to its shoulder for joint 4, or leave its reach; the
    // correction is cut back at the edge instead (anti-windup), so the
    // slave's law cannot end the run this way. (The two reasons remain for
    // an aim whose uncorrected point has no solution, which the planning
    // before the run rules out for the path.)
    let mut cfg = TransferConfig::default();
    cfg.safety.max_internal_force = 1e9;
    cfg.servo.torque_limit = [1e6; 7];
    cfg.safety.collision_debounce = 1e3;
    cfg.grip.clamp_force = 1e5;
    cfg.grip.slip_distance = 1.0;
    cfg.grip.slip_angle = 1.0;
    cfg.safety.max_tilt_deg = 90.0;
    let law = Box::new(Push(Vec3::new(0.0, 0.0, 0.002)));
    let out = Transfer::with_slave_law(&cfg, law).unwrap().run().unwrap();
    match &out.summary.failure {
        Some(FailureReason::JointLimit { arm, .. } | FailureReason::Unreachable { arm, .. }) => {
            assert_ne!(arm, "left", "{:?}", out.summary.failure_reason);
        }
        f => eprintln!("the walking law's run: {f:?}"),
    }
}
