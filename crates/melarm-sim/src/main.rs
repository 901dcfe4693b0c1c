//! The `melarm` command line: see [`melarm_sim::cli_main`].
fn main() {
    std::process::exit(melarm_sim::cli_main(std::env::args()));
}
