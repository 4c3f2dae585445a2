//! The `actor` binary: parses the command line and hands off to [`actor::cli`].

use clap::Parser;

fn main() {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    let cli = actor::cli::Cli::parse();
    if let Err(error) = actor::cli::run(cli) {
        eprintln!("error: {error:#}");
        std::process::exit(2);
    }
}
