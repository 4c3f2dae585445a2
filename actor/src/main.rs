//! The `actor` binary: parses the command line and hands off to [`actor::cli`].

use clap::Parser;

fn main() {
    let cli = actor::cli::Cli::parse();
    if let Err(error) = actor::cli::run(cli) {
        eprintln!("error: {error:#}");
        std::process::exit(2);
    }
}
