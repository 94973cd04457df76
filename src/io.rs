//! The file-system edge: reading clips with the path in every error, and writing files
//! atomically (a temporary file beside the target, synced, then renamed over it), so that an
//! interrupted export never leaves a half-written file. Clips are read from BVH, glTF/GLB and
//! FBX, recognised by content (GLB magic, FBX header, BVH text) and else by extension, and
//! written as BVH, GLB or glTF by the output's extension.

use crate::formats::gltf_write::{file_name_of_uri, uri_of_file_name};
use crate::formats::{
    AnimationInfo, BvhError, FbxError, GltfError, GltfLayout, GltfSource, SceneReadOptions, is_fbx, read_bvh, read_fbx,
    read_gltf, write_bvh, write_gltf_into, write_gltf_new,
};
use crate::kinematics::{Body, FootChoice, bone_mesh, forward_kinematics};
use crate::model::{Clip, LocalPose, SkinnedMesh};
use glam::Quat;
use std::io::Write;
use std::path::{Path, PathBuf};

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
}

/// Reads a clip (the first animation of a glTF or FBX file) from a path.
pub fn read_clip(path: &Path) -> Result<LoadedClip, FileError> {
    read_clip_with(path, &SceneReadOptions::default())
}

/// Reads a clip from a path: BVH, glTF (`.gltf` with its buffers, `.glb`) or FBX, known by
/// content first and by extension else; `options` choose the animation and sample rate of a
/// glTF or FBX file.
pub fn read_clip_with(path: &Path, options: &SceneReadOptions) -> Result<LoadedClip, FileError> {
    let bytes = std::fs::read(path).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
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
            Some("bvh") => Format::Bvh,
            Some("gltf") => Format::Gltf,
            Some("glb") => Format::Glb,
            Some("fbx") => Format::Fbx,
            _ => return Err(FileError::Unsupported { path: path.to_owned() }),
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
                std::fs::read(&file).map_err(|e| format!("cannot read '{}': {e}", file.display()))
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

/// What to write a clip with.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions<'a> {
    /// The file the clip was made from: a glTF one is written back whole with the clip added as
    /// an animation; the meshes of a glTF or FBX one are written with the clip.
    pub source: Option<&'a LoadedClip>,
    /// The written animation's name (glTF); default `NAME_loop`, NAME the source animation's
    /// name or the file's stem.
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
        return write_atomic(path, write_bvh(clip).as_bytes());
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "clip".into());
    let layout = match format {
        OutputFormat::Gltf => GltfLayout::Separate { bin_uri: uri_of_file_name(&format!("{stem}.bin")) },
        _ => GltfLayout::Glb,
    };
    let source = options.source;
    let base_name = source
        .and_then(|s| s.gltf.as_ref().map(|g| g.animation_name().to_string()))
        .or_else(|| source.and_then(|s| s.animation.and_then(|i| s.animations.get(i)).map(|a| a.name.clone())))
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
