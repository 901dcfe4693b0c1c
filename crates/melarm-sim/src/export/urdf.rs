//! The URDF export: one robot, the arms' links and joints from the torso,
//! the table and the box as fixed links.

use melarm_core::Vec3;

use super::xml::{Xml, num, vec3};
use super::{ArmSpec, ExportFormat, ExportOptions, Spec, down, header};
use crate::config::TransferConfig;
use crate::error::SimError;
use crate::rig::{LINK_RADIUS, PAD_HALF_SIDE, PAD_THICKNESS, table_slab};

/// The URDF text of `opts`, with the layout, torque limits and box of
/// `cfg` (see the module docs for what it holds).
///
/// # Errors
/// [`SimError::InvalidParameter`] or [`SimError::Core`] for an invalid
/// configuration or model.
pub fn urdf(cfg: &TransferConfig, opts: &ExportOptions) -> Result<String, SimError> {
    let spec = Spec::new(cfg, opts)?;
    let mut x = Xml::default();
    x.line("<?xml version=\"1.0\"?>");
    x.comment(&header(&spec, ExportFormat::Urdf));
    x.open("robot", &[("name", "melarm".into())]);
    x.open("material", &[("name", "link".into())]);
    x.empty("color", &[("rgba", "0.75 0.75 0.8 1".into())]);
    x.close();
    x.open("material", &[("name", "pad".into())]);
    x.empty("color", &[("rgba", "0.2 0.2 0.2 1".into())]);
    x.close();
    x.open("material", &[("name", "joint".into())]);
    x.empty("color", &[("rgba", "0.35 0.4 0.55 1".into())]);
    x.close();
    x.empty("link", &[("name", "torso".into())]);
    for a in &spec.arms {
        urdf_arm(&mut x, a, &spec.cfg);
    }
    if spec.scene {
        let (centre, half) = table_slab(&spec.cfg.layout);
        urdf_fixed_box(&mut x, "table", &centre, &(half * 2.0));
        let l = &spec.cfg.layout;
        let start = Vec3::new(l.box_start[0], l.box_start[1], l.resting_z());
        urdf_fixed_box(&mut x, "box", &start, &Vec3::from(l.box_size));
    }
    x.close();
    Ok(x.text)
}

fn urdf_arm(x: &mut Xml, a: &ArmSpec, cfg: &TransferConfig) {
    let p = a.prefix;
    let l = a.arm.lengths();
    let base = format!("{p}_shoulder");
    x.empty("link", &[("name", base.clone())]);
    urdf_joint(
        x,
        &format!("{p}_mount"),
        "fixed",
        "torso",
        &base,
        &a.shoulder,
    );
    // The offset of joint i from the previous link's frame.
    let origins = [0.0, 0.0, 0.0, l[0], l[1], 0.0, 0.0].map(down);
    let mut parent = base;
    for (i, origin) in origins.iter().enumerate() {
        let child = format!("{p}_link{}", i + 1);
        x.open("link", &[("name", child.clone())]);
        if let Some(k) = segment_of_link(i) {
            urdf_segment(x, a, k);
        }
        x.close();
        let kind = if a.range(i).is_some() {
            "revolute"
        } else {
            "continuous"
        };
        x.open(
            "joint",
            &[
                ("name", format!("{p}_joint{}", i + 1)),
                ("type", kind.into()),
            ],
        );
        x.empty("parent", &[("link", parent)]);
        x.empty("child", &[("link", child.clone())]);
        x.empty("origin", &[("xyz", vec3(origin)), ("rpy", "0 0 0".into())]);
        x.empty("axis", &[("xyz", vec3(&a.axes[i]))]);
        let mut limit = vec![
            ("effort", num(cfg.servo.torque_limit[i])),
            ("velocity", num(a.arm.rates()[i])),
        ];
        if let Some((lo, hi)) = a.range(i) {
            limit.splice(0..0, [("lower", num(lo)), ("upper", num(hi))]);
        }
        x.empty("limit", &limit);
        x.close();
        parent = child;
    }
    let hand = format!("{p}_hand");
    x.empty("link", &[("name", hand.clone())]);
    urdf_joint(
        x,
        &format!("{p}_prehension"),
        "fixed",
        &parent,
        &hand,
        &down(l[2]),
    );
}

/// Segment `k`'s (upper arm, forearm, hand) inertial, its cylinder and,
/// on the hand, the pad.
fn urdf_segment(x: &mut Xml, a: &ArmSpec, k: usize) {
    x.open("inertial", &[]);
    x.empty("origin", &[("xyz", vec3(&down(a.com_depth(k))))]);
    x.empty("mass", &[("value", num(a.arm.masses()[k]))]);
    let i = a.inertia[k];
    let zero = || "0".to_string();
    x.empty(
        "inertia",
        &[
            ("ixx", num(i.x)),
            ("ixy", zero()),
            ("ixz", zero()),
            ("iyy", num(i.y)),
            ("iyz", zero()),
            ("izz", num(i.z)),
        ],
    );
    x.close();
    let (top, bottom) = a.capsule(k);
    let cylinder = [
        ("radius", num(LINK_RADIUS[k])),
        ("length", num(top.z - bottom.z)),
    ];
    urdf_shape(
        x,
        &((top + bottom) * 0.5),
        "cylinder",
        &cylinder,
        Some("link"),
    );
    // URDF has no capsule: the simulator's capsule is drawn as the
    // cylinder and a sphere on each end (visual only: the collision shape
    // stays the one cylinder, so the spheres of two links meeting at a
    // joint never report a collision), and the joint at the segment's top
    // (shoulder, elbow, wrist) as a darker, larger sphere.
    for end in [top, bottom] {
        urdf_element(
            x,
            "visual",
            &end,
            "sphere",
            &[("radius", num(LINK_RADIUS[k]))],
            Some("link"),
        );
    }
    urdf_element(
        x,
        "visual",
        &top,
        "sphere",
        &[("radius", num(JOINT_SPHERE * LINK_RADIUS[k]))],
        Some("joint"),
    );
    if k == 2 {
        let size = Vec3::new(PAD_THICKNESS, 2.0 * PAD_HALF_SIDE, 2.0 * PAD_HALF_SIDE);
        urdf_shape(
            x,
            &a.pad_centre(),
            "box",
            &[("size", vec3(&size))],
            Some("pad"),
        );
    }
}

/// A `<visual>` and a `<collision>` of one shape at `origin`.
fn urdf_shape(
    x: &mut Xml,
    origin: &Vec3,
    shape: &str,
    attrs: &[(&str, String)],
    material: Option<&str>,
) {
    urdf_element(x, "visual", origin, shape, attrs, material);
    urdf_element(x, "collision", origin, shape, attrs, None);
}

/// One `<visual>` or `<collision>` (`tag`) of one shape at `origin`, with
/// a material (visuals only).
fn urdf_element(
    x: &mut Xml,
    tag: &'static str,
    origin: &Vec3,
    shape: &str,
    attrs: &[(&str, String)],
    material: Option<&str>,
) {
    x.open(tag, &[]);
    x.empty("origin", &[("xyz", vec3(origin))]);
    x.open("geometry", &[]);
    x.empty(shape, attrs);
    x.close();
    if let Some(m) = material {
        x.empty("material", &[("name", m.into())]);
    }
    x.close();
}

/// The radius of a joint's sphere, in link radii: large enough to show
/// past the link.
const JOINT_SPHERE: f64 = 1.3;

fn urdf_joint(x: &mut Xml, name: &str, kind: &str, parent: &str, child: &str, at: &Vec3) {
    x.open("joint", &[("name", name.into()), ("type", kind.into())]);
    x.empty("parent", &[("link", parent.into())]);
    x.empty("child", &[("link", child.into())]);
    x.empty("origin", &[("xyz", vec3(at)), ("rpy", "0 0 0".into())]);
    x.close();
}

/// A fixed link `name`: a box of `size` centred at `centre` in R.
fn urdf_fixed_box(x: &mut Xml, name: &str, centre: &Vec3, size: &Vec3) {
    x.open("link", &[("name", name.into())]);
    urdf_shape(x, &Vec3::zeros(), "box", &[("size", vec3(size))], None);
    x.close();
    urdf_joint(x, &format!("{name}_fixed"), "fixed", "torso", name, centre);
}

/// The segment (0 upper arm, 1 forearm, 2 hand) that link `i` (0-based:
/// the link after joint `i + 1`) carries, if any.
fn segment_of_link(i: usize) -> Option<usize> {
    match i {
        2 => Some(0),
        3 => Some(1),
        6 => Some(2),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    //! The URDF is one tree, rooted at the torso.
    use super::super::ExportFormat;
    use super::super::tests::all;
    use std::collections::HashSet;

    #[test]
    fn urdf_is_one_tree_rooted_at_the_torso() {
        for (format, opts, text) in all() {
            if format != ExportFormat::Urdf {
                continue;
            }
            let doc = roxmltree::Document::parse(&text).unwrap();
            let links: HashSet<_> = doc
                .descendants()
                .filter(|n| {
                    n.has_tag_name("link") && n.parent().is_some_and(|p| p.has_tag_name("robot"))
                })
                .map(|n| n.attribute("name").unwrap())
                .collect();
            let mut children = HashSet::new();
            for j in doc.descendants().filter(|n| n.has_tag_name("joint")) {
                let end = |tag| {
                    j.children()
                        .find(|c| c.has_tag_name(tag))
                        .and_then(|c| c.attribute("link"))
                        .unwrap()
                };
                assert!(links.contains(end("parent")), "{opts:?}");
                assert!(
                    children.insert(end("child")),
                    "{opts:?}: a link with two parents"
                );
            }
            // Every link but the root is some joint's child: one tree.
            let roots: Vec<_> = links.difference(&children).collect();
            assert_eq!(roots, [&"torso"], "{opts:?}");
        }
    }

    #[test]
    fn each_segment_is_drawn_as_a_capsule_with_its_joint_and_collides_as_a_cylinder() {
        for (format, opts, text) in all() {
            if format != ExportFormat::Urdf {
                continue;
            }
            let doc = roxmltree::Document::parse(&text).unwrap();
            let shapes = |link: roxmltree::Node<'_, '_>, tag: &str| -> Vec<String> {
                link.children()
                    .filter(|c| c.has_tag_name(tag))
                    .filter_map(|v| v.descendants().find(|g| g.has_tag_name("geometry")))
                    .filter_map(|g| g.first_element_child())
                    .map(|s| s.tag_name().name().to_string())
                    .collect()
            };
            let mut segments = 0;
            for link in doc.descendants().filter(|n| n.has_tag_name("link")) {
                let visual = shapes(link, "visual");
                if !visual.iter().any(|s| s == "cylinder") {
                    continue;
                }
                segments += 1;
                // The cylinder, a sphere on each end and the joint's.
                let spheres = visual.iter().filter(|s| *s == "sphere").count();
                assert_eq!(spheres, 3, "{opts:?}: {visual:?}");
                let collision = shapes(link, "collision");
                assert!(!collision.iter().any(|s| s == "sphere"), "{opts:?}");
                assert!(collision.iter().any(|s| s == "cylinder"), "{opts:?}");
            }
            // Upper arm, forearm and hand of every arm exported.
            assert_eq!(segments, 3 * opts.arms.sides().len(), "{opts:?}");
        }
    }
}
