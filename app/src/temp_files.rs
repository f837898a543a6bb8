//! Interrupted writes leave nothing behind: the command registers the places it writes into
//! ([`watch`]) and the SIGINT/SIGTERM handler removes this process's temporary files there
//! ([`remove_all`]). The library names its temporary files after the process id and keeps
//! no list of them (`gabornorm::image_io::remove_temporary_files_in`).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The folders this process writes outputs into.
static FOLDERS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Registers an output: the folder that holds it, and the output itself for commands that
/// write a folder (a file output is not a folder, and reading it as one finds nothing).
pub fn watch(output: &Path) {
    let parent = match output.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut folders = FOLDERS.lock().unwrap_or_else(|e| e.into_inner());
    for folder in [parent, output.to_path_buf()] {
        if !folders.contains(&folder) {
            folders.push(folder);
        }
    }
}

/// Removes this process's temporary files from every registered folder; returns how many.
pub fn remove_all() -> usize {
    let folders = FOLDERS.lock().unwrap_or_else(|e| e.into_inner());
    folders
        .iter()
        .map(|folder| gabornorm::image_io::remove_temporary_files_in(folder))
        .sum()
}
