//! melarm's own URDF export loaded back, and every error of the loader.

use melarm_core::{Arm, Joints, Side, Vec3, fk, gravity_torques, jacobian};
use melarm_sim::TransferConfig;
use melarm_sim::export::{ArmSelection, ExportOptions, urdf};
use melarm_urdf::{
    FromUrdf, UrdfError, UrdfOptions, arm_from_urdf, arm_from_urdf_str, chain_from_urdf_str,
    load_urdf_str,
};

/// Both arms on the torso, as `melarm export` writes them.
fn export() -> String {
    let opts = ExportOptions {
        arms: ArmSelection::Both,
        ..ExportOptions::default()
    };
    urdf(&TransferConfig::default(), &opts).unwrap()
}

fn opts(base: &str, tip: &str) -> UrdfOptions {
    UrdfOptions {
        base: Some(base.into()),
        tip: Some(tip.into()),
        ..UrdfOptions::default()
    }
}

/// Postures spread over every joint's range (a fixed generator: the
/// tests are deterministic).
fn postures(n: usize) -> Vec<Joints> {
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| Joints::from_fn(|_, _| (next() * 2.0 - 1.0) * 3.0))
        .collect()
}

/// Replaces the one occurrence of `from` in `text`.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "{from:?}");
    text.replacen(from, to, 1)
}

/// The `<joint name="name" ...> ... </joint>` element of `text`.
fn joint_element<'a>(text: &'a str, name: &str) -> &'a str {
    let start = text.find(&format!("<joint name=\"{name}\"")).unwrap();
    let end = start + text[start..].find("</joint>").unwrap();
    &text[start..end]
}

/// `text` with `from` replaced by `to` inside joint `name` only.
fn edit_joint(text: &str, name: &str, from: &str, to: &str) -> String {
    let old = joint_element(text, name);
    edit(text, old, &edit(old, from, to))
}

/// `text` with `from` replaced by `to` inside link `name` only.
fn edit_link(text: &str, name: &str, from: &str, to: &str) -> String {
    let start = text.find(&format!("<link name=\"{name}\">")).unwrap();
    let end = start + text[start..].find("</link>").unwrap();
    let old = &text[start..end];
    edit(text, old, &edit(old, from, to))
}

#[test]
fn the_right_arm_of_the_export_loads_back_exactly() {
    let text = export();
    let arm = arm_from_urdf_str(&text, &opts("right_shoulder", "right_hand")).unwrap();
    assert!(!arm.is_chain());
    assert_eq!(arm, Arm::melarm(Side::Right));
    // The default tip is the one leaf below the shoulder.
    let by_default = UrdfOptions {
        base: Some("right_shoulder".into()),
        ..UrdfOptions::default()
    };
    assert_eq!(arm_from_urdf_str(&text, &by_default).unwrap(), arm);
    // The export of the right arm alone: the torso is the root, so the
    // default base is the torso and the default tip the hand.
    let right = urdf(
        &TransferConfig::default(),
        &ExportOptions {
            arms: ArmSelection::Right,
            ..ExportOptions::default()
        },
    )
    .unwrap();
    let from_torso = arm_from_urdf_str(&right, &UrdfOptions::default()).unwrap();
    assert!(from_torso.is_chain());
}

#[test]
fn the_export_without_limits_loads_back_as_the_arm_without_limits() {
    let model = Arm::melarm(Side::Right).without_limits();
    let text = urdf(
        &TransferConfig::default(),
        &ExportOptions {
            model,
            ..ExportOptions::default()
        },
    )
    .unwrap();
    let arm = arm_from_urdf_str(&text, &opts("right_shoulder", "right_hand")).unwrap();
    assert_eq!(arm, model);
}

#[test]
fn the_left_arm_of_the_export_is_a_chain_arm_with_the_left_arms_kinematics() {
    let text = export();
    let chain = chain_from_urdf_str(&text, &opts("left_shoulder", "left_hand")).unwrap();
    let arm = arm_from_urdf_str(&text, &opts("left_shoulder", "left_hand")).unwrap();
    // The left arm's axes are mirrored (-M j), which is not Table 1's
    // right-arm chain: the loader gives a right-handed chain arm whose
    // joints turn the other way, with the same points.
    assert!(arm.is_chain());
    assert_eq!(arm.side(), Side::Right);
    let loaded = load_urdf_str(&text, &opts("left_shoulder", "left_hand")).unwrap();
    assert_eq!(loaded.chain, chain);
    assert_eq!(loaded.arm, arm);
    assert_eq!(loaded.joints[6], "left_joint7");
    assert_eq!(
        (loaded.base.as_str(), loaded.tip.as_str()),
        ("left_shoulder", "left_hand")
    );
    assert_eq!(melarm_core::Arm::from_chain(&chain).unwrap(), arm);
    assert!(arm.chain_residual() < 1e-12, "{}", arm.chain_residual());
    assert_eq!(chain.joints[1].axis, Vec3::new(0.0, -1.0, 0.0));
    let left = Arm::melarm(Side::Left);
    for k in 0..3 {
        assert!((arm.lengths()[k] - left.lengths()[k]).abs() < 1e-15);
        assert!((arm.masses()[k] - left.masses()[k]).abs() < 1e-12);
    }
    assert_eq!(arm.limits(), left.limits());
    let mut worst = [0.0f64; 4];
    for q in postures(2000) {
        let (a, b) = (fk(&arm, &q).unwrap(), fk(&left, &q).unwrap());
        worst[0] = worst[0].max((a.hand - b.hand).amax());
        worst[0] = worst[0].max((a.elbow - b.elbow).amax());
        worst[0] = worst[0].max((a.wrist - b.wrist).amax());
        worst[1] = worst[1].max((a.hand_rotation - b.hand_rotation).amax());
        let (ga, gb) = (
            gravity_torques(&arm, &q).unwrap(),
            gravity_torques(&left, &q).unwrap(),
        );
        worst[2] = worst[2].max((ga - gb).amax());
        let (ja, jb) = (jacobian(&arm, &q).unwrap(), jacobian(&left, &q).unwrap());
        worst[3] = worst[3].max((ja - jb).amax());
    }
    assert!(worst.iter().all(|&w| w < 1e-12), "{worst:?}");
}

#[test]
fn from_the_torso_the_kinematics_are_the_shoulders_offset_by_the_mount() {
    let text = export();
    let mount = Vec3::new(0.4, 0.0, 0.0);
    let arm = arm_from_urdf_str(&text, &opts("torso", "right_hand")).unwrap();
    let shoulder = Arm::melarm(Side::Right);
    assert!(arm.is_chain());
    let mut worst: f64 = 0.0;
    for q in postures(2000) {
        let (a, b) = (fk(&arm, &q).unwrap(), fk(&shoulder, &q).unwrap());
        worst = worst.max((a.hand - (b.hand + mount)).amax());
        worst = worst.max((a.elbow - (b.elbow + mount)).amax());
        worst = worst.max((a.hand_rotation - b.hand_rotation).amax());
        let (ga, gb) = (
            gravity_torques(&arm, &q).unwrap(),
            gravity_torques(&shoulder, &q).unwrap(),
        );
        worst = worst.max((ga - gb).amax());
    }
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn fixed_links_fold_into_the_joints_and_their_masses_into_the_bodies() {
    // A fixed link between joints 3 and 4 with 2 kg at its origin, and
    // the elbow joint's origin shortened by the fixed joint's offset: the
    // same arm, the upper arm's body 2 kg heavier at that point.
    let text = export();
    let l1 = Arm::melarm(Side::Right).lengths()[0];
    let extra = "<link name=\"right_brace\"><inertial><origin xyz=\"0 0 0\"/><mass value=\"2\"/>\
                 <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>\
                 <joint name=\"right_brace_fixed\" type=\"fixed\"><parent link=\"right_link3\"/>\
                 <child link=\"right_brace\"/><origin xyz=\"0 0 -0.1\" rpy=\"0 0 0\"/></joint>";
    let text = edit(&text, "</robot>", &format!("{extra}</robot>"));
    let text = edit_joint(
        &text,
        "right_joint4",
        "<parent link=\"right_link3\"/>",
        "<parent link=\"right_brace\"/>",
    );
    let text = edit_joint(
        &text,
        "right_joint4",
        &format!("xyz=\"0 0 -{l1}\""),
        &format!("xyz=\"0 0 -{}\"", l1 - 0.1),
    );
    let chain = chain_from_urdf_str(&text, &opts("right_shoulder", "right_hand")).unwrap();
    let plain = chain_from_urdf_str(&export(), &opts("right_shoulder", "right_hand")).unwrap();
    let m = plain.joints[2].mass;
    assert_eq!(chain.joints[2].mass, m + 2.0);
    let expected = (plain.joints[2].com * m + Vec3::new(0.0, 0.0, -0.1) * 2.0) / (m + 2.0);
    assert!((chain.joints[2].com - expected).amax() < 1e-15);
    assert!((chain.joints[3].origin.translation - Vec3::new(0.0, 0.0, -l1)).amax() < 1e-15);
    let arm = arm_from_urdf_str(&text, &opts("right_shoulder", "right_hand")).unwrap();
    let q = postures(1)[0];
    let p = fk(&arm, &q).unwrap();
    let r = fk(&Arm::melarm(Side::Right), &q).unwrap();
    assert!((p.hand - r.hand).amax() < 1e-12);
}

#[test]
fn links_beyond_a_moving_joint_off_the_chain_are_not_part_of_the_arm() {
    // A 5 kg finger on the hand's link through a prismatic joint: it is
    // not one of the seven joints' bodies, so the arm is Table 1's still.
    let finger = "<link name=\"right_finger\"><inertial><origin xyz=\"0 0 -0.1\"/><mass value=\"5\"/>\
                  <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>\
                  <joint name=\"right_finger_slide\" type=\"prismatic\"><parent link=\"right_link7\"/>\
                  <child link=\"right_finger\"/><axis xyz=\"1 0 0\"/>\
                  <limit lower=\"0\" upper=\"0.05\" effort=\"10\" velocity=\"0.1\"/></joint>";
    let text = edit(&export(), "</robot>", &format!("{finger}</robot>"));
    let arm = arm_from_urdf_str(&text, &opts("right_shoulder", "right_hand")).unwrap();
    assert_eq!(arm, Arm::melarm(Side::Right));
    // Two leaves below the shoulder now; the finger's chain has a
    // prismatic joint.
    let e = arm_from_urdf_str(
        &text,
        &UrdfOptions {
            base: Some("right_shoulder".into()),
            ..UrdfOptions::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(&e, UrdfError::SeveralLeaves { leaves, .. } if leaves.len() == 2),
        "{e:?}"
    );
    let e = error(&text, "right_shoulder", "right_finger");
    assert!(
        matches!(&e, UrdfError::UnsupportedJoint { joint, .. } if joint == "right_finger_slide"),
        "{e:?}"
    );
}

#[test]
fn from_urdf_reads_a_file_and_names_it_in_errors() {
    let dir = std::env::temp_dir().join(format!("melarm-urdf-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("melarm.urdf");
    std::fs::write(&path, export()).unwrap();
    let arm = Arm::from_urdf(&path, &opts("right_shoulder", "right_hand")).unwrap();
    assert_eq!(arm, Arm::melarm(Side::Right));
    let missing = dir.join("missing.urdf");
    let e = arm_from_urdf(&missing, &UrdfOptions::default()).unwrap_err();
    assert!(
        matches!(&e, UrdfError::Read { path, source }
            if path == &missing && source.kind() == std::io::ErrorKind::NotFound),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("cannot read URDF file "), "{e}");
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, "<robot name=\"x\"><link name=\"a\"></robot>").unwrap();
    let e = arm_from_urdf(&bad, &UrdfOptions::default()).unwrap_err();
    assert!(
        matches!(&e, UrdfError::Parse { path: Some(p), .. } if p == &bad),
        "{e:?}"
    );
    std::fs::write(&bad, b"<robot name=\"\xff\"/>").unwrap();
    let e = arm_from_urdf(&bad, &UrdfOptions::default()).unwrap_err();
    assert!(e.to_string().contains("not UTF-8"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The error of loading `text` from `base` to `tip`.
fn error(text: &str, base: &str, tip: &str) -> UrdfError {
    arm_from_urdf_str(text, &opts(base, tip)).unwrap_err()
}

#[test]
fn malformed_text_is_a_parse_error() {
    for text in [
        "",
        "not xml",
        "<robot",
        "<robot><joint name=\"j\" type=\"revolute\"/></robot>",
    ] {
        let e = arm_from_urdf_str(text, &UrdfOptions::default()).unwrap_err();
        assert!(
            matches!(e, UrdfError::Parse { path: None, .. }),
            "{text:?}: {e:?}"
        );
        assert!(e.to_string().starts_with("cannot parse URDF: "), "{e}");
    }
}

#[test]
fn a_tree_that_is_not_one_is_refused() {
    let text = export();
    let dup = edit(
        &text,
        "<link name=\"right_link1\">",
        "<link name=\"right_link2\">",
    );
    let e = error(&dup, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::DuplicateName { kind: "link", name } if name == "right_link2"),
        "{e:?}"
    );
    let dup = edit(&text, "name=\"left_joint1\"", "name=\"right_joint1\"");
    let e = error(&dup, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::DuplicateName { kind: "joint", .. }),
        "{e:?}"
    );
    let undeclared = edit_joint(
        &text,
        "right_joint2",
        "<parent link=\"right_link1\"/>",
        "<parent link=\"nowhere\"/>",
    );
    let e = error(&undeclared, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::UndeclaredLink { joint, link } if joint == "right_joint2" && link == "nowhere"),
        "{e:?}"
    );
    let two = edit_joint(
        &text,
        "left_joint1",
        "<child link=\"left_link1\"/>",
        "<child link=\"right_link1\"/>",
    );
    let e = error(&two, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::TwoParents { link, joints } if link == "right_link1"
            && joints == &["right_joint1".to_string(), "left_joint1".to_string()]),
        "{e:?}"
    );
    // Two roots: the left shoulder cut from the torso.
    let cut = edit(
        &text,
        joint_element(&text, "left_mount"),
        "<joint name=\"x\" type=\"fixed\"><parent link=\"torso\"/><child link=\"left_link1\"/>",
    );
    let cut = edit(
        &cut,
        joint_element(&cut, "left_joint1"),
        "<joint name=\"y\" type=\"fixed\"><parent link=\"left_shoulder\"/><child link=\"left_hand\"/>",
    );
    let cut = edit(
        &cut,
        joint_element(&cut, "left_prehension"),
        "<joint name=\"z\" type=\"fixed\"><parent link=\"left_link7\"/><child link=\"left_link8\"/>",
    );
    let cut = edit(&cut, "</robot>", "<link name=\"left_link8\"/></robot>");
    let e = arm_from_urdf_str(&cut, &UrdfOptions::default()).unwrap_err();
    assert!(
        matches!(&e, UrdfError::Roots { roots } if roots == &["torso".to_string(), "left_shoulder".to_string()]),
        "{e:?}"
    );
}

#[test]
fn base_and_tip_must_be_links_with_one_chain_between_them() {
    let text = export();
    let e = error(&text, "right_shoulder", "right_palm");
    match &e {
        UrdfError::MissingLink { role, name, links } => {
            assert_eq!((*role, name.as_str()), ("tip", "right_palm"));
            assert_eq!(links.len(), 2 * 9 + 1);
            assert!(links.contains(&"left_hand".to_string()));
        }
        _ => panic!("{e:?}"),
    }
    assert!(
        e.to_string()
            .contains("its links are: torso, right_shoulder"),
        "{e}"
    );
    let e = error(&text, "shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::MissingLink { role: "base", .. }),
        "{e:?}"
    );
    let e = arm_from_urdf_str(&text, &UrdfOptions::default()).unwrap_err();
    assert!(
        matches!(&e, UrdfError::SeveralLeaves { base, leaves } if base == "torso"
            && leaves == &["right_hand".to_string(), "left_hand".to_string()]),
        "{e:?}"
    );
    let e = error(&text, "right_shoulder", "left_hand");
    assert!(
        matches!(&e, UrdfError::NoChain { base, tip } if base == "right_shoulder" && tip == "left_hand"),
        "{e:?}"
    );
    // Upwards is no chain either.
    let e = error(&text, "right_hand", "right_shoulder");
    assert!(matches!(&e, UrdfError::NoChain { .. }), "{e:?}");
}

#[test]
fn the_chain_must_have_seven_revolute_joints_with_rates() {
    let text = export();
    let e = error(&text, "right_shoulder", "right_link6");
    match &e {
        UrdfError::JointCount { joints, .. } => {
            let names: Vec<String> = (1..=6).map(|i| format!("right_joint{i}")).collect();
            assert_eq!(joints, &names);
        }
        _ => panic!("{e:?}"),
    }
    assert!(e.to_string().contains("has 6 moving joints"), "{e}");
    let e = error(&text, "right_shoulder", "right_shoulder");
    assert!(
        matches!(&e, UrdfError::JointCount { joints, .. } if joints.is_empty()),
        "{e:?}"
    );
    let prismatic = edit_joint(
        &text,
        "right_joint3",
        "type=\"revolute\"",
        "type=\"prismatic\"",
    );
    let e = error(&prismatic, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::UnsupportedJoint { joint, kind } if joint == "right_joint3" && kind == "prismatic"),
        "{e:?}"
    );
    let mixed = edit_joint(
        &text,
        "right_joint5",
        "type=\"revolute\"",
        "type=\"continuous\"",
    );
    let e = error(&mixed, "right_shoulder", "right_hand");
    match &e {
        UrdfError::MixedLimits {
            revolute,
            continuous,
        } => {
            assert_eq!(revolute.len(), 6);
            assert_eq!(continuous, &["right_joint5".to_string()]);
        }
        _ => panic!("{e:?}"),
    }
    let rate = Arm::melarm(Side::Right).rates()[1];
    let still = edit_joint(
        &text,
        "right_joint2",
        &format!("velocity=\"{rate}\""),
        "velocity=\"0\"",
    );
    let e = error(&still, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::Velocity { joint, value } if joint == "right_joint2" && *value == 0.0),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("joint \"right_joint2\" has velocity limit 0 rad/s"),
        "{e}"
    );
}

#[test]
fn inertials_and_limits_out_of_their_domain_name_the_link_or_joint() {
    let text = export();
    let m = Arm::melarm(Side::Right).masses()[1];
    let negative = edit_link(
        &text,
        "right_link4",
        &format!("<mass value=\"{m}\"/>"),
        "<mass value=\"-1\"/>",
    );
    let e = error(&negative, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::Inertial { link, what: "mass", .. } if link == "right_link4"),
        "{e:?}"
    );
    let d = Arm::melarm(Side::Right).com_ratios()[2] * Arm::melarm(Side::Right).lengths()[2];
    let nan = edit_link(
        &text,
        "right_link7",
        &format!("<origin xyz=\"0 0 -{d}\"/>"),
        "<origin xyz=\"0 NaN 0\"/>",
    );
    let e = error(&nan, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::Inertial { link, what: "origin", value, .. } if link == "right_link7" && value.is_nan()),
        "{e:?}"
    );
    let lim = *Arm::melarm(Side::Right).limits().unwrap();
    let swapped = edit_joint(
        &text,
        "right_joint6",
        &format!("lower=\"{}\"", lim.lower[5]),
        &format!("lower=\"{}\"", lim.upper[5] + 1.0),
    );
    let e = error(&swapped, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::Core { joint: Some(j), source: melarm_core::Error::InvalidParameter { .. } } if j == "right_joint6"),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("joint \"right_joint6\": invalid parameter"),
        "{e}"
    );
    let zero_axis = edit_joint(
        &text,
        "right_joint7",
        "<axis xyz=\"1 0 0\"/>",
        "<axis xyz=\"0 0 0\"/>",
    );
    let e = error(&zero_axis, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::Core { joint: Some(j), .. } if j == "right_joint7"),
        "{e:?}"
    );
    let e = arm_from_urdf_str(
        &text,
        &UrdfOptions {
            gravity: -1.0,
            ..opts("right_shoulder", "right_hand")
        },
    )
    .unwrap_err();
    assert!(matches!(&e, UrdfError::Core { joint: None, .. }), "{e:?}");
}

#[test]
fn a_chain_that_is_not_srs_names_its_joints() {
    let text = export();
    // Joint 3's origin 1 mm sideways: the shoulder axes no longer meet.
    let moved = edit_joint(&text, "right_joint3", "xyz=\"0 0 0\"", "xyz=\"0.001 0 0\"");
    let e = error(&moved, "right_shoulder", "right_hand");
    match &e {
        UrdfError::NotSrs { joints, value, .. } => {
            assert_eq!(
                joints,
                &["right_joint1".to_string(), "right_joint3".to_string()]
            );
            assert!(*value > 1e-4 && *value < 1e-3, "{value}");
        }
        _ => panic!("{e:?}"),
    }
    assert!(
        e.to_string().starts_with(
            "not a spherical-revolute-spherical arm: joints right_joint1 and right_joint3: the shoulder axes do not meet"
        ),
        "{e}"
    );
    // The elbow 1 mm off the upper arm's axis.
    let l1 = Arm::melarm(Side::Right).lengths()[0];
    let moved = edit_joint(
        &text,
        "right_joint4",
        &format!("xyz=\"0 0 -{l1}\""),
        &format!("xyz=\"0 0.001 -{l1}\""),
    );
    let e = error(&moved, "right_shoulder", "right_hand");
    assert!(
        matches!(&e, UrdfError::NotSrs { joints, .. } if joints[0].starts_with("right_joint")),
        "{e:?}"
    );
    eprintln!("elbow moved: {e}");
}

#[test]
fn no_prefix_of_the_export_panics() {
    let text = export();
    let o = opts("right_shoulder", "right_hand");
    let mut ends: Vec<usize> = (0..text.len()).step_by(97).collect();
    ends.push(text.len() - 1);
    for end in ends {
        if text.is_char_boundary(end) {
            let _ = arm_from_urdf_str(&text[..end], &o);
        }
    }
}
