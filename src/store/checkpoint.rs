//! Checkpoint files: the serialized state of one replica in progress, written atomically
//! (`store::atomic`) and verified when read, so that a torn, truncated or
//! foreign file is refused, never resumed from.
//!
//! ```text
//! magic "WETFOAM-CKPT" | format u32 LE | length u64 LE | postcard(Header) postcard(state) | BLAKE3 (32 bytes)
//! ```
//! The hash covers every byte before it. The store knows the layout, not what the state means.

use super::error::StoreError;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::Path;

const MAGIC: &[u8; 12] = b"WETFOAM-CKPT";
/// Bumped whenever the layout or the serialized state changes shape.
pub const FORMAT: u32 = 2;
const PREFIX: usize = MAGIC.len() + 4 + 8;

/// What a checkpoint says about itself, readable without trusting the state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Header {
    pub run_id: String,
    /// The build that wrote it, as the engine's fingerprint (`sweep::checkpointed::program`):
    /// a resumed run is bit-identical to an uninterrupted one only under the same engine.
    pub program: String,
    /// A hash of everything the run's future depends on (parameters and output schedule).
    pub spec_hash: String,
    pub t_star: f64,
    pub bubbles: u64,
    /// Seconds since the Unix epoch when written.
    pub written_unix: u64,
}

/// Seconds since the Unix epoch now (what `Header::written_unix` holds).
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("{path}: not a wetfoam checkpoint or truncated ({why})")]
    Corrupt { path: String, why: String },
    #[error("{path}: checkpoint format {found}, this build reads format {FORMAT}")]
    Format { path: String, found: u32 },
}

/// Write `state` under `header` to `path` atomically.
pub fn write<T: Serialize>(path: &Path, header: &Header, state: &T) -> Result<(), StoreError> {
    let mut body = postcard::to_stdvec(header).expect("a header serializes");
    postcard::to_io(state, &mut body).expect("the state serializes into memory");
    let mut bytes = Vec::with_capacity(PREFIX + body.len() + 32);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&body);
    let hash = blake3::hash(&bytes);
    bytes.extend_from_slice(hash.as_bytes());

    super::atomic::write_bytes(path, &bytes)
}

/// Remove a checkpoint that has served (absent is fine).
pub fn remove(path: &Path) -> Result<(), StoreError> {
    super::atomic::remove_if_present(path)
}

fn verified(path: &Path) -> Result<Vec<u8>, CheckpointError> {
    let shown = || path.display().to_string();
    let bytes = std::fs::read(path).map_err(|cause| CheckpointError::Io { path: shown(), cause })?;
    let corrupt = |why: &str| CheckpointError::Corrupt {
        path: shown(),
        why: why.into(),
    };
    if bytes.len() < PREFIX + 32 || &bytes[..MAGIC.len()] != MAGIC {
        return Err(corrupt("no checkpoint header"));
    }
    let format = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes"));
    if format != FORMAT {
        return Err(CheckpointError::Format {
            path: shown(),
            found: format,
        });
    }
    let len = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    // a damaged length must not overflow the sum
    let announced = usize::try_from(len).ok().and_then(|l| l.checked_add(PREFIX + 32));
    if announced != Some(bytes.len()) {
        return Err(corrupt(&format!(
            "{} bytes, the header announces {} of content",
            bytes.len(),
            len
        )));
    }
    let len = len as usize;
    let (content, hash) = bytes.split_at(PREFIX + len);
    if blake3::hash(content).as_bytes() != hash {
        return Err(corrupt("checksum mismatch"));
    }
    Ok(bytes)
}

/// Read only the header (the whole file is still verified).
pub fn read_header(path: &Path) -> Result<Header, CheckpointError> {
    let bytes = verified(path)?;
    let (h, _) = postcard::take_from_bytes::<Header>(&bytes[PREFIX..]).map_err(|e| CheckpointError::Corrupt {
        path: path.display().to_string(),
        why: format!("header: {e}"),
    })?;
    Ok(h)
}

/// Read and verify a checkpoint.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<(Header, T), CheckpointError> {
    let bytes = verified(path)?;
    let bad = |what: &str, e: postcard::Error| CheckpointError::Corrupt {
        path: path.display().to_string(),
        why: format!("{what}: {e}"),
    };
    let body = &bytes[PREFIX..bytes.len() - 32];
    let (h, rest) = postcard::take_from_bytes::<Header>(body).map_err(|e| bad("header", e))?;
    let (state, rest) = postcard::take_from_bytes::<T>(rest).map_err(|e| bad("state", e))?;
    if !rest.is_empty() {
        return Err(CheckpointError::Corrupt {
            path: path.display().to_string(),
            why: format!("{} bytes after the state", rest.len()),
        });
    }
    Ok((h, state))
}
