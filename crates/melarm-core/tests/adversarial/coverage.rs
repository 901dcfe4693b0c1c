//! Every public function of the core has a section: the core's sources are
//! read at compile time and each `pub fn` looked up in `COVERED`.

/// Every `pub fn` of the core, by source file, with the section that covers
/// it.
const COVERED: &[(&str, &str)] = &[
    ("batch.rs", "gravity_torques_into"),
    ("batch.rs", "jacobian_into"),
    ("batch.rs", "fk_into"),
    ("batch.rs", "external_torques_into"),
    ("batch.rs", "ik_into"),
    ("batch.rs", "gravity_torques_into_at"),
    ("batch.rs", "jacobian_into_at"),
    ("batch.rs", "fk_into_at"),
    // The structure-of-arrays FK forms: adv_batch_fk_into_soa.
    ("batch/soa.rs", "fk_into_soa"),
    ("batch/soa.rs", "fk_into_soa_at"),
    ("batch/soa.rs", "fk_into_columns"),
    ("batch/soa.rs", "fk_into_columns_at"),
    ("batch.rs", "external_torques_into_at"),
    ("batch.rs", "ik_into_at"),
    ("batch.rs", "estimate_force_into"),
    ("batch.rs", "estimate_force_into_at"),
    ("batch.rs", "fk_batch"),
    ("batch.rs", "ik_wrist_batch"),
    ("batch.rs", "ik_batch"),
    ("batch.rs", "ik_path"),
    ("batch.rs", "gravity_torques_batch"),
    ("batch.rs", "external_torques_batch"),
    ("batch.rs", "jacobian_batch"),
    ("batch.rs", "estimate_force_batch"),
    ("ik.rs", "nearest"), // Swivel::nearest: adv_ik_nearest
    ("ik.rs", "point"),   // ElbowCircle::point: adv_elbow_circle
    ("ik.rs", "hand_angles"),
    ("ik.rs", "elbow_circle"),
    ("ik.rs", "lowest_feasible_swivel"),
    ("ik.rs", "ik_wrist"),
    ("ik.rs", "lowest_elbow"),
    ("ik.rs", "ik"),
    ("kinematics.rs", "mirrored"), // Pose::mirrored: adv_fk
    ("kinematics.rs", "fk"),
    ("kinematics.rs", "joint_axes"),
    ("lib.rs", "within_limits"),
    ("lib.rs", "check_limits"),
    ("math.rs", "rot_x"),
    ("math.rs", "rot_y"),
    ("math.rs", "rot_z"),
    ("math.rs", "mirror_vector"),
    ("math.rs", "mirror_rotation"),
    // Arm and ArmParams: adv_arm_new.
    ("model.rs", "melarm"),
    ("model.rs", "new"),
    ("model.rs", "with_side"),
    ("model.rs", "without_limits"),
    ("model.rs", "params"),
    ("model.rs", "side"),
    ("model.rs", "lengths"),
    ("model.rs", "masses"),
    ("model.rs", "com_ratios"),
    ("model.rs", "limits"),
    ("model.rs", "rates"),
    ("model.rs", "gravity"),
    ("model.rs", "wrist_reach"),
    // Arms from a chain, Frame: adv_from_chain.
    ("model.rs", "is_chain"),
    ("model.rs", "chain_residual"),
    ("srs.rs", "from_xyz_rpy"),
    ("srs.rs", "then"),
    ("srs.rs", "point"),
    ("srs.rs", "from_chain"),
    ("srs.rs", "melarm"), // ChainSpec::melarm: chain.rs table_1_as_a_chain, adv_from_chain
    ("statics.rs", "gravity_torques"),
    ("statics.rs", "potential_energy"),
    ("statics.rs", "jacobian"),
    ("statics.rs", "external_torques"),
    ("statics.rs", "estimate_force"),
    ("statics.rs", "jacobian_condition"),
    // Arc, SwivelSet and Solutions methods: adv_feasible_swivels, adv_ik_all.
    ("swivel.rs", "contains"),
    ("swivel.rs", "len"),
    ("swivel.rs", "is_empty"),
    ("swivel.rs", "full"),
    ("swivel.rs", "arcs"),
    ("swivel.rs", "measure"),
    ("swivel.rs", "nearest_to_zero"),
    ("swivel.rs", "union"),
    ("swivel.rs", "feasible_swivels"),
    ("swivel.rs", "as_slice"),
    ("swivel.rs", "ik_all"),
    // DualArm, Grasp and the free functions: adv_transfer_*.
    ("transfer.rs", "with_separation"),
    ("transfer.rs", "right_to_left"),
    ("transfer.rs", "left_to_right"),
    ("transfer.rs", "pointing"),
    ("transfer.rs", "left_hand_in_box"),
    ("transfer.rs", "grasp_targets"),
    ("transfer.rs", "box_from_left_hand"),
    ("transfer.rs", "right_point_in_left_frame"),
    ("transfer.rs", "secant_correction"),
];

/// Public functions that have no section yet (while one is being written):
/// reported, not failed, by `every_public_fn_has_a_section`.
const PENDING: &[(&str, &str)] = &[];

#[test]
fn every_public_fn_has_a_section() {
    let sources = [
        ("batch.rs", include_str!("../../src/batch.rs")),
        ("batch/soa.rs", include_str!("../../src/batch/soa.rs")),
        ("error.rs", include_str!("../../src/error.rs")),
        ("ik.rs", include_str!("../../src/ik.rs")),
        ("kinematics.rs", include_str!("../../src/kinematics.rs")),
        ("lib.rs", include_str!("../../src/lib.rs")),
        ("math.rs", include_str!("../../src/math.rs")),
        ("model.rs", include_str!("../../src/model.rs")),
        ("srs.rs", include_str!("../../src/srs.rs")),
        ("chain_ik.rs", include_str!("../../src/chain_ik.rs")),
        ("statics.rs", include_str!("../../src/statics.rs")),
        ("swivel.rs", include_str!("../../src/swivel.rs")),
        ("transfer.rs", include_str!("../../src/transfer.rs")),
    ];
    let mut found = Vec::new();
    for (file, text) in sources {
        for line in text.lines() {
            let l = line.trim_start();
            let rest = l
                .strip_prefix("pub fn ")
                .or_else(|| l.strip_prefix("pub const fn "));
            if let Some(rest) = rest {
                let name = rest
                    .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .next()
                    .unwrap_or("");
                found.push((file, name));
            }
        }
    }
    let missing: Vec<_> = found
        .iter()
        .filter(|f| !COVERED.contains(f) && !PENDING.contains(f))
        .collect();
    let stale: Vec<_> = COVERED.iter().filter(|c| !found.contains(c)).collect();
    for p in PENDING.iter().filter(|p| found.contains(p)) {
        println!("adversarial: {}::{} has no section yet (PENDING)", p.0, p.1);
    }
    println!(
        "adversarial coverage: {} public functions, {} covered",
        found.len(),
        found.iter().filter(|f| COVERED.contains(f)).count()
    );
    assert!(
        missing.is_empty() && stale.is_empty(),
        "public functions without a section: {missing:?}; listed but gone: {stale:?}"
    );
}
