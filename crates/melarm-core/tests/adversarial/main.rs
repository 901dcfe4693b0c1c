//! Adversarial input harness over every public function of `melarm-core`:
//! whatever the input, a documented error or an answer that satisfies its
//! identity, never a panic.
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
//! `Ok` identity, in the module of its function family; then list it in
//! `COVERED` (`coverage.rs`).
//!
//! Layout: this file holds the plumbing every section shares (the scale,
//! `Tally` and `check!`, `Expect`, the numeric predicates, bit equality and
//! the `G` input generators); the sections live in one module per function
//! family, declared at the end of this file.

#[path = "../common/mod.rs"]
mod common;

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::{Debug, Write as _};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::LazyLock;
use std::time::Instant;

use common::Rng;
use melarm_core::batch::PathPoint;
use melarm_core::{
    Arm, ArmParams, Error, ForceEstimate, IkSolution, JointLimits, Joints, LIMIT_SNAP, MAX_GRAVITY,
    MAX_LENGTH, MAX_MASS, MAX_SWIVEL, Mat3, Pose, ROTATION_TOLERANCE, Side, Singularity, Swivel,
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

// ================================================================ sections
//
// One #[test] per public function (or family); each draws `count()`
// inputs (or the stated fraction) from a fixed seed.

mod arm;
mod batch;
mod batch_flat;
mod batch_soa;
mod chain;
mod coverage;
mod dual_arm;
mod estimate_force;
mod fk;
mod ik;
mod limits;
mod math;
mod messages;
mod statics;
mod swivel;
