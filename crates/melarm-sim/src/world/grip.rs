//! The vises: closing and opening them on the box, the elasto-plastic
//! friction that bounds what they carry and makes a slide permanent, the
//! slip sensors and the grip force.
//!
//! # The grip
//! A vise closes on the box wall with a bounded clamping force `N`
//! ([`crate::GripConfig`]); its two jaws hold the wall by Coulomb friction
//! `mu`. It is modelled as a compliant 6-axis joint between the hand's
//! prehension point and a *grip point* on the box (the pads' rubber:
//! spring and damper per axis, stiffness `k` along each axis, `k_a` in
//! rotation), plus a friction element that moves the grip point when the
//! rubber's elastic force reaches the friction limit.
//!
//! **The normal force.** The clamp presses each jaw with `N`. A load `f_n`
//! along the wall's normal (the squeeze or stretch between the hands, the
//! box's inertia) goes onto the jaw it pushes the wall into, through that
//! jaw's rigid stop, while the clamp's actuator keeps pressing the other
//! one with `N`: the jaws carry `N_j = 2 N + |f_n|` in all
//! ([`crate::GripConfig::jaw_normal_force`]; `|f_n|` bounded by the normal
//! capacity). This is the upper of the two readings a vise allows: a
//! screw vise preloaded to `N` with equally stiff jaws would share the
//! load between them and keep `2 N` until one jaw unloads. `f_n` is the
//! grip joint's normal force over the last physics step, so the limit
//! lags the load by one step (2.1 ms at the default 480 Hz).
//!
//! **The limit surface.** Sliding and twisting about the normal share one
//! limit: with `F_t` the tangential force and `M_n` the moment about the
//! normal that the rubber carries, the grip holds while
//! `(F_t / F_max)^2 + (M_n / M_max)^2 <= 1`, `F_max = mu N_j`,
//! `M_max = mu N_j r` (`r = 0.383 (2 h)`, the mean friction radius of a
//! uniformly pressed square pad of side `2 h`). That ellipsoid is the
//! standard approximation of a pressed patch's limit surface (Goyal, Ruina
//! and Papadopoulos 1991, "Planar sliding with dry friction. Part 1: limit
//! surface and moment function", Wear 143; Howe and Cutkosky 1996,
//! "Practical force-motion models for sliding manipulation", IJRR 15(6)).
//! The moments about the two in-plane axes are not friction: they move the
//! jaws' pressure toward a pad edge, and are capped at `2 N h` (`h` the
//! pad's half side) where the wall starts to rock on that edge. Rocking
//! dissipates nothing and springs back once the moment falls, so those
//! two axes stay reversible caps (and the tilt stop, not the slip sensor,
//! watches them). Along the normal the jaws are rigid stops.
//!
//! **The friction element.** It is the reset integrator of Haessig and
//! Friedland (1991, "On the modeling and simulation of friction", J. Dyn.
//! Sys. Meas. Control 113(3)), the limiting case of the single-state
//! elastoplastic models of Dupont, Hayward, Armstrong and Altpeter (2002,
//! "Single state elastoplastic friction models", IEEE TAC 47(5)) in which
//! the breakaway and the sliding deflection coincide: below the limit the
//! rubber is purely elastic (no drift at all, which is why these models
//! were made: LuGre's and Dahl's states creep under any oscillating load
//! below breakaway, and a load below the cap must leave no permanent
//! offset); at the limit the elastic state stays on it and the rest of the
//! motion is slip. After each physics step ([`RapierEngine::slide_grips`]), if
//! the rubber's elastic load (the spring part, `k` times the deflection
//! of the box's grip point from the hand's) lies outside the limit
//! surface, the grip point is moved along the pad so that the load lands
//! back on the surface: the closest point in the rubber's energy norm
//! (the return mapping of plasticity, Simo and Hughes 1998, "Computational
//! Inelasticity", ch. 3), so that the slip increment is normal to the
//! limit surface, the maximum-dissipation rule by which Goyal et al.
//! define it. The elastic deflection therefore never exceeds
//! `F_max / k` (`2 M_max / k_a` in twist: rapier applies half of `k_a`,
//! see [`RapierEngine::twist_stiffness`]) after a step, a slide is
//! permanent, and the energy a slide dissipates is the limit times the
//! slide. Within a step rapier's motors are capped at the surface's point
//! along the direction of the last step's load (with a 5 % floor per axis
//! so an unloaded axis keeps a spring), which bounds the force the box
//! feels while it slides, the pads' damping included.
//!
//! A rapier contact would need the pads to stay in contact under a
//! force-limited vise, and its friction cone is solved per contact point,
//! approximately, by the same iterative solver that made the impulse arms
//! rate-dependent; the element gives the friction limit exactly and the
//! slip directly.
//!
//! # The slip sensors
//! Each pad carries a slip sensor (an optical displacement sensor looking
//! at the box wall through the pad's surface): it measures how far the box
//! has slid on the pad since the vise closed, the permanent part only,
//! i.e. the grip point's travel, not the rubber's elastic deflection (the
//! rubber's shear lies below the pad's surface, which is where the sensor
//! looks from). It reads the slide along the pad's two axes and the turn
//! about the normal, each with white Gaussian noise of its own
//! ([`crate::GripConfig::slip_noise`], drawn from a stream of its own) and
//! quantised to the sensor's resolution
//! ([`crate::GripConfig::slip_resolution`]); the turn is sensed from the
//! slide at the mean friction radius, so its noise and step are the
//! distance's over `r`. It reports the distance (the length of the slide
//! vector, net since the grip closed: a slide back undoes a slide forth)
//! and the turn's magnitude.

use melarm_core::{Side, Vec3};
use rand_distr::{Distribution, StandardNormal};
use rapier3d_f64::prelude::*;

use super::rapier::side_of;
use super::sense::quantise;
use super::{Grip, RapierEngine, World, nm, nv};
use crate::engine::Engine;
use crate::rig::{PAD_FRICTION_RADIUS as FRICTION_RADIUS, PAD_HALF_SIDE, arm_index};

/// The smallest share of its limit a rapier motor cap keeps on an axis
/// that carried nothing in the last step, so that its spring still acts
/// until the next update.
const CAP_FLOOR: f64 = 0.05;

/// The rotation vector (axis times angle) of a rotation.
fn rotation_vector(r: &Rotation) -> Vec3 {
    let (axis, angle) = r.to_axis_angle();
    // The quaternion's sign is arbitrary: the shorter way round.
    let angle = if angle > std::f64::consts::PI {
        angle - std::f64::consts::TAU
    } else {
        angle
    };
    nv(axis) * angle
}

/// The return mapping onto the limit surface. `p = (F_t / F_max)^2` and
/// `q = (M_n / M_max)^2` of an elastic load outside it (`p + q > 1`), and
/// `c = (k_a / M_max^2) / (k / F_max^2)`, the twist's stiffness against the
/// slide's in units of the limits. Returns the factors `(a, b)` that scale
/// the tangential and the twist deflections to the closest point of the
/// surface in the energy norm (`p a^2 + q b^2 = 1`).
///
/// The closest point is `F_i / (1 + lambda c_i)` with `lambda` the root of
/// `g(lambda) = p / (1 + lambda)^2 + q / (1 + c lambda)^2 - 1`, which falls
/// and is convex for `lambda >= 0`, so Newton's method from 0 climbs to the
/// root from below without overshooting.
fn return_map(p: f64, q: f64, c: f64) -> (f64, f64) {
    let mut lambda = 0.0;
    for _ in 0..60 {
        let a = 1.0 / (1.0 + lambda);
        let b = 1.0 / (1.0 + c * lambda);
        let g = p * a * a + q * b * b - 1.0;
        if g <= 1e-13 {
            break;
        }
        let slope = -2.0 * (p * a * a * a + q * c * b * b * b);
        lambda -= g / slope;
    }
    let a = 1.0 / (1.0 + lambda);
    let b = 1.0 / (1.0 + c * lambda);
    // Onto the surface exactly, whatever is left of the iteration.
    let s = (p * a * a + q * b * b).sqrt();
    (a / s, b / s)
}

impl<E: Engine> World<E> {
    /// Closes an arm's vise on the box where the hand is now (see
    /// [`RapierEngine::close_vise`] for how rapier does it).
    pub fn grip(&mut self, side: Side) {
        self.engine.grip(arm_index(side));
    }

    /// Opens both vises.
    pub fn release(&mut self) {
        self.engine.release();
    }

    /// The slip sensor of one pad: how far the box has slid on the pad
    /// since the vise closed (metres) and turned about the pad's normal
    /// (radians), with the sensor's noise (drawn from its own stream) and
    /// quantisation; `(0, 0)` while the vise is open (no draw).
    pub fn read_slip(&mut self, side: Side) -> (f64, f64) {
        let k = arm_index(side);
        if !self.engine.gripped(k) {
            return (0.0, 0.0);
        }
        let ([mut y, mut z], mut turn) = self.engine.slide(k);
        let sd = self.grip_cfg.slip_noise;
        let step = self.grip_cfg.slip_resolution;
        if sd > 0.0 {
            let rng = &mut self.slip_rng;
            let mut draw = || -> f64 { StandardNormal.sample(rng) };
            y += sd * draw();
            z += sd * draw();
            turn += sd / FRICTION_RADIUS * draw();
        }
        let y = quantise(y, step);
        let z = quantise(z, step);
        let turn = quantise(turn, step / FRICTION_RADIUS);
        (y.hypot(z), turn.abs())
    }
}

impl RapierEngine {
    /// Closes arm `k`'s vise on the box where the hand is now: the grip
    /// joint is anchored at the prehension point, and the pad stops
    /// colliding with the box.
    pub(super) fn close_vise(&mut self, k: usize) {
        if self.grips[k].is_some() {
            return;
        }
        let g = self.grip_cfg;
        let hand = self.arms[k].bodies[6];
        let frame1 = Pose::from_translation(self.arms[k].prehension);
        let hp = *self.physics.bodies[hand].position() * frame1;
        let bp = *self.physics.bodies[self.box_body].position();
        let kl = g.pad_stiffness;
        let ka = g.pad_angular_stiffness;
        let mut b = GenericJointBuilder::new(JointAxesMask::empty())
            .local_frame1(frame1)
            .local_frame2(bp.inverse() * hp)
            .contacts_enabled(false);
        let caps = self.friction_caps(Vec3::zeros(), Vec3::zeros());
        for (axis, stiff) in [
            (JointAxis::LinX, kl),
            (JointAxis::LinY, kl),
            (JointAxis::LinZ, kl),
            (JointAxis::AngX, ka),
            (JointAxis::AngY, ka),
            (JointAxis::AngZ, ka),
        ] {
            b = b
                .motor_model(axis, MotorModel::ForceBased)
                .motor_position(axis, 0.0, stiff, stiff * g.pad_damping_time)
                .motor_max_force(axis, caps[axis as usize]);
        }
        let h = self
            .physics
            .impulse_joints
            .insert(hand, self.box_body, b.build(), true);
        let pad = self.arms[k].pad;
        self.physics.colliders[pad].set_collision_groups(InteractionGroups::none());
        self.grips[k] = Some(Grip {
            joint: h,
            slid: [0.0; 2],
            turned: 0.0,
        });
    }

    /// Opens both vises. The pads stay out of contact with the box: they
    /// start inside the rubber's compression and would kick the box as
    /// the hands back away (nothing after the release needs their touch).
    pub(super) fn open_vises(&mut self) {
        for g in &mut self.grips {
            if let Some(g) = g.take() {
                self.physics.impulse_joints.remove(g.joint, true);
            }
        }
    }

    /// The friction limits of a vise whose pad carries `normal_load` along
    /// its normal (newtons): the largest tangential force (N) and moment
    /// about the normal (N m) it holds alone, `mu N_j` and `mu N_j r`.
    fn friction_limits(&self, normal_load: f64) -> (f64, f64) {
        let f = self.grip_cfg.friction * self.grip_cfg.jaw_normal_force(normal_load);
        (f, f * FRICTION_RADIUS)
    }

    /// The rapier motor caps of a grip (`LinX..AngZ` of the hand's grip
    /// frame) for the load `(f, m)` it carried in the last step: the
    /// normal's capacity; on the two tangential axes and in twist, the
    /// point of the limit surface along the direction of that load (each
    /// at least [`CAP_FLOOR`] of its limit); `2 N h` in tipping.
    fn friction_caps(&self, f: Vec3, m: Vec3) -> [f64; 6] {
        let g = &self.grip_cfg;
        let (fl, ml) = self.friction_limits(f.x);
        let s = ((f.y.hypot(f.z) / fl).powi(2) + (m.x / ml).powi(2)).sqrt();
        let (cy, cz, cm) = if s > 1e-9 {
            (f.y.abs() / s, f.z.abs() / s, m.x.abs() / s)
        } else {
            // Nothing carried yet: an even share of the surface.
            let e = 1.0 / 3.0_f64.sqrt();
            (e * fl, e * fl, e * ml)
        };
        let tip = 2.0 * g.clamp_force * PAD_HALF_SIDE;
        [
            g.normal_capacity,
            cy.max(CAP_FLOOR * fl),
            cz.max(CAP_FLOOR * fl),
            cm.max(CAP_FLOOR * ml),
            tip,
            tip,
        ]
    }

    /// Re-caps each closed grip's motors on the limit surface along the
    /// direction of the load it carried in the last step (and at the
    /// limit of the normal force it carried then).
    pub(super) fn cap_grips(&mut self) {
        for k in 0..2 {
            let Some(g) = self.grips[k] else { continue };
            let (f, m) = self.grip_wrench_local(side_of(k));
            let caps = self.friction_caps(f, m);
            if let Some(j) = self.physics.impulse_joints.get_mut(g.joint, false) {
                j.data.set_motor_max_force(JointAxis::LinY, caps[1]);
                j.data.set_motor_max_force(JointAxis::LinZ, caps[2]);
                j.data.set_motor_max_force(JointAxis::AngX, caps[3]);
            }
        }
    }

    /// The friction element, once after each physics step: for each closed
    /// grip whose rubber's elastic load lies outside the limit surface,
    /// moves the grip point along the pad (and turns it about the normal)
    /// so that the load lies on the surface, and adds that move to the
    /// slide since the vise closed (see the module docs).
    pub(super) fn slide_grips(&mut self) {
        let kl = self.grip_cfg.pad_stiffness;
        let ka = self.twist_stiffness();
        for k in 0..2 {
            let Some(mut g) = self.grips[k] else { continue };
            let (f, _) = self.grip_wrench_local(side_of(k));
            let (fl, ml) = self.friction_limits(f.x);
            let Some(j) = self.physics.impulse_joints.get(g.joint) else {
                continue;
            };
            let rel = self.deflection(j);
            let d = nv(rel.translation);
            let th = rotation_vector(&rel.rotation);
            let p = (kl * d.y.hypot(d.z) / fl).powi(2);
            let q = (ka * th.x / ml).powi(2);
            if p + q <= 1.0 {
                continue;
            }
            let c = (ka / (ml * ml)) / (kl / (fl * fl));
            let (a, b) = return_map(p, q, c);
            g.slid[0] += d.y * (1.0 - a);
            g.slid[1] += d.z * (1.0 - a);
            g.turned += th.x * (1.0 - b);
            // The deflection the grip keeps: the tangential and twist
            // parts scaled onto the surface, the normal and tipping ones
            // as they are.
            let kept = Pose::new(
                Vector::new(d.x, d.y * a, d.z * a),
                Vector::new(th.x * b, th.y, th.z),
            );
            let frame2 = j.data.local_frame2 * (rel.inverse() * kept);
            if let Some(j) = self.physics.impulse_joints.get_mut(g.joint, false) {
                j.data.set_local_frame2(frame2);
            }
            self.grips[k] = Some(g);
        }
    }

    /// The rubber's stiffness about the pad's normal as the grip joint
    /// applies it, N m/rad: half of
    /// [`crate::GripConfig::pad_angular_stiffness`]. Rapier's motor on a
    /// joint whose first body is a multibody link (the hand) measures its
    /// angle as `sin(theta / 2)` of the relative rotation, not `theta`, so
    /// the torque it applies is `k_a sin(theta / 2)`, about `k_a theta / 2`
    /// at the pads' milliradians (about the in-plane axes too). The element
    /// uses the stiffness the motor really has; the unit tests measure it.
    fn twist_stiffness(&self) -> f64 {
        0.5 * self.grip_cfg.pad_angular_stiffness
    }

    /// A grip joint's deflection: the box's grip point relative to the
    /// hand's prehension frame.
    fn deflection(&self, j: &ImpulseJoint) -> Pose {
        let p1 = *self.physics.bodies[j.body1()].position() * j.data.local_frame1;
        let p2 = *self.physics.bodies[j.body2()].position() * j.data.local_frame2;
        p1.inverse() * p2
    }

    /// The force and torque one hand's vise applies on the box, in the
    /// hand's grip frame, over the last sub-step (zero when open).
    pub(super) fn grip_wrench_local(&self, side: Side) -> (Vec3, Vec3) {
        let Some(g) = self.grips[arm_index(side)] else {
            return (Vec3::zeros(), Vec3::zeros());
        };
        let Some(j) = self.physics.impulse_joints.get(g.joint) else {
            return (Vec3::zeros(), Vec3::zeros());
        };
        let h = self.substep();
        let m = &j.data.motors;
        // The motor impulse is the one applied to body 1, the hand; the box
        // receives its opposite.
        (
            -Vec3::new(m[0].impulse, m[1].impulse, m[2].impulse) / h,
            -Vec3::new(m[3].impulse, m[4].impulse, m[5].impulse) / h,
        )
    }

    /// Physics sub-step, seconds: the impulses rapier reports are those of
    /// one sub-step.
    fn substep(&self) -> f64 {
        let p = &self.physics.integration_parameters;
        p.dt / p.num_solver_iterations as f64
    }

    /// The force one hand applies on the box through its grip (robot frame),
    /// newtons; zero when not gripped.
    pub(super) fn grip_force(&self, side: Side) -> Vec3 {
        let k = arm_index(side);
        let Some(g) = self.grips[k] else {
            return Vec3::zeros();
        };
        let Some(j) = self.physics.impulse_joints.get(g.joint) else {
            return Vec3::zeros();
        };
        let p1 = *self.physics.bodies[j.body1()].position() * j.data.local_frame1;
        let (f, _) = self.grip_wrench_local(side);
        nm(&p1.rotation) * f
    }
}

#[cfg(test)]
mod tests {
    //! The friction element on one hand holding the box: a push past the
    //! limit leaves a permanent slide, the elastic part springs back, the
    //! energy lost is the limit times the slide, an overload repeated or
    //! held keeps adding slide, a load below the limit leaves nothing, a
    //! twist lowers the tangential force held; the slip sensor has its
    //! resolution and noise.
    use super::super::tests::{POSTURES, held};
    use super::*;
    use crate::config::TransferConfig;
    use melarm_core::Joints;

    /// Clamping force of the test vise, newtons: the limits are then
    /// 60 N and 2.3 N m, which the arm holds without saturating.
    const CLAMP: f64 = 50.0;

    /// The ideal world with the right hand alone holding the box, the
    /// box's centre at the prehension point (a push on the centre has no
    /// moment about the grip), the box weightless and out of collision
    /// (only the pushes load the grip), settled. Returns it with the
    /// grip's tangential and twist limits at no normal load.
    fn one_hand(cfg: &TransferConfig) -> (World, f64, f64) {
        let q = Joints::from(POSTURES[0]);
        let mut w = held(cfg, &q, 0.3);
        let hand = w.engine.arms[0].bodies[6];
        let hp = *w.engine.physics.bodies[hand].position()
            * Pose::from_translation(w.engine.arms[0].prehension);
        let c = w.engine.box_collider;
        w.engine.physics.colliders[c].set_collision_groups(InteractionGroups::none());
        let b = &mut w.engine.physics.bodies[w.engine.box_body];
        b.set_position(hp, true);
        b.set_linvel(Vector::ZERO, true);
        b.set_angvel(Vector::ZERO, true);
        b.set_gravity_scale(0.0, true);
        w.grip(Side::Right);
        let end = w.time + 0.2;
        while w.time < end {
            w.step().unwrap();
        }
        let (fl, ml) = w.engine.friction_limits(0.0);
        (w, fl, ml)
    }

    fn test_cfg() -> TransferConfig {
        let mut cfg = TransferConfig::ideal();
        cfg.grip.clamp_force = CLAMP;
        cfg
    }

    /// The pad's first tangential axis and its normal, robot frame.
    fn pad_axes(w: &World) -> (Vector, Vector) {
        let hand = w.engine.arms[0].bodies[6];
        let r = *w.engine.physics.bodies[hand].rotation();
        (r * Vector::Y, r * Vector::X)
    }

    /// Holds the force `f` and torque `m` on the box (robot frame) for
    /// the next step.
    fn load(w: &mut World, f: Vector, m: Vector) {
        let b = &mut w.engine.physics.bodies[w.engine.box_body];
        b.reset_forces(true);
        b.reset_torques(true);
        b.add_force(f, true);
        b.add_torque(m, true);
    }

    /// Where the point the box was gripped at is now, relative to the
    /// hand's prehension frame, along the pad (metres): the box's whole
    /// displacement on the pad, elastic and slid.
    fn offset(w: &World, frame2: Pose) -> f64 {
        let g = w.engine.grips[0].unwrap();
        let j = w.engine.physics.impulse_joints.get(g.joint).unwrap();
        let p1 = *w.engine.physics.bodies[j.body1()].position() * j.data.local_frame1;
        let p2 = *w.engine.physics.bodies[j.body2()].position() * frame2;
        let d = (p1.inverse() * p2).translation;
        d.y.hypot(d.z)
    }

    fn slid(w: &World) -> f64 {
        let g = w.engine.grips[0].unwrap();
        g.slid[0].hypot(g.slid[1])
    }

    fn frame2(w: &World) -> Pose {
        let g = w.engine.grips[0].unwrap();
        w.engine
            .physics
            .impulse_joints
            .get(g.joint)
            .unwrap()
            .data
            .local_frame2
    }

    #[test]
    fn the_return_map_lands_on_the_surface_normal_to_it() {
        for (p, q, c) in [
            (4.0, 0.0, 68.0),
            (0.0, 2.0, 68.0),
            (1.0, 1.0, 68.0),
            (0.5, 3.0, 0.1),
        ] {
            let (a, b) = return_map(p, q, c);
            assert!((p * a * a + q * b * b - 1.0).abs() < 1e-12, "{p} {q}");
            assert!(a > 0.0 && a <= 1.0 && b > 0.0 && b <= 1.0);
        }
        // Pure slide: the radial return, the force at the limit.
        let (a, _) = return_map(4.0, 0.0, 68.0);
        assert!((a - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_push_past_the_limit_leaves_a_permanent_slide_and_loses_limit_times_slide() {
        let cfg = test_cfg();
        let (mut w, fl, _) = one_hand(&cfg);
        let lf2 = frame2(&w);
        let (y, _) = pad_axes(&w);
        let f = y * (2.0 * fl);
        let k = cfg.grip.pad_stiffness;
        // Work of the grip's force against the slide, and the limit times
        // each step's slide, while the push acts and the box slows down.
        let (mut work, mut expected, mut peak) = (0.0, 0.0, 0.0_f64);
        let start = w.time;
        // Long enough for the arm's swing after the push to die out, so
        // that the rubber carries almost nothing at the end.
        while w.time < start + 1.5 {
            let push = if w.time < start + 0.025 {
                f
            } else {
                Vector::ZERO
            };
            load(&mut w, push, Vector::ZERO);
            let before = w.engine.grips[0].unwrap().slid;
            w.step().unwrap();
            let after = w.engine.grips[0].unwrap().slid;
            let step = Vec3::new(0.0, after[0] - before[0], after[1] - before[1]);
            let (fg, _) = w.engine.grip_wrench_local(Side::Right);
            work -= fg.dot(&step);
            expected += w.engine.friction_limits(fg.x).0 * step.norm();
            peak = peak.max(offset(&w, lf2));
        }
        let slide = slid(&w);
        let permanent = offset(&w, lf2);
        // A real slide, several times the elastic part (0.6 mm).
        assert!(slide > 3e-3, "slide {slide}");
        // Unloaded, the box stays where it slid to: the permanent offset is
        // the slide...
        assert!(
            (permanent - slide).abs() < 0.01 * slide,
            "{permanent} vs {slide}"
        );
        // ...which is the largest displacement less the elastic part at the
        // limit.
        let elastic = fl / k;
        assert!(
            (peak - elastic - permanent).abs() < 0.05 * permanent,
            "peak {peak}, elastic {elastic}, permanent {permanent}"
        );
        // The energy lost to friction is the limit times the slide.
        assert!(
            (work - expected).abs() < 0.03 * expected,
            "work {work} J, limit x slide {expected} J"
        );
        assert!((expected - fl * slide).abs() < 0.05 * fl * slide);
    }

    #[test]
    fn a_load_below_the_limit_leaves_no_permanent_offset() {
        let cfg = test_cfg();
        let (mut w, fl, _) = one_hand(&cfg);
        let lf2 = frame2(&w);
        let (y, _) = pad_axes(&w);
        let start = w.time;
        let base = offset(&w, lf2);
        let mut peak = 0.0_f64;
        while w.time < start + 1.5 {
            let push = if w.time < start + 0.025 {
                y * (0.5 * fl)
            } else {
                Vector::ZERO
            };
            load(&mut w, push, Vector::ZERO);
            w.step().unwrap();
            peak = peak.max(offset(&w, lf2));
        }
        let g = w.engine.grips[0].unwrap();
        assert_eq!((g.slid, g.turned), ([0.0; 2], 0.0));
        // It moved elastically, and came back.
        assert!(peak > 1e-4, "{peak}");
        // What is left is the arm's last swing through the rubber (a few
        // micrometres), not a slide.
        let end = offset(&w, lf2);
        assert!((end - base).abs() < 5e-6, "{base} -> {end}");
    }

    #[test]
    fn an_overload_repeated_or_held_keeps_adding_slide() {
        let cfg = test_cfg();
        // Repeated: ten pulses of 1.5 times the limit for 40 ms, each adding
        // slide, with no sign of an end.
        let (mut w, fl, _) = one_hand(&cfg);
        let (y, _) = pad_axes(&w);
        let start = w.time;
        let mut after_pulse = Vec::new();
        for i in 0..10 {
            let t0 = start + 0.12 * f64::from(i);
            while w.time < t0 + 0.12 {
                let on = w.time < t0 + 0.04;
                load(
                    &mut w,
                    if on { y * (1.5 * fl) } else { Vector::ZERO },
                    Vector::ZERO,
                );
                w.step().unwrap();
            }
            after_pulse.push(slid(&w));
        }
        // How much each pulse adds depends on where the arm's swing from
        // the last one stands (0.5 to 3.8 mm on this rig with the default
        // torque limits), but every pulse adds, and the last five add as
        // much as the first five.
        let first = after_pulse[0];
        assert!(first > 1e-3, "{after_pulse:?}");
        for p in after_pulse.windows(2) {
            assert!(p[1] - p[0] > 0.1 * first, "{after_pulse:?}");
        }
        let half = after_pulse[4];
        assert!(after_pulse[9] - half > 0.8 * half, "{after_pulse:?}");
        // Held: a constant 1.1 times the limit; the slide grows and its rate
        // does not fall.
        let (mut w, fl, _) = one_hand(&cfg);
        let (y, _) = pad_axes(&w);
        let start = w.time;
        let mut at = Vec::new();
        for i in 1..=4 {
            while w.time < start + 0.05 * f64::from(i) {
                load(&mut w, y * (1.1 * fl), Vector::ZERO);
                w.step().unwrap();
            }
            at.push(slid(&w));
        }
        for s in at.windows(3) {
            assert!(s[2] - s[1] >= s[1] - s[0], "{at:?}");
        }
        assert!(at[0] > 0.0, "{at:?}");
    }

    #[test]
    fn a_twist_lowers_the_tangential_force_held() {
        let cfg = test_cfg();
        // 0.8 of each limit alone holds; both at once lie outside the
        // surface (0.8^2 + 0.8^2 > 1) and slide. Ramped, so no overshoot.
        let run = |tangential: f64, twist: f64| {
            let (mut w, fl, ml) = one_hand(&cfg);
            let (y, n) = pad_axes(&w);
            let start = w.time;
            while w.time < start + 0.3 {
                let s = ((w.time - start) / 0.15).min(1.0);
                load(&mut w, y * (s * tangential * fl), n * (s * twist * ml));
                w.step().unwrap();
            }
            let g = w.engine.grips[0].unwrap();
            (slid(&w), g.turned.abs())
        };
        assert_eq!(run(0.8, 0.0), (0.0, 0.0));
        assert_eq!(run(0.0, 0.8), (0.0, 0.0));
        let (s, t) = run(0.8, 0.8);
        assert!(s > 1e-4 && t > 1e-3, "slide {s} m, turn {t} rad");
    }

    #[test]
    fn the_pads_twist_stiffness_is_what_the_element_uses() {
        // A twist of half the limit, ramped and held: the torque the grip
        // carries over its twist is the element's stiffness (half the
        // configured one), within 2 %.
        let cfg = test_cfg();
        let (mut w, _, ml) = one_hand(&cfg);
        let (_, n) = pad_axes(&w);
        let start = w.time;
        while w.time < start + 0.6 {
            let s = ((w.time - start) / 0.2).min(1.0);
            load(&mut w, Vector::ZERO, n * (0.5 * s * ml));
            w.step().unwrap();
        }
        let g = w.engine.grips[0].unwrap();
        let j = w.engine.physics.impulse_joints.get(g.joint).unwrap();
        let twist = rotation_vector(&w.engine.deflection(j).rotation).x;
        let (_, m) = w.engine.grip_wrench_local(Side::Right);
        let k = (m.x / twist).abs();
        assert!(
            (k - w.engine.twist_stiffness()).abs() < 0.02 * w.engine.twist_stiffness(),
            "{k} N m/rad"
        );
    }

    #[test]
    fn the_slip_sensor_has_its_resolution_and_noise() {
        let mut cfg = test_cfg();
        let d = crate::config::GripConfig::default();
        cfg.grip.slip_resolution = d.slip_resolution;
        cfg.grip.slip_noise = 0.0;
        let (mut w, _, _) = one_hand(&cfg);
        let set = |w: &mut World, y: f64, turn: f64| {
            let mut g = w.engine.grips[0].unwrap();
            g.slid = [y, 0.0];
            g.turned = turn;
            w.engine.grips[0] = Some(g);
        };
        // Noise off: the slide quantised to whole counts of 63.5 um.
        set(&mut w, 1e-3, 0.01);
        let (s, t) = w.read_slip(Side::Right);
        assert_eq!(s, 16.0 * d.slip_resolution);
        let turn_step = d.slip_resolution / FRICTION_RADIUS;
        assert!((t / turn_step - (t / turn_step).round()).abs() < 1e-9);
        assert!((t - 0.01).abs() <= 0.5 * turn_step);
        // Noise on: readings scatter by about the noise, in counts, around
        // the slide.
        w.grip_cfg.slip_noise = d.slip_noise;
        let n = 4000;
        let r: Vec<f64> = (0..n).map(|_| w.read_slip(Side::Right).0).collect();
        let mean = r.iter().sum::<f64>() / f64::from(n);
        let sd = (r.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / f64::from(n)).sqrt();
        assert!((mean - 1e-3).abs() < 5e-6, "{mean}");
        assert!(sd > 0.7 * d.slip_noise && sd < 1.6 * d.slip_noise, "{sd}");
        // An open vise reads nothing and draws nothing.
        w.release();
        assert_eq!(w.read_slip(Side::Right), (0.0, 0.0));
    }
}
