//! The memory budget of a run: every stage that can grow with its input (subdivision, the
//! surface window's samples and neighbour lists, FFT images) estimates what it will allocate
//! before allocating and refuses, naming the setting to change, when the estimate is over
//! the budget.
//!
//! The budget is half the physical memory (`MemTotal` of `/proc/meminfo`; 8 GiB assumed
//! where it cannot be read) or half the address-space limit (`ulimit -v`) when that is
//! lower, or `GABORNORM_MEMORY_BUDGET` (bytes, or with a `K`, `M` or `G` suffix, powers of
//! 1024). Work is refused on estimates, so a run stays under the budget by a margin, not
//! exactly; the largest allocations also go through [`try_vec`], so that an allocator's
//! refusal is an error, not an abort.

use std::path::Path;
use std::sync::OnceLock;

use crate::error::{Change, Error, Remedy, Result, Setting};

/// The environment variable that sets the budget.
pub const BUDGET_VAR: &str = "GABORNORM_MEMORY_BUDGET";

/// Parses a size: bytes, or a number with a `K`, `M` or `G` suffix (powers of 1024).
pub fn parse_bytes(text: &str) -> Option<u64> {
    let text = text.trim();
    let (number, unit) = match text.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => (&text[..i], text[i..].trim_end_matches(['B', 'b', 'i'])),
        None => (text, ""),
    };
    let scale: u64 = match unit.to_ascii_uppercase().as_str() {
        "" => 1,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        _ => return None,
    };
    let value: f64 = number.trim().parse().ok()?;
    (value.is_finite() && value >= 0.0).then_some((value * scale as f64) as u64)
}

fn physical_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// The soft address-space limit (`ulimit -v`), when one is set.
fn address_space_limit() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

/// The run's memory budget in bytes (read once per process).
pub fn memory_budget() -> u64 {
    static BUDGET: OnceLock<u64> = OnceLock::new();
    *BUDGET.get_or_init(|| {
        if let Some(bytes) = std::env::var(BUDGET_VAR)
            .ok()
            .as_deref()
            .and_then(parse_bytes)
        {
            return bytes;
        }
        let physical = physical_memory().unwrap_or(8 << 30);
        physical.min(address_space_limit().unwrap_or(u64::MAX)) / 2
    })
}

/// Refuses `what` when its estimated `bytes` exceed the budget; `remedies` say which
/// settings to change (and to what); raising the budget is always offered last.
pub fn check(what: &str, bytes: u64, remedies: impl FnOnce() -> Vec<Remedy>) -> Result<()> {
    let budget = memory_budget();
    if bytes <= budget {
        return Ok(());
    }
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    let mut remedies = remedies();
    remedies.push(Remedy::new(
        Setting::MemoryBudget,
        Change::Raise {
            from: gib(budget),
            to: gib(bytes) * 1.1,
            unit: " GiB",
        },
    ));
    Err(Error::too_large(
        format!(
            "{what} would need about {}, over the memory budget of {}",
            human(bytes),
            human(budget)
        ),
        remedies,
    ))
}

/// Refuses an image of `width x height` whose work takes about `bytes_per_pixel` per pixel
/// when it does not fit the budget, offering the largest square side that would.
pub fn check_image(what: &str, width: u32, height: u32, bytes_per_pixel: u64) -> Result<()> {
    let pixels = u64::from(width) * u64::from(height);
    check(
        &format!("{what} at {width}x{height}"),
        pixels.saturating_mul(bytes_per_pixel),
        || {
            let fits = (memory_budget() as f64 / bytes_per_pixel as f64)
                .sqrt()
                .floor();
            vec![Remedy::new(
                Setting::ImageSize,
                Change::Lower {
                    from: f64::from(width.max(height)),
                    to: fits.min(f64::from(width.max(height))),
                    unit: " pixels",
                },
            )]
        },
    )
}

/// What `path` is when it exists but is not a regular file (links followed): "a FIFO", "a
/// directory", "a character device"...; `None` for a regular file or a missing path. Checked
/// before a file is opened: opening a FIFO blocks until something writes to it.
pub fn not_regular(path: &Path) -> Option<&'static str> {
    let kind = std::fs::metadata(path).ok()?.file_type();
    if kind.is_file() {
        return None;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return Some("a FIFO");
        }
        if kind.is_socket() {
            return Some("a socket");
        }
        if kind.is_char_device() {
            return Some("a character device");
        }
        if kind.is_block_device() {
            return Some("a block device");
        }
    }
    Some(if kind.is_dir() {
        "a directory"
    } else {
        "a special file"
    })
}

/// The bytes of the regular file `path`, refused when it is longer than `max` bytes (checked
/// before reading, and the read is capped, so a file growing meanwhile cannot exceed it);
/// `limit` names where `max` comes from, and `error` makes the error about the file (a mesh,
/// an image). Anything but a regular file is refused before it is opened ([`not_regular`]).
pub fn read_bounded(
    path: &Path,
    max: u64,
    limit: &str,
    error: impl Fn(&Path, String) -> Error,
) -> Result<Vec<u8>> {
    use std::io::Read;
    if let Some(kind) = not_regular(path) {
        return Err(error(path, format!("not a regular file ({kind})")));
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(error(path, "not a regular file".into()));
    }
    if meta.len() > max {
        return Err(error(
            path,
            format!(
                "the file has {} bytes, more than {limit} ({max})",
                meta.len()
            ),
        ));
    }
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(meta.len() as usize)
        .map_err(|_| error(path, format!("cannot allocate {} bytes", meta.len())))?;
    file.take(max.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max {
        return Err(error(
            path,
            format!("the file grew past the {max} bytes allowed while it was read"),
        ));
    }
    Ok(bytes)
}

/// Allocates a vector for `len` elements, or fails with an error naming `what` instead of
/// aborting the process when the allocator refuses.
pub fn try_vec<T: Clone>(what: &str, len: usize, value: T) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        Error::too_large(
            format!(
                "{what}: the allocation of {} failed",
                human((len as u64).saturating_mul(size_of::<T>() as u64))
            ),
            vec![],
        )
    })?;
    v.resize(len, value);
    Ok(v)
}

/// `bytes` with a binary unit, e.g. `1.5 GiB`.
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else if b >= (1u64 << 20) as f64 {
        format!("{:.0} MiB", b / (1u64 << 20) as f64)
    } else {
        format!("{:.0} KiB", b / 1024.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_suffixes() {
        assert_eq!(parse_bytes("1024"), Some(1024));
        assert_eq!(parse_bytes("2K"), Some(2048));
        assert_eq!(parse_bytes("1.5 GiB"), Some(3 << 29));
        assert_eq!(parse_bytes("512m"), Some(512 << 20));
        assert_eq!(parse_bytes("lots"), None);
        assert_eq!(parse_bytes("-1G"), None);
        assert_eq!(human(3 << 29), "1.5 GiB");
    }

    #[test]
    fn the_budget_refuses_with_advice() {
        assert!(check("a tiny thing", 1, || unreachable!()).is_ok());
        let e = check("everything", u64::MAX, || {
            vec![Remedy::new(Setting::ImageSize, Change::Reduce)]
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("everything")
                && e.contains("lower the image size, or raise the memory budget"),
            "{e}"
        );
        assert!(try_vec("a galaxy", usize::MAX / 2, 0u8).is_err());
    }
}
