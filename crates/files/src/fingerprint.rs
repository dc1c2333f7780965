//! Stable content hashes (64-bit FNV-1a) for cache keys: not security, just
//! the same key for the same content on every machine and version of Rust.

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// Continues a 64-bit FNV-1a hash `h` over `bytes`.
fn fnv1a_update(h: u64, bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(h, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// 64-bit FNV-1a over bytes (a stable content hash, not security).
pub fn fnv1a_bytes(bytes: &[u8]) -> u64 {
    fnv1a_update(FNV_OFFSET, bytes.iter().copied())
}

/// 64-bit FNV-1a over several strings, each closed by a 0xff byte (a stable
/// cache key, not security).
pub fn fnv1a(parts: &[&str]) -> u64 {
    parts.iter().fold(FNV_OFFSET, |h, part| {
        fnv1a_update(h, part.bytes().chain(std::iter::once(0xff)))
    })
}
