//! `Short` and the messages of `Error` and `BatchError`.

use melarm_core::batch::BatchError;
use melarm_core::{Error, ROTATION_TOLERANCE, Short, Singularity};

use crate::{G, OK, Tally, close, count};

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
