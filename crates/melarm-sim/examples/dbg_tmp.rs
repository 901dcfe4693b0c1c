use melarm_sim::*;
fn main() {
    for (y, z) in [(0.3, 0.5), (0.3, 0.6), (0.6, 0.5), (0.6, 0.6)] {
        let mut cfg = TransferConfig::default();
        cfg.layout.box_size = [0.4, y, z];
        cfg.goal[2] = cfg.layout.resting_z();
        match simulate_transfer(&cfg) {
            Ok(out) => println!("{y} {z}: {:?}", out.summary.failure_reason),
            Err(e) => println!("{y} {z}: refused {e}"),
        }
    }
}
