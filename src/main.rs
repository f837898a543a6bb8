//! The `gabornorm` command: see `gabornorm --help`.

use clap::Parser;

fn main() {
    let cli = gabornorm::cli::Cli::parse();
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .init();
    match gabornorm::cli::run(cli) {
        Ok(true) => {}
        Ok(false) => std::process::exit(1),
        Err(error) => {
            eprintln!("gabornorm: {error}");
            std::process::exit(1);
        }
    }
}
