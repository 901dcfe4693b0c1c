//! The `melarm` command line: see [`melarm_cli::cli_main`].
fn main() {
    std::process::exit(melarm_cli::cli_main(std::env::args()));
}
