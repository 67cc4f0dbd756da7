//! The scene's identity for checkpoints and shards: a hash of the bytes of every file it was
//! read from.
//!
//! Bytes, not paths: a scene copied to another machine (a cluster node's scratch disk, a
//! container's volume) has the same hash, and a scene whose OBJ changed under the same name
//! has another.

use anyhow::{Context, Result};
use sha2::{Digest, Sha256};
use std::path::PathBuf;

/// SHA-256, in hex, over each source file's length (8 bytes, little-endian) and bytes, in
/// reading order.
pub fn scene_hash(sources: &[PathBuf]) -> Result<String> {
    let mut hasher = Sha256::new();
    for path in sources {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        hasher.update((bytes.len() as u64).to_le_bytes());
        hasher.update(&bytes);
    }
    Ok(hex(&hasher.finalize()))
}

/// Bytes as lower-case hex digits.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
