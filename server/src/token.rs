//! Bearer tokens: how a TCP client proves who it is.
//!
//! A token is 256 random bits from the operating system, written as
//! `rmuq_` and 64 hex digits so that it is easy to spot in a leaked file and
//! easy to paste. The store keeps only its SHA-256: a token is as strong as a
//! 256-bit key, so a plain hash (no salt, no slow KDF) is enough to make a
//! stolen database useless for calling the server, and it lets a request find
//! its token with one indexed lookup.

use sha2::{Digest, Sha256};

/// What every token starts with.
pub const PREFIX: &str = "rmuq_";
/// Hex digits after the prefix (256 bits).
const HEX_DIGITS: usize = 64;

/// A fresh token's text, shown once to whoever created it.
pub fn generate() -> std::io::Result<String> {
    let mut bits = [0u8; 32];
    getrandom::fill(&mut bits).map_err(|e| std::io::Error::other(format!("no random bits from the system: {e}")))?;
    Ok(format!("{PREFIX}{}", hex(&bits)))
}

/// The SHA-256 of a token's text: what the store keeps.
pub fn hash(token: &str) -> [u8; 32] {
    Sha256::digest(token.as_bytes()).into()
}

/// Whether `token` has the form [`generate`] writes (checked before any
/// lookup, so that a mistyped header gets its own error).
pub fn well_formed(token: &str) -> bool {
    token.strip_prefix(PREFIX).is_some_and(|h| h.len() == HEX_DIGITS && h.bytes().all(|b| b.is_ascii_hexdigit()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_well_formed_distinct_and_hash_to_sha256() {
        let (a, b) = (generate().unwrap(), generate().unwrap());
        assert!(well_formed(&a) && well_formed(&b) && a != b);
        assert_eq!(a.len(), PREFIX.len() + HEX_DIGITS);
        // The SHA-256 test vector of "abc" (FIPS 180-2).
        assert_eq!(hex(&hash("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        assert_ne!(hash(&a), hash(&b));
    }

    #[test]
    fn malformed_tokens_are_told_apart() {
        assert!(!well_formed(""));
        assert!(!well_formed("rmuq_"));
        assert!(!well_formed(&format!("rmuq_{}", "g".repeat(64))));
        assert!(!well_formed(&format!("xmuq_{}", "a".repeat(64))));
        assert!(!well_formed(&format!("rmuq_{}", "a".repeat(63))));
        assert!(well_formed(&format!("rmuq_{}", "aF".repeat(32))));
    }
}
