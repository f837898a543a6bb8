//! The `gabornorm` command: see `gabornorm --help`. A client of the library like any other
//! application; the commands live in `src/cli/`.

mod cli;

use clap::Parser;

fn main() {
    let cli = cli::Cli::parse();
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .init();
    match cli::run(cli) {
        Ok(true) => {}
        Ok(false) => std::process::exit(1),
        Err(error) => {
            eprintln!("gabornorm: {error}");
            std::process::exit(1);
        }
    }
}
