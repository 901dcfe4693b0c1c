//! What a person reads: every error message prints its numbers with four
//! significant digits (`melarm_core::Short`), however large the value, while the
//! error's fields keep full precision; the swivel angle's bound.

use melarm_core::{Arm, Error, Mat3, Short, Side, Swivel, Target, Vec3, ik, ik_all, ik_wrist};

#[test]
fn short_prints_four_significant_digits() {
    for (v, s) in [
        (17.323105957073633, "17.32"),
        (0.07999999999999996, "0.08"),
        (1.1800000000000002, "1.18"),
        (1.0471975511965976, "1.047"),
        (-0.5235987755982988, "-0.5236"),
        (60.00000000000001, "60"),
        (9.99961, "10"),
        (1234.56, "1235"),
        (9999.6, "1e4"),
        (12346.0, "1.235e4"),
        (0.00012346, "0.0001235"),
        (0.000012346, "1.235e-5"),
        (1e300, "1e300"),
        (-1e300, "-1e300"),
        (f64::MAX, "1.798e308"),
        (5e-324, "4.941e-324"),
        (0.0, "0"),
        (-0.0, "0"),
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
    ] {
        assert_eq!(Short(v).to_string(), s, "{v:e}");
    }
    // Width and alignment apply to the whole text.
    assert_eq!(format!("[{:>7}]", Short(1.5)), "[    1.5]");
    assert_eq!(format!("[{:<6}]", Short(1e300)), "[1e300 ]");
}

#[test]
fn error_messages_are_short_and_keep_the_fields_exact() {
    let huge = Error::InvalidParameter {
        name: "lengths[0]",
        value: 1e300,
        reason: "must be at most 1e6 m",
    };
    let s = huge.to_string();
    assert!(s.len() < 120, "{} chars: {s}", s.len());
    assert!(s.contains("lengths[0] = 1e300"), "{s}");
    let e = Error::Unreachable {
        distance: 17.323105957073633,
        min: 0.07999999999999996,
        max: 1.1800000000000002,
    };
    assert_eq!(
        e.to_string(),
        "unreachable: the wrist target is 17.32 m from the shoulder, \
         the arm reaches from 0.08 m to 1.18 m"
    );
    let e = Error::JointLimit {
        joint: 4,
        value: 1.8313340023572298,
        min: -1.0471975511965976,
        max: 1.0471975511965976,
    };
    assert_eq!(
        e.to_string(),
        "joint 4 would be at 1.831 rad (104.9 deg), outside its range [-1.047, 1.047] rad \
         ([-60, 60] deg)"
    );
    let e = Error::NotARotation {
        orthogonality_error: 1e300,
        determinant: -1e300,
        tolerance: 1e-6,
    };
    let s = e.to_string();
    assert!(
        s.len() < 120 && s.contains("1e300") && s.contains("1e-6"),
        "{s}"
    );
    // A real one from the solver: the value in the message is the field's,
    // shortened.
    let arm = Arm::melarm(Side::Right);
    match ik_wrist(&arm, &Vec3::new(10.0, 10.0, 10.0), Swivel::Lowest) {
        Err(e @ Error::Unreachable { distance, .. }) => {
            assert_eq!(distance, 300f64.sqrt());
            assert!(e.to_string().contains("17.32 m"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    match ik_wrist(&arm, &Vec3::new(1e300, 0.0, 0.0), Swivel::Lowest) {
        Err(e @ Error::Unreachable { distance, .. }) => {
            assert_eq!(distance, 1e300);
            assert!(e.to_string().len() < 120, "{e}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn swivel_angles_beyond_1e6_rad_are_refused() {
    let arm = Arm::melarm(Side::Right).without_limits();
    let k = Mat3::identity();
    let p = Vec3::new(0.2, 0.5, -1.2);
    assert_eq!(melarm_core::MAX_SWIVEL, 1e6);
    for phi in [1e6 + 1.0, -2e6, 1e16, 1e300] {
        match ik(&arm, Target::Hand, &p, &k, Swivel::Angle(phi)) {
            Err(
                e @ Error::InvalidParameter {
                    name: "swivel",
                    value,
                    ..
                },
            ) => {
                assert_eq!(value, phi);
                assert!(e.to_string().len() < 120, "{e}");
            }
            other => panic!("{phi}: {other:?}"),
        }
        assert!(matches!(
            ik_wrist(&arm, &p, Swivel::Angle(phi)),
            Err(Error::InvalidParameter { name: "swivel", .. })
        ));
        assert!(matches!(
            ik_all(&arm, Target::Hand, &p, &k, phi),
            Err(Error::InvalidParameter { name: "swivel", .. })
        ));
    }
    for phi in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            ik(&arm, Target::Hand, &p, &k, Swivel::Angle(phi)),
            Err(Error::NonFinite { what: "swivel" })
        ));
        assert!(matches!(
            ik_all(&arm, Target::Hand, &p, &k, phi),
            Err(Error::NonFinite { what: "swivel" })
        ));
    }
    // Up to the bound: the angle modulo 2 pi.
    let phi = 1e6;
    let far = ik(&arm, Target::Hand, &p, &k, Swivel::Angle(phi)).unwrap();
    let wrapped = phi.rem_euclid(std::f64::consts::TAU);
    let near = ik(&arm, Target::Hand, &p, &k, Swivel::Angle(wrapped)).unwrap();
    assert!((far.q - near.q).amax() < 1e-8, "{:?} {:?}", far.q, near.q);
}
