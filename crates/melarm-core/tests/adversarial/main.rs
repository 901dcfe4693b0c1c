//! Adversarial input harness over every public function of `melarm-core`
//! (issue 14, item 5).
//!
//! Each section (one `#[test]`) feeds one function, or one small family, a
//! mix of ordinary random inputs and hostile ones:
//! - scalars: NaN, +/-infinity, +/-0, subnormals, +/-1e300, +/-1e-300,
//!   `f64::MAX`, the fast sine/cosine bound (1e5), the swivel bound (1e6)
//!   and one ulp beyond, +/-pi, random magnitudes from 1e-323 to 1e308 and
//!   random bit patterns;
//! - postures: t2 = 0 with t4 = 0 and t6 = 0, the stretched and the folded
//!   arm, the upper arm sideways (t2 = +/-90 deg), the wrist gimbal
//!   (t6 = +/-90 deg), joints on their limits and a few ulp or
//!   `LIMIT_SNAP` beyond;
//! - wrist targets: on the workspace shell (reach exactly, +/- a few ulp,
//!   +/- the 1e-12 reach tolerance), on the inner radius, at and next to
//!   the origin (down to underflow), on the shoulder vertical, beyond reach
//!   up to 1e300;
//! - rotations: random, gimbal, perturbed by 1e-16..1e-5 (either side of
//!   `ROTATION_TOLERANCE`), det -1, scaled, with a non-finite or huge entry;
//! - arms: Table 1 (both sides, with and without limits), equal links (the
//!   wrist can reach the shoulder point), huge and heavy (lengths 1e6 m,
//!   masses 1e9 kg, gravity 1e3, limits past +/-pi), tiny and massless,
//!   zero-width limits, and (in the `Arm::new` section) every parameter at
//!   and beyond its bounds.
//!
//! For every input it checks that
//! - the call does not panic (each input runs under `catch_unwind`; a panic
//!   is counted, its input printed, and fails the section);
//! - an `Ok` satisfies its identity: finite outputs; orthonormal FK
//!   rotations matching an independent nalgebra chain; IK then FK gives the
//!   target (1e-9 of the arm's length, plus what a rotation off by its
//!   accepted deviation moves the hand) within the limits when the arm has
//!   them; torques finite, gravity the negative gradient of the potential
//!   energy, `external_torques = J^T f`, `jacobian` the derivative of FK,
//!   `estimate_force` recovers f when the condition is good; every feasible
//!   swivel arc lies in [-pi, pi] and its midpoint solves within the
//!   limits; `ik_all`'s eight solutions FK-check;
//! - an `Err` is one of the variants the docs promise for the input's first
//!   fault in the order the function checks them (an input close to a
//!   threshold, such as a wrist within rounding of the reach tolerance,
//!   allows either side), with sane fields: no NaN except a caller's NaN
//!   reported back, the arm's reach and limits, the offending value, and a
//!   message that formats;
//! - batch forms (`*_batch` and the flat `*_into`) equal the single calls
//!   item by item, bit for bit, with NaN rows and the first failing index
//!   where a single call errs, and length mismatches are refused.
//!
//! Scale: `MELARM_ADVERSARIAL` inputs per function (default 800, about
//! 20,000 in all, a few seconds in release); the costly sections (the
//! feasible swivel set, lowest feasible and nearest IK, paths) take the
//! fraction of it printed in their summary line. `scripts/test` runs
//! `MELARM_ADVERSARIAL=1000000 cargo test --release -p melarm-core --test
//! adversarial -- --nocapture`; 10,000,000 works the same, only longer.
//! Every section draws from a fixed seed, so a failure reproduces. With
//! `--nocapture` each section prints one line: inputs, `Ok`s, each error
//! kind, panics, failures, time, and the worst ratio of each checked error
//! to its tolerance.
//!
//! What it tolerates, each a documented convention or an ambiguity at the
//! level of rounding (see the constants and helpers named):
//! - the hand gimbal's `t7 = 0` within 1e-12 of it and the forward plane of
//!   a wrist within 1e-12 of the shoulder vertical: rotation identities to
//!   1e-11 (`ROT_TOL`), the elbow circle's frame to 1e-11;
//! - feasible-set arcs shorter than `SLIVER` (1e-6 rad), at a tangency of
//!   limits or next to a singular posture: not checked, and a `JointLimit`
//!   where the set holds only such slivers (counted as "sets with
//!   slivers");
//! - a hand rotation off orthonormal (the library accepts 1e-6): where the
//!   feasible set and the solver disagree, the disagreement must go away
//!   for the nearest exact rotation (`consistent`; counted as "set vs
//!   solver, rotation off orthonormal");
//! - a lowest feasible swivel that is not the set's point nearest to 0 if
//!   the solver itself rejects every nearer point of the set (singular
//!   postures can hide a gap of 1e-5 rad from the set), and one off the set
//!   where the set is degenerate (slivers, or the isolated points a locked
//!   joint allows);
//! - a sine joint's limit within 1e-6 rad inside +/-90 degrees (t6's 90
//!   degrees less a tiny margin): the map resolves it to 1.5e-8 rad only
//!   (counted as "sine limit next to 90 deg");
//! - `Nearest` finds the posture that made its target again only if that
//!   posture is one the solver can return (strictly inside the limits, not
//!   at a singular posture, angles within +/-pi, `cos t2, cos t6 > 0`).
//!
//! Coverage: `every_public_fn_has_a_section` reads the core's sources and
//! fails on a `pub fn` that is not in `COVERED` (or `PENDING`), so a new
//! function cannot be missed. To add one: a `#[test]` section built from a
//! `Tally` (counts, `run` under `catch_unwind`, `finish`), the `G`
//! generators, an `Expect` walk of its documented errors and a judge of its
//! `Ok` identity; then list it in `COVERED`. The flat batches being added
//! in parallel have a marked place below the `jacobian_into` section.

#[path = "../common/mod.rs"]
mod common;

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::{Debug, Write as _};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::LazyLock;
use std::time::Instant;

use common::{Rng, reference_fk};
use melarm_core::batch::{self, BatchError, PATH_STEP, PathPoint};
use melarm_core::simd::SimdLevel;
use melarm_core::transfer::{self, BoxPose, DualArm, Grasp, SecantGuard};
use melarm_core::{
    Arm, ArmParams, ElbowCircle, Error, FeasibleSwivels, ForceEstimate, IkSolution, Jacobian,
    JointLimits, Joints, LIMIT_SNAP, MAX_FORCE_CONDITION, MAX_GRAVITY, MAX_LENGTH, MAX_MASS,
    MAX_SWIVEL, Mat3, Pose, ROTATION_TOLERANCE, Short, Side, Singularity, Swivel, SwivelSet,
    Target, Vec3, WristSolution,
};

// ------------------------------------------------------------------ scale

/// Inputs per function: `MELARM_ADVERSARIAL`, default 800.
fn count() -> usize {
    static N: LazyLock<usize> = LazyLock::new(|| {
        std::env::var("MELARM_ADVERSARIAL")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(800)
    });
    *N
}

/// The budget of a section whose inputs cost about `div` ordinary ones.
fn scaled(div: usize) -> usize {
    (count() / div).max(1)
}

// ---------------------------------------------------------------- tallies

/// An outcome: `("Ok", "")` or an error's variant and its `what`/`name`.
type Key = (&'static str, &'static str);

const OK: Key = ("Ok", "");
const UNREACHABLE: Key = ("Unreachable", "");
const JOINT_LIMIT: Key = ("JointLimit", "");
const AT_SHOULDER: Key = ("Singular", "WristAtShoulder");
const RANK_DEFICIENT: Key = ("Singular", "RankDeficientJacobian");
const NOT_A_ROTATION: Key = ("NotARotation", "");

fn non_finite(what: &'static str) -> Key {
    ("NonFinite", what)
}
fn invalid(name: &'static str) -> Key {
    ("InvalidParameter", name)
}
fn mismatch(what: &'static str) -> Key {
    ("LengthMismatch", what)
}

fn key_of(e: &Error) -> Key {
    match e {
        Error::Unreachable { .. } => UNREACHABLE,
        Error::JointLimit { .. } => JOINT_LIMIT,
        Error::Singular {
            kind: Singularity::WristAtShoulder,
        } => AT_SHOULDER,
        Error::Singular {
            kind: Singularity::RankDeficientJacobian,
        } => RANK_DEFICIENT,
        Error::Singular { .. } => ("Singular", "?"),
        Error::NonFinite { what } => non_finite(what),
        Error::NotARotation { .. } => NOT_A_ROTATION,
        Error::InvalidParameter { name, .. } => invalid(name),
        Error::LengthMismatch { what, .. } => mismatch(what),
        _ => ("unknown variant", ""),
    }
}

fn key<T>(r: &Result<T, Error>) -> Key {
    match r {
        Ok(_) => OK,
        Err(e) => key_of(e),
    }
}

/// One section's counts, failures and worst tolerance ratios.
struct Tally {
    name: &'static str,
    note: String,
    inputs: u64,
    outcomes: BTreeMap<Key, u64>,
    panics: u64,
    failures: u64,
    examples: Vec<String>,
    worst: BTreeMap<&'static str, f64>,
    start: Instant,
}

/// Records a failure (formatting the message only when `cond` is false).
macro_rules! check {
    ($t:expr, $cond:expr, $($fmt:tt)+) => {{
        let holds: bool = $cond;
        if !holds {
            $t.fail(format!($($fmt)+));
        }
    }};
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(non-string panic payload)".to_string()
    }
}

impl Tally {
    fn new(name: &'static str) -> Tally {
        Tally {
            name,
            note: String::new(),
            inputs: 0,
            outcomes: BTreeMap::new(),
            panics: 0,
            failures: 0,
            examples: Vec::new(),
            worst: BTreeMap::new(),
            start: Instant::now(),
        }
    }

    fn fail(&mut self, msg: String) {
        self.failures += 1;
        if self.examples.len() < 12 {
            self.examples.push(msg);
        }
    }

    /// Keeps the largest value of a named error-to-tolerance ratio.
    fn worst(&mut self, what: &'static str, v: f64) {
        let w = self.worst.entry(what).or_insert(0.0);
        if v > *w || v.is_nan() {
            *w = v;
        }
    }

    fn count(&mut self, k: Key) {
        self.inputs += 1;
        *self.outcomes.entry(k).or_insert(0) += 1;
    }

    /// Runs one input's call and checks under `catch_unwind`.
    fn run<I: Debug + ?Sized>(&mut self, input: &I, body: impl FnOnce(&mut Tally)) {
        let before = self.inputs;
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| body(self))) {
            self.panics += 1;
            if self.inputs == before {
                self.inputs += 1;
            }
            let msg = format!("PANIC '{}' on {input:?}", panic_text(&*p));
            eprintln!("{}: {msg}", self.name);
            if self.examples.len() < 12 {
                self.examples.push(msg);
            }
        }
    }

    fn finish(self) {
        let mut line = format!(
            "adversarial {:<34} inputs {:>9}{}",
            self.name, self.inputs, self.note
        );
        let ok = self.outcomes.get(&OK).copied().unwrap_or(0);
        let _ = write!(line, "  ok {ok}");
        for (&(v, d), n) in &self.outcomes {
            if (v, d) == OK {
                continue;
            }
            if d.is_empty() {
                let _ = write!(line, ", {v} {n}");
            } else {
                let _ = write!(line, ", {v}({d}) {n}");
            }
        }
        let _ = write!(
            line,
            "  | panics {} failures {}  {:.2} s",
            self.panics,
            self.failures,
            self.start.elapsed().as_secs_f64()
        );
        if !self.worst.is_empty() {
            line.push_str("  | worst/tol:");
            for (k, v) in &self.worst {
                let _ = write!(line, " {k} {v:.2e}");
            }
        }
        println!("{line}");
        assert!(
            self.panics == 0 && self.failures == 0,
            "{}: {} panics, {} failures; first ones:\n{}",
            self.name,
            self.panics,
            self.failures,
            self.examples.join("\n")
        );
    }
}

// ---------------------------------------------------------- expectations

/// Whether an input certainly has a fault, certainly not, or is within
/// rounding of the threshold (either outcome is right).
#[derive(Debug, Clone, Copy, PartialEq)]
enum S {
    Yes,
    No,
    Maybe,
}

/// The outcomes allowed for one input, built by walking the checks in the
/// order the function makes them: the first certain fault ends the walk.
#[derive(Debug, Default)]
struct Expect {
    keys: Vec<Key>,
    done: bool,
}

impl Expect {
    fn new() -> Expect {
        Expect::default()
    }
    fn step(&mut self, s: S, k: Key) -> &mut Expect {
        if !self.done {
            match s {
                S::Yes => {
                    self.keys.push(k);
                    self.done = true;
                }
                S::Maybe => self.keys.push(k),
                S::No => {}
            }
        }
        self
    }
    fn when(&mut self, fault: bool, k: Key) -> &mut Expect {
        self.step(if fault { S::Yes } else { S::No }, k)
    }
    /// What remains possible once no fault stopped the walk.
    fn end(&mut self, ks: &[Key]) -> &mut Expect {
        if !self.done {
            self.keys.extend_from_slice(ks);
            self.done = true;
        }
        self
    }
    fn allows(&self, k: Key) -> bool {
        self.keys.contains(&k)
    }
}

/// Generic sanity of an error: fields without a silent NaN, consistent
/// with the variant, and a message that formats.
fn check_error_fields(t: &mut Tally, e: &Error, input: &dyn Debug) {
    let text = e.to_string();
    check!(t, !text.is_empty(), "empty message for {e:?}");
    let good = match *e {
        Error::Unreachable { distance, min, max } => {
            !distance.is_nan()
                && min.is_finite()
                && max.is_finite()
                && min <= max
                && (distance < min || distance > max)
        }
        Error::JointLimit {
            joint,
            value,
            min,
            max,
        } => {
            (1..=7).contains(&joint)
                && !value.is_nan()
                && !min.is_nan()
                && !max.is_nan()
                && (value < min || value > max)
        }
        Error::NotARotation {
            orthogonality_error,
            determinant,
            tolerance,
        } => {
            !orthogonality_error.is_nan()
                && !determinant.is_nan()
                && tolerance == ROTATION_TOLERANCE
                && (orthogonality_error > tolerance || (determinant - 1.0).abs() > tolerance)
        }
        Error::InvalidParameter { name, reason, .. } => !name.is_empty() && !reason.is_empty(),
        Error::NonFinite { what } => !what.is_empty(),
        Error::LengthMismatch {
            what,
            expected,
            actual,
        } => !what.is_empty() && expected != actual,
        Error::Singular { .. } => true,
        _ => false,
    };
    check!(t, good, "bad error fields {e:?} for {input:?}");
}

/// Counts `r`, checks its kind against `e` and, for an error, its fields;
/// true for an `Ok`.
fn outcome<T>(t: &mut Tally, r: &Result<T, Error>, e: &Expect, input: &dyn Debug) -> bool {
    let k = key(r);
    t.count(k);
    if !e.allows(k) {
        let got = match r {
            Ok(_) => "Ok(..)".to_string(),
            Err(err) => format!("{err:?}"),
        };
        t.fail(format!(
            "got {got}, expected one of {:?} for {input:?}",
            e.keys
        ));
    }
    if let Err(err) = r {
        check_error_fields(t, err, input);
    }
    r.is_ok()
}

// ----------------------------------------------------- numeric predicates

fn finite_v(v: &Vec3) -> bool {
    v.iter().all(|x| x.is_finite())
}
fn finite_m(m: &Mat3) -> bool {
    m.iter().all(|x| x.is_finite())
}
fn finite_j(q: &Joints) -> bool {
    q.iter().all(|x| x.is_finite())
}

/// Euclidean norm without overflow or underflow of the squares.
fn norm(v: &Vec3) -> f64 {
    let m = v.amax();
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * (v / m).norm()
}

/// Largest of `|R^T R - I|` and `|det R - 1|` (an independent evaluation of
/// the library's rotation test).
fn deviation(m: &Mat3) -> f64 {
    let orth = (m.transpose() * m - Mat3::identity()).amax();
    orth.max((m.determinant() - 1.0).abs())
}

/// Whether `m` (finite) fails the library's rotation test.
fn not_a_rotation(m: &Mat3) -> S {
    if m.iter().any(|v| v.abs() > 2.0) {
        return S::Yes;
    }
    let d = deviation(m);
    let tol = ROTATION_TOLERANCE;
    if d > tol * (1.0 + 1e-8) {
        S::Yes
    } else if d < tol * (1.0 - 1e-8) {
        S::No
    } else {
        S::Maybe
    }
}

fn rotation_steps(e: &mut Expect, m: &Mat3) {
    e.when(!finite_m(m), non_finite("rotation"));
    if !e.done {
        e.step(not_a_rotation(m), NOT_A_ROTATION);
    }
}

/// The reach checks of the elbow circle (Eq 7): outside the shell (with
/// its 1e-12 tolerance) is `Unreachable`, at the shoulder point
/// `WristAtShoulder`.
fn reach_steps(e: &mut Expect, arm: &Arm, w: &Vec3) {
    if e.done {
        return;
    }
    let (min, max) = arm.wrist_reach();
    let d = norm(w);
    let band = 1e-14 * max;
    let (hi, lo) = (max * (1.0 + 1e-12), min - max * 1e-12);
    let out = if !d.is_finite() || d > hi + band || d < lo - band {
        S::Yes
    } else if d < hi - band && d > lo + band {
        S::No
    } else {
        S::Maybe
    };
    e.step(out, UNREACHABLE);
    let at = max * 1e-12;
    let s = if d < at * (1.0 - 1e-9) {
        S::Yes
    } else if d > at * (1.0 + 1e-9) {
        S::No
    } else {
        S::Maybe
    };
    e.step(s, AT_SHOULDER);
}

/// Rotation tolerance of an identity (largest entry of the difference):
/// rounding, and the hand gimbal's convention, which takes `t7 = 0` once
/// `cos t6` is below 1e-12.
const ROT_TOL: f64 = 1e-11;

/// Position tolerance of an identity: 1e-9 of the arm's length.
fn tol_pos(arm: &Arm) -> f64 {
    let [l1, l2, l3] = arm.lengths();
    1e-9 * (l1 + l2 + l3)
}

fn total_length(arm: &Arm) -> f64 {
    arm.lengths().iter().sum()
}

fn shrink(lim: &JointLimits, margin: f64) -> JointLimits {
    JointLimits {
        lower: lim.lower.map(|v| v + margin),
        upper: lim.upper.map(|v| v - margin),
    }
}

/// Whether the first `n` joints of `q` lie within `lim` widened by `tol`.
fn within(lim: &JointLimits, q: &[f64], tol: f64) -> bool {
    q.iter()
        .enumerate()
        .all(|(j, &v)| lim.lower[j] - tol <= v && v <= lim.upper[j] + tol)
}

/// `a` within `rel` of `b` (relative to the larger), or both tiny.
fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r > PI { r - 2.0 * PI } else { r }
}

// ---------------------------------------------------------- bit equality

/// Bit-for-bit equality (NaN equal to the same NaN, 0 unequal to -0).
trait Bits {
    fn same(&self, other: &Self) -> bool;
}

impl Bits for f64 {
    fn same(&self, o: &f64) -> bool {
        self.to_bits() == o.to_bits()
    }
}

impl<const R: usize, const C: usize> Bits for nalgebra::SMatrix<f64, R, C> {
    fn same(&self, o: &Self) -> bool {
        self.iter().zip(o.iter()).all(|(a, b)| a.same(b))
    }
}

impl<const N: usize> Bits for [f64; N] {
    fn same(&self, o: &Self) -> bool {
        self.iter().zip(o).all(|(a, b)| a.same(b))
    }
}

impl Bits for Pose {
    fn same(&self, o: &Pose) -> bool {
        self.elbow_rotation.same(&o.elbow_rotation)
            && self.wrist_rotation.same(&o.wrist_rotation)
            && self.hand_rotation.same(&o.hand_rotation)
            && self.elbow.same(&o.elbow)
            && self.wrist.same(&o.wrist)
            && self.hand.same(&o.hand)
    }
}

impl Bits for WristSolution {
    fn same(&self, o: &Self) -> bool {
        self.angles.same(&o.angles) && self.elbow.same(&o.elbow) && self.swivel.same(&o.swivel)
    }
}

impl Bits for IkSolution {
    fn same(&self, o: &Self) -> bool {
        self.q.same(&o.q)
            && self.elbow.same(&o.elbow)
            && self.wrist.same(&o.wrist)
            && self.swivel.same(&o.swivel)
    }
}

impl Bits for ForceEstimate {
    fn same(&self, o: &Self) -> bool {
        self.force.same(&o.force)
            && self.condition.same(&o.condition)
            && self.residual.same(&o.residual)
    }
}

impl Bits for PathPoint {
    fn same(&self, o: &Self) -> bool {
        self.q.same(&o.q)
            && self.swivel.same(&o.swivel)
            && self.branch == o.branch
            && self.split == o.split
    }
}

impl Bits for Error {
    fn same(&self, o: &Error) -> bool {
        match (self, o) {
            (
                Error::Unreachable { distance, min, max },
                Error::Unreachable {
                    distance: d,
                    min: a,
                    max: b,
                },
            ) => distance.same(d) && min.same(a) && max.same(b),
            (
                Error::JointLimit {
                    joint,
                    value,
                    min,
                    max,
                },
                Error::JointLimit {
                    joint: j,
                    value: v,
                    min: a,
                    max: b,
                },
            ) => joint == j && value.same(v) && min.same(a) && max.same(b),
            (
                Error::NotARotation {
                    orthogonality_error,
                    determinant,
                    tolerance,
                },
                Error::NotARotation {
                    orthogonality_error: e,
                    determinant: d,
                    tolerance: t,
                },
            ) => orthogonality_error.same(e) && determinant.same(d) && tolerance.same(t),
            (
                Error::InvalidParameter {
                    name,
                    value,
                    reason,
                },
                Error::InvalidParameter {
                    name: n,
                    value: v,
                    reason: r,
                },
            ) => name == n && value.same(v) && reason == r,
            _ => self == o,
        }
    }
}

impl<T: Bits> Bits for Result<T, Error> {
    fn same(&self, o: &Self) -> bool {
        match (self, o) {
            (Ok(a), Ok(b)) => a.same(b),
            (Err(a), Err(b)) => a.same(b),
            _ => false,
        }
    }
}

// ------------------------------------------------------------- generators

/// The special scalars every section draws from.
static SPECIAL: LazyLock<Vec<f64>> = LazyLock::new(|| {
    vec![
        f64::NAN,
        -f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        1e-310,
        -1e-310,
        1e-300,
        -1e-300,
        1e300,
        -1e300,
        f64::MAX,
        f64::MIN,
        1e-15,
        -1e-15,
        1.0,
        -1.0,
        PI,
        -PI,
        PI.next_up(),
        (-PI).next_down(),
        FRAC_PI_2,
        -FRAC_PI_2,
        1e5,
        -1e5,
        1e5f64.next_down(),
        MAX_SWIVEL,
        -MAX_SWIVEL,
        MAX_SWIVEL.next_up(),
        (-MAX_SWIVEL).next_down(),
        1e16,
        LIMIT_SNAP,
        -LIMIT_SNAP,
    ]
});

/// The arms every section draws from.
fn arm_pool() -> Vec<Arm> {
    let r = Arm::melarm(Side::Right);
    let l = Arm::melarm(Side::Left);
    let custom = |f: &dyn Fn(&mut ArmParams)| {
        let mut p = ArmParams::melarm(Side::Right);
        f(&mut p);
        Arm::new(p).expect("a valid custom arm")
    };
    vec![
        r,
        l,
        r.without_limits(),
        l.without_limits(),
        // Equal links: the wrist can reach the shoulder point.
        custom(&|p| p.lengths = [0.5, 0.5, 0.2]),
        custom(&|p| {
            p.lengths = [0.5, 0.5, 0.2];
            p.side = Side::Left;
            p.limits = None;
        }),
        // Every parameter at its upper bound; limits past +/-pi.
        custom(&|p| {
            p.lengths = [MAX_LENGTH, 7e5, 3e5];
            p.masses = [MAX_MASS; 3];
            p.gravity = MAX_GRAVITY;
            p.com_ratios = [0.0, 1.0, 0.5];
            p.limits = Some(JointLimits {
                lower: [-4.0; 7],
                upper: [4.0; 7],
            });
        }),
        // Tiny, massless, weightless, forearm longer than the upper arm.
        custom(&|p| {
            p.side = Side::Left;
            p.lengths = [1e-3, 2e-3, 5e-4];
            p.masses = [0.0; 3];
            p.gravity = 0.0;
        }),
        // Zero-width limits: t3 fixed at 0, t7 at 0.1.
        custom(&|p| {
            let mut lim = JointLimits::MELARM;
            lim.lower[2] = 0.0;
            lim.upper[2] = 0.0;
            lim.lower[6] = 0.1;
            lim.upper[6] = 0.1;
            p.limits = Some(lim);
        }),
        // Wide limits, some wider than pi, some past +/-pi.
        custom(&|p| {
            p.side = Side::Left;
            p.limits = Some(JointLimits {
                lower: [-PI, -2.0, -3.5, -PI, -3.0, -1.0, -PI],
                upper: [PI, 2.5, 0.5, PI, 3.0, 2.0, 3.5],
            });
        }),
    ]
}

/// Proper rotations with a gimbal or a half turn in them.
fn special_rotations() -> [Mat3; 10] {
    use melarm_core::{rot_x, rot_y, rot_z};
    [
        Mat3::identity(),
        rot_x(FRAC_PI_2),
        rot_x(-FRAC_PI_2),
        rot_y(FRAC_PI_2),
        rot_y(-FRAC_PI_2),
        rot_z(PI),
        rot_x(PI),
        rot_y(PI) * rot_z(FRAC_PI_2),
        rot_z(0.3) * rot_y(FRAC_PI_2),
        rot_x(0.2) * rot_y(-FRAC_PI_2) * rot_x(0.7),
    ]
}

/// A generator of ordinary and hostile inputs.
struct G {
    rng: Rng,
    arms: Vec<Arm>,
}

impl G {
    fn new(seed: u64) -> G {
        G {
            rng: Rng::new(seed),
            arms: arm_pool(),
        }
    }
    fn below(&mut self, n: usize) -> usize {
        (self.rng.next_u64() % n as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.rng.unit() < p
    }
    fn sign(&mut self) -> f64 {
        if self.rng.next_u64() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }
    /// `10^u`, `u` uniform in `[lo, hi)`.
    fn pow10(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(self.rng.range(lo, hi))
    }
    /// `x` moved by `k` ulp.
    fn ulps(x: f64, k: i32) -> f64 {
        let mut v = x;
        for _ in 0..k.unsigned_abs() {
            v = if k > 0 { v.next_up() } else { v.next_down() };
        }
        v
    }
    /// A few ulp either way, or none.
    fn few(&mut self) -> i32 {
        self.below(9) as i32 - 4
    }
    fn special(&mut self) -> f64 {
        let s = &*SPECIAL;
        s[self.below(s.len())]
    }
    /// A hostile scalar.
    fn scalar(&mut self) -> f64 {
        match self.below(10) {
            0..=4 => self.special(),
            5..=7 => self.sign() * self.pow10(-323.5, 308.2),
            8 => f64::from_bits(self.rng.next_u64()),
            _ => self.rng.range(-10.0, 10.0),
        }
    }

    fn arm(&mut self) -> Arm {
        let i = if self.chance(0.6) {
            self.below(4)
        } else {
            4 + self.below(self.arms.len() - 4)
        };
        self.arms[i]
    }

    /// A finite posture: ordinary, singular, or on a limit.
    fn finite_joints(&mut self, arm: &Arm) -> Joints {
        let lim = arm.limits().copied().unwrap_or(JointLimits::MELARM);
        match self.below(8) {
            0..=3 => self.rng.joints_in(&lim),
            4 => self.rng.joints_any(),
            5 | 6 => self.singular(&lim),
            _ => self.on_limits(&lim),
        }
    }

    fn singular(&mut self, lim: &JointLimits) -> Joints {
        let mut q = self.rng.joints_in(lim);
        let m = self.rng.next_u64();
        if m & 1 != 0 {
            q[1] = 0.0;
        }
        if m & 2 != 0 {
            q[3] = 0.0; // stretched
        }
        if m & 4 != 0 {
            q[5] = 0.0;
        }
        if m & 8 != 0 {
            q[3] = self.sign() * PI; // folded
        }
        if m & 16 != 0 {
            q[1] = self.sign() * FRAC_PI_2; // upper arm sideways
        }
        if m & 32 != 0 {
            q[5] = self.sign() * FRAC_PI_2; // wrist gimbal
        }
        if m & 64 != 0 {
            q[0] = 0.0;
            q[2] = 0.0;
            q[4] = 0.0;
            q[6] = 0.0;
        }
        if m & 128 != 0 && m & 0x300 == 0 {
            q = Joints::zeros();
        }
        if m & 0x400 != 0 {
            let j = self.below(7);
            q[j] = if self.chance(0.5) {
                let k = self.few();
                G::ulps(q[j], k)
            } else {
                q[j] + self.sign() * self.pow10(-16.0, -8.0)
            };
        }
        q
    }

    fn on_limits(&mut self, lim: &JointLimits) -> Joints {
        let mut q = self.rng.joints_in(lim);
        for j in 0..7 {
            if self.chance(0.5) {
                let edge = if self.chance(0.5) {
                    lim.lower[j]
                } else {
                    lim.upper[j]
                };
                q[j] = match self.below(4) {
                    0 => edge,
                    1 => {
                        let k = self.few();
                        G::ulps(edge, k)
                    }
                    2 => edge + self.sign() * LIMIT_SNAP * [0.5, 2.0][self.below(2)],
                    _ => {
                        // Not within rounding of the snap distance itself,
                        // where inside or outside is a coin toss.
                        let mut o = self.pow10(-15.0, -9.0);
                        if (o / LIMIT_SNAP - 1.0).abs() < 0.1 {
                            o *= 3.0;
                        }
                        edge + self.sign() * o
                    }
                };
            }
        }
        q
    }

    /// Any posture, hostile entries included.
    fn joints(&mut self, arm: &Arm) -> Joints {
        match self.below(10) {
            0..=6 => self.finite_joints(arm),
            7 | 8 => {
                let mut q = self.finite_joints(arm);
                for _ in 0..=self.below(3) {
                    let j = self.below(7);
                    q[j] = self.scalar();
                }
                q
            }
            _ => Joints::from_fn(|_, _| self.scalar()),
        }
    }

    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(
                self.rng.range(-1.0, 1.0),
                self.rng.range(-1.0, 1.0),
                self.rng.range(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    fn direction(&mut self) -> Vec3 {
        match self.below(6) {
            0 => {
                let mut v = Vec3::zeros();
                v[self.below(3)] = self.sign();
                v
            }
            1 => {
                // Next to the shoulder vertical.
                let tiny = [0.0, -0.0, 1e-300, 1e-17, 1e-13, 1e-12, 1e-11][self.below(7)];
                Vec3::new(self.sign() * tiny, self.sign() * tiny, self.sign()).normalize()
            }
            _ => self.unit(),
        }
    }

    /// A wrist point: from FK, on and near the workspace shell, at the
    /// origin, beyond reach, or with a hostile coordinate.
    fn wrist_point(&mut self, arm: &Arm) -> Vec3 {
        let (min, max) = arm.wrist_reach();
        let d = self.direction();
        match self.below(12) {
            0..=3 => {
                let q = self.finite_joints(arm);
                melarm_core::fk(arm, &q).map_or(Vec3::zeros(), |p| p.wrist)
            }
            4 => {
                let k = self.few();
                d * G::ulps(max, k)
            }
            5 => {
                let k = self.few();
                d * G::ulps(max * (1.0 + self.sign() * 1e-12), k)
            }
            6 => {
                let k = self.few();
                let r = if self.chance(0.5) {
                    min
                } else {
                    min - max * 1e-12 * self.sign()
                };
                d * G::ulps(r, k).max(0.0)
            }
            7 => d * (max * self.pow10(-323.0, -3.0)),
            8 => [Vec3::zeros(), Vec3::new(-0.0, 0.0, -0.0)][self.below(2)],
            9 => {
                let f = if self.chance(0.5) {
                    1.0 + self.pow10(-15.0, 0.0)
                } else {
                    self.pow10(0.0, 300.0)
                };
                d * (max * f)
            }
            10 => d * self.rng.range(min, max),
            _ => {
                let mut v = d * self.rng.range(min, max);
                let j = self.below(3);
                v[j] = self.scalar();
                v
            }
        }
    }

    fn proper_rotation(&mut self) -> Mat3 {
        match self.below(4) {
            0 | 1 => self.rng.rotation(),
            2 => {
                let arm = Arm::melarm(Side::Right);
                let q = self.finite_joints(&arm);
                melarm_core::fk(&arm, &q).map_or(Mat3::identity(), |p| p.hand_rotation)
            }
            _ => special_rotations()[self.below(10)],
        }
    }

    fn perturbation(&mut self, lo: f64, hi: f64) -> Mat3 {
        let s = self.pow10(lo, hi);
        Mat3::from_fn(|_, _| self.rng.range(-1.0, 1.0)) * s
    }

    /// A rotation, or something a hair (or far) from one.
    fn rotation(&mut self) -> Mat3 {
        let r = self.proper_rotation();
        match self.below(12) {
            0..=4 => r,
            5 => r + self.perturbation(-16.0, -5.0),
            6 => {
                let mut m = r;
                let (i, j) = (self.below(3), self.below(3));
                m[(i, j)] += self.sign() * self.pow10(-16.0, -5.0);
                m
            }
            7 => match self.below(3) {
                0 => -r,
                1 => {
                    let mut m = r;
                    let j = self.below(3);
                    m.column_mut(j).neg_mut();
                    m
                }
                _ => {
                    let mut m = r;
                    m.swap_columns(0, 1 + self.below(2));
                    m
                }
            },
            8 => r * (1.0 + self.sign() * self.pow10(-16.0, -3.0)),
            9 => r * [0.0, 2.0, -1.0, 1e300, 1e-300, 5e-324][self.below(6)],
            10 => {
                let mut m = r;
                let (i, j) = (self.below(3), self.below(3));
                m[(i, j)] = self.scalar();
                m
            }
            _ => Mat3::from_fn(|_, _| self.scalar()),
        }
    }

    /// A force: ordinary, of any magnitude, or with hostile entries.
    fn force(&mut self) -> Vec3 {
        match self.below(6) {
            0..=2 => Vec3::from_fn(|_, _| self.rng.range(-200.0, 200.0)),
            3 => {
                let s = self.pow10(-320.0, 308.0);
                self.unit() * s
            }
            4 => {
                let mut f = Vec3::from_fn(|_, _| self.rng.range(-200.0, 200.0));
                let j = self.below(3);
                f[j] = self.scalar();
                f
            }
            _ => Vec3::from_fn(|_, _| self.scalar()),
        }
    }

    fn vec3(&mut self) -> Vec3 {
        if self.chance(0.7) {
            Vec3::from_fn(|_, _| self.rng.range(-2.0, 2.0))
        } else {
            Vec3::from_fn(|_, _| self.scalar())
        }
    }

    /// A swivel angle: ordinary, at the bounds, or hostile.
    fn angle(&mut self) -> f64 {
        match self.below(8) {
            0..=3 => self.rng.range(-PI, PI),
            4 => [
                0.0,
                -0.0,
                PI,
                -PI,
                MAX_SWIVEL,
                -MAX_SWIVEL,
                MAX_SWIVEL.next_up(),
                1e5,
                1e5f64.next_down(),
                2.0 * PI,
                1e-300,
            ][self.below(11)],
            5 => self.sign() * self.pow10(-3.0, 6.0),
            _ => self.scalar(),
        }
    }

    fn margin(&mut self) -> f64 {
        match self.below(6) {
            0 | 1 => 0.0,
            2 | 3 => self.rng.range(0.0, 0.2),
            4 => self.pow10(-15.0, 1.0),
            _ => self.scalar(),
        }
    }

    fn weights(&mut self) -> Joints {
        match self.below(6) {
            0..=2 => Joints::repeat(1.0),
            3 | 4 => Joints::from_fn(|_, _| self.rng.range(0.0, 3.0)),
            _ => {
                let mut w = Joints::repeat(1.0);
                let j = self.below(7);
                w[j] = self.scalar();
                w
            }
        }
    }

    fn lowest_or_angle(&mut self) -> Swivel {
        if self.chance(0.4) {
            Swivel::Lowest
        } else {
            Swivel::Angle(self.angle())
        }
    }

    fn nearest(&mut self, arm: &Arm, source: Option<Joints>) -> Swivel {
        let seed = match source {
            Some(q) if self.chance(0.5) => q,
            _ => self.joints(arm),
        };
        if self.chance(0.5) {
            Swivel::nearest(seed)
        } else {
            Swivel::Nearest {
                seed,
                weights: self.weights(),
            }
        }
    }

    fn any_swivel(&mut self, arm: &Arm) -> Swivel {
        match self.below(8) {
            0..=4 => self.lowest_or_angle(),
            5 | 6 => Swivel::LowestFeasible {
                margin: self.margin(),
            },
            _ => self.nearest(arm, None),
        }
    }

    /// An IK target: the pose of a posture (maybe perturbed), or a hostile
    /// rotation with a wrist point from [`G::wrist_point`].
    fn ik_target(&mut self, arm: &Arm) -> (Target, Vec3, Mat3, Option<Joints>) {
        let target = if self.chance(0.5) {
            Target::Hand
        } else {
            Target::Wrist
        };
        if self.chance(0.4) {
            let q = self.finite_joints(arm);
            if let Ok(pose) = melarm_core::fk(arm, &q) {
                let p = match target {
                    Target::Hand => pose.hand,
                    Target::Wrist => pose.wrist,
                };
                if self.chance(0.15) {
                    let k = pose.hand_rotation + self.perturbation(-16.0, -6.0);
                    return (target, p, k, None);
                }
                return (target, p, pose.hand_rotation, Some(q));
            }
        }
        let k = self.rotation();
        let w = self.wrist_point(arm);
        let p = match target {
            Target::Hand if finite_m(&k) => w - k.column(2) * arm.lengths()[2],
            _ => w,
        };
        (target, p, k, None)
    }

    fn ik_input(&mut self, swivel: impl FnOnce(&mut G, &Arm, Option<Joints>) -> Swivel) -> IkIn {
        let arm = self.arm();
        let (target, position, rotation, source) = self.ik_target(&arm);
        let swivel = swivel(self, &arm, source);
        IkIn {
            arm,
            target,
            position,
            rotation,
            swivel,
            source,
        }
    }

    fn torques(&mut self) -> Joints {
        if self.chance(0.5) {
            Joints::from_fn(|_, _| self.rng.range(-500.0, 500.0))
        } else {
            let mut t = Joints::from_fn(|_, _| self.rng.range(-500.0, 500.0));
            for _ in 0..=self.below(3) {
                let j = self.below(7);
                t[j] = self.scalar();
            }
            t
        }
    }

    fn batch_len(&mut self) -> usize {
        match self.below(8) {
            0 => 0,
            1 => 1 + self.below(3),
            7 => 17 + self.below(24),
            _ => 4 + self.below(10),
        }
    }
}

// --------------------------------------------------- per-function judges

/// Independent rotation test of an FK output.
fn orthonormal(m: &Mat3) -> f64 {
    deviation(m)
}

fn judge_fk(t: &mut Tally, arm: &Arm, q: &Joints, r: &Result<Pose, Error>) {
    let input = (arm, q);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q")).end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(p) = r else { return };
    let fin = [p.elbow_rotation, p.wrist_rotation, p.hand_rotation]
        .iter()
        .all(finite_m)
        && [p.elbow, p.wrist, p.hand].iter().all(finite_v);
    check!(t, fin, "non-finite pose {p:?} for {input:?}");
    let dev = orthonormal(&p.elbow_rotation)
        .max(orthonormal(&p.wrist_rotation))
        .max(orthonormal(&p.hand_rotation));
    t.worst("rotation deviation", dev / 1e-13);
    check!(t, dev <= 1e-13, "FK rotations off by {dev:e} for {input:?}");
    let [l1, l2, l3] = arm.lengths();
    let tp = tol_pos(arm);
    let links = (norm(&p.elbow) - l1)
        .abs()
        .max((norm(&(p.wrist - p.elbow)) - l2).abs())
        .max((norm(&(p.hand - p.wrist)) - l3).abs());
    check!(
        t,
        links <= tp,
        "link lengths off by {links:e} for {input:?}"
    );
    // An independent chain of nalgebra axis-angle rotations (right arm).
    let (ce, cw, ch, pe, pw, ph) = reference_fk(arm, q);
    let right = match arm.side() {
        Side::Right => *p,
        Side::Left => p.mirrored(),
    };
    let rot = (right.elbow_rotation - ce)
        .amax()
        .max((right.wrist_rotation - cw).amax())
        .max((right.hand_rotation - ch).amax());
    let pts = (right.elbow - pe)
        .amax()
        .max((right.wrist - pw).amax())
        .max((right.hand - ph).amax());
    t.worst("vs reference", (rot / 1e-12).max(pts / tp));
    check!(
        t,
        rot <= 1e-12 && pts <= tp,
        "FK differs from the reference chain by {rot:e} / {pts:e} for {input:?}"
    );
    // The left arm's pose is the right one's mirror, exactly.
    let other = melarm_core::fk(&arm.with_side(Side::Right), q);
    if let (Side::Left, Ok(o)) = (arm.side(), other) {
        // Equal values (a mirrored zero may differ in sign only).
        check!(
            t,
            *p == o.mirrored(),
            "left pose is not the mirror of the right one for {input:?}"
        );
    }
}

fn judge_gravity(t: &mut Tally, arm: &Arm, q: &Joints, r: &Result<Joints, Error>) {
    let input = (arm, q);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q")).end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(g) = r else { return };
    check!(
        t,
        finite_j(g),
        "non-finite gravity torques {g:?} for {input:?}"
    );
}

/// Gravity torques are the negative gradient of the potential energy
/// (central differences, for ordinary postures).
fn gravity_is_gradient(t: &mut Tally, arm: &Arm, q: &Joints, g: &Joints) {
    let h = 1e-6;
    let [m1, m2, m3] = arm.masses();
    let scale = arm.gravity() * (m1 + m2 + m3) * total_length(arm) + 1e-300;
    let mut worst = 0.0f64;
    for i in 0..7 {
        let mut a = *q;
        let mut b = *q;
        a[i] += h;
        b[i] -= h;
        let (Ok(ua), Ok(ub)) = (
            melarm_core::potential_energy(arm, &a),
            melarm_core::potential_energy(arm, &b),
        ) else {
            t.fail(format!("potential energy fails near {q:?}"));
            return;
        };
        let d = -(ua - ub) / (2.0 * h);
        worst = worst.max((d - g[i]).abs() / scale);
    }
    t.worst("gradient", worst / 1e-7);
    check!(
        t,
        worst <= 1e-7,
        "gravity torques are not -dU/dq ({worst:e}) for {arm:?} {q:?}"
    );
}

fn judge_jacobian(t: &mut Tally, arm: &Arm, q: &Joints, r: &Result<Jacobian, Error>) {
    let input = (arm, q);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q")).end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(j) = r else { return };
    check!(
        t,
        j.iter().all(|v| v.is_finite()),
        "non-finite Jacobian for {input:?}"
    );
}

/// The Jacobian is the derivative of the prehension point (central
/// differences, for ordinary postures).
fn jacobian_is_derivative(t: &mut Tally, arm: &Arm, q: &Joints, j: &Jacobian) {
    let h = 1e-6;
    let mut worst = 0.0f64;
    for i in 0..7 {
        let mut a = *q;
        let mut b = *q;
        a[i] += h;
        b[i] -= h;
        let (Ok(pa), Ok(pb)) = (melarm_core::fk(arm, &a), melarm_core::fk(arm, &b)) else {
            t.fail(format!("fk fails near {q:?}"));
            return;
        };
        let d = (pa.hand - pb.hand) / (2.0 * h);
        worst = worst.max((d - j.column(i)).amax() / total_length(arm));
    }
    t.worst("derivative", worst / 1e-7);
    check!(
        t,
        worst <= 1e-7,
        "jacobian is not dP/dq ({worst:e}) for {arm:?} {q:?}"
    );
}

/// Whether `6 L |f|` could overflow: only then may `external_torques`
/// refuse a finite force.
fn force_may_overflow(arm: &Arm, f: &Vec3) -> bool {
    6.0 * total_length(arm) * f.amax() >= f64::MAX
}

fn judge_external(t: &mut Tally, arm: &Arm, q: &Joints, f: &Vec3, r: &Result<Joints, Error>) {
    let input = (arm, q, f);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q"))
        .when(!finite_v(f), non_finite("force"))
        .step(
            if force_may_overflow(arm, f) {
                S::Maybe
            } else {
                S::No
            },
            invalid("force"),
        )
        .end(&[OK]);
    let ok = outcome(t, r, &e, &input);
    if let Err(Error::InvalidParameter { value, .. }) = r {
        check!(
            t,
            value.same(&f.amax()),
            "refused force reports {value:e} for {input:?}"
        );
    }
    if !ok {
        return;
    }
    let Ok(tau) = r else { return };
    check!(t, finite_j(tau), "non-finite torques {tau:?} for {input:?}");
    let Ok(j) = melarm_core::jacobian(arm, q) else {
        t.fail(format!(
            "jacobian fails where external_torques works: {input:?}"
        ));
        return;
    };
    // Scaled, so that the reference does not overflow where the library's
    // torques do not.
    let s = if f.amax() > 0.0 { f.amax() } else { 1.0 };
    let jt = (j.transpose() * (f / s)) * s;
    let bound = 1e-13 * total_length(arm) * f.amax() + 1e-300;
    let err = (tau - jt).amax();
    t.worst("J^T f", err / bound);
    check!(
        t,
        err <= bound,
        "external torques differ from J^T f by {err:e} for {input:?}"
    );
    // The left arm mirrors the force, nothing else.
    if arm.side() == Side::Left {
        let right = melarm_core::external_torques(
            &arm.with_side(Side::Right),
            q,
            &melarm_core::mirror_vector(f),
        );
        check!(
            t,
            matches!(&right, Ok(o) if o.same(tau)),
            "left torques are not the right ones of the mirrored force for {input:?}"
        );
    }
}

fn judge_estimate(
    t: &mut Tally,
    arm: &Arm,
    q: &Joints,
    measured: &Joints,
    applied: Option<&Vec3>,
    r: &Result<ForceEstimate, Error>,
) {
    let input = (arm, q, measured);
    let cond = melarm_core::jacobian_condition(arm, q).unwrap_or(f64::NAN);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q"))
        .when(!finite_j(measured), non_finite("measured torques"));
    let rank = if cond.is_nan() || cond > 1e13 {
        S::Yes
    } else if cond < 1e11 {
        S::No
    } else {
        S::Maybe
    };
    e.step(rank, RANK_DEFICIENT);
    let huge = measured.amax() >= 1e200 || arm.masses().iter().any(|&m| m > 1e6);
    e.step(
        if huge { S::Maybe } else { S::No },
        invalid("measured torques"),
    )
    .end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(est) = r else { return };
    check!(
        t,
        finite_v(&est.force)
            && est.condition.is_finite()
            && est.condition >= 1.0 - 1e-9
            && est.condition <= MAX_FORCE_CONDITION
            && est.residual.is_finite()
            && est.residual >= 0.0,
        "bad estimate {est:?} for {input:?}"
    );
    check!(
        t,
        close(est.condition, cond, 1e-6 * cond.max(1.0), 0.0),
        "estimate's condition {} differs from jacobian_condition {cond} for {input:?}",
        est.condition
    );
    if let Some(f) = applied
        && est.condition <= 1e4
    {
        let g = melarm_core::gravity_torques(arm, q).unwrap_or_default();
        let scale = f.amax() + g.amax() / total_length(arm);
        let bound = 1e-13 * est.condition * est.condition * scale + 1e-300;
        let err = (est.force - f).amax();
        t.worst("recovered force", err / bound);
        check!(
            t,
            err <= bound,
            "estimate {:?} misses the applied force {f:?} by {err:e} (condition {}) for {input:?}",
            est.force,
            est.condition
        );
    }
}

/// An IK call's inputs.
#[derive(Debug, Clone, Copy)]
struct IkIn {
    arm: Arm,
    target: Target,
    position: Vec3,
    rotation: Mat3,
    swivel: Swivel,
    /// The posture whose FK gave the target, if it did (unperturbed).
    source: Option<Joints>,
}

impl IkIn {
    fn wrist(&self) -> Vec3 {
        match self.target {
            Target::Hand => self.position + self.rotation.column(2) * self.arm.lengths()[2],
            Target::Wrist => self.position,
        }
    }
}

fn swivel_angle_steps(e: &mut Expect, swivel: &Swivel) {
    if let Swivel::Angle(phi) = *swivel {
        e.when(!phi.is_finite(), non_finite("swivel"))
            .when(phi.abs() > MAX_SWIVEL, invalid("swivel"));
    }
}

fn bad_weight(w: &f64) -> bool {
    !(w.is_finite() && *w >= 0.0)
}

fn swivel_parameter_steps(e: &mut Expect, swivel: &Swivel) {
    match swivel {
        Swivel::LowestFeasible { margin } => {
            e.when(!(margin.is_finite() && *margin >= 0.0), invalid("margin"));
        }
        Swivel::Nearest { seed, weights } => {
            e.when(!finite_j(seed), non_finite("seed"))
                .when(weights.iter().any(bad_weight), invalid("weights"));
        }
        _ => {}
    }
}

/// The limits an IK call with this swivel checks (shrunk by a margin).
fn checked_limits(arm: &Arm, swivel: &Swivel) -> Option<JointLimits> {
    let lim = arm.limits()?;
    Some(match swivel {
        Swivel::LowestFeasible { margin } => shrink(lim, *margin),
        _ => *lim,
    })
}

fn tail(arm: &Arm) -> &'static [Key] {
    if arm.limits().is_some() {
        &[OK, JOINT_LIMIT]
    } else {
        &[OK]
    }
}

/// Field checks of an IK error: the reach, the limits, the offending value.
fn check_ik_error(
    t: &mut Tally,
    e: &Error,
    arm: &Arm,
    wrist: &Vec3,
    swivel: &Swivel,
    n: usize,
    input: &dyn Debug,
) {
    match *e {
        Error::Unreachable { distance, min, max } => {
            let (a, b) = arm.wrist_reach();
            let d = norm(wrist);
            check!(
                t,
                min.same(&a) && max.same(&b) && (close(distance, d, 1e-12, 1e-150)),
                "Unreachable fields {e:?} (true distance {d:e}) for {input:?}"
            );
        }
        Error::JointLimit {
            joint, min, max, ..
        } => {
            let lim = checked_limits(arm, swivel);
            let j = joint as usize;
            let good = matches!(lim, Some(l) if (1..=n).contains(&j)
                && min.same(&l.lower[j - 1]) && max.same(&l.upper[j - 1]));
            check!(t, good, "JointLimit fields {e:?} for {input:?}");
        }
        Error::InvalidParameter { name, value, .. } => {
            let want = match (name, swivel) {
                ("swivel", Swivel::Angle(phi)) => Some(*phi),
                ("margin", Swivel::LowestFeasible { margin }) => Some(*margin),
                ("weights", Swivel::Nearest { weights, .. }) => {
                    weights.iter().copied().find(bad_weight)
                }
                _ => None,
            };
            check!(
                t,
                want.is_some_and(|w| w.same(&value)),
                "InvalidParameter value {e:?} for {input:?}"
            );
        }
        _ => {}
    }
}

/// `ik`: expectation, error fields and the FK identity of a solution.
fn judge_ik(t: &mut Tally, inp: &IkIn, r: &Result<IkSolution, Error>) {
    let arm = &inp.arm;
    let wrist = inp.wrist();
    let mut e = Expect::new();
    e.when(!finite_v(&inp.position), non_finite("position"));
    rotation_steps(&mut e, &inp.rotation);
    e.when(!finite_v(&wrist), non_finite("wrist"));
    swivel_angle_steps(&mut e, &inp.swivel);
    reach_steps(&mut e, arm, &wrist);
    swivel_parameter_steps(&mut e, &inp.swivel);
    e.end(tail(arm));
    let ok = outcome(t, r, &e, inp);
    match r {
        Err(err) => check_ik_error(t, err, arm, &wrist, &inp.swivel, 7, inp),
        Ok(sol) if ok => check_ik_solution(t, inp, sol),
        Ok(_) => {}
    }
}

fn check_ik_solution(t: &mut Tally, inp: &IkIn, sol: &IkSolution) {
    let arm = &inp.arm;
    let good =
        finite_j(&sol.q) && finite_v(&sol.elbow) && finite_v(&sol.wrist) && sol.swivel.is_finite();
    check!(t, good, "non-finite solution {sol:?} for {inp:?}");
    let Ok(pose) = melarm_core::fk(arm, &sol.q) else {
        t.fail(format!("fk fails on the solution {sol:?} of {inp:?}"));
        return;
    };
    let tp = tol_pos(arm);
    let want = inp.wrist();
    let ew = norm(&(pose.wrist - want))
        .max(norm(&(pose.elbow - sol.elbow)))
        .max(norm(&(sol.wrist - want)));
    t.worst("wrist", ew / tp);
    check!(
        t,
        ew <= tp,
        "FK of the solution misses the wrist by {ew:e} for {inp:?}: {sol:?}"
    );
    let rerr = (pose.hand_rotation - inp.rotation).amax();
    let rtol = ROT_TOL + 10.0 * deviation(&inp.rotation);
    t.worst("rotation", rerr / rtol);
    check!(
        t,
        rerr <= rtol,
        "FK rotation off by {rerr:e} for {inp:?}: {sol:?}"
    );
    if inp.target == Target::Hand {
        let l3 = arm.lengths()[2];
        let eh = norm(&(pose.hand - inp.position));
        let bound = tp + 2.0 * l3 * rerr;
        t.worst("hand", eh / bound);
        check!(t, eh <= bound, "FK misses the hand by {eh:e} for {inp:?}");
    }
    if let Some(lim) = checked_limits(arm, &inp.swivel) {
        check!(
            t,
            melarm_core::within_limits(arm, &sol.q) && within(&lim, sol.q.as_slice(), 0.0),
            "solution {:?} outside the limits for {inp:?}",
            sol.q
        );
    }
    match inp.swivel {
        Swivel::Lowest => check!(
            t,
            sol.swivel == 0.0,
            "lowest elbow at swivel {}",
            sol.swivel
        ),
        Swivel::Angle(phi) => check!(
            t,
            sol.swivel.same(&phi),
            "swivel {} returned for Angle({phi})",
            sol.swivel
        ),
        _ => check!(
            t,
            sol.swivel.abs() <= PI,
            "swivel {} outside [-pi, pi] for {inp:?}",
            sol.swivel
        ),
    }
}

/// `ik_wrist`'s inputs.
#[derive(Debug, Clone, Copy)]
struct WristIn {
    arm: Arm,
    wrist: Vec3,
    swivel: Swivel,
}

fn judge_ik_wrist(t: &mut Tally, inp: &WristIn, r: &Result<WristSolution, Error>) {
    let arm = &inp.arm;
    let mut e = Expect::new();
    e.when(!finite_v(&inp.wrist), non_finite("wrist"));
    swivel_angle_steps(&mut e, &inp.swivel);
    reach_steps(&mut e, arm, &inp.wrist);
    swivel_parameter_steps(&mut e, &inp.swivel);
    e.end(tail(arm));
    let ok = outcome(t, r, &e, inp);
    let sol = match r {
        Err(err) => {
            check_ik_error(t, err, arm, &inp.wrist, &inp.swivel, 4, inp);
            return;
        }
        Ok(sol) if ok => sol,
        Ok(_) => return,
    };
    let a = sol.angles;
    check!(
        t,
        a.iter().all(|v| v.is_finite()) && finite_v(&sol.elbow) && sol.swivel.is_finite(),
        "non-finite solution {sol:?} for {inp:?}"
    );
    let q = Joints::from([a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0]);
    let Ok(pose) = melarm_core::fk(arm, &q) else {
        t.fail(format!("fk fails on {sol:?} for {inp:?}"));
        return;
    };
    let tp = tol_pos(arm);
    let ew = norm(&(pose.wrist - inp.wrist)).max(norm(&(pose.elbow - sol.elbow)));
    t.worst("wrist", ew / tp);
    check!(
        t,
        ew <= tp,
        "FK misses the wrist by {ew:e} for {inp:?}: {sol:?}"
    );
    if let Some(lim) = checked_limits(arm, &inp.swivel) {
        check!(
            t,
            within(&lim, a.as_slice(), 0.0),
            "angles {a:?} outside the limits for {inp:?}"
        );
    }
    match inp.swivel {
        Swivel::Lowest => check!(t, sol.swivel == 0.0, "lowest at {}", sol.swivel),
        Swivel::Angle(phi) => check!(t, sol.swivel.same(&phi), "swivel {}", sol.swivel),
        _ => check!(t, sol.swivel.abs() <= PI, "swivel {}", sol.swivel),
    }
}

// ================================================================ sections
//
// One #[test] per public function (or family); each draws `count()`
// inputs (or the stated fraction) from its own seed.

#[test]
fn adv_arm_new() {
    let mut t = Tally::new("Arm::new (+ accessors)");
    let mut g = G::new(1);
    for _ in 0..count() {
        let p = arm_params(&mut g);
        let q = g.finite_joints(&Arm::melarm(Side::Right));
        let f = g.force();
        t.run(&p, |t| {
            let r = Arm::new(p);
            let want = first_bad_parameter(&p);
            let mut e = Expect::new();
            if let Some((name, _)) = want {
                e.when(true, invalid(name));
            }
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &p);
            match (&r, want) {
                (Err(Error::InvalidParameter { value, .. }), Some((_, v))) => {
                    check!(
                        t,
                        value.same(&v),
                        "reported {value:e}, offending {v:e}: {p:?}"
                    );
                }
                (Ok(arm), _) if ok => check_valid_arm(t, arm, &p, &q, &f),
                _ => {}
            }
        });
    }
    // The constructors without validation.
    t.run("constructors", |t| {
        for side in [Side::Right, Side::Left] {
            let a = Arm::melarm(side);
            let p = ArmParams::melarm(side);
            check!(t, a.params() == &p, "melarm params");
            check!(t, Arm::new(p) == Ok(a), "Arm::new(melarm) differs");
            check!(t, a.with_side(side) == a, "with_side");
            check!(t, a.without_limits().limits().is_none(), "without_limits");
            t.count(OK);
        }
        check!(t, Arm::default() == Arm::melarm(Side::Right), "default");
        check!(
            t,
            ArmParams::default() == ArmParams::melarm(Side::Right),
            "default"
        );
    });
    t.finish();
}

/// Table 1 or random valid parameters with hostile values in a few fields.
fn arm_params(g: &mut G) -> ArmParams {
    let mut p = ArmParams::melarm(if g.chance(0.5) {
        Side::Right
    } else {
        Side::Left
    });
    if g.chance(0.5) {
        p.lengths = [0.0; 3].map(|_| g.pow10(-3.0, 6.0));
        p.masses = [0.0; 3].map(|_| g.pow10(-3.0, 9.0));
        p.com_ratios = [0.0; 3].map(|_| g.rng.unit());
        p.gravity = g.rng.range(0.0, MAX_GRAVITY);
        p.rates = [0.0; 7].map(|_| g.pow10(-3.0, 3.0));
    }
    if g.chance(0.2) {
        p.limits = None;
    }
    let hostile = |g: &mut G, bound: f64| -> f64 {
        match g.below(6) {
            0 => g.scalar(),
            1 => bound,
            2 => bound.next_up(),
            3 => [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1.0f64.next_up()][g.below(6)],
            4 => -g.pow10(-5.0, 3.0),
            _ => g.pow10(-320.0, 10.0),
        }
    };
    for _ in 0..g.below(4) {
        match g.below(7) {
            0 => p.lengths[g.below(3)] = hostile(g, MAX_LENGTH),
            1 => p.masses[g.below(3)] = hostile(g, MAX_MASS),
            2 => p.com_ratios[g.below(3)] = hostile(g, 1.0),
            3 => p.rates[g.below(7)] = hostile(g, 1.0),
            4 => p.gravity = hostile(g, MAX_GRAVITY),
            _ => {
                let mut lim = p.limits.unwrap_or(JointLimits::MELARM);
                let j = g.below(7);
                match g.below(4) {
                    0 => lim.lower[j] = g.scalar(),
                    1 => lim.upper[j] = g.scalar(),
                    2 => lim.lower[j] = lim.upper[j],
                    _ => lim.lower[j] = lim.upper[j].next_up(),
                }
                p.limits = Some(lim);
            }
        }
    }
    p
}

/// The first parameter `Arm::new` must refuse, in its documented order.
fn first_bad_parameter(p: &ArmParams) -> Option<(&'static str, f64)> {
    const L: [&str; 3] = ["lengths[0]", "lengths[1]", "lengths[2]"];
    const M: [&str; 3] = ["masses[0]", "masses[1]", "masses[2]"];
    const C: [&str; 3] = ["com_ratios[0]", "com_ratios[1]", "com_ratios[2]"];
    const R: [&str; 7] = [
        "rates[0]", "rates[1]", "rates[2]", "rates[3]", "rates[4]", "rates[5]", "rates[6]",
    ];
    const LO: [&str; 7] = [
        "limits.lower[0]",
        "limits.lower[1]",
        "limits.lower[2]",
        "limits.lower[3]",
        "limits.lower[4]",
        "limits.lower[5]",
        "limits.lower[6]",
    ];
    const UP: [&str; 7] = [
        "limits.upper[0]",
        "limits.upper[1]",
        "limits.upper[2]",
        "limits.upper[3]",
        "limits.upper[4]",
        "limits.upper[5]",
        "limits.upper[6]",
    ];
    for (k, &v) in p.lengths.iter().enumerate() {
        if !(v.is_finite() && v > 0.0 && v <= MAX_LENGTH) {
            return Some((L[k], v));
        }
    }
    for (k, &v) in p.masses.iter().enumerate() {
        if !(v.is_finite() && (0.0..=MAX_MASS).contains(&v)) {
            return Some((M[k], v));
        }
    }
    for (k, &v) in p.com_ratios.iter().enumerate() {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return Some((C[k], v));
        }
    }
    for (k, &v) in p.rates.iter().enumerate() {
        if !(v.is_finite() && v > 0.0) {
            return Some((R[k], v));
        }
    }
    if !(p.gravity.is_finite() && p.gravity >= 0.0 && p.gravity <= MAX_GRAVITY) {
        return Some(("gravity", p.gravity));
    }
    if let Some(l) = &p.limits {
        for j in 0..7 {
            if !l.lower[j].is_finite() {
                return Some((LO[j], l.lower[j]));
            }
            if !l.upper[j].is_finite() {
                return Some((UP[j], l.upper[j]));
            }
            if l.lower[j] > l.upper[j] {
                return Some((LO[j], l.lower[j]));
            }
        }
    }
    None
}

/// A valid arm keeps its parameters, and (as `ArmParams` promises) its
/// points, gravity torques, energy and Jacobian are finite at every finite
/// posture.
fn check_valid_arm(t: &mut Tally, arm: &Arm, p: &ArmParams, q: &Joints, f: &Vec3) {
    check!(t, arm.params() == p, "params changed: {p:?}");
    let [l1, l2, _] = p.lengths;
    let good = arm.side() == p.side
        && arm.lengths() == p.lengths
        && arm.masses() == p.masses
        && arm.com_ratios() == p.com_ratios
        && arm.limits() == p.limits.as_ref()
        && arm.rates() == p.rates
        && arm.gravity() == p.gravity
        && arm.wrist_reach() == ((l1 - l2).abs(), l1 + l2)
        && arm.with_side(Side::Left).side() == Side::Left
        && arm.without_limits().limits().is_none()
        && arm.without_limits().lengths() == p.lengths;
    check!(t, good, "accessors disagree with {p:?}");
    let pose = melarm_core::fk(arm, q);
    let fin =
        matches!(&pose, Ok(p) if finite_v(&p.hand) && finite_v(&p.wrist) && finite_v(&p.elbow));
    let g = melarm_core::gravity_torques(arm, q);
    let u = melarm_core::potential_energy(arm, q);
    let j = melarm_core::jacobian(arm, q);
    let fin = fin
        && matches!(&g, Ok(g) if finite_j(g))
        && matches!(u, Ok(u) if u.is_finite())
        && matches!(&j, Ok(j) if j.iter().all(|v| v.is_finite()));
    check!(
        t,
        fin,
        "non-finite statics {pose:?} {g:?} {u:?} for {p:?} at {q:?}"
    );
    if finite_v(f) && !force_may_overflow(arm, f) {
        let ext = melarm_core::external_torques(arm, q, f);
        check!(
            t,
            matches!(&ext, Ok(x) if finite_j(x)),
            "external torques {ext:?} for {p:?} {q:?} {f:?}"
        );
    }
}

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

#[test]
fn adv_limits() {
    let mut t = Tally::new("within_limits, check_limits");
    let mut g = G::new(3);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::check_limits(&arm, &q);
            let w = melarm_core::within_limits(&arm, &q);
            let bad = arm
                .limits()
                .and_then(|l| (0..7).find(|&j| !(l.lower[j] <= q[j] && q[j] <= l.upper[j])));
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q"))
                .when(bad.is_some(), JOINT_LIMIT)
                .end(&[OK]);
            outcome(t, &r, &e, &(arm, q));
            check!(
                t,
                w == r.is_ok(),
                "within_limits {w} but check_limits {r:?}"
            );
            if let (
                Err(Error::JointLimit {
                    joint,
                    value,
                    min,
                    max,
                }),
                Some(j),
                Some(l),
            ) = (r, bad, arm.limits())
            {
                check!(
                    t,
                    joint as usize == j + 1
                        && value.same(&q[j])
                        && min.same(&l.lower[j])
                        && max.same(&l.upper[j]),
                    "check_limits {r:?} but joint {} is the first outside for {q:?}",
                    j + 1
                );
            }
        });
    }
    t.finish();
}

#[test]
fn adv_fk() {
    let mut t = Tally::new("fk (+ Pose::mirrored)");
    let mut g = G::new(4);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            judge_fk(t, &arm, &q, &melarm_core::fk(&arm, &q))
        });
    }
    t.finish();
}

#[test]
fn adv_joint_axes() {
    let mut t = Tally::new("joint_axes");
    let mut g = G::new(5);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::joint_axes(&arm, &q);
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q")).end(&[OK]);
            if !outcome(t, &r, &e, &(arm, q)) {
                return;
            }
            let Ok(ax) = r else { return };
            let (Ok(pose), Ok(jac)) = (melarm_core::fk(&arm, &q), melarm_core::jacobian(&arm, &q))
            else {
                t.fail(format!(
                    "fk or jacobian fails where joint_axes works: {q:?}"
                ));
                return;
            };
            let tp = tol_pos(&arm);
            let unit = ax
                .axes
                .iter()
                .map(|a| (a.norm() - 1.0).abs())
                .fold(0.0, f64::max);
            check!(t, unit <= 1e-13, "axes not unit ({unit:e}) for {q:?}");
            let want = [
                Vec3::zeros(),
                Vec3::zeros(),
                Vec3::zeros(),
                pose.elbow,
                pose.wrist,
                pose.wrist,
                pose.wrist,
            ];
            let pts = (0..7)
                .map(|i| norm(&(ax.points[i] - want[i])))
                .fold(0.0, f64::max);
            check!(t, pts <= tp, "axis points off by {pts:e} for {q:?}");
            // Column i of the Jacobian is j_i x (P_h - p_i).
            let mut worst = 0.0f64;
            for i in 0..7 {
                let c = ax.axes[i].cross(&(pose.hand - ax.points[i]));
                worst = worst.max((c - jac.column(i)).amax());
            }
            let bound = 1e-12 * total_length(&arm);
            t.worst("J columns", worst / bound);
            check!(
                t,
                worst <= bound,
                "Jacobian columns off by {worst:e} for {arm:?} {q:?}"
            );
        });
    }
    t.finish();
}

#[test]
fn adv_gravity_torques() {
    let mut t = Tally::new("gravity_torques");
    let mut g = G::new(6);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::gravity_torques(&arm, &q);
            judge_gravity(t, &arm, &q, &r);
            if let Ok(tau) = &r {
                // The mirror keeps heights: both sides give the same torques.
                let other = melarm_core::gravity_torques(&arm.with_side(Side::Left), &q);
                check!(
                    t,
                    matches!(&other, Ok(o) if o.same(tau)),
                    "left != right for {q:?}"
                );
                if q.amax() < 10.0 {
                    gravity_is_gradient(t, &arm, &q, tau);
                }
            }
        });
    }
    t.finish();
}

#[test]
fn adv_potential_energy() {
    let mut t = Tally::new("potential_energy");
    let mut g = G::new(7);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::potential_energy(&arm, &q);
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q")).end(&[OK]);
            if !outcome(t, &r, &e, &(arm, q)) {
                return;
            }
            let Ok(u) = r else { return };
            let Ok(p) = melarm_core::fk(&arm, &q) else {
                t.fail(format!("fk fails where potential_energy works: {q:?}"));
                return;
            };
            let [m1, m2, m3] = arm.masses();
            let [k1, k2, k3] = arm.com_ratios();
            let z = [
                p.elbow.z * k1,
                p.elbow.z + (p.wrist.z - p.elbow.z) * k2,
                p.wrist.z + (p.hand.z - p.wrist.z) * k3,
            ];
            let want = arm.gravity() * (m1 * z[0] + m2 * z[1] + m3 * z[2]);
            let scale = arm.gravity() * (m1 + m2 + m3) * total_length(&arm);
            check!(
                t,
                u.is_finite() && (u - want).abs() <= 1e-12 * scale + 1e-300,
                "potential energy {u} but sum m g z = {want} for {arm:?} {q:?}"
            );
        });
    }
    t.finish();
}

#[test]
fn adv_jacobian() {
    let mut t = Tally::new("jacobian");
    let mut g = G::new(8);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::jacobian(&arm, &q);
            judge_jacobian(t, &arm, &q, &r);
            let Ok(j) = &r else { return };
            // Left: the right arm's Jacobian with its x row negated.
            let mut right = match melarm_core::jacobian(&arm.with_side(Side::Right), &q) {
                Ok(j) => j,
                Err(e) => {
                    t.fail(format!("right jacobian {e:?} for {q:?}"));
                    return;
                }
            };
            if arm.side() == Side::Left {
                right.row_mut(0).neg_mut();
            }
            check!(t, right.same(j), "left Jacobian is not M J_right for {q:?}");
            if q.amax() < 10.0 {
                jacobian_is_derivative(t, &arm, &q, j);
            }
        });
    }
    t.finish();
}

#[test]
fn adv_jacobian_condition() {
    let mut t = Tally::new("jacobian_condition");
    let mut g = G::new(9);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::jacobian_condition(&arm, &q);
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q")).end(&[OK]);
            if !outcome(t, &r, &e, &(arm, q)) {
                return;
            }
            let Ok(c) = r else { return };
            check!(
                t,
                !c.is_nan() && c >= 1.0 - 1e-9,
                "condition {c} for {arm:?} {q:?}"
            );
            // Against the singular values (nalgebra's SVD of J^T).
            let Ok(j) = melarm_core::jacobian(&arm, &q) else {
                return;
            };
            let sv = j.transpose().svd(false, false).singular_values;
            let want = sv.max() / sv.min();
            if want < 1e6 {
                // The eigenvalues of J J^T in closed form: relative error
                // about eps cond^2, and up to sqrt(eps) where two of them
                // (nearly) coincide.
                let rel = 5e-14 * want * want + 1e-8;
                t.worst("vs SVD", (c - want).abs() / want / rel);
                check!(
                    t,
                    close(c, want, rel, 0.0),
                    "condition {c} but the SVD gives {want} for {arm:?} {q:?}"
                );
            }
        });
    }
    t.finish();
}

#[test]
fn adv_external_torques() {
    let mut t = Tally::new("external_torques");
    let mut g = G::new(10);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        let f = g.force();
        t.run(&(arm, q, f), |t| {
            judge_external(
                t,
                &arm,
                &q,
                &f,
                &melarm_core::external_torques(&arm, &q, &f),
            );
        });
    }
    t.finish();
}

/// A posture, measured torques, and the force that made them (when they
/// are gravity plus `J^T f`).
fn estimate_input(g: &mut G, arm: &Arm) -> (Joints, Joints, Option<Vec3>) {
    let q = g.joints(arm);
    if g.chance(0.6) {
        let f = Vec3::from_fn(|_, _| g.rng.range(-200.0, 200.0));
        if let (Ok(gr), Ok(ex)) = (
            melarm_core::gravity_torques(arm, &q),
            melarm_core::external_torques(arm, &q, &f),
        ) {
            return (q, gr + ex, Some(f));
        }
    }
    (q, g.torques(), None)
}

#[test]
fn adv_estimate_force() {
    let mut t = Tally::new("estimate_force");
    let mut g = G::new(11);
    for _ in 0..count() {
        let arm = g.arm();
        let (q, m, f) = estimate_input(&mut g, &arm);
        t.run(&(arm, q, m), |t| {
            let r = melarm_core::estimate_force(&arm, &q, &m);
            judge_estimate(t, &arm, &q, &m, f.as_ref(), &r);
        });
    }
    t.finish();
}

#[test]
fn adv_elbow_circle() {
    let mut t = Tally::new("elbow_circle (+ ElbowCircle::point)");
    let mut g = G::new(12);
    for _ in 0..count() {
        let arm = g.arm();
        let w = g.wrist_point(&arm);
        let phi = g.angle();
        t.run(&(arm, w, phi), |t| {
            let r = melarm_core::elbow_circle(&arm, &w);
            let mut e = Expect::new();
            e.when(!finite_v(&w), non_finite("wrist"));
            reach_steps(&mut e, &arm, &w);
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &(arm, w));
            match &r {
                Err(err) => check_ik_error(t, err, &arm, &w, &Swivel::Lowest, 4, &(arm, w)),
                Ok(c) if ok => check_circle(t, &arm, &w, c, phi),
                Ok(_) => {}
            }
        });
    }
    t.finish();
}

fn check_circle(t: &mut Tally, arm: &Arm, w: &Vec3, c: &ElbowCircle, phi: f64) {
    let input = (arm, w);
    let frame = [c.axis, c.lowest, c.binormal];
    let good = finite_v(&c.center)
        && c.radius.is_finite()
        && c.radius >= 0.0
        && frame.iter().all(finite_v);
    check!(t, good, "non-finite circle {c:?} for {input:?}");
    // The left arm's circle is the right one's mirror: a left-handed frame.
    let hand = if arm.side() == Side::Left { -1.0 } else { 1.0 };
    let m = Mat3::from_columns(&[c.axis, c.lowest, c.binormal * hand]);
    let dev = deviation(&m);
    // 1e-12: a wrist that close to the shoulder vertical takes the forward
    // plane (the documented convention), whose lowest direction is then
    // off the perpendicular by up to twice that.
    check!(
        t,
        dev <= 1e-11,
        "circle frame off by {dev:e} for {input:?}: {c:?}"
    );
    check!(
        t,
        c.lowest.z <= 0.0,
        "lowest points up: {c:?} for {input:?}"
    );
    let [l1, l2, _] = arm.lengths();
    let tp = tol_pos(arm);
    let ang = if phi.is_finite() && phi.abs() < 1e3 {
        phi
    } else {
        1.0
    };
    let mut worst = 0.0f64;
    for a in [0.0, ang, -ang, FRAC_PI_2] {
        let e = c.point(a);
        worst = worst
            .max((norm(&e) - l1).abs())
            .max((norm(&(w - e)) - l2).abs());
        check!(
            t,
            c.point(0.0).z <= e.z + tp,
            "point(0) is not the lowest for {input:?}"
        );
    }
    t.worst("elbow on circle", worst / tp);
    check!(
        t,
        worst <= tp,
        "circle points off the links by {worst:e} for {input:?}"
    );
    let _ = c.point(phi); // any angle, hostile ones included: no panic
    if arm.limits().is_none() {
        let low = melarm_core::lowest_elbow(arm, w);
        let d = low.map(|s| norm(&(s.elbow - c.point(0.0))));
        check!(
            t,
            matches!(d, Ok(d) if d <= tp),
            "lowest_elbow {d:?} away from point(0) for {input:?}"
        );
    }
}

#[test]
fn adv_hand_angles() {
    use melarm_core::{mirror_rotation, rot_x, rot_y, rot_z};
    let mut t = Tally::new("hand_angles");
    let mut g = G::new(13);
    for _ in 0..count() {
        let arm = g.arm();
        let (cw, k) = if g.chance(0.4) {
            let q = g.finite_joints(&arm);
            let p = melarm_core::fk(&arm, &q).expect("finite posture");
            let k = if g.chance(0.2) {
                p.hand_rotation + g.perturbation(-16.0, -6.0)
            } else {
                p.hand_rotation
            };
            (p.wrist_rotation, k)
        } else {
            (g.rotation(), g.rotation())
        };
        t.run(&(arm, cw, k), |t| {
            let r = melarm_core::hand_angles(&arm, &cw, &k);
            let mut e = Expect::new();
            rotation_steps(&mut e, &cw);
            rotation_steps(&mut e, &k);
            e.end(&[OK]);
            if !outcome(t, &r, &e, &(arm, cw, k)) {
                return;
            }
            let Ok(a) = r else { return };
            check!(
                t,
                a.iter().all(|v| v.is_finite() && v.abs() <= PI),
                "angles {a:?} for {cw:?} {k:?}"
            );
            let turn = rot_z(a[0]) * rot_y(a[1]) * rot_x(a[2]);
            let err = match arm.side() {
                Side::Right => (cw * turn - k).amax(),
                Side::Left => (mirror_rotation(&cw) * turn - mirror_rotation(&k)).amax(),
            };
            let tol = ROT_TOL + 10.0 * (deviation(&cw) + deviation(&k));
            t.worst("C_w A vs K", err / tol);
            check!(
                t,
                err <= tol,
                "C_w Cz Cy Cx misses K by {err:e} for {arm:?} {cw:?} {k:?}"
            );
        });
    }
    t.finish();
}

#[test]
fn adv_ik_wrist_and_lowest_elbow() {
    let mut t = Tally::new("ik_wrist, lowest_elbow");
    let mut g = G::new(14);
    let n = scaled(2);
    t.note = " (count/2)".to_string();
    for _ in 0..n {
        let arm = g.arm();
        let wrist = g.wrist_point(&arm);
        let swivel = g.any_swivel(&arm);
        let inp = WristIn { arm, wrist, swivel };
        t.run(&inp, |t| {
            let r = melarm_core::ik_wrist(&arm, &wrist, swivel);
            judge_ik_wrist(t, &inp, &r);
            if swivel == Swivel::Lowest {
                let l = melarm_core::lowest_elbow(&arm, &wrist);
                check!(
                    t,
                    l.same(&r),
                    "lowest_elbow {l:?} != ik_wrist(Lowest) {r:?}"
                );
            }
        });
    }
    t.finish();
}

#[test]
fn adv_ik_lowest_and_angle() {
    let mut t = Tally::new("ik (Lowest, Angle)");
    let mut g = G::new(15);
    for _ in 0..count() {
        let inp = g.ik_input(|g, _, _| g.lowest_or_angle());
        t.run(&inp, |t| {
            let r = melarm_core::ik(
                &inp.arm,
                inp.target,
                &inp.position,
                &inp.rotation,
                inp.swivel,
            );
            judge_ik(t, &inp, &r);
        });
    }
    t.finish();
}

/// Arcs shorter than this (radians) are slivers: at a tangency of two
/// limits, or next to a singular posture (the wrist gimbal, the upper arm
/// sideways, a nearly straight elbow) where a joint angle is known only to
/// about 1e-16 over the distance from the singularity, an arc that narrow
/// is within the swivel map's rounding, and the solver (whose conventions
/// take over within 1e-12 of a singularity) may find no solution on it.
const SLIVER: f64 = 1e-6;

/// Whether the set has an arc that is more than a sliver.
fn has_arc(set: &SwivelSet) -> bool {
    set.arcs().iter().any(|a| a.len() > SLIVER)
}

/// The nearest proper rotation to `k` (its polar factor, by SVD).
fn nearest_rotation(k: &Mat3) -> Mat3 {
    let svd = k.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v)) => u * v,
        _ => *k,
    }
}

/// Checks an agreement between the feasible swivel set and the solver:
/// `problem(k)` describes the disagreement, if any, for hand rotation `k`.
/// With a rotation off orthonormal (the library accepts up to 1e-6) the
/// swivel map, which uses `K` as given, and the solver, which normalises
/// it, describe slightly different rotations, and next to the wrist gimbal
/// a difference of 1e-8 moves t5 and t7 by 1e-2: a disagreement that goes
/// away for the nearest exact rotation is counted, not failed.
///
/// Also counted, not failed: any disagreement when a sine joint (t2, t6)
/// has a limit within 1e-6 rad inside +/-90 degrees (`lim`, shrunk by the
/// margin), which the map, working with the sine, resolves only to about
/// `sqrt(2 eps)` = 1.5e-8 rad: the sine is flat there.
fn consistent(
    t: &mut Tally,
    k: Option<&Mat3>,
    lim: Option<&JointLimits>,
    problem: impl Fn(Option<&Mat3>) -> Option<String>,
) {
    let Some(p) = problem(k) else {
        return;
    };
    let flat = lim.is_some_and(|l| {
        [1, 5].iter().any(|&j| {
            [l.lower[j], l.upper[j]].iter().any(|v| {
                let d = FRAC_PI_2 - v.abs();
                d > 0.0 && d < 1e-6
            })
        })
    });
    match k.filter(|k| deviation(k) > 1e-13).map(nearest_rotation) {
        Some(exact) if problem(Some(&exact)).is_none() => {
            let key = ("(set vs solver, rotation off orthonormal)", "");
            *t.outcomes.entry(key).or_insert(0) += 1;
        }
        _ if flat => {
            let key = ("(set vs solver, sine limit next to 90 deg)", "");
            *t.outcomes.entry(key).or_insert(0) += 1;
        }
        _ => t.fail(p),
    }
}

/// Whether the solver itself accepts swivel `phi`: a branch within `lim`
/// (the solver's snap included).
fn solver_accepts(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    lim: &JointLimits,
    phi: f64,
) -> bool {
    branches_at(arm, target, position, rotation, phi)
        .is_some_and(|q| q.iter().any(|q| within(lim, q, LIMIT_SNAP)))
}

/// What is wrong, if anything, with a lowest feasible swivel result `r`
/// against the feasible set of the same target: an answer off the set
/// (unless the set is degenerate there: slivers, or isolated points as a
/// locked joint gives), a strictly nearer swivel the solver accepts, or a
/// `JointLimit` while the set has arcs.
fn lowest_feasible_problem(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    margin: f64,
    r: &Result<f64, Error>,
) -> Option<String> {
    let lim = shrink(arm.limits()?, margin);
    let fs = melarm_core::feasible_swivels(arm, target, position, rotation, margin).ok()?;
    match r {
        Ok(phi) => {
            let near_arc = fs
                .union
                .arcs()
                .iter()
                .any(|a| a.len() > SLIVER && arc_distance(a, *phi) <= 1e-5);
            let d = distance_to_set(&fs.union, *phi);
            if d > 1e-5 && near_arc {
                return Some(format!(
                    "lowest feasible swivel {phi} is {d:e} off the set {:?}",
                    fs.union.arcs()
                ));
            }
            for a in fs.union.arcs().iter().filter(|a| a.len() > SLIVER) {
                let p = if a.contains(0.0) {
                    0.0
                } else if a.start > 0.0 {
                    a.start
                } else {
                    a.end
                };
                if p.abs() < phi.abs() - 1e-9
                    && solver_accepts(arm, target, position, rotation, &lim, p)
                {
                    return Some(format!(
                        "lowest feasible swivel {phi}, but the solver accepts {p} on {a:?}"
                    ));
                }
            }
            None
        }
        Err(Error::JointLimit { .. }) if has_arc(&fs.union) => Some(format!(
            "JointLimit though the feasible set is {:?}",
            fs.union.arcs()
        )),
        Err(_) => None,
    }
}

/// Distance from `phi` to the arc `a`.
fn arc_distance(a: &melarm_core::Arc, phi: f64) -> f64 {
    (a.start - phi).max(phi - a.end).max(0.0)
}

/// Distance from `phi` to the nearest arc of `set`.
fn distance_to_set(set: &SwivelSet, phi: f64) -> f64 {
    set.arcs()
        .iter()
        .map(|a| arc_distance(a, phi))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn adv_ik_lowest_feasible() {
    let mut t = Tally::new("ik (LowestFeasible)");
    let mut g = G::new(16);
    let n = scaled(4);
    t.note = " (count/4)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|g, _, _| Swivel::LowestFeasible { margin: g.margin() });
        t.run(&inp, |t| {
            let r = melarm_core::ik(
                &inp.arm,
                inp.target,
                &inp.position,
                &inp.rotation,
                inp.swivel,
            );
            judge_ik(t, &inp, &r);
            let Swivel::LowestFeasible { margin } = inp.swivel else {
                return;
            };
            if inp.arm.limits().is_none() {
                if let Ok(sol) = &r {
                    check!(t, sol.swivel == 0.0, "no limits but swivel {}", sol.swivel);
                }
                return;
            }
            let (arm, target, p) = (&inp.arm, inp.target, &inp.position);
            let lim = checked_limits(arm, &inp.swivel);
            consistent(t, Some(&inp.rotation), lim.as_ref(), |k| {
                let k = k?;
                let r = melarm_core::ik(arm, target, p, k, inp.swivel).map(|s| s.swivel);
                lowest_feasible_problem(arm, target, p, Some(k), margin, &r)
                    .map(|m| format!("{m} for {inp:?}"))
            });
        });
    }
    t.finish();
}

#[test]
fn adv_ik_nearest() {
    let mut t = Tally::new("ik (Nearest, Swivel::nearest)");
    let mut g = G::new(17);
    let n = scaled(8);
    t.note = " (count/8)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|g, arm, source| g.nearest(arm, source));
        t.run(&inp, |t| {
            let r = melarm_core::ik(
                &inp.arm,
                inp.target,
                &inp.position,
                &inp.rotation,
                inp.swivel,
            );
            judge_ik(t, &inp, &r);
            let Swivel::Nearest { seed, weights } = inp.swivel else {
                return;
            };
            match &r {
                Ok(sol) => {
                    let (arm, target, p) = (&inp.arm, inp.target, &inp.position);
                    consistent(t, Some(&inp.rotation), inp.arm.limits(), |k| {
                        let k = k?;
                        let phi = melarm_core::ik(arm, target, p, k, inp.swivel).ok()?.swivel;
                        let fs =
                            melarm_core::feasible_swivels(arm, target, p, Some(k), 0.0).ok()?;
                        let d = distance_to_set(&fs.union, phi);
                        let near_arc = fs
                            .union
                            .arcs()
                            .iter()
                            .any(|a| a.len() > SLIVER && arc_distance(a, phi) <= 1e-5);
                        (d > 1e-9 && near_arc).then(|| {
                            format!(
                                "nearest's swivel {phi} is {d:e} off the feasible set for {inp:?}"
                            )
                        })
                    });
                    // Seeded with the posture that made the target, it finds
                    // it again (unless the posture is one where a convention
                    // fixes a free angle: a straight or folded elbow, the
                    // upper arm sideways, the wrist gimbal).
                    // The solver's own conventions: cos t2 >= 0, cos t6 >= 0.
                    // Angles beyond +/-pi it cannot return at all.
                    let regular = seed[3].sin().abs() > 1e-6
                        && seed[1].cos() > 1e-6
                        && seed[5].cos() > 1e-6
                        && seed.iter().all(|v| v.abs() < PI);
                    // Strictly inside: a posture on two limits at once can
                    // be an isolated feasible point, not on any arc.
                    let inside = regular
                        && inp
                            .arm
                            .limits()
                            .is_none_or(|l| within(l, seed.as_slice(), -1e-9));
                    if inp.source == Some(seed) && weights == Joints::repeat(1.0) && inside {
                        let d = (0..7)
                            .map(|i| wrap(sol.q[i] - seed[i]).abs())
                            .fold(0.0, f64::max);
                        t.worst("seed recovered", d / 1e-6);
                        check!(
                            t,
                            d <= 1e-6,
                            "nearest to its own source is {d:e} away for {inp:?}"
                        );
                    }
                }
                Err(Error::JointLimit { .. }) => {
                    let (arm, target, p) = (&inp.arm, inp.target, &inp.position);
                    consistent(t, Some(&inp.rotation), inp.arm.limits(), |k| {
                        let k = k?;
                        let r = melarm_core::ik(arm, target, p, k, inp.swivel);
                        let fs =
                            melarm_core::feasible_swivels(arm, target, p, Some(k), 0.0).ok()?;
                        (matches!(r, Err(Error::JointLimit { .. })) && has_arc(&fs.union)).then(
                            || {
                                format!(
                                    "JointLimit though the feasible set is {:?} for {inp:?}",
                                    fs.union.arcs()
                                )
                            },
                        )
                    });
                }
                Err(_) => {}
            }
        });
    }
    t.finish();
}

/// `lowest_feasible_swivel`'s inputs.
#[derive(Debug, Clone, Copy)]
struct LfsIn {
    arm: Arm,
    wrist: Vec3,
    rotation: Option<Mat3>,
    margin: f64,
}

#[test]
fn adv_lowest_feasible_swivel() {
    let mut t = Tally::new("lowest_feasible_swivel");
    let mut g = G::new(18);
    let n = scaled(4);
    t.note = " (count/4)".to_string();
    for _ in 0..n {
        let mut inp = g.ik_input(|g, _, _| Swivel::LowestFeasible { margin: g.margin() });
        let rotation = if g.chance(0.3) {
            None
        } else {
            Some(inp.rotation)
        };
        inp.target = Target::Wrist;
        inp.position = inp.wrist();
        let Swivel::LowestFeasible { margin } = inp.swivel else {
            unreachable!()
        };
        let li = LfsIn {
            arm: inp.arm,
            wrist: inp.position,
            rotation,
            margin,
        };
        t.run(&li, |t| {
            let arm = &li.arm;
            let r = melarm_core::lowest_feasible_swivel(
                arm,
                &li.wrist,
                li.rotation.as_ref(),
                li.margin,
            );
            let mut e = Expect::new();
            e.when(!finite_v(&li.wrist), non_finite("wrist"));
            if let Some(k) = &li.rotation {
                rotation_steps(&mut e, k);
            }
            reach_steps(&mut e, arm, &li.wrist);
            swivel_parameter_steps(&mut e, &inp.swivel);
            e.end(tail(arm));
            let ok = outcome(t, &r, &e, &li);
            let phi = match &r {
                Err(err) => {
                    let n = if li.rotation.is_some() { 7 } else { 4 };
                    check_ik_error(t, err, arm, &li.wrist, &inp.swivel, n, &li);
                    if matches!(err, Error::JointLimit { .. }) {
                        lfs_consistent(t, &li);
                    }
                    return;
                }
                Ok(phi) if ok => *phi,
                Ok(_) => return,
            };
            lfs_consistent(t, &li);
            check!(
                t,
                phi.is_finite() && phi.abs() <= PI,
                "swivel {phi} for {li:?}"
            );
            let Some(lim) = checked_limits(arm, &inp.swivel) else {
                check!(t, phi == 0.0, "no limits, but swivel {phi}");
                return;
            };
            // The swivel solves within the (shrunk) limits on a branch.
            let q = branches_at(arm, Target::Wrist, &li.wrist, li.rotation.as_ref(), phi);
            check!(
                t,
                q.as_ref()
                    .is_some_and(|q| q.iter().any(|q| within(&lim, q, 1e-9))),
                "swivel {phi} does not solve within the limits ({q:?}) for {li:?}"
            );
        });
    }
    t.finish();
}

/// `lowest_feasible_swivel` agrees with the feasible set (see
/// [`lowest_feasible_problem`]).
fn lfs_consistent(t: &mut Tally, li: &LfsIn) {
    let (arm, w, margin) = (&li.arm, &li.wrist, li.margin);
    let problem = |k: Option<&Mat3>| {
        let r = melarm_core::lowest_feasible_swivel(arm, w, k, margin);
        lowest_feasible_problem(arm, Target::Wrist, w, k, margin, &r)
            .map(|m| format!("{m} for {li:?}"))
    };
    let lim = arm.limits().map(|l| shrink(l, margin));
    consistent(t, li.rotation.as_ref(), lim.as_ref(), problem);
}

/// The solver's wrap into `(-pi, pi]` (one turn at most).
fn solver_wrap(a: f64) -> f64 {
    if a > PI {
        a - 2.0 * PI
    } else if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

/// Both elbow branches' postures at swivel `phi` (joints 1-7, or 1-4
/// without a rotation), exactly as the solver makes them before it checks
/// the limits: `t4 >= 0` (what it returns without limits) and the flip
/// `(t3 + pi, -t4, t5 + pi)`. (Not `ik_all`'s, which wraps `-pi` to `pi`:
/// that matters for limits past +/-pi.)
fn branches_at(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    phi: f64,
) -> Option<[Vec<f64>; 2]> {
    let free = arm.without_limits();
    let a: Vec<f64> = match rotation {
        Some(k) => melarm_core::ik(&free, target, position, k, Swivel::Angle(phi))
            .ok()?
            .q
            .as_slice()
            .to_vec(),
        None => melarm_core::ik_wrist(&free, position, Swivel::Angle(phi))
            .ok()?
            .angles
            .as_slice()
            .to_vec(),
    };
    let mut b = a.clone();
    b[2] = solver_wrap(a[2] + PI);
    b[3] = -a[3];
    if b.len() == 7 {
        b[4] = solver_wrap(a[4] + PI);
    }
    Some([a, b])
}

/// `feasible_swivels`' inputs.
#[derive(Debug, Clone, Copy)]
struct FsIn {
    arm: Arm,
    target: Target,
    position: Vec3,
    rotation: Option<Mat3>,
    margin: f64,
}

#[test]
fn adv_feasible_swivels() {
    let mut t = Tally::new("feasible_swivels (+ SwivelSet, Arc)");
    let mut g = G::new(19);
    let n = scaled(8);
    t.note = " (count/8)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|_, _, _| Swivel::Lowest);
        let rotation = if g.chance(0.25) {
            None
        } else {
            Some(inp.rotation)
        };
        let fi = FsIn {
            arm: inp.arm,
            target: inp.target,
            position: if rotation.is_some() {
                inp.position
            } else {
                inp.wrist()
            },
            rotation,
            margin: g.margin(),
        };
        t.run(&fi, |t| check_feasible(t, &fi));
    }
    t.finish();
}

fn check_feasible(t: &mut Tally, fi: &FsIn) {
    let arm = &fi.arm;
    let r = melarm_core::feasible_swivels(
        arm,
        fi.target,
        &fi.position,
        fi.rotation.as_ref(),
        fi.margin,
    );
    let wrist = match (fi.target, &fi.rotation) {
        (Target::Hand, Some(k)) => fi.position + k.column(2) * arm.lengths()[2],
        _ => fi.position,
    };
    let mut e = Expect::new();
    e.when(
        !(fi.margin.is_finite() && fi.margin >= 0.0),
        invalid("margin"),
    )
    .when(!finite_v(&fi.position), non_finite("position"));
    if let Some(k) = &fi.rotation {
        rotation_steps(&mut e, k);
    }
    reach_steps(&mut e, arm, &wrist);
    e.end(&[OK]);
    let ok = outcome(t, &r, &e, fi);
    let fs = match &r {
        Err(err) => {
            let sw = Swivel::LowestFeasible { margin: fi.margin };
            check_ik_error(t, err, arm, &wrist, &sw, 7, fi);
            return;
        }
        Ok(fs) if ok => fs,
        Ok(_) => return,
    };
    let Some(lim) = arm.limits() else {
        let full = SwivelSet::full();
        check!(
            t,
            fs.union == full && fs.branches == [full, full],
            "an arm without limits has {fs:?}"
        );
        return;
    };
    let lim = shrink(lim, fi.margin);
    for set in fs.branches.iter().chain([&fs.union]) {
        let arcs = set.arcs();
        let good = arcs.len() == set.len()
            && set.is_empty() == arcs.is_empty()
            && arcs.iter().all(|a| {
                -PI <= a.start
                    && a.start <= a.end
                    && a.end <= PI
                    && a.start_bound.joint <= 7
                    && a.end_bound.joint <= 7
                    && a.len() >= 0.0
                    && a.is_empty() == (a.end <= a.start)
                    && a.contains(0.5 * (a.start + a.end))
            })
            && arcs.windows(2).all(|w| w[0].end <= w[1].start);
        check!(t, good, "malformed swivel set {arcs:?} for {fi:?}");
        let m: f64 = arcs.iter().map(|a| a.len()).sum();
        check!(
            t,
            set.measure() == m && m <= 2.0 * PI + 1e-12,
            "measure of {arcs:?}"
        );
        match set.nearest_to_zero() {
            None => check!(t, set.is_empty(), "no nearest in {arcs:?}"),
            Some((p, a)) => check!(
                t,
                a.contains(p) && set.contains(p) && arcs.contains(&a),
                "nearest_to_zero {p} not in {arcs:?}"
            ),
        }
    }
    check!(
        t,
        fs.branches[0].union(&fs.branches[1]) == fs.union,
        "union of the branches differs from the union for {fi:?}"
    );
    let slivers = fs.union.arcs().iter().filter(|a| a.len() <= SLIVER).count();
    if slivers > 0 {
        *t.outcomes.entry(("(sets with slivers)", "")).or_insert(0) += 1;
    }
    let (target, p, margin) = (fi.target, &fi.position, fi.margin);
    let problem = |k: Option<&Mat3>| {
        let fs = melarm_core::feasible_swivels(arm, target, p, k, margin).ok()?;
        midpoint_problem(arm, target, p, k, &lim, &fs).map(|m| format!("{m} for {fi:?}"))
    };
    consistent(t, fi.rotation.as_ref(), Some(&lim), problem);
}

/// Whether every arc's midpoint (not a sliver's, see `SLIVER`) solves
/// within the (shrunk) limits `lim` on the arc's own branch, and `ik` at a
/// union arc's midpoint succeeds; the first that does not, if any.
fn midpoint_problem(
    arm: &Arm,
    target: Target,
    p: &Vec3,
    rot: Option<&Mat3>,
    lim: &JointLimits,
    fs: &FeasibleSwivels,
) -> Option<String> {
    for (b, set) in fs.branches.iter().enumerate() {
        for a in set.arcs().iter().filter(|a| a.len() > SLIVER) {
            let mid = 0.5 * (a.start + a.end);
            if !fs.union.contains(mid) {
                return Some(format!("branch arc {a:?} not in the union"));
            }
            let q = branches_at(arm, target, p, rot, mid);
            if !q.as_ref().is_some_and(|q| within(lim, &q[b], 1e-9)) {
                return Some(format!(
                    "branch {b} arc {a:?}: midpoint {mid} gives {q:?}, outside the limits"
                ));
            }
        }
    }
    for a in fs.union.arcs().iter().filter(|a| a.len() > SLIVER) {
        let mid = 0.5 * (a.start + a.end);
        let r = match rot {
            Some(k) => melarm_core::ik(arm, target, p, k, Swivel::Angle(mid)).map(|_| ()),
            None => melarm_core::ik_wrist(arm, p, Swivel::Angle(mid)).map(|_| ()),
        };
        if let Err(e) = r {
            return Some(format!("arc {a:?}: ik at its midpoint {mid} gives {e:?}"));
        }
    }
    None
}

#[test]
fn adv_ik_all() {
    let mut t = Tally::new("ik_all (+ Solutions)");
    let mut g = G::new(20);
    let n = scaled(2);
    t.note = " (count/2)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|g, _, _| Swivel::Angle(g.angle()));
        let Swivel::Angle(phi) = inp.swivel else {
            unreachable!()
        };
        t.run(&inp, |t| {
            let arm = &inp.arm;
            let r = melarm_core::ik_all(arm, inp.target, &inp.position, &inp.rotation, phi);
            let wrist = inp.wrist();
            let mut e = Expect::new();
            swivel_angle_steps(&mut e, &inp.swivel);
            e.when(!finite_v(&inp.position), non_finite("position"));
            rotation_steps(&mut e, &inp.rotation);
            reach_steps(&mut e, arm, &wrist);
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &inp);
            let sols = match &r {
                Err(err) => {
                    check_ik_error(t, err, arm, &wrist, &inp.swivel, 7, &inp);
                    return;
                }
                Ok(s) if ok => s,
                Ok(_) => return,
            };
            check!(
                t,
                sols.len() == 8 && sols.as_slice().len() == 8 && !sols.is_empty(),
                "{} solutions for {inp:?}",
                sols.len()
            );
            let tp = tol_pos(arm);
            let rtol = ROT_TOL + 10.0 * deviation(&inp.rotation);
            let l3 = arm.lengths()[2];
            for c in sols.as_slice() {
                let good = finite_j(&c.q) && c.q.iter().all(|v| -PI < *v && *v <= PI);
                check!(
                    t,
                    good,
                    "solution {:?} not finite in (-pi, pi] for {inp:?}",
                    c.q
                );
                let Ok(pose) = melarm_core::fk(arm, &c.q) else {
                    continue;
                };
                let point = match inp.target {
                    Target::Hand => pose.hand,
                    Target::Wrist => pose.wrist,
                };
                let err = (point - inp.position)
                    .norm()
                    .max((pose.hand_rotation - inp.rotation).amax());
                check!(
                    t,
                    c.fk_error.same(&err),
                    "fk_error {} but FK gives {err} for {inp:?}",
                    c.fk_error
                );
                let bound = tp + rtol * (1.0 + 2.0 * l3);
                t.worst("fk_error", c.fk_error / bound);
                check!(
                    t,
                    c.fk_error <= bound,
                    "solution {:?} misses by {} for {inp:?}",
                    c.q,
                    c.fk_error
                );
                check!(
                    t,
                    c.within_limits == melarm_core::within_limits(arm, &c.q),
                    "within_limits flag wrong for {:?}",
                    c.q
                );
            }
            // The solver's own answer is the first solution or its flip.
            if let Ok(s) =
                melarm_core::ik(arm, inp.target, &inp.position, &inp.rotation, inp.swivel)
            {
                let d = |k: usize| {
                    let c = sols.as_slice()[k].q;
                    (0..7)
                        .map(|i| wrap(c[i] - s.q[i]).abs())
                        .fold(0.0, f64::max)
                };
                check!(
                    t,
                    d(0) <= 1e-11 || d(4) <= 1e-11,
                    "ik's answer {:?} is not among ik_all's first solutions for {inp:?}",
                    s.q
                );
            }
        });
    }
    t.finish();
}

// ----------------------------------------------------------------- batch

/// A batch over postures alone (`fk_batch`, `gravity_torques_batch`,
/// `jacobian_batch`): every item judged as the single call is, equal to
/// it bit for bit, and an `out` of the wrong length refused.
fn posture_batch<T: Clone + Debug>(
    name: &'static str,
    seed: u64,
    call: impl Fn(&Arm, &[Joints], &mut [Result<T, Error>]) -> Result<(), Error>,
    single: impl Fn(&Arm, &Joints) -> Result<T, Error>,
    judge: impl Fn(&mut Tally, &Arm, &Joints, &Result<T, Error>),
) where
    Result<T, Error>: Bits,
{
    let mut t = Tally::new(name);
    let mut g = G::new(seed);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q: Vec<Joints> = (0..n).map(|_| g.joints(&arm)).collect();
        let wrong = g.chance(0.1);
        t.run(&(arm, &q), |t| {
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + usize::from(wrong)];
            let r = call(&arm, &q, &mut out);
            if length_refused(t, &r, wrong, "out", n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                judge(t, &arm, &q[i], o);
                let one = single(&arm, &q[i]);
                check!(t, o.same(&one), "item {i}: {o:?} != {one:?}");
            }
        });
    }
    t.finish();
}

#[test]
fn adv_batch_fk_batch() {
    posture_batch(
        "batch::fk_batch",
        21,
        batch::fk_batch,
        melarm_core::fk,
        judge_fk,
    );
}

/// For a call made with one slice too long: the refusal; otherwise that
/// the call succeeded. True if the items are not to be checked.
fn length_refused(
    t: &mut Tally,
    r: &Result<(), Error>,
    wrong: bool,
    what: &'static str,
    n: usize,
) -> bool {
    if wrong {
        let want = Error::LengthMismatch {
            what,
            expected: n,
            actual: n + 1,
        };
        let mut e = Expect::new();
        e.end(&[mismatch(what)]);
        outcome(t, r, &e, &want);
        check!(t, *r == Err(want), "{r:?} instead of {want:?}");
        return true;
    }
    check!(t, r.is_ok(), "batch call failed: {r:?}");
    r.is_err()
}

#[test]
fn adv_batch_ik_wrist_batch() {
    let mut t = Tally::new("batch::ik_wrist_batch");
    let mut g = G::new(22);
    let mut done = 0;
    t.note = " (count/2)".to_string();
    while done < scaled(2) {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let swivel = g.any_swivel(&arm);
        let w: Vec<Vec3> = (0..n).map(|_| g.wrist_point(&arm)).collect();
        let wrong = g.chance(0.1);
        t.run(&(arm, swivel, &w), |t| {
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + usize::from(wrong)];
            let r = batch::ik_wrist_batch(&arm, &w, swivel, &mut out);
            if length_refused(t, &r, wrong, "out", n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                let inp = WristIn {
                    arm,
                    wrist: w[i],
                    swivel,
                };
                judge_ik_wrist(t, &inp, o);
                let single = melarm_core::ik_wrist(&arm, &w[i], swivel);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

#[test]
fn adv_batch_ik_batch() {
    let mut t = Tally::new("batch::ik_batch");
    let mut g = G::new(23);
    let mut done = 0;
    t.note = " (count/2)".to_string();
    while done < scaled(2) {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let target = if g.chance(0.5) {
            Target::Hand
        } else {
            Target::Wrist
        };
        let swivel = g.any_swivel(&arm);
        let mut p = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        for _ in 0..n {
            let (_, pi, ki, _) = g.ik_target(&arm);
            p.push(pi);
            k.push(ki);
        }
        // One slice too long: rotations first, then out.
        let wrong = match g.below(20) {
            0 => Some("rotations"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("rotations") {
            k.push(Mat3::identity());
        }
        t.run(&(arm, target, swivel, &p, &k), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::ik_batch(&arm, target, &p, &k, swivel, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                let inp = IkIn {
                    arm,
                    target,
                    position: p[i],
                    rotation: k[i],
                    swivel,
                    source: None,
                };
                judge_ik(t, &inp, o);
                let single = melarm_core::ik(&arm, target, &p[i], &k[i], swivel);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

/// A path: mostly small steps of a posture (continuous), some jumps and
/// hostile items.
fn path_input(g: &mut G, arm: &Arm) -> (Target, Vec<Vec3>, Vec<Mat3>, Joints) {
    let target = if g.chance(0.5) {
        Target::Hand
    } else {
        Target::Wrist
    };
    let lim = arm.limits().copied().unwrap_or(JointLimits::MELARM);
    let mut q = g.rng.joints_in(&lim);
    let seed = if g.chance(0.85) { q } else { g.joints(arm) };
    let n = g.below(7);
    let (mut p, mut k) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        match g.below(20) {
            0..=15 => {
                let d = g.rng.range(0.0, 0.04);
                q = Joints::from_fn(|i, _| q[i] + g.rng.range(-d, d));
            }
            16 => q = g.rng.joints_in(&lim),
            _ => {
                let (_, pi, ki, _) = g.ik_target(arm);
                p.push(pi);
                k.push(ki);
                continue;
            }
        }
        let pose = melarm_core::fk(arm, &q).expect("finite posture");
        p.push(match target {
            Target::Hand => pose.hand,
            Target::Wrist => pose.wrist,
        });
        k.push(pose.hand_rotation);
    }
    (target, p, k, seed)
}

#[test]
fn adv_batch_ik_path() {
    let mut t = Tally::new("batch::ik_path");
    let mut g = G::new(24);
    let mut done = 0;
    t.note = " (count/16)".to_string();
    while done < scaled(16) {
        let arm = g.arm();
        let (target, p, mut k, seed) = path_input(&mut g, &arm);
        let n = p.len();
        done += n.max(1);
        let wrong = match g.below(20) {
            0 => Some("rotations"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("rotations") {
            k.push(Mat3::identity());
        }
        t.run(&(arm, target, &p, &k, seed), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::ik_path(&arm, target, &p, &k, &seed, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            check_path(t, &arm, target, &p, &k, &seed, &out);
        });
    }
    t.finish();
}

fn check_path(
    t: &mut Tally,
    arm: &Arm,
    target: Target,
    p: &[Vec3],
    k: &[Mat3],
    seed: &Joints,
    out: &[Result<PathPoint, Error>],
) {
    // The posture the next item is seeded with: the last success's.
    let mut last: Option<Joints> = None;
    let mut failed = false;
    for (i, o) in out.iter().enumerate() {
        let s = last.unwrap_or(*seed);
        let inp = IkIn {
            arm: *arm,
            target,
            position: p[i],
            rotation: k[i],
            swivel: Swivel::nearest(s),
            source: None,
        };
        let as_ik = o.map(|pp| IkSolution {
            q: pp.q,
            elbow: Vec3::zeros(),
            wrist: inp.wrist(),
            swivel: pp.swivel,
        });
        // The elbow is not part of a path point: take FK's.
        let as_ik = as_ik.map(|mut s| {
            if let Ok(pose) = melarm_core::fk(arm, &s.q) {
                s.elbow = pose.elbow;
            }
            s
        });
        judge_ik(t, &inp, &as_ik);
        let single = melarm_core::ik(arm, target, &p[i], &k[i], Swivel::nearest(s));
        match (o, &single) {
            (Ok(pp), _) => {
                check!(
                    t,
                    pp.branch == u8::from(pp.q[3] < 0.0),
                    "item {i}: branch {} for t4 = {}",
                    pp.branch,
                    pp.q[3]
                );
                check!(t, !failed || pp.split, "item {i} after a failure is not split");
            }
            (Err(e), Ok(sol)) => t.fail(format!(
                "item {i} fails with {e:?}, but ik(Nearest) solves it ({:?}) for {arm:?} {target:?} {p:?} {k:?} {seed:?}",
                sol.q
            )),
            (Err(e), Err(se)) => check!(t, e.same(se), "item {i}: {e:?} but ik gives {se:?}"),
        }
        // Without a previous success, or with a small step, the item is the
        // single call itself.
        if let Ok(sol) = &single {
            let step = last.map_or(0.0, |q0| {
                (0..7).fold(0.0f64, |m, j| m.max(wrap(sol.q[j] - q0[j]).abs()))
            });
            if last.is_none() || step <= PATH_STEP * (1.0 - 1e-9) {
                let want = PathPoint {
                    q: sol.q,
                    swivel: sol.swivel,
                    branch: u8::from(sol.q[3] < 0.0),
                    split: failed,
                };
                check!(
                    t,
                    matches!(o, Ok(pp) if pp.same(&want)),
                    "item {i}: {o:?} but the single call gives {want:?}"
                );
            }
        }
        match o {
            Ok(pp) => {
                last = Some(pp.q);
                failed = false;
            }
            Err(_) => failed = true,
        }
    }
}

#[test]
fn adv_batch_gravity_torques_batch() {
    posture_batch(
        "batch::gravity_torques_batch",
        25,
        batch::gravity_torques_batch,
        melarm_core::gravity_torques,
        judge_gravity,
    );
}

#[test]
fn adv_batch_external_torques_batch() {
    let mut t = Tally::new("batch::external_torques_batch");
    let mut g = G::new(26);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q: Vec<Joints> = (0..n).map(|_| g.joints(&arm)).collect();
        let mut f: Vec<Vec3> = (0..n).map(|_| g.force()).collect();
        let wrong = match g.below(20) {
            0 => Some("forces"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("forces") {
            f.push(Vec3::zeros());
        }
        t.run(&(arm, &q, &f), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::external_torques_batch(&arm, &q, &f, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                judge_external(t, &arm, &q[i], &f[i], o);
                let single = melarm_core::external_torques(&arm, &q[i], &f[i]);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

#[test]
fn adv_batch_jacobian_batch() {
    posture_batch(
        "batch::jacobian_batch",
        27,
        batch::jacobian_batch,
        melarm_core::jacobian,
        judge_jacobian,
    );
}

#[test]
fn adv_batch_estimate_force_batch() {
    let mut t = Tally::new("batch::estimate_force_batch");
    let mut g = G::new(28);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let mut q = Vec::with_capacity(n);
        let mut m = Vec::with_capacity(n);
        let mut f = Vec::with_capacity(n);
        for _ in 0..n {
            let (qi, mi, fi) = estimate_input(&mut g, &arm);
            q.push(qi);
            m.push(mi);
            f.push(fi);
        }
        let wrong = match g.below(20) {
            0 => Some("measured"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("measured") {
            m.push(Joints::zeros());
        }
        t.run(&(arm, &q, &m), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::estimate_force_batch(&arm, &q, &m, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                judge_estimate(t, &arm, &q[i], &m[i], f[i].as_ref(), o);
                let single = melarm_core::estimate_force(&arm, &q[i], &m[i]);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

/// A flat batch's rows against the single calls: the same numbers, NaN
/// rows where they fail, and the first failure as the call's error.
fn check_flat<const W: usize>(
    t: &mut Tally,
    r: Result<(), BatchError>,
    out: &[[f64; W]],
    singles: &[Result<[f64; W], Error>],
) {
    for (i, (row, s)) in out.iter().zip(singles).enumerate() {
        match s {
            Ok(v) => check!(t, row.same(v), "row {i}: {row:?} != {v:?}"),
            Err(_) => check!(
                t,
                row.iter().all(|v| v.is_nan()),
                "row {i} of a failing item: {row:?}"
            ),
        }
    }
    let first = singles.iter().enumerate().find_map(|(i, s)| {
        s.as_ref().err().map(|e| BatchError {
            index: i,
            error: *e,
        })
    });
    match (r, first) {
        (Ok(()), None) => {}
        (Err(e), Some(f)) => check!(
            t,
            e.index == f.index && e.error.same(&f.error) && !e.to_string().is_empty(),
            "flat batch error {e:?}, first failing item {f:?}"
        ),
        (r, f) => t.fail(format!(
            "flat batch returned {r:?}, first failing item {f:?}"
        )),
    }
}

/// A flat call with `out` one row short or long: refused, nothing written.
fn check_flat_mismatch<const W: usize>(
    t: &mut Tally,
    r: Result<(), BatchError>,
    out: &[[f64; W]],
    n: usize,
) {
    let want = BatchError {
        index: n.min(out.len()),
        error: Error::LengthMismatch {
            what: "out",
            expected: n,
            actual: out.len(),
        },
    };
    let mut e = Expect::new();
    e.end(&[mismatch("out")]);
    outcome(t, &r.map_err(|e| e.error), &e, &want);
    check!(t, r == Err(want), "{r:?} instead of {want:?}");
    check!(
        t,
        out.iter().all(|row| row.iter().all(|v| *v == 12345.0)),
        "a refused flat batch wrote its output"
    );
}

fn flat_rows(g: &mut G, arm: &Arm, n: usize) -> Vec<[f64; 7]> {
    (0..n).map(|_| g.joints(arm).into()).collect()
}

/// A flat batch over postures alone (`fk_into`, `gravity_torques_into`,
/// `jacobian_into`): the same bits at every SIMD level, an `out` of the
/// wrong length refused, and every row the single call's (judged as the
/// single call is), laid out by `row`.
fn posture_into<T, const W: usize>(
    name: &'static str,
    seed: u64,
    call: impl Fn(&Arm, &[[f64; 7]], &mut [[f64; W]]) -> Result<(), BatchError>,
    at: impl Fn(SimdLevel, &Arm, &[[f64; 7]], &mut [[f64; W]]) -> Result<(), BatchError>,
    single: impl Fn(&Arm, &Joints) -> Result<T, Error>,
    judge: impl Fn(&mut Tally, &Arm, &Joints, &Result<T, Error>),
    row: impl Fn(&T) -> [f64; W],
) {
    let mut t = Tally::new(name);
    let mut g = G::new(seed);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q = flat_rows(&mut g, &arm, n);
        let len = match g.below(10) {
            0 if n > 0 => n - 1,
            1 => n + 1,
            _ => n,
        };
        t.run(&(arm, &q), |t| {
            let mut out = vec![[12345.0; W]; len];
            let r = call(&arm, &q, &mut out);
            check_levels(t, &r, &out, |l, o| at(l, &arm, &q, o));
            if len != n {
                check_flat_mismatch(t, r, &out, n);
                return;
            }
            let singles: Vec<Result<[f64; W], Error>> = q
                .iter()
                .map(|qi| {
                    let r = single(&arm, &Joints::from(*qi));
                    judge(t, &arm, &Joints::from(*qi), &r);
                    r.map(|v| row(&v))
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}

#[test]
fn adv_batch_gravity_torques_into() {
    posture_into(
        "batch::gravity_torques_into",
        29,
        batch::gravity_torques_into,
        batch::gravity_torques_into_at,
        melarm_core::gravity_torques,
        judge_gravity,
        |g: &Joints| (*g).into(),
    );
}

#[test]
fn adv_batch_jacobian_into() {
    posture_into(
        "batch::jacobian_into",
        30,
        batch::jacobian_into,
        batch::jacobian_into_at,
        melarm_core::jacobian,
        judge_jacobian,
        |j: &Jacobian| core::array::from_fn(|k| j[(k / 7, k % 7)]),
    );
}

/// The flat call at every SIMD level this CPU has gives the bits and the
/// first failure of the call at the current level.
fn check_levels<const W: usize>(
    t: &mut Tally,
    r: &Result<(), BatchError>,
    out: &[[f64; W]],
    f: impl Fn(SimdLevel, &mut [[f64; W]]) -> Result<(), BatchError>,
) {
    for level in SimdLevel::ALL.into_iter().filter(|l| l.is_available()) {
        let mut o = vec![[12345.0; W]; out.len()];
        let r2 = f(level, &mut o);
        let agree = match (&r2, r) {
            (Ok(()), Ok(())) => true,
            (Err(a), Err(b)) => a.index == b.index && a.error.same(&b.error),
            _ => false,
        };
        check!(t, agree, "at {level}: {r2:?} != {r:?}");
        let same = o
            .iter()
            .zip(out)
            .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits));
        check!(
            t,
            same,
            "at {level}: the rows differ from the current level's"
        );
    }
}

/// The [`batch::POSE_ROW`] numbers of a pose, as `batch::fk_into` lays
/// them out.
fn pose_row(p: &Pose) -> [f64; batch::POSE_ROW] {
    let mut r = [0.0; batch::POSE_ROW];
    for i in 0..3 {
        r[i] = p.elbow[i];
        r[3 + i] = p.wrist[i];
        r[6 + i] = p.hand[i];
        for (k, m) in [p.elbow_rotation, p.wrist_rotation, p.hand_rotation]
            .iter()
            .enumerate()
        {
            for j in 0..3 {
                r[9 + 9 * k + 3 * i + j] = m[(i, j)];
            }
        }
    }
    r
}

#[test]
fn adv_batch_fk_into() {
    posture_into(
        "batch::fk_into",
        31,
        batch::fk_into,
        batch::fk_into_at,
        melarm_core::fk,
        judge_fk,
        pose_row,
    );
}

#[test]
fn adv_batch_external_torques_into() {
    let mut t = Tally::new("batch::external_torques_into");
    let mut g = G::new(32);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q = flat_rows(&mut g, &arm, n);
        let mut f: Vec<[f64; 3]> = (0..n).map(|_| g.force().into()).collect();
        // One slice too long: the forces first, then out.
        let wrong = match g.below(20) {
            0 => Some("force"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("force") {
            f.push([0.0; 3]);
        }
        t.run(&(arm, &q, &f), |t| {
            let len = n + usize::from(wrong == Some("out"));
            let mut out = vec![[12345.0; 7]; len];
            let r = batch::external_torques_into(&arm, &q, &f, &mut out);
            check_levels(t, &r, &out, |l, o| {
                batch::external_torques_into_at(l, &arm, &q, &f, o)
            });
            match wrong {
                Some("out") => return check_flat_mismatch(t, r, &out, n),
                Some(what) => {
                    let want = BatchError {
                        index: n,
                        error: Error::LengthMismatch {
                            what,
                            expected: n,
                            actual: n + 1,
                        },
                    };
                    check!(t, r == Err(want), "{r:?} instead of {want:?}");
                    check!(
                        t,
                        out.iter().all(|row| row.iter().all(|v| *v == 12345.0)),
                        "a refused flat batch wrote its output"
                    );
                    return;
                }
                None => {}
            }
            let singles: Vec<Result<[f64; 7], Error>> = q
                .iter()
                .zip(&f)
                .map(|(qi, fi)| {
                    let (qi, fi) = (Joints::from(*qi), Vec3::from(*fi));
                    let r = melarm_core::external_torques(&arm, &qi, &fi);
                    judge_external(t, &arm, &qi, &fi, &r);
                    r.map(Into::into)
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}

#[test]
fn adv_batch_ik_into() {
    let mut t = Tally::new("batch::ik_into");
    let mut g = G::new(33);
    let mut done = 0;
    t.note = " (count/2)".to_string();
    while done < scaled(2) {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let target = if g.chance(0.5) {
            Target::Hand
        } else {
            Target::Wrist
        };
        // Mostly the vectorised rules (lowest, a fixed swivel, lowest
        // feasible), sometimes any rule.
        let swivel = match g.below(4) {
            0 => g.any_swivel(&arm),
            1 => Swivel::LowestFeasible { margin: g.margin() },
            _ => g.lowest_or_angle(),
        };
        let mut p = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        for _ in 0..n {
            let (_, pi, ki, _) = g.ik_target(&arm);
            p.push(pi);
            k.push(ki);
        }
        let p3: Vec<[f64; 3]> = p.iter().map(|v| (*v).into()).collect();
        let k9: Vec<[f64; 9]> = k
            .iter()
            .map(|m| core::array::from_fn(|i| m[(i / 3, i % 3)]))
            .collect();
        let short = g.chance(0.05) && n > 0;
        t.run(&(arm, target, swivel, &p, &k), |t| {
            let len = if short { n - 1 } else { n };
            let mut out = vec![[12345.0; 7]; len];
            let r = batch::ik_into(&arm, target, &p3, &k9, swivel, &mut out);
            check_levels(t, &r, &out, |l, o| {
                batch::ik_into_at(l, &arm, target, &p3, &k9, swivel, o)
            });
            if short {
                return check_flat_mismatch(t, r, &out, n);
            }
            let singles: Vec<Result<[f64; 7], Error>> = (0..n)
                .map(|i| {
                    let inp = IkIn {
                        arm,
                        target,
                        position: p[i],
                        rotation: k[i],
                        swivel,
                        source: None,
                    };
                    let r = melarm_core::ik(&arm, target, &p[i], &k[i], swivel);
                    judge_ik(t, &inp, &r);
                    r.map(|s| s.q.into())
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}

// -------------------------------------------------------------- transfer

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

// -------------------------------------------------------------- messages

#[test]
fn adv_short_and_messages() {
    let mut t = Tally::new("Short, Error/BatchError Display");
    let mut g = G::new(33);
    for _ in 0..count() {
        let x = g.scalar();
        let y = g.scalar();
        let which = g.below(8);
        t.run(&(x, y), |t| {
            let s = Short(x).to_string();
            t.count(OK);
            let good = if x.is_nan() {
                s == "NaN"
            } else if x.is_infinite() {
                s == if x > 0.0 { "inf" } else { "-inf" }
            } else if x == 0.0 {
                s == "0"
            } else {
                s.len() <= 11
                    && s.parse::<f64>().is_ok_and(|v| {
                        close(v, x, 5.001e-4, 0.0) || (v.is_infinite() && x.abs() > 9.9e307)
                    })
            };
            check!(t, good, "Short({x:e}) = {s:?}");
            check!(
                t,
                format!("{:>14}", Short(x)).len() == 14.max(s.len()),
                "width of Short({x:e})"
            );
            let errors = [
                Error::Unreachable {
                    distance: x,
                    min: y,
                    max: x,
                },
                Error::JointLimit {
                    joint: 3,
                    value: x,
                    min: y,
                    max: -y,
                },
                Error::NotARotation {
                    orthogonality_error: x,
                    determinant: y,
                    tolerance: ROTATION_TOLERANCE,
                },
                Error::InvalidParameter {
                    name: "x",
                    value: x,
                    reason: "is hostile",
                },
                Error::NonFinite { what: "q" },
                Error::Singular {
                    kind: Singularity::WristAtShoulder,
                },
                Error::Singular {
                    kind: Singularity::RankDeficientJacobian,
                },
                Error::LengthMismatch {
                    what: "out",
                    expected: 3,
                    actual: 4,
                },
            ];
            // One error a time (formatting is the cost of this section).
            let e = errors[which];
            let m = e.to_string();
            let b = BatchError { index: 7, error: e }.to_string();
            check!(
                t,
                !m.is_empty() && b.starts_with("item 7: ") && b.ends_with(&m),
                "{e:?}: {m:?} / {b:?}"
            );
        });
    }
    t.finish();
}

// -------------------------------------------------------------- coverage

/// Every `pub fn` of the core, by source file, with the section above that
/// covers it.
const COVERED: &[(&str, &str)] = &[
    ("batch.rs", "gravity_torques_into"),
    ("batch.rs", "jacobian_into"),
    ("batch.rs", "fk_into"),
    ("batch.rs", "external_torques_into"),
    ("batch.rs", "ik_into"),
    ("batch.rs", "gravity_torques_into_at"),
    ("batch.rs", "jacobian_into_at"),
    ("batch.rs", "fk_into_at"),
    ("batch.rs", "external_torques_into_at"),
    ("batch.rs", "ik_into_at"),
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

/// Public functions being added elsewhere that have no section yet (see
/// the marked place above the transfer sections).
const PENDING: &[(&str, &str)] = &[];

#[test]
fn every_public_fn_has_a_section() {
    let sources = [
        ("batch.rs", include_str!("../../src/batch.rs")),
        ("error.rs", include_str!("../../src/error.rs")),
        ("ik.rs", include_str!("../../src/ik.rs")),
        ("kinematics.rs", include_str!("../../src/kinematics.rs")),
        ("lib.rs", include_str!("../../src/lib.rs")),
        ("math.rs", include_str!("../../src/math.rs")),
        ("model.rs", include_str!("../../src/model.rs")),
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
