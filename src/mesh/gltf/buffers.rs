//! Buffers and the URIs they come from: the GLB binary chunk, base64 or percent-encoded data
//! URIs, and external files under the loader's [`ExternalFiles`] policy.

use std::path::{Path, PathBuf};

use super::Loader;
use crate::Result;
use crate::mesh::{ExternalFiles, Unresolved};

fn uri_scheme(uri: &str) -> Option<&str> {
    let colon = uri.find(':')?;
    let scheme = &uri[..colon];
    // A one-letter "scheme" is a Windows drive letter.
    (scheme.len() > 1
        && scheme
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)))
    .then_some(scheme)
}

fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// Decodes standard or URL-safe base64, ignoring whitespace; padding is optional.
fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0u32;
    let mut padding = false;
    for (pos, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding = true;
                continue;
            }
            b' ' | b'\t' | b'\r' | b'\n' => continue,
            _ => return Err(format!("invalid base64 character at position {pos}")),
        };
        if padding {
            return Err(format!("base64 data continues after '=' at position {pos}"));
        }
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        return Err("truncated base64 data".into());
    }
    Ok(out)
}

impl Loader<'_> {
    /// Loads buffer `b` (GLB chunk, data URI or external file) unless already loaded.
    pub(super) fn ensure_buffer(&mut self, b: usize) -> Result<()> {
        if self.buffers.get(b).is_some_and(Option::is_some) {
            return Ok(());
        }
        let root = self.root;
        let buffer = root.buffers.get(b).ok_or_else(|| {
            self.err(format!(
                "buffer {b} does not exist ({} buffers)",
                root.buffers.len()
            ))
        })?;
        let declared = buffer.byte_length.0;
        if declared > self.options.max_file_bytes {
            return Err(self.err(format!(
                "buffer {b} declares {declared} bytes, over the limit of {} (LoadOptions::max_file_bytes)",
                self.options.max_file_bytes
            )));
        }
        let data = match buffer.uri.as_deref() {
            None => match (b, self.bin) {
                // The BIN chunk is padded to 4 bytes.
                (0, Some(bin)) if (bin.len() as u64) < declared.saturating_add(4) => bin.to_vec(),
                (0, Some(bin)) => {
                    return Err(self.err(format!(
                        "buffer 0 declares {declared} bytes, but the GLB binary chunk holds {}",
                        bin.len()
                    )));
                }
                _ => {
                    let meshopt = self
                        .value
                        .get("buffers")
                        .and_then(|v| v.get(b))
                        .and_then(|v| v.get("extensions"))
                        .and_then(|v| v.get("EXT_meshopt_compression"))
                        .is_some();
                    return Err(self.err(if meshopt {
                        format!(
                            "buffer {b} is a placeholder for EXT_meshopt_compression data, \
                             which gabornorm does not support"
                        )
                    } else {
                        format!("buffer {b} has no uri and there is no GLB binary chunk")
                    }));
                }
            },
            Some(uri) => self.read_uri(
                &format!("buffer {b}"),
                uri,
                self.options.max_file_bytes,
                Some(declared),
            )?,
        };
        if (data.len() as u64) < declared {
            return Err(self.err(format!(
                "buffer {b} has {} bytes, but the file declares {declared}",
                data.len()
            )));
        }
        if let Some(slot) = self.buffers.get_mut(b) {
            *slot = Some(data);
        }
        Ok(())
    }

    /// The bytes at `uri` of the object `item` names ("buffer 3"): a data URI, or a file the
    /// loader options allow, read up to `limit` bytes. With `exact`, any other length is an
    /// error (a buffer's `byteLength`).
    pub(super) fn read_uri(
        &self,
        item: &str,
        uri: &str,
        limit: u64,
        exact: Option<u64>,
    ) -> Result<Vec<u8>> {
        let b = item;
        let cap = exact.unwrap_or(limit);
        let checked = |data: Vec<u8>, what: &str| match exact {
            Some(declared) if data.len() as u64 != declared => Err(self.err(format!(
                "{b}: {what} holds {} bytes, but byteLength declares {declared}",
                data.len()
            ))),
            _ if data.len() as u64 > limit => Err(self.err(format!(
                "{b}: {what} holds {} bytes, over the limit of {limit} \
                 (LoadOptions::max_file_bytes)",
                data.len()
            ))),
            _ => Ok(data),
        };
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((header, payload)) = rest.split_once(',') else {
                return Err(self.err(format!("{b}: malformed data URI (no ',')")));
            };
            let data = if header.ends_with(";base64") {
                base64_decode(payload)
                    .map_err(|e| self.err(format!("{b}: bad base64 data URI: {e}")))?
            } else {
                percent_decode(payload)
            };
            return checked(data, "the data URI");
        }
        let relative = match uri_scheme(uri) {
            Some("file") => uri
                .strip_prefix("file://")
                .or_else(|| uri.strip_prefix("file:"))
                .unwrap_or(uri),
            Some(scheme) => {
                return Err(self.err(format!(
                    "{b}: unsupported URI scheme '{scheme}:' in '{uri}'"
                )));
            }
            None => uri,
        };
        let decoded = String::from_utf8(percent_decode(relative))
            .map_err(|_| self.err(format!("{b}: URI '{uri}' is not valid UTF-8")))?;
        let file = self.external_file(b, uri, Path::new(&decoded))?;
        let data = crate::mesh::read_bounded(&file, cap, "the byteLength or the file size limit")
            .map_err(|e| self.err(format!("cannot read {b} '{uri}': {e}")))?;
        checked(data, &format!("'{uri}'"))
    }

    /// The file an external buffer's URI names, if the loader options allow it: with
    /// [`ExternalFiles::InsideAssetFolder`], a relative path without `..` that resolves
    /// (symlinks followed) to a regular file inside the asset's folder.
    fn external_file(&self, b: &str, uri: &str, path: &Path) -> Result<PathBuf> {
        let refuse = |why: &str| {
            Err(self.err(format!(
                "{b}: external file '{uri}' refused: {why} (the loader's external-file \
                 policy: `LoadOptions::external_files`)"
            )))
        };
        let policy = self.options.external_files;
        let resolved = match (policy, self.base_dir) {
            (ExternalFiles::Forbidden, _) => return refuse("external files are not allowed"),
            (ExternalFiles::Anywhere, None) if path.is_absolute() => {
                policy.resolve(Path::new("/"), path)
            }
            (_, None) => {
                return Err(self.err(format!(
                    "{b}: external file '{uri}' but no folder to resolve it in"
                )));
            }
            (_, Some(dir)) => policy.resolve(dir, path),
        };
        match resolved {
            Ok(file) => Ok(file),
            Err(Unresolved::Refused(why)) => refuse(&why),
            Err(Unresolved::Unreadable(why)) => Err(self.err(format!("{b} '{uri}': {why}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVs\nbG8h").unwrap(), b"hello!");
        assert_eq!(base64_decode("").unwrap(), b"");
        assert!(base64_decode("aGV*").is_err());
        assert!(base64_decode("a").is_err());
        assert!(base64_decode("aG=Vs").is_err());
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin"), b"a b.bin");
        assert_eq!(percent_decode("100%"), b"100%");
        assert_eq!(percent_decode("%4"), b"%4");
        assert_eq!(percent_decode("%zz"), b"%zz");
    }
}
