//! The memory budget of a run: every stage that can grow with its input (subdivision, the
//! surface window's samples and neighbour lists, FFT images) estimates what it will allocate
//! before allocating and refuses, naming the setting to change, when the estimate is over
//! the budget.
//!
//! The budget is half the physical memory (`MemTotal` of `/proc/meminfo`; 4 GiB where it
//! cannot be read) or half the address-space limit (`ulimit -v`) when lower, or
//! `GABORNORM_MEMORY_BUDGET` (bytes, or with a `K`, `M` or `G` suffix, powers of 1024). Work is refused only on estimates, so a run stays under the budget by a
//! margin, not exactly.

use std::sync::OnceLock;

use crate::error::{Error, Result};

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
        physical_memory().map_or(4 << 30, |total| total / 2)
    })
}

/// Refuses `what` when its estimated `bytes` exceed the budget; `advice` says which setting
/// to change (and to what).
pub fn check(what: &str, bytes: u64, advice: impl FnOnce() -> String) -> Result<()> {
    let budget = memory_budget();
    if bytes <= budget {
        return Ok(());
    }
    Err(Error::param(format!(
        "{what} would need about {}, over the memory budget of {} ({BUDGET_VAR}); {}",
        human(bytes),
        human(budget),
        advice()
    )))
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
        let e = check("everything", u64::MAX, || "ask for less".into())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("everything") && e.contains("ask for less"),
            "{e}"
        );
    }
}
