use melarm_core::*;
fn main() {
    let arm = Arm::melarm(Side::Right);
    let which = std::env::args().nth(1).unwrap_or_default();
    let n = 2_000_000;
    let mut acc = 0.0;
    let qs: Vec<Joints> = (0..64)
        .map(|i| {
            let t = i as f64 * 0.1;
            Joints::from([
                0.3 * t.sin(),
                -0.4 + 0.1 * t.cos(),
                0.2,
                0.8 + 0.1 * t.sin(),
                0.1,
                0.2 * t.cos(),
                -0.1,
            ])
        })
        .collect();
    let m: Vec<Joints> = qs
        .iter()
        .map(|q| {
            gravity_torques(&arm, q).unwrap()
                + external_torques(&arm, q, &Vec3::new(1.0, 2.0, 3.0)).unwrap()
        })
        .collect();
    let poses: Vec<Pose> = qs.iter().map(|q| fk(&arm, q).unwrap()).collect();
    let t = std::time::Instant::now();
    for i in 0..n {
        let k = i & 63;
        match which.as_str() {
            "ef" => {
                acc += estimate_force(&arm, std::hint::black_box(&qs[k]), &m[k])
                    .unwrap()
                    .force
                    .x
            }
            "ik" => {
                acc += ik(
                    &arm.without_limits(),
                    Target::Hand,
                    std::hint::black_box(&poses[k].hand),
                    &poses[k].hand_rotation,
                    Swivel::Lowest,
                )
                .map(|s| s.q[0])
                .unwrap_or(0.0)
            }
            "ikw" => {
                acc += ik_wrist(
                    &arm.without_limits(),
                    std::hint::black_box(&poses[k].wrist),
                    Swivel::Lowest,
                )
                .map(|s| s.angles[0])
                .unwrap_or(0.0)
            }
            _ => acc += fk(&arm, std::hint::black_box(&qs[k])).unwrap().hand.x,
        }
    }
    println!("{} {:.1} ns", acc, t.elapsed().as_nanos() as f64 / n as f64);
}
