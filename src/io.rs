//! The file-system edge: reading clips with the path in every error, and writing files
//! atomically (a temporary file beside the target, synced, then renamed over it), so that an
//! interrupted export never leaves a half-written file.
//!
//! Inputs are read only from regular files of at most [`MAX_INPUT_BYTES`] (a FIFO, a device or
//! a folder is refused before it is opened, so nothing blocks or reads without end). Outputs
//! are checked by [`check_outputs`] against every input, and every write refuses folders and
//! special files and writes through a symbolic link to the file it names. A temporary file
//! that an interrupted write leaves is removed by [`remove_temporary_files`], which the
//! program calls when it is stopped by a signal.

use crate::formats::{BvhError, BvhFile, read_bvh, write_bvh_to};
use crate::model::Clip;
use std::fs::{File, Metadata};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The largest input file read, bytes (2 GiB: five hours of a 120 fps take).
pub const MAX_INPUT_BYTES: u64 = 2 << 30;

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
    #[error("{}: no such file or folder", path.display())]
    NotFound { path: PathBuf },
    #[error("{}: this is {kind}, not a regular file; clips are read from regular files only", path.display())]
    NotAFile { path: PathBuf, kind: &'static str },
    #[error("{}: the file is {bytes} bytes, more than the {MAX_INPUT_BYTES} bytes (2 GiB) read at most", path.display())]
    TooLarge { path: PathBuf, bytes: u64 },
    #[error("{}: this is the input file {}; refusing to write over it", output.display(), input.display())]
    OutputIsInput { output: PathBuf, input: PathBuf },
    #[error("{}: cannot be written: {reason}", path.display())]
    BadOutput { path: PathBuf, reason: String },
}

/// Reads a BVH clip from a path.
pub fn read_clip(path: &Path) -> Result<BvhFile, FileError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if ext.as_deref() != Some("bvh") {
        check_input(path)?;
        return Err(FileError::Unsupported { path: path.to_owned() });
    }
    let bytes = read_input(path)?;
    read_bvh(&bytes).map_err(|cause| FileError::Bvh { path: path.to_owned(), cause })
}

/// What kind of file system node `m` is, for a message; `None` for a regular file.
fn special_kind(m: &Metadata) -> Option<&'static str> {
    let t = m.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("a special file")
}

/// Checks that `path` names a regular file (following symbolic links) of at most
/// [`MAX_INPUT_BYTES`], without opening it.
pub fn check_input(path: &Path) -> Result<Metadata, FileError> {
    let m = std::fs::metadata(path).map_err(|cause| match cause.kind() {
        std::io::ErrorKind::NotFound => FileError::NotFound { path: path.to_owned() },
        _ => FileError::Io { path: path.to_owned(), cause },
    })?;
    if let Some(kind) = special_kind(&m) {
        return Err(FileError::NotAFile { path: path.to_owned(), kind });
    }
    if m.len() > MAX_INPUT_BYTES {
        return Err(FileError::TooLarge { path: path.to_owned(), bytes: m.len() });
    }
    Ok(m)
}

/// The bytes of an input file: a regular file of at most [`MAX_INPUT_BYTES`]. A FIFO, a device,
/// a socket or a folder is refused before it is opened (and, should one be swapped in between,
/// it is opened without blocking and refused then).
pub fn read_input(path: &Path) -> Result<Vec<u8>, FileError> {
    let io_err = |cause| FileError::Io { path: path.to_owned(), cause };
    check_input(path)?;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(io_err)?;
    let m = file.metadata().map_err(io_err)?;
    if let Some(kind) = special_kind(&m) {
        return Err(FileError::NotAFile { path: path.to_owned(), kind });
    }
    let mut bytes = Vec::with_capacity(m.len().min(MAX_INPUT_BYTES) as usize);
    // A file that grows while it is read is still read only up to the limit.
    file.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes).map_err(io_err)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(FileError::TooLarge { path: path.to_owned(), bytes: bytes.len() as u64 });
    }
    Ok(bytes)
}

/// True when both paths name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => same_node(&x, &y),
        _ => false,
    }
}

#[cfg(unix)]
fn same_node(a: &Metadata, b: &Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_node(a: &Metadata, b: &Metadata) -> bool {
    a.len() == b.len() && a.modified().ok() == b.modified().ok() && a.created().ok() == b.created().ok()
}

/// Where a write to `path` lands: `path` itself, or, for a symbolic link, the file it names
/// (the link is kept and the file it names replaced). Refused: a folder, a special file
/// (FIFO, device, socket), a link that names no existing file, a path whose folder does not
/// exist.
pub fn output_target(path: &Path) -> Result<PathBuf, FileError> {
    let bad = |reason: String| FileError::BadOutput { path: path.to_owned(), reason };
    if path.as_os_str().is_empty() {
        return Err(bad("the path is empty".into()));
    }
    if path.as_os_str().to_string_lossy().ends_with(std::path::MAIN_SEPARATOR) {
        return Err(bad("it names a folder; give a file name".into()));
    }
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(path) {
            Ok(real) => real,
            Err(_) => {
                let to = std::fs::read_link(path).map(|t| t.display().to_string()).unwrap_or_default();
                return Err(bad(format!(
                    "it is a symbolic link to {to}, which does not exist; refusing to create a file through it"
                )));
            }
        },
        Ok(_) => path.to_owned(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let dir = parent_dir(path);
            match std::fs::metadata(dir) {
                Ok(m) if m.is_dir() => return Ok(path.to_owned()),
                Ok(_) => return Err(bad(format!("{} is not a folder", dir.display()))),
                Err(_) => return Err(bad(format!("the folder {} does not exist", dir.display()))),
            }
        }
        Err(cause) => return Err(FileError::Io { path: path.to_owned(), cause }),
    };
    let m = std::fs::metadata(&target).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    if let Some(kind) = special_kind(&m) {
        let through = if target.as_path() != path {
            format!(" (the symbolic link names {})", target.display())
        } else {
            String::new()
        };
        return Err(bad(format!("it is {kind}{through}; cyclify writes regular files only")));
    }
    Ok(target)
}

fn parent_dir(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Checks every output path before any work is done: each can be written (see
/// [`output_target`]), none is (or links to) one of the inputs, and no two outputs are the same
/// file. The editor's exports and every subcommand's outputs go through here.
pub fn check_outputs(inputs: &[&Path], outputs: &[&Path]) -> Result<(), FileError> {
    let inputs: Vec<(&Path, Metadata)> =
        inputs.iter().filter_map(|p| std::fs::metadata(p).ok().map(|m| (*p, m))).collect();
    let mut seen: Vec<(&Path, PathBuf)> = Vec::new();
    for &output in outputs {
        let target = output_target(output)?;
        if let Ok(m) = std::fs::metadata(&target)
            && let Some((input, _)) = inputs.iter().find(|(_, im)| same_node(im, &m))
        {
            return Err(FileError::OutputIsInput { output: output.to_owned(), input: input.to_path_buf() });
        }
        let absolute = std::path::absolute(&target).unwrap_or(target);
        if let Some((first, _)) = seen.iter().find(|(_, t)| *t == absolute) {
            return Err(FileError::BadOutput {
                path: output.to_owned(),
                reason: format!("it is the same file as the output {}", first.display()),
            });
        }
        seen.push((output, absolute));
    }
    Ok(())
}

/// Temporary files of writes in progress, for [`remove_temporary_files`]. A file is created
/// and registered under the lock, so that no temporary file appears after a signal handler
/// has emptied the list.
static TEMPORARY: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static TEMPORARY_COUNT: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary files of every atomic write still in progress. A signal handler
/// calls this just before the process ends; the lock stays held, so no new temporary file is
/// created after it.
pub fn remove_temporary_files() {
    let mut list = TEMPORARY.lock().unwrap_or_else(|e| e.into_inner());
    for p in list.drain(..) {
        let _ = std::fs::remove_file(p);
    }
    std::mem::forget(list);
}

fn deregister(path: &Path) {
    let mut list = TEMPORARY.lock().unwrap_or_else(|e| e.into_inner());
    list.retain(|p| p != path);
}

/// A file being written atomically: the bytes go to a hidden temporary file beside the target
/// (`.NAME.PID.N.tmp`), which [`AtomicFile::commit`] syncs and renames over the target.
/// Dropped without a commit (an error, a panic, a closed pipe), the temporary file is removed;
/// stopped by a signal, [`remove_temporary_files`] removes it.
pub struct AtomicFile {
    path: PathBuf,
    target: PathBuf,
    temp: PathBuf,
    file: Option<BufWriter<File>>,
    committed: bool,
}

impl AtomicFile {
    /// Starts writing `path` (see [`output_target`] for what may be written).
    pub fn create(path: &Path) -> Result<AtomicFile, FileError> {
        let target = output_target(path)?;
        let dir = parent_dir(&target);
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let n = TEMPORARY_COUNT.fetch_add(1, Ordering::Relaxed);
        let temp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
        let file = {
            let mut list = TEMPORARY.lock().unwrap_or_else(|e| e.into_inner());
            let file = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp)
                .map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
            list.push(temp.clone());
            file
        };
        if let Ok(m) = std::fs::metadata(&target) {
            // A replaced file keeps its permissions.
            let _ = file.set_permissions(m.permissions());
        }
        let file = Some(BufWriter::with_capacity(1 << 20, file));
        Ok(AtomicFile { path: path.to_owned(), target, temp, file, committed: false })
    }

    fn io_err(&self, cause: std::io::Error) -> FileError {
        FileError::Io { path: self.path.clone(), cause }
    }

    /// Flushes, syncs and renames the temporary file over the target.
    pub fn commit(mut self) -> Result<(), FileError> {
        let Some(writer) = self.file.take() else { return Ok(()) };
        let file = writer.into_inner().map_err(|e| self.io_err(e.into_error()))?;
        file.sync_all().map_err(|e| self.io_err(e))?;
        drop(file);
        std::fs::rename(&self.temp, &self.target).map_err(|e| self.io_err(e))?;
        self.committed = true;
        deregister(&self.temp);
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("the file is already committed")),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match &mut self.file {
            Some(f) => f.write_all(buf),
            None => Err(std::io::Error::other("the file is already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().map_or(Ok(()), |f| f.flush())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            drop(self.file.take());
            let _ = std::fs::remove_file(&self.temp);
            deregister(&self.temp);
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    f.commit()
}

/// Writes a clip as BVH atomically, streaming it to the file.
pub fn write_clip(path: &Path, clip: &Clip) -> Result<(), FileError> {
    let mut f = AtomicFile::create(path)?;
    write_bvh_to(clip, &mut f).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    f.commit()
}
