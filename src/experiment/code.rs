//! The identity of the running code, for caches: results cached by another build are
//! never served. The executable's own SHA-256 changes with any change to the code that
//! went into it (ours or a dependency's), whatever the version number says.

use anyhow::{Context, Result};
use sha2::{Digest, Sha256};
use std::sync::OnceLock;

/// `feedlab VERSION build SHA256-PREFIX` of this executable (hashed once per process).
pub fn identity() -> Result<&'static str> {
    static ID: OnceLock<String> = OnceLock::new();
    if let Some(id) = ID.get() {
        return Ok(id);
    }
    let exe = std::env::current_exe().context("locating the running executable")?;
    // Streamed: a debug build is hundreds of MB, which would otherwise be a process's peak memory.
    let mut hasher = Sha256::new();
    let mut file = std::fs::File::open(&exe).with_context(|| format!("opening {} to identify the build", exe.display()))?;
    std::io::copy(&mut file, &mut hasher).with_context(|| format!("reading {} to identify the build", exe.display()))?;
    let hash: String = hasher.finalize().iter().take(12).map(|b| format!("{b:02x}")).collect();
    Ok(ID.get_or_init(|| format!("feedlab {} build {hash}", env!("CARGO_PKG_VERSION"))))
}

/// A cache entry's key: the SHA-256, in hex, of `parts` each followed by a zero byte (so
/// that no two lists of parts give the same bytes).
pub fn cache_key(parts: &[&str]) -> String {
    let mut h = Sha256::new();
    for part in parts {
        h.update(part.as_bytes());
        h.update([0]);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}
