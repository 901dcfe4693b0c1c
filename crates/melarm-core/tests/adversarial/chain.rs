//! Arms from a chain of joints: `Arm::from_chain` (and `Frame`'s helpers,
//! `Arm::is_chain`, `Arm::chain_residual`) on an S-R-S chain with one field
//! made hostile at a time. Every answer is a value or a named error; an arm
//! that is accepted solves its own forward kinematics back.

use melarm_core::{Arm, ChainSpec, Error, Frame, Joints, Mat3, Swivel, Target, Vec3};

use crate::{G, Tally, count, key};

#[path = "../common/iiwa.rs"]
mod iiwa_model;

/// An S-R-S chain with the iiwa's layout, exact right angles, a turned
/// tool; or Table 1's chain with its base moved.
fn base_chain(g: &mut G) -> ChainSpec {
    use core::f64::consts::{FRAC_PI_2, PI};
    if g.chance(0.2) {
        let mut spec = ChainSpec::melarm(&melarm_core::ArmParams::melarm(melarm_core::Side::Right));
        spec.joints[0].origin.translation = Vec3::new(0.1, -0.2, 0.3);
        return spec;
    }
    let mut spec = iiwa_model::iiwa_with(FRAC_PI_2, PI);
    spec.tip = Frame::from_xyz_rpy([0.0, 0.0, 0.05], [0.1, 0.2, 0.3]);
    spec
}

/// One field of the chain replaced by a hostile value.
fn hostile(g: &mut G, mut spec: ChainSpec) -> ChainSpec {
    let v = g.special();
    let i = g.below(7);
    let k = g.below(3);
    match g.below(10) {
        0 => spec.joints[i].origin.translation[k] = v,
        1 => spec.joints[i].axis[k] = v,
        2 => spec.joints[i].axis = Vec3::zeros(),
        3 => spec.joints[i].lower = v,
        4 => spec.joints[i].rate = v,
        5 => spec.joints[i].mass = v,
        6 => spec.joints[i].com[k] = v,
        7 => spec.gravity = v,
        8 => spec.joints[i].origin.rotation[(k, 0)] = v,
        // A small offset: near the tolerance, either side.
        _ => spec.joints[i].origin.translation[k] += g.sign() * g.pow10(-13.0, -6.0),
    }
    spec
}

#[test]
fn adv_from_chain() {
    let mut t = Tally::new("Arm::from_chain (+ Frame, is_chain, chain_residual)");
    let mut g = G::new(41);
    for _ in 0..count() {
        let base = base_chain(&mut g);
        let spec = hostile(&mut g, base);
        let q = Joints::from_fn(|_, _| g.rng.range(-2.9, 2.9));
        t.run(&spec, |t| {
            let r = Arm::from_chain(&spec);
            t.count(key(&r));
            let arm = match r {
                Ok(a) => a,
                Err(
                    Error::InvalidParameter { .. }
                    | Error::NonFinite { .. }
                    | Error::NotARotation { .. }
                    | Error::NotSrs { .. },
                ) => return,
                Err(e) => {
                    t.fail(format!("unexpected error {e:?}"));
                    return;
                }
            };
            check!(
                t,
                arm.is_chain(),
                "an iiwa-shaped chain came back in MELARM's form"
            );
            let res = arm.chain_residual();
            check!(t, res.is_finite() && res <= 1e-6, "residual {res:e}");
            let Ok(p) = melarm_core::fk(&arm, &q) else {
                t.fail(format!("fk fails on {q:?}"));
                return;
            };
            let finite = p
                .hand
                .iter()
                .chain(p.hand_rotation.iter())
                .all(|v| v.is_finite());
            check!(t, finite, "non-finite pose {p:?}");
            let tau = melarm_core::gravity_torques(&arm, &q);
            check!(
                t,
                tau.is_ok_and(|v| v.iter().all(|x| x.is_finite())),
                "gravity {tau:?}"
            );
            // The pose solves back at its own tool point and rotation (some
            // swivel reaches it; the lowest elbow may not be within the
            // limits, and then the error names a joint).
            match melarm_core::ik(
                &arm,
                Target::Hand,
                &p.hand,
                &p.hand_rotation,
                Swivel::Lowest,
            ) {
                Ok(s) => {
                    let b = melarm_core::fk(&arm, &s.q).map(|b| (b.hand - p.hand).norm());
                    let tol = 1e-9 * (1.0 + p.hand.norm());
                    check!(
                        t,
                        b.is_ok_and(|d| d <= tol),
                        "IK round trip {b:?} for {q:?}"
                    );
                }
                Err(
                    Error::JointLimit { .. } | Error::Unreachable { .. } | Error::Singular { .. },
                ) => {}
                Err(e) => t.fail(format!("ik: unexpected {e:?}")),
            }
        });
    }
    // Frame's helpers: composition and points against matrices.
    let a = Frame::from_xyz_rpy([0.1, 0.2, 0.3], [0.4, -0.5, 0.6]);
    let b = Frame::from_xyz_rpy([-1.0, 0.5, 2.0], [1.0, 0.1, -2.0]);
    let p = Vec3::new(0.3, -0.2, 0.9);
    let d = (a.then(&b).point(&p) - a.point(&b.point(&p))).norm();
    check!(t, d < 1e-15, "Frame::then / point disagree by {d:e}");
    let r: Mat3 = a.rotation;
    check!(
        t,
        (r.transpose() * r - Mat3::identity()).amax() < 1e-15,
        "from_xyz_rpy is not a rotation"
    );
    t.finish();
}
