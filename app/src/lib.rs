//! The `gabornorm` application, a client of the `gabornorm` library like any other: the
//! command line and its subcommands ([`cli`], the viewer in `cli::view`), the seed's
//! [`figures`], the [`demo`] scenes, the choice of the GPU or the CPU with the process-wide
//! GPU context ([`backend`]), and the cleanup of interrupted writes ([`temp_files`]).
//! `src/main.rs` is the process entry: signals, logging, exit codes.

pub mod backend;
pub mod cli;
pub mod demo;
pub mod figures;
pub mod temp_files;
