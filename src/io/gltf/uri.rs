//! A glTF buffer's bytes from its URI: base64 `data:` URIs and files relative to the glTF's folder.

use std::fs;
use std::path::{Path, PathBuf};

pub(super) enum UriError {
    Io(PathBuf, std::io::Error),
    Other(String),
}

/// A buffer's bytes from its URI: a base64 `data:` URI, or a file relative to the glTF's folder.
/// A relative URI must stay inside that folder (the glTF spec's relative references resolve
/// against the asset's location): an absolute path, any scheme but `data:` or a `..` that climbs
/// out of it is refused, so a file handed to hymesh cannot make it read others.
pub(super) fn load_uri(uri: &str, base: &Path) -> std::result::Result<Vec<u8>, UriError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) =
            rest.split_once(";base64,").ok_or_else(|| UriError::Other("only base64 data URIs are supported".into()))?;
        return base64_decode(payload).ok_or_else(|| UriError::Other("malformed base64 in its data URI".into()));
    }
    if uri.contains(':') {
        return Err(UriError::Other(format!(
            "unsupported URI {uri:?} (only data: URIs and files relative to the glTF's folder)"
        )));
    }
    let rel = percent_decode(uri).ok_or_else(|| UriError::Other(format!("malformed URI {uri:?}")))?;
    let rel = Path::new(&rel);
    // Lexically inside the folder: no root, no prefix, and never more `..` than names before it.
    let mut depth = 0i64;
    for c in rel.components() {
        match c {
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => depth -= 1,
            std::path::Component::RootDir | std::path::Component::Prefix(_) => depth = -1,
        }
        if depth < 0 {
            return Err(UriError::Other(format!("URI {uri:?} points outside the glTF's folder")));
        }
    }
    // (A symbolic link placed in the folder is followed: that is the user's own choice.)
    let p = base.join(rel);
    fs::read(&p).map_err(|e| UriError::Io(p, e))
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let h = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(h, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Standard base64 (padding optional, ASCII whitespace ignored).
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let body = s.trim_end_matches(|c: char| c == '=' || c.is_ascii_whitespace());
    let mut out = Vec::with_capacity(body.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in body.bytes().filter(|c| !c.is_ascii_whitespace()) {
        acc = (acc << 6) | val(c)?;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    (bits < 6).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_and_percent() {
        assert_eq!(base64_decode("aGVsbG8gd29ybGQ=").unwrap(), b"hello world");
        assert_eq!(base64_decode("aGVsbG8gd29ybGQ").unwrap(), b"hello world");
        assert_eq!(base64_decode("AAECAwQ=").unwrap(), [0, 1, 2, 3, 4]);
        assert_eq!(base64_decode("").unwrap(), b"");
        assert!(base64_decode("a").is_none());
        assert!(base64_decode("a*bc").is_none());
        assert_eq!(percent_decode("my%20model.bin").unwrap(), "my model.bin");
        assert!(percent_decode("x%2").is_none());
    }
}
