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

use crate::formats::gltf_write::{file_name_of_uri, uri_of_file_name};
use crate::formats::{
    AnimationInfo, BvhError, FbxError, GltfError, GltfLayout, GltfSource, SceneReadOptions, is_fbx, read_bvh, read_fbx,
    read_gltf, write_bvh_to, write_gltf_into, write_gltf_new,
};
use crate::kinematics::{Body, FootChoice, bone_mesh, forward_kinematics};
use crate::model::{Clip, LocalPose, SkinnedMesh};
use glam::Quat;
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
    #[error("{}: {cause}", path.display())]
    Gltf { path: PathBuf, cause: GltfError },
    #[error("{}: {cause}", path.display())]
    Fbx { path: PathBuf, cause: FbxError },
    #[error("{}: unsupported file type (cyclify reads .bvh, .gltf, .glb and .fbx)", path.display())]
    Unsupported { path: PathBuf },
    #[error("{}: cyclify cannot write this file type (it writes .bvh, .glb and .gltf; FBX is read only)", path.display())]
    CannotWrite { path: PathBuf },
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

/// Reads a clip (the first animation of a glTF or FBX file) from a path.
pub fn read_clip(path: &Path) -> Result<LoadedClip, FileError> {
    read_clip_with(path, &SceneReadOptions::default())
}

/// Reads a clip from a path: BVH, glTF (`.gltf` with its buffers, `.glb`) or FBX. The file
/// must be named as one of them; it is read as what its content is (GLB magic, FBX header,
/// glTF JSON, BVH text), else as its extension says. `options` choose the animation and sample
/// rate of a glTF or FBX file.
pub fn read_clip_with(path: &Path, options: &SceneReadOptions) -> Result<LoadedClip, FileError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    // Only files named as clips are read (a text file is not taken for BVH); among those the
    // content decides, so a GLB named .gltf or an FBX named .glb still reads.
    if !matches!(ext.as_deref(), Some("bvh" | "gltf" | "glb" | "fbx")) {
        check_input(path)?;
        return Err(FileError::Unsupported { path: path.to_owned() });
    }
    let bytes = read_input(path)?;
    let text_start = bytes.iter().copied().find(|b| !b.is_ascii_whitespace() && *b != 0xEF && *b != 0xBB && *b != 0xBF);
    let format = if crate::formats::gltf::is_glb(&bytes) {
        Format::Glb
    } else if is_fbx(&bytes) {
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
        match ext.as_deref() {
            Some("gltf") => Format::Gltf,
            Some("glb") => Format::Glb,
            Some("fbx") => Format::Fbx,
            _ => Format::Bvh,
        }
    };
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
    };
    match format {
        Format::Bvh => {
            let file = read_bvh(&bytes).map_err(|cause| FileError::Bvh { path: path.to_owned(), cause })?;
            let warnings = file.warnings.iter().map(|w| w.to_string()).collect();
            Ok(loaded(file.clip, warnings, Vec::new(), Vec::new(), None, None, None))
        }
        Format::Gltf | Format::Glb => {
            let dir = path.parent().map(Path::to_owned).unwrap_or_default();
            let mut resolve = |uri: &str| -> Result<Vec<u8>, String> {
                if uri.contains("://") || uri.starts_with('/') || uri.contains('\\') {
                    return Err(format!(
                        "'{uri}' is not a relative file reference; only files beside the glTF are read"
                    ));
                }
                let file = dir.join(file_name_of_uri(uri));
                read_input(&file).map_err(|e| e.to_string())
            };
            let file = read_gltf(&bytes, options, &mut resolve)
                .map_err(|cause| FileError::Gltf { path: path.to_owned(), cause })?;
            let (index, source) = (file.animation, file.source);
            Ok(loaded(file.clip, file.warnings, file.meshes, file.animations, Some(index), Some(source), Some(1.0)))
        }
        Format::Fbx => {
            let file = read_fbx(&bytes, options).map_err(|cause| FileError::Fbx { path: path.to_owned(), cause })?;
            Ok(loaded(file.clip, file.warnings, file.meshes, file.animations, Some(file.animation), None, Some(1.0)))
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

/// What to write a clip with.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions<'a> {
    /// The file the clip was made from: a glTF one is written back whole with the clip added as
    /// an animation; the meshes of a glTF or FBX one are written with the clip.
    pub source: Option<&'a LoadedClip>,
    /// The written animation's name (glTF); default `NAME_loop`, NAME the source animation's
    /// name (of an FBX take named `Armature|Action`, the action's) or the file's stem.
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
/// `.gltf` with a `.bin` of the same stem); any other extension is refused.
pub fn write_clip(path: &Path, clip: &Clip, options: &WriteOptions) -> Result<(), FileError> {
    let format = OutputFormat::of(path)?;
    if format == OutputFormat::Bvh {
        let mut f = AtomicFile::create(path)?;
        write_bvh_to(clip, &mut f).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
        return f.commit();
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "clip".into());
    let layout = match format {
        OutputFormat::Gltf => GltfLayout::Separate { bin_uri: uri_of_file_name(&format!("{stem}.bin")) },
        _ => GltfLayout::Glb,
    };
    let source = options.source;
    let base_name = source
        .and_then(|s| s.gltf.as_ref().map(|g| g.animation_name().to_string()))
        // An FBX take named the DCC way, "Armature|Action": the action's name.
        .or_else(|| {
            source
                .and_then(|s| s.animation.and_then(|i| s.animations.get(i)))
                .map(|a| a.name.rsplit('|').next().unwrap_or(&a.name).to_string())
        })
        .or_else(|| source.and_then(|s| s.path.file_stem()).map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| stem.clone());
    let name = options.animation_name.map(str::to_string).unwrap_or_else(|| format!("{base_name}_loop"));
    let same_skeleton = |s: &LoadedClip| s.clip.skeleton().joints() == clip.skeleton().joints();
    let bytes = match source.and_then(|s| s.gltf.as_ref().filter(|_| same_skeleton(s))) {
        Some(gltf) => write_gltf_into(gltf, clip, &name, options.replace_animation, &layout)
            .map_err(|cause| FileError::Gltf { path: path.to_owned(), cause })?,
        None => {
            let body = Body::measure(clip, &forward_kinematics(clip), &FootChoice::Auto).ok();
            let meters_per_unit = source
                .and_then(|s| s.meters_per_unit)
                .or_else(|| body.as_ref().map(|b| b.unit.meters_per_unit()))
                .unwrap_or(1.0);
            let meshes = match source.filter(|s| !s.meshes.is_empty() && same_skeleton(s)) {
                Some(s) => s.meshes.clone(),
                None => rest_bone_mesh(clip, body.as_ref()).into_iter().collect(),
            };
            write_gltf_new(clip, &meshes, meters_per_unit, &name, &layout)
        }
    };
    if let Some(bin) = &bytes.bin {
        write_atomic(&path.with_file_name(format!("{stem}.bin")), bin)?;
    }
    write_atomic(path, &bytes.main)
}

/// The files writing `path` creates: the file, and for `.gltf` its `.bin` beside it.
pub fn output_files(path: &Path) -> Vec<PathBuf> {
    let mut out = vec![path.to_owned()];
    if matches!(OutputFormat::of(path), Ok(OutputFormat::Gltf)) {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "clip".into());
        out.push(path.with_file_name(format!("{stem}.bin")));
    }
    out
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
    /// The files the clip was read from: the file itself and, for a `.gltf`, the buffers and
    /// images it refers to beside it (an output must be none of them).
    pub fn files(&self) -> Vec<PathBuf> {
        let mut files = vec![self.path.clone()];
        let Some(gltf) = self.gltf.as_ref().filter(|_| self.format == Format::Gltf) else { return files };
        let dir = self.path.parent().map(Path::to_owned).unwrap_or_default();
        for list in ["buffers", "images"] {
            let uris = gltf.json.get(list).and_then(|v| v.as_array()).into_iter().flatten();
            for uri in uris.filter_map(|x| x.get("uri").and_then(|u| u.as_str())) {
                if !uri.starts_with("data:") {
                    files.push(dir.join(file_name_of_uri(uri)));
                }
            }
        }
        files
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
}
