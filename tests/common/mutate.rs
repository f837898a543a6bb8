//! The fuzz targets' mutator (`tests/fuzz.rs`, `app/tests/fuzz.rs`): bit flips, bytes set
//! or inserted, ranges deleted or duplicated, truncation, a number token replaced by an
//! extreme value, a 32-bit field overwritten.

use proptest::prelude::*;

/// Values a number token is replaced by: limits of f32, u32, i32, f64 and their neighbours.
pub const EXTREMES: [&str; 16] = [
    "0",
    "-0",
    "-1",
    "1e38",
    "-3.5e38",
    "1e-45",
    "nan",
    "inf",
    "4294967295",
    "4294967296",
    "-2147483649",
    "18446744073709551616",
    "1e308",
    "2147483647",
    "65535",
    "0.5",
];

#[derive(Clone, Debug)]
pub enum Mutation {
    Flip { at: usize, bit: u8 },
    Set { at: usize, byte: u8 },
    Insert { at: usize, bytes: Vec<u8> },
    Delete { at: usize, len: usize },
    Duplicate { at: usize, len: usize, to: usize },
    Truncate { at: usize },
    Number { at: usize, value: usize },
    Word { at: usize, value: u32 },
}

pub fn mutation() -> impl Strategy<Value = Mutation> {
    let at = any::<usize>();
    prop_oneof![
        (at, 0u8..8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (at, any::<u8>()).prop_map(|(at, byte)| Mutation::Set { at, byte }),
        (at, proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (at, 1usize..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (at, 1usize..256, any::<usize>()).prop_map(|(at, len, to)| Mutation::Duplicate {
            at,
            len,
            to
        }),
        at.prop_map(|at| Mutation::Truncate { at }),
        (at, 0..EXTREMES.len()).prop_map(|(at, value)| Mutation::Number { at, value }),
        (
            at,
            prop_oneof![
                Just(0u32),
                Just(1),
                Just(u32::MAX),
                Just(0x7fff_ffff),
                Just(0x8000_0000),
                any::<u32>()
            ]
        )
            .prop_map(|(at, value)| Mutation::Word { at, value }),
    ]
}

/// `bytes` with `mutations` applied in order (positions taken modulo the current length).
pub fn mutate(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        let len = bytes.len();
        let pos = |at: usize| if len == 0 { 0 } else { at % len };
        match m {
            Mutation::Flip { at, bit } if len > 0 => bytes[pos(*at)] ^= 1 << bit,
            Mutation::Set { at, byte } if len > 0 => bytes[pos(*at)] = *byte,
            Mutation::Insert { at, bytes: new } => {
                let p = pos(*at);
                bytes.splice(p..p, new.iter().copied());
            }
            Mutation::Delete { at, len: n } if len > 0 => {
                let p = pos(*at);
                bytes.drain(p..(p + n).min(len));
            }
            Mutation::Duplicate { at, len: n, to } if len > 0 => {
                let p = pos(*at);
                let chunk: Vec<u8> = bytes[p..(p + n).min(len)].to_vec();
                let q = pos(*to);
                bytes.splice(q..q, chunk);
            }
            Mutation::Truncate { at } => bytes.truncate(pos(*at)),
            Mutation::Number { at, value } => {
                // The first number token at or after `at` (wrapping around).
                let is_number = |b: u8| b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'e';
                let start = (0..len)
                    .map(|k| (pos(*at) + k) % len)
                    .find(|&k| bytes[k].is_ascii_digit() && (k == 0 || !is_number(bytes[k - 1])));
                if let Some(start) = start {
                    let end = (start..len).find(|&k| !is_number(bytes[k])).unwrap_or(len);
                    bytes.splice(start..end, EXTREMES[*value].bytes());
                }
            }
            Mutation::Word { at, value } if len >= 4 => {
                let p = pos(*at).min(len - 4);
                bytes[p..p + 4].copy_from_slice(&value.to_le_bytes());
            }
            _ => {}
        }
    }
    bytes
}
