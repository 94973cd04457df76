//! The file-system edge: reading clips with the path in every error, and writing files
//! atomically (a temporary file beside the target, synced, then renamed over it), so that an
//! interrupted export never leaves a half-written file.

use crate::formats::{BvhError, BvhFile, read_bvh, write_bvh};
use crate::model::Clip;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{}: {cause}", path.display())]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("{}: {cause}", path.display())]
    Bvh { path: PathBuf, cause: BvhError },
    #[error("{}: unsupported file type (expected .bvh)", path.display())]
    Unsupported { path: PathBuf },
    #[error("{}: refusing to overwrite the input file (pass --force to allow it)", path.display())]
    WouldOverwriteInput { path: PathBuf },
}

/// Reads a BVH clip from a path.
pub fn read_clip(path: &Path) -> Result<BvhFile, FileError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if ext.as_deref() != Some("bvh") {
        return Err(FileError::Unsupported { path: path.to_owned() });
    }
    let bytes = std::fs::read(path).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    read_bvh(&bytes).map_err(|cause| FileError::Bvh { path: path.to_owned(), cause })
}

/// True when both paths name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let io_err = |cause| FileError::Io { path: path.to_owned(), cause };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}

/// Writes a clip as BVH atomically.
pub fn write_clip(path: &Path, clip: &Clip) -> Result<(), FileError> {
    write_atomic(path, write_bvh(clip).as_bytes())
}
