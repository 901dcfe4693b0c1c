//! The elementary rotations `rot_x`, `rot_y`, `rot_z` and the left/right
//! mirror of vectors and rotations.

use melarm_core::{Mat3, Vec3};

use crate::{Bits, G, OK, Tally, common, count, deviation, finite_m};

#[test]
fn adv_rotations_and_mirrors() {
    use melarm_core::{mirror_rotation, mirror_vector, rot_x, rot_y, rot_z};
    let mut t = Tally::new("rot_x/y/z, mirror_vector/rotation");
    let mut g = G::new(2);
    for _ in 0..count() {
        let a = if g.chance(0.5) {
            g.rng.range(-10.0, 10.0)
        } else {
            g.scalar()
        };
        let v = g.vec3();
        let m = g.rotation();
        t.run(&(a, v, m), |t| {
            let rs = [rot_x(a), rot_y(a), rot_z(a)];
            t.count(OK);
            if a.is_finite() {
                for (i, r) in rs.iter().enumerate() {
                    let mut axis = Vec3::zeros();
                    axis[i] = 1.0;
                    let want = common::axis_angle(axis, a);
                    let err = (r - want).amax();
                    let dev = deviation(r);
                    check!(
                        t,
                        err <= 1e-15 && dev <= 1e-15 && r[(i, i)] == 1.0,
                        "rot about axis {i} of {a} off by {err:e} / {dev:e}"
                    );
                }
            }
            let mv = mirror_vector(&v);
            check!(
                t,
                mirror_vector(&mv).same(&v) && mv.x.same(&-v.x) && mv.y.same(&v.y),
                "mirror_vector of {v:?}"
            );
            let mm = mirror_rotation(&m);
            check!(
                t,
                mirror_rotation(&mm).same(&m),
                "mirror_rotation twice of {m:?}"
            );
            if finite_m(&m) && m.amax() < 1e100 {
                let d = Mat3::from_diagonal(&Vec3::new(-1.0, 1.0, 1.0));
                let err = (mm - d * m * d).amax();
                check!(t, err == 0.0, "mirror_rotation is not M R M for {m:?}");
            }
        });
    }
    t.finish();
}
