//! The file-system edge: reading clips with the path in every error, and writing files
//! atomically (a temporary file beside the target, synced, then renamed over it), so that an
//! interrupted export never leaves a half-written file. Clips are read from BVH, glTF/GLB and
//! FBX, recognised by content (GLB magic, FBX header, BVH text) and else by extension, and
//! written as BVH, GLB or glTF by the output's extension.
//!
//! Inputs are read only from regular files of at most [`MAX_INPUT_BYTES`] (a FIFO, a device or
//! a folder is refused before it is opened, so nothing blocks or reads without end). Outputs
//! are checked by [`check_outputs`] against every input, and every write refuses folders and
//! special files and writes through a symbolic link to the file it names. A temporary file
//! that an interrupted write leaves is removed by [`remove_temporary_files`], which the
//! program calls when it is stopped by a signal.

use crate::formats::gltf_write::uri_of_file_name;
use crate::formats::{
    AnimationInfo, BvhError, FbxError, GltfError, GltfOutput, GltfSource, SceneReadOptions, is_fbx, read_bvh,
    read_fbx_with, read_gltf, write_bvh_to,
};
use crate::kinematics::{Body, FootChoice, bone_mesh, forward_kinematics};
use crate::model::{Clip, Frames, LocalPose, SkinnedMesh};
use crate::text::shown;
use glam::Quat;
use std::fs::{File, Metadata};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

pub mod refs;

pub use refs::{MAX_REFERENCED_BYTES, UriError, referenced_files};

/// The largest input file read, bytes (2 GiB: five hours of a 120 fps take).
pub const MAX_INPUT_BYTES: u64 = 2 << 30;

/// Why a file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{}: {cause}", shown(path))]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("{}: {cause}", shown(path))]
    Bvh { path: PathBuf, cause: BvhError },
    #[error("{}: {cause}", shown(path))]
    Gltf { path: PathBuf, cause: GltfError },
    #[error("{}: {cause}", shown(path))]
    Fbx { path: PathBuf, cause: FbxError },
    #[error("{}: unsupported file type (cyclify reads .bvh, .gltf, .glb and .fbx)", shown(path))]
    Unsupported { path: PathBuf },
    #[error("{}: cyclify cannot write this file type (it writes .bvh, .glb and .gltf; FBX is read only)", shown(path))]
    CannotWrite { path: PathBuf },
    #[error("{}: refusing to overwrite the input file {} (pass --force to allow it)", shown(path), shown(input))]
    WouldOverwriteInput { path: PathBuf, input: PathBuf },
    #[error("{}: no such file or folder", shown(path))]
    NotFound { path: PathBuf },
    #[error("{}: this is {kind}, not a regular file; clips are read from regular files only", shown(path))]
    NotAFile { path: PathBuf, kind: &'static str },
    #[error("{}: the file is {bytes} bytes, more than the {MAX_INPUT_BYTES} bytes (2 GiB) read at most", shown(path))]
    TooLarge { path: PathBuf, bytes: u64 },
    #[error("{}: this is the input file {}; refusing to write over it", shown(output), shown(input))]
    OutputIsInput { output: PathBuf, input: PathBuf },
    #[error("{}: cannot be written: {reason}", shown(path))]
    BadOutput { path: PathBuf, reason: String },
}

/// Reads a clip (the first animation of a glTF or FBX file) from a path.
pub fn read_clip(path: &Path) -> Result<LoadedClip, FileError> {
    read_clip_with(path, &SceneReadOptions::default())
}

/// Reads a clip from a path: BVH, glTF (`.gltf` with its buffers, `.glb`) or FBX. The file
/// must be named as one of them; it is read as what its content is (GLB magic, FBX header,
/// glTF JSON, BVH text), else as its extension says. `options` choose the animation and sample
/// rate of a glTF or FBX file.
pub fn read_clip_with(path: &Path, options: &SceneReadOptions) -> Result<LoadedClip, FileError> {
    let (bytes, format) = read_clip_file(path)?;
    let loaded = |clip, warnings, meshes, animations, animation, gltf, meters_per_unit| LoadedClip {
        path: path.to_owned(),
        format,
        clip,
        warnings,
        meshes,
        animations,
        animation,
        gltf,
        meters_per_unit,
        files: vec![path.to_owned()],
    };
    match format {
        Format::Bvh => {
            let file = read_bvh(&bytes).map_err(|cause| FileError::Bvh { path: path.to_owned(), cause })?;
            let warnings = file.warnings.iter().map(|w| w.to_string()).collect();
            Ok(loaded(file.clip, warnings, Vec::new(), Vec::new(), None, None, None))
        }
        Format::Gltf | Format::Glb => {
            let mut references = refs::References::new(path)?;
            let file = read_gltf(&bytes, options, &mut |uri| references.read(uri))
                .map_err(|cause| FileError::Gltf { path: path.to_owned(), cause })?;
            let (index, source) = (file.animation, file.source);
            let mut loaded =
                loaded(file.clip, file.warnings, file.meshes, file.animations, Some(index), Some(source), Some(1.0));
            loaded.files.extend(references.files);
            Ok(loaded)
        }
        Format::Fbx => {
            // Textures not embedded are read beside the file, by the glTF references' rules.
            let mut references = refs::References::new(path)?;
            let file = read_fbx_with(&bytes, options, &mut |name| references.read_file_name(name))
                .map_err(|cause| FileError::Fbx { path: path.to_owned(), cause })?;
            let mut loaded =
                loaded(file.clip, file.warnings, file.meshes, file.animations, Some(file.animation), None, Some(1.0));
            loaded.files.extend(references.files);
            Ok(loaded)
        }
    }
}

/// What a clip file is by its content (GLB magic, FBX header, glTF JSON, BVH text), else by its
/// extension.
/// The bytes of a clip file and its format. Only files named as clips are read (a text file is
/// not taken for BVH); among those the content decides, so a GLB named .gltf or an FBX named
/// .glb still reads.
fn read_clip_file(path: &Path) -> Result<(Vec<u8>, Format), FileError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("bvh" | "gltf" | "glb" | "fbx")) {
        check_input(path)?;
        return Err(FileError::Unsupported { path: path.to_owned() });
    }
    let bytes = read_input(path)?;
    let format = format_of(&bytes, ext.as_deref());
    Ok((bytes, format))
}

fn format_of(bytes: &[u8], ext: Option<&str>) -> Format {
    let text_start = bytes.iter().copied().find(|b| !b.is_ascii_whitespace() && *b != 0xEF && *b != 0xBB && *b != 0xBF);
    if crate::formats::gltf::is_glb(bytes) {
        Format::Glb
    } else if is_fbx(bytes) {
        Format::Fbx
    } else if text_start == Some(b'{') {
        Format::Gltf
    } else if bytes.len() >= 9
        && String::from_utf8_lossy(&bytes[..bytes.len().min(64)])
            .trim_start_matches('\u{feff}')
            .trim_start()
            .to_ascii_uppercase()
            .starts_with("HIERARCHY")
    {
        Format::Bvh
    } else {
        match ext {
            Some("gltf") => Format::Gltf,
            Some("glb") => Format::Glb,
            Some("fbx") => Format::Fbx,
            _ => Format::Bvh,
        }
    }
}

/// What `cyclify info` says of a clip file.
#[derive(Clone, Debug, PartialEq)]
pub struct FileSummary {
    pub format: Format,
    pub frames: usize,
    pub frame_time_secs: f64,
    pub joints: usize,
    /// Joints with position channels (BVH only: a scene file's are known once it is sampled).
    pub translated: Option<usize>,
    pub animations: Vec<AnimationInfo>,
    pub animation: Option<usize>,
    /// Each mesh.
    pub meshes: Vec<crate::formats::MeshSummary>,
    pub warnings: Vec<String>,
}

/// A clip file described as [`read_clip_with`] would read it, checked as it checks, but a glTF
/// or FBX file's animation is not sampled nor its meshes read (nor a glTF's images): quick.
pub fn read_summary(path: &Path, options: &SceneReadOptions) -> Result<FileSummary, FileError> {
    let (bytes, format) = read_clip_file(path)?;
    let scene = |s: crate::formats::SceneSummary| FileSummary {
        format,
        frames: s.frames,
        frame_time_secs: s.frame_time_secs,
        joints: s.joints,
        translated: None,
        animations: s.animations,
        animation: Some(s.animation),
        meshes: s.meshes,
        warnings: s.warnings,
    };
    match format {
        Format::Gltf | Format::Glb => {
            let mut references = refs::References::new(path)?;
            let s = crate::formats::read_gltf_summary(&bytes, options, &mut |uri| references.read(uri))
                .map_err(|cause| FileError::Gltf { path: path.to_owned(), cause })?;
            Ok(scene(s))
        }
        Format::Fbx => {
            let s = crate::formats::read_fbx_summary(&bytes, options)
                .map_err(|cause| FileError::Fbx { path: path.to_owned(), cause })?;
            Ok(scene(s))
        }
        Format::Bvh => {
            drop(bytes);
            let c = read_clip_with(path, options)?;
            Ok(FileSummary {
                format,
                frames: c.clip.frame_count(),
                frame_time_secs: c.clip.frame_time_secs(),
                joints: c.clip.skeleton().len(),
                translated: Some(c.clip.skeleton().translated_joints().len()),
                animations: c.animations,
                animation: c.animation,
                meshes: Vec::new(),
                warnings: c.warnings,
            })
        }
    }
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

/// Opens an input for reading: a regular file, following symbolic links (see
/// [`check_input`]). A FIFO, a device, a socket or a folder is refused before it is opened
/// (and, should one be swapped in between, it is opened without blocking and refused then).
pub(crate) fn open_regular(path: &Path) -> Result<File, FileError> {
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
    Ok(file)
}

/// The bytes of an input file: a regular file of at most [`MAX_INPUT_BYTES`], opened by
/// [`open_regular`].
pub fn read_input(path: &Path) -> Result<Vec<u8>, FileError> {
    let io_err = |cause| FileError::Io { path: path.to_owned(), cause };
    let file = open_regular(path)?;
    let len = file.metadata().map_err(io_err)?.len();
    let mut bytes = Vec::with_capacity(len.min(MAX_INPUT_BYTES) as usize);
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
                let to = std::fs::read_link(path).map(|t| shown(&t).to_string()).unwrap_or_default();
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
                Ok(_) => return Err(bad(format!("{} is not a folder", shown(dir)))),
                Err(_) => return Err(bad(format!("the folder {} does not exist", shown(dir)))),
            }
        }
        Err(cause) => return Err(FileError::Io { path: path.to_owned(), cause }),
    };
    let m = std::fs::metadata(&target).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    if let Some(kind) = special_kind(&m) {
        let through = if target.as_path() != path {
            format!(" (the symbolic link names {})", shown(&target))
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
                reason: format!("it is the same file as the output {}", shown(first)),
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
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let mut f = AtomicFile::temporary(parent_dir(&target), &name, path)?;
        if let Ok(m) = std::fs::metadata(&target)
            && let Some(file) = &f.file
        {
            // A replaced file keeps its permissions.
            let _ = file.get_ref().set_permissions(m.permissions());
        }
        f.target = target;
        Ok(f)
    }

    /// Starts writing a file in `dir` whose name is known only once it is written (see
    /// [`AtomicFile::commit_as`]); `name` names the temporary file and the errors.
    pub fn create_unnamed(dir: &Path, name: &str) -> Result<AtomicFile, FileError> {
        AtomicFile::temporary(dir, name, &dir.join(name))
    }

    fn temporary(dir: &Path, name: &str, path: &Path) -> Result<AtomicFile, FileError> {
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
        let file = Some(BufWriter::with_capacity(1 << 20, file));
        Ok(AtomicFile { path: path.to_owned(), target: path.to_owned(), temp, file, committed: false })
    }

    fn io_err(&self, cause: std::io::Error) -> FileError {
        FileError::Io { path: self.path.clone(), cause }
    }

    /// Flushes, syncs and renames the temporary file over the target (and syncs the folder,
    /// so that the rename itself is on disk before anything written after it). While a
    /// [`DeferredSyncs`] is held, the syncs wait for it: the rename is as atomic (a reader or
    /// an interrupted process sees the old file or the new one), only the trip to the disk is
    /// made once for many files.
    pub fn commit(mut self) -> Result<(), FileError> {
        let Some(writer) = self.file.take() else { return Ok(()) };
        let file = writer.into_inner().map_err(|e| self.io_err(e.into_error()))?;
        let sync = DEFERRED_SYNCS.load(Ordering::Relaxed) == 0;
        if sync {
            file.sync_all().map_err(|e| self.io_err(e))?;
        }
        drop(file);
        std::fs::rename(&self.temp, &self.target).map_err(|e| self.io_err(e))?;
        self.committed = true;
        deregister(&self.temp);
        if sync {
            sync_folder(parent_dir(&self.target));
        }
        Ok(())
    }

    /// [`AtomicFile::commit`] to `path` instead (checked as [`AtomicFile::create`] checks).
    pub fn commit_as(mut self, path: &Path) -> Result<(), FileError> {
        self.target = output_target(path)?;
        self.path = path.to_owned();
        self.commit()
    }
}

/// How many [`DeferredSyncs`] are held.
static DEFERRED_SYNCS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// While held, [`AtomicFile::commit`] renames without syncing; [`DeferredSyncs::finish`] then
/// syncs the file system of a folder once, for every file written in the meantime (what a
/// batch of thousands of small outputs wants: one trip to the disk instead of two a file).
/// Dropped without `finish` (an error), the syncs are simply no longer deferred.
pub struct DeferredSyncs {
    done: bool,
}

impl DeferredSyncs {
    pub fn start() -> DeferredSyncs {
        DEFERRED_SYNCS.fetch_add(1, Ordering::Relaxed);
        DeferredSyncs { done: false }
    }

    /// Syncs the file system that holds `dir` (every file written there, renames included).
    pub fn finish(mut self, dir: &Path) -> Result<(), FileError> {
        self.release();
        let d = File::open(dir).map_err(|cause| FileError::Io { path: dir.to_owned(), cause })?;
        #[cfg(target_os = "linux")]
        rustix::fs::syncfs(&d).map_err(|e| FileError::Io { path: dir.to_owned(), cause: e.into() })?;
        #[cfg(not(target_os = "linux"))]
        d.sync_all().map_err(|cause| FileError::Io { path: dir.to_owned(), cause })?;
        Ok(())
    }

    fn release(&mut self) {
        if !self.done {
            self.done = true;
            DEFERRED_SYNCS.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

impl Drop for DeferredSyncs {
    fn drop(&mut self) {
        self.release();
    }
}

/// Syncs a folder's entries to disk (a rename in it is durable once this returns); where a
/// folder cannot be opened for that, nothing is done.
fn sync_folder(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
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

/// What to write a clip with.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions<'a> {
    /// The file the clip was made from: a glTF one is written back whole with the clip added as
    /// an animation; the meshes of a glTF or FBX one are written with the clip.
    pub source: Option<&'a LoadedClip>,
    /// The written animation's name (glTF); default `NAME_loop`, NAME the source animation's
    /// name (of an FBX take named `Armature|Action`, the action's) or the file's stem, and the
    /// source animation's own name when it is replaced.
    pub animation_name: Option<&'a str>,
    /// Replace the source animation instead of adding one (glTF written back).
    pub replace_animation: bool,
}

/// The file types cyclify writes, by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    Bvh,
    Glb,
    Gltf,
}

impl OutputFormat {
    /// The format a path's extension asks for, or the error that names the file.
    pub fn of(path: &Path) -> Result<OutputFormat, FileError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("bvh") => Ok(OutputFormat::Bvh),
            Some("glb") => Ok(OutputFormat::Glb),
            Some("gltf") => Ok(OutputFormat::Gltf),
            _ => Err(FileError::CannotWrite { path: path.to_owned() }),
        }
    }

    /// True for formats played by time, where a loop needs its closing key at `L / fps`.
    pub fn wants_closing_key(self) -> bool {
        self != OutputFormat::Bvh
    }
}

/// Writes a clip atomically, in the format the path's extension names (`.bvh`, `.glb`, or
/// `.gltf` with a `.bin` beside it); any other extension is refused. Returns the files
/// written. See [`write_frames`].
pub fn write_clip(path: &Path, clip: &Clip, options: &WriteOptions) -> Result<Vec<PathBuf>, FileError> {
    write_frames(path, clip, options)
}

/// Writes frames (a clip, or a stream made as it is written) atomically, in the format the
/// path's extension names; returns the files written.
///
/// Nothing is written that cyclify would not read back: a BVH file within the BVH reader's
/// limits, a glTF within [`crate::formats::gltf::MAX_JOINT_SAMPLES`] joint samples (and a GLB
/// within its 4 GiB). A `.gltf`'s buffer is written first, under a name made of its content's
/// hash (`NAME.0123456789abcdef.bin`), then the `.gltf` that names it; so an interrupted
/// write leaves the old pair reading as before or the new pair complete, and two writers of
/// the same `.gltf` never mix their buffers. The buffer of the `.gltf` replaced is removed
/// afterwards when it was one such (named for the same file, not read from, no longer named).
/// A `.bin` named as one of `options.source`'s files is never written.
pub fn write_frames(path: &Path, frames: &dyn Frames, options: &WriteOptions) -> Result<Vec<PathBuf>, FileError> {
    write_animations(path, &[(frames, options.source)], options)
}

/// [`write_frames`] for several animations in one glTF file, each with the clip it was made
/// from (its `source`, one animation of the same file): written back into a glTF source, each
/// added as `NAME_loop` (or, with `replace_animation`, in the place of the animation it was
/// read from, under its name); from any other source, one document with every animation. A
/// BVH file holds one animation. `options.source` is not used; `options.animation_name`
/// names a single animation only.
pub fn write_animations(
    path: &Path,
    animations: &[(&dyn Frames, Option<&LoadedClip>)],
    options: &WriteOptions,
) -> Result<Vec<PathBuf>, FileError> {
    let format = OutputFormat::of(path)?;
    let Some(&(frames, source)) = animations.first() else {
        return Err(FileError::BadOutput { path: path.to_owned(), reason: "there is no animation to write".into() });
    };
    for (f, _) in animations {
        check_output_size(path, format, *f)?;
    }
    if format == OutputFormat::Bvh {
        if animations.len() > 1 {
            return Err(FileError::BadOutput {
                path: path.to_owned(),
                reason: format!("a BVH file holds one animation, not {}; write .glb or .gltf", animations.len()),
            });
        }
        let mut f = AtomicFile::create(path)?;
        write_bvh_to(frames, &mut f).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
        f.commit()?;
        return Ok(vec![path.to_owned()]);
    }
    let name_of = |source: Option<&LoadedClip>| {
        let base_name = source
            .and_then(|s| s.gltf.as_ref().map(|g| g.animation_name().to_string()))
            // An FBX take named the DCC way, "Armature|Action": the action's name.
            .or_else(|| {
                source
                    .and_then(|s| s.animation.and_then(|i| s.animations.get(i)))
                    .map(|a| a.name.rsplit('|').next().unwrap_or(&a.name).to_string())
            })
            .or_else(|| source.and_then(|s| s.path.file_stem()).map(|s| s.to_string_lossy().into_owned()))
            .unwrap_or_else(|| file_stem(path));
        let replacing = options.replace_animation && source.is_some_and(|s| s.gltf.is_some());
        // A replaced animation keeps its name (an engine asks for it by name).
        match options.animation_name.filter(|_| animations.len() == 1) {
            Some(n) => n.to_string(),
            None if replacing => base_name,
            None => format!("{base_name}_loop"),
        }
    };
    let same_skeleton = |s: &LoadedClip, frames: &dyn Frames| s.clip.skeleton().joints() == frames.skeleton().joints();
    // Root motion may add a root joint above the source's skeleton: written back with a node
    // added for it, and the source's meshes bound one joint on.
    let adds_root = |s: &LoadedClip, frames: &dyn Frames| frames.skeleton().adds_root_to(s.clip.skeleton());
    let gltf_err = |cause| FileError::Gltf { path: path.to_owned(), cause };
    let written_back: Option<Vec<_>> = animations
        .iter()
        .map(|(f, s)| {
            let s = (*s)?;
            s.gltf.as_ref().filter(|_| same_skeleton(s, *f) || adds_root(s, *f)).map(|g| (g, *f, name_of(Some(s))))
        })
        .collect();
    let meshes;
    let output = match written_back {
        Some(loops) => GltfOutput::into_source_all(&loops, options.replace_animation).map_err(gltf_err)?,
        None => {
            let rest = rest_clip(frames);
            let body = rest.as_ref().and_then(|c| Body::measure(c, &forward_kinematics(c), &FootChoice::Auto).ok());
            let meters_per_unit = source
                .and_then(|s| s.meters_per_unit)
                .or_else(|| body.as_ref().map(|b| b.unit.meters_per_unit()))
                .unwrap_or(1.0);
            let own = source.filter(|s| !s.meshes.is_empty());
            meshes = match own {
                Some(s) if same_skeleton(s, frames) => s.meshes.clone(),
                Some(s) if adds_root(s, frames) => s
                    .meshes
                    .iter()
                    .map(|m| m.with_joint_added_above(frames.skeleton()))
                    .collect::<Result<_, _>>()
                    .map_err(|e| FileError::BadOutput { path: path.to_owned(), reason: e.to_string() })?,
                _ => rest.as_ref().and_then(|c| rest_bone_mesh(c, body.as_ref())).into_iter().collect(),
            };
            let loops: Vec<(&dyn Frames, String)> = animations.iter().map(|(f, s)| (*f, name_of(*s))).collect();
            if let Some((f, _)) = loops.iter().find(|(f, _)| f.skeleton().len() != frames.skeleton().len()) {
                return Err(FileError::BadOutput {
                    path: path.to_owned(),
                    reason: format!(
                        "its animations move skeletons of {} and {} joints; one document holds one skeleton",
                        frames.skeleton().len(),
                        f.skeleton().len()
                    ),
                });
            }
            GltfOutput::new_document_all(&loops, &meshes, meters_per_unit)
        }
    };
    let mut inputs: Vec<&Path> = Vec::new();
    for (_, s) in animations {
        inputs.extend(s.iter().flat_map(|s| s.files().iter().map(PathBuf::as_path)));
    }

    match format {
        OutputFormat::Gltf => write_gltf_pair(path, &output, &inputs),
        _ => {
            let mut f = AtomicFile::create(path)?;
            output.write_glb(&mut f).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
            f.commit()?;
            Ok(vec![path.to_owned()])
        }
    }
}

fn file_stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "clip".into())
}

/// A clip that stands for `frames` in the body measure and the box mesh: their
/// representative, else their first frame.
fn rest_clip(frames: &dyn Frames) -> Option<Clip> {
    if let Some(c) = frames.representative() {
        return Some(c.clone());
    }
    let sk = frames.skeleton();
    let rotations = (0..sk.len()).map(|j| frames.rotation(0, crate::model::JointId(j))).collect();
    let translations = sk.translated_joints().iter().map(|j| frames.translation(0, *j)).collect();
    Clip::new(frames.skeleton_arc().clone(), frames.frame_time_secs(), rotations, translations).ok()
}

/// Refuses an output cyclify would not read back (see [`write_frames`]), before anything is
/// written.
fn check_output_size(path: &Path, format: OutputFormat, frames: &dyn Frames) -> Result<(), FileError> {
    use crate::formats::bvh;
    let sk = frames.skeleton();
    let (count, joints) = (frames.frame_count(), sk.len());
    let bad = |reason: String| Err(FileError::BadOutput { path: path.to_owned(), reason });
    match format {
        OutputFormat::Bvh => {
            let depth = sk.max_depth();
            if joints > bvh::MAX_JOINTS || depth > bvh::MAX_DEPTH {
                return bad(format!(
                    "the skeleton has {joints} joints nested {depth} deep; a BVH file holds at most {} joints nested \
                     {} deep (write .glb or .gltf)",
                    bvh::MAX_JOINTS,
                    bvh::MAX_DEPTH
                ));
            }
            if count > bvh::MAX_FRAMES || count.saturating_mul(joints) > bvh::MAX_JOINT_FRAMES {
                return bad(format!(
                    "it would hold {count} frames of {joints} joints; a BVH file holds at most {} frames and {} joint \
                     rotations, what cyclify reads back",
                    bvh::MAX_FRAMES,
                    bvh::MAX_JOINT_FRAMES
                ));
            }
        }
        OutputFormat::Glb | OutputFormat::Gltf => {
            let limit = crate::formats::gltf::MAX_JOINT_SAMPLES;
            if count.saturating_mul(joints) > limit {
                return bad(format!(
                    "it would hold {count} frames of {joints} joints, more than the {limit} joint samples cyclify reads \
                     back from a glTF file"
                ));
            }
        }
    }
    Ok(())
}

/// Writes a `.gltf` and its `.bin` as a unit (see [`write_frames`]); returns both paths.
///
/// Both are written to temporary files first. Then, holding a lock on the folder (so that two
/// writers of the same `.gltf` take their turns), the `.bin` is renamed into place, then the
/// `.gltf`, and only then is the buffer of the `.gltf` it replaced removed: at every point the
/// `.gltf` in place names a `.bin` that is there.
fn write_gltf_pair(path: &Path, output: &GltfOutput, inputs: &[&Path]) -> Result<Vec<PathBuf>, FileError> {
    let dir = parent_dir(path).to_owned();
    let stem = file_stem(path);
    let io_err = |p: &Path| {
        let p = p.to_owned();
        move |cause| FileError::Io { path: p, cause }
    };
    let mut bin = AtomicFile::create_unnamed(&dir, &format!("{stem}.bin"))?;
    let mut hashing = Hashing { inner: &mut bin, hasher: blake3::Hasher::new() };
    output.write_bin(&mut hashing).map_err(io_err(path))?;
    let hash = hashing.hasher.finalize();
    let bin_name = format!("{stem}.{}.bin", &hash.to_hex()[..16]);
    let bin_path = dir.join(&bin_name);
    if let Some(input) = inputs.iter().find(|i| same_file(i, &bin_path)) {
        return Err(FileError::OutputIsInput { output: bin_path, input: input.to_path_buf() });
    }
    let mut gltf = AtomicFile::create(path)?;
    gltf.write_all(&output.json(Some(&uri_of_file_name(&bin_name)))).map_err(io_err(path))?;
    let _lock = FolderLock::new(&dir);
    let replaced = referenced_files(path);
    bin.commit_as(&bin_path)?;
    gltf.commit()?;
    // The replaced document's own buffer, when it was one of ours and nothing here needs it.
    let kept = std::fs::canonicalize(&bin_path).ok();
    for old in replaced {
        let ours = old.file_name().and_then(|n| n.to_str()).is_some_and(|n| is_hashed_bin_name(n, &stem));
        if ours && Some(&old) != kept.as_ref() && !inputs.iter().any(|i| same_file(i, &old)) {
            let _ = std::fs::remove_file(&old);
        }
    }
    Ok(vec![path.to_owned(), bin_path])
}

/// An advisory lock on a folder, held until dropped (and by the system until the process
/// ends, however it ends): writers of `.gltf` pairs in one folder take turns to put theirs in
/// place. Where the folder cannot be locked, nothing is held.
struct FolderLock(#[allow(dead_code)] Option<File>);

impl FolderLock {
    fn new(dir: &Path) -> FolderLock {
        FolderLock(File::open(dir).ok().filter(|f| f.lock().is_ok()))
    }
}

/// True for `STEM.<16 hex digits>.bin`, the name [`write_frames`] gives a `.gltf`'s buffer.
fn is_hashed_bin_name(name: &str, stem: &str) -> bool {
    name.strip_prefix(stem)
        .and_then(|r| r.strip_prefix('.'))
        .and_then(|r| r.strip_suffix(".bin"))
        .is_some_and(|h| h.len() == 16 && h.bytes().all(|b| b.is_ascii_hexdigit()))
}

/// A writer that hashes what passes through it.
struct Hashing<'a, W: Write> {
    inner: &'a mut W,
    hasher: blake3::Hasher,
}

impl<W: Write> Write for Hashing<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The files writing `path` replaces, as far as they are known before it is written: the
/// file itself (a `.gltf`'s buffer gets a new name of its own, see [`write_frames`]).
pub fn output_files(path: &Path) -> Vec<PathBuf> {
    vec![path.to_owned()]
}

/// A box around every bone of the skeleton's rest pose (its offsets, no rotation), which is
/// the bind pose of the nodes a glTF is written with.
fn rest_bone_mesh(clip: &Clip, body: Option<&Body>) -> Option<SkinnedMesh> {
    let sk = clip.skeleton_arc().clone();
    let pose = LocalPose {
        rotations: vec![Quat::IDENTITY; sk.len()],
        translations: sk.translated_joints().iter().map(|j| sk.joint(*j).offset).collect(),
    };
    let rest = Clip::from_poses(sk, clip.frame_time_secs(), &[pose]).ok()?;
    let height = body.map_or_else(
        || {
            let p = forward_kinematics(&rest);
            let (lo, hi) =
                p.positions().iter().fold((glam::Vec3::MAX, glam::Vec3::MIN), |(l, h), x| (l.min(*x), h.max(*x)));
            (hi - lo).length().max(1e-6)
        },
        |b| b.height,
    );
    bone_mesh(&rest, 0, height).ok()
}

impl LoadedClip {
    /// The files the clip was read from: the file itself and, for a glTF, every buffer and
    /// image it refers to (an output must be none of them).
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

/// The file formats cyclify reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Bvh,
    Gltf,
    Glb,
    Fbx,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Bvh => "BVH",
            Format::Gltf => "glTF",
            Format::Glb => "GLB",
            Format::Fbx => "FBX",
        }
    }
}

/// A clip read from a file, with what the file held beside it.
#[derive(Clone, Debug)]
pub struct LoadedClip {
    pub path: PathBuf,
    pub format: Format,
    pub clip: Clip,
    /// Oddities that did not stop the file from being read.
    pub warnings: Vec<String>,
    /// Meshes skinned to the clip's skeleton, in its model space (glTF, FBX; none for BVH).
    pub meshes: Vec<SkinnedMesh>,
    /// The file's animations (glTF) or takes (FBX).
    pub animations: Vec<AnimationInfo>,
    /// Which of them the clip was read from.
    pub animation: Option<usize>,
    /// The glTF document, written back with the loop added.
    pub gltf: Option<GltfSource>,
    /// Metres per unit of the clip's lengths, when the format says (glTF and FBX: 1).
    pub meters_per_unit: Option<f32>,
    /// The files it was read from: the file as given, then (canonical) each file a glTF refers
    /// to.
    pub(crate) files: Vec<PathBuf>,
}
