//! The `gabornorm` application, a client of the `gabornorm` library like any other: the
//! command line and its subcommands ([`cli`], the viewer in `cli::view`), the seed's
//! [`figures`], the [`demo`] scenes, the choice of the GPU or the CPU with the process-wide
//! GPU context ([`backend`]), the reports on stdout ([`stdout`]) and the cleanup of
//! interrupted writes ([`temp_files`]).
//! `src/main.rs` is the process entry: signals, logging, exit codes.

/// `println!` for the command's reports, which never panics on a closed or full stdout
/// ([`stdout`]).
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::stdout::line(format_args!($($arg)*))
    };
}

pub mod backend;
pub mod cli;
pub mod demo;
pub mod figures;
pub mod stdout;
pub mod temp_files;
