//! The dual-arm pieces of the core's `transfer` module: the shoulder frames,
//! the grasp and box geometry (Eq 26) and the guarded secant step (Eq 27).

use std::f64::consts::PI;

use melarm_core::transfer::{self, BoxPose, DualArm, Grasp, SecantGuard};
use melarm_core::{Error, Mat3, Vec3};

use crate::{
    Bits, Expect, G, OK, Tally, count, deviation, finite_m, finite_v, invalid, non_finite, outcome,
};

/// The transfer geometry's inputs.
#[derive(Debug, Clone, Copy)]
struct TransferIn {
    separation: f64,
    width: f64,
    pitch: f64,
    center: Vec3,
    rotation: Mat3,
    point: Vec3,
}

#[test]
fn adv_transfer_geometry() {
    use melarm_core::mirror_rotation;
    let mut t = Tally::new("transfer geometry (DualArm, Grasp, ..)");
    let mut g = G::new(31);
    for _ in 0..count() {
        let hostile = g.chance(0.4);
        let pick = |g: &mut G, ordinary: f64| {
            if hostile && g.chance(0.3) {
                g.scalar()
            } else {
                ordinary
            }
        };
        let inp = TransferIn {
            separation: {
                let s = g.rng.range(0.1, 1.0);
                pick(&mut g, s)
            },
            width: {
                let w = g.rng.range(0.05, 0.6);
                pick(&mut g, w)
            },
            pitch: {
                let p = g.rng.range(-PI, PI);
                pick(&mut g, p)
            },
            center: g.vec3(),
            rotation: if hostile {
                g.rotation()
            } else {
                g.proper_rotation()
            },
            point: g.vec3(),
        };
        t.run(&inp, |t| {
            let dual = DualArm::with_separation(inp.separation);
            let grasp = Grasp::pointing(inp.width, inp.pitch);
            let pose = BoxPose {
                center: inp.center,
                rotation: inp.rotation,
            };
            let back = dual.left_to_right(&dual.right_to_left(&inp.point));
            let targets = transfer::grasp_targets(&dual, &grasp, &pose);
            let from_left = transfer::box_from_left_hand(
                &dual,
                &grasp,
                &targets.left_position,
                &targets.left_rotation,
            );
            let right = transfer::right_point_in_left_frame(
                &grasp,
                &targets.left_position,
                &targets.left_rotation,
            );
            t.count(OK);
            let nice = [inp.separation, inp.width, inp.pitch]
                .iter()
                .all(|v| v.is_finite() && v.abs() < 1e6)
                && finite_v(&inp.center)
                && inp.center.amax() < 1e6
                && finite_v(&inp.point)
                && inp.point.amax() < 1e6
                && finite_m(&inp.rotation)
                && deviation(&inp.rotation) < 1e-12;
            if !nice {
                return;
            }
            let scale = 1e-14
                * (1.0
                    + inp.separation.abs()
                    + inp.width.abs()
                    + inp.center.amax()
                    + inp.point.amax());
            check!(
                t,
                dual.left_shoulder
                    .same(&Vec3::new(-inp.separation, 0.0, 0.0)),
                "with_separation"
            );
            check!(
                t,
                (back - inp.point).amax() <= scale,
                "S -> S' -> S moves {:?}",
                inp.point
            );
            let h = grasp.right_hand_in_box;
            let (s, c) = inp.pitch.sin_cos();
            let good = grasp.width.same(&inp.width)
                && deviation(&h) <= 1e-14
                && (h.column(2) - Vec3::new(0.0, -c, s)).amax() <= 1e-15
                && grasp.left_hand_in_box().same(&mirror_rotation(&h));
            check!(
                t,
                good,
                "Grasp::pointing({}, {}) = {grasp:?}",
                inp.width,
                inp.pitch
            );
            let r = inp.rotation;
            let span = targets.right_position - dual.left_to_right(&targets.left_position);
            let good = (span - r.column(0) * inp.width).amax() <= scale
                && (targets.right_rotation - r * h).amax() <= 1e-14
                && (targets.left_rotation - r * mirror_rotation(&h)).amax() <= 1e-14;
            check!(t, good, "grasp_targets {targets:?} for {inp:?}");
            let good = (from_left.center - inp.center).amax() <= 10.0 * scale
                && (from_left.rotation - r).amax() <= 1e-13;
            check!(t, good, "box_from_left_hand {from_left:?} for {inp:?}");
            let want = dual.right_to_left(&targets.right_position);
            check!(
                t,
                (right - want).amax() <= 10.0 * scale,
                "right_point_in_left_frame {right:?}, want {want:?} for {inp:?}"
            );
        });
    }
    t.finish();
}

/// `secant_correction`'s inputs.
#[derive(Debug, Clone, Copy)]
struct SecantIn {
    guard: SecantGuard,
    force: Vec3,
    previous_force: Vec3,
    previous_correction: Vec3,
}

#[test]
fn adv_transfer_secant_correction() {
    let mut t = Tally::new("transfer::secant_correction");
    let mut g = G::new(32);
    for _ in 0..count() {
        let mut guard = SecantGuard::default();
        if g.chance(0.3) {
            let v = g.scalar();
            match g.below(4) {
                0 => guard.max_step = v,
                1 => guard.min_force_change = v,
                2 => guard.compliance = v,
                _ => guard.deadband = v,
            }
        }
        if g.chance(0.2) {
            guard.min_force_change = 0.0;
        }
        let v3 = |g: &mut G| {
            if g.chance(0.7) {
                Vec3::from_fn(|_, _| g.rng.range(-30.0, 30.0))
            } else if g.chance(0.5) {
                let s = g.pow10(-320.0, 308.0);
                Vec3::from_fn(|_, _| g.rng.range(-1.0, 1.0) * s)
            } else {
                g.force()
            }
        };
        let inp = SecantIn {
            guard,
            force: v3(&mut g),
            previous_force: v3(&mut g),
            previous_correction: v3(&mut g) * 1e-3,
        };
        t.run(&inp, |t| {
            let r = transfer::secant_correction(
                &inp.guard,
                &inp.force,
                &inp.previous_force,
                &inp.previous_correction,
            );
            let gd = inp.guard;
            let fields = [
                ("max_step", gd.max_step),
                ("min_force_change", gd.min_force_change),
                ("compliance", gd.compliance),
                ("deadband", gd.deadband),
            ];
            let bad = fields.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0));
            let mut e = Expect::new();
            e.when(!finite_v(&inp.force), non_finite("force"))
                .when(!finite_v(&inp.previous_force), non_finite("previous force"))
                .when(
                    !finite_v(&inp.previous_correction),
                    non_finite("previous correction"),
                );
            if let Some((name, _)) = bad {
                e.when(true, invalid(name));
            }
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &inp);
            if let (Err(Error::InvalidParameter { value, .. }), Some((_, v))) = (&r, bad) {
                check!(t, value.same(v), "reported {value}, offending {v}");
            }
            let Ok(d) = r else { return };
            if !ok {
                return;
            }
            // The documented rule, axis by axis.
            for a in 0..3 {
                let f = inp.force[a];
                let want = if f.abs() <= gd.deadband {
                    0.0
                } else {
                    let df = f - inp.previous_force[a];
                    let dp = inp.previous_correction[a];
                    let step = if df.abs() >= gd.min_force_change && dp != 0.0 && df / dp < 0.0 {
                        -f / df * dp
                    } else {
                        gd.compliance * f
                    };
                    step.clamp(-gd.max_step, gd.max_step)
                };
                check!(
                    t,
                    d[a].is_finite()
                        && d[a].abs() <= gd.max_step
                        && d[a].same(&want)
                        && d[a] * f >= 0.0,
                    "axis {a}: {} but the rule gives {want} for {inp:?}",
                    d[a]
                );
            }
        });
    }
    t.finish();
}
