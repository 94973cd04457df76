//! The files a glTF document refers to (buffers and images by URI), found only inside the
//! document's folder.
//!
//! A URI is percent-decoded first, then accepted only as a relative path of plain components:
//! no scheme (`file:`, `http:`, a drive letter), no leading `/`, no query or fragment, no
//! empty or `..` component, no backslash, colon or NUL. It is then resolved in the folder of
//! the glTF file as given, symbolic links followed, and refused unless the file it reaches is
//! still inside that folder; the file opened is checked again after opening. Nothing outside
//! the folder is ever opened.

use super::{FileError, MAX_INPUT_BYTES, check_input, open_regular};
use crate::text::escaped;
use std::io::Read;
use std::path::{Path, PathBuf};

/// At most this many bytes are read for the files one glTF document refers to, together.
pub const MAX_REFERENCED_BYTES: u64 = 1 << 30;

/// Why a URI is not read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum UriError {
    #[error("the URI is empty")]
    Empty,
    #[error(
        "'{}' names the scheme '{}:'; only relative references to files inside the glTF's folder are read",
        escaped(uri),
        escaped(scheme)
    )]
    Scheme { uri: String, scheme: String },
    #[error("'{}' is an absolute path; only relative references to files inside the glTF's folder are read", escaped(.0))]
    Absolute(String),
    #[error("'{}' has a query or fragment ('?' or '#'), which a file reference does not", escaped(.0))]
    QueryOrFragment(String),
    #[error("'{}' has a malformed percent escape at byte {at}", escaped(uri))]
    BadEscape { uri: String, at: usize },
    #[error("'{}' holds a NUL byte", escaped(.0))]
    Nul(String),
    #[error("'{}' holds a backslash; path components are separated by '/' only", escaped(.0))]
    Backslash(String),
    #[error("'{}' holds a colon (a drive letter or a stream name); it is not a plain relative path", escaped(.0))]
    Colon(String),
    #[error("'{}' has an empty path component", escaped(.0))]
    EmptyComponent(String),
    #[error("'{}' has a '..' component; files outside the glTF's folder are never read", escaped(.0))]
    Parent(String),
    #[error(
        "'{}' leads outside the glTF's folder (to {}) through a symbolic link; files outside it are never read",
        escaped(uri),
        crate::text::shown(target)
    )]
    Outside { uri: String, target: PathBuf },
    #[error("'{}': no such file in the glTF's folder", escaped(.0))]
    Missing(String),
    #[error(
        "'{}' would bring the files this glTF refers to past {MAX_REFERENCED_BYTES} bytes (1 GiB) together",
        escaped(.0)
    )]
    TooMuch(String),
}

/// The relative path a URI stands for, checked as the module says; `.` components are
/// dropped. Pure: nothing is looked up.
pub fn relative_path_of_uri(uri: &str) -> Result<PathBuf, UriError> {
    if uri.is_empty() {
        return Err(UriError::Empty);
    }
    // RFC 3986: a scheme is a letter, then letters, digits, '+', '-' or '.', then ':'. A
    // Windows drive letter ("C:") reads as one too.
    if let Some(colon) = uri.find(':') {
        let head = &uri[..colon];
        let is_scheme = head.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && head.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
        if is_scheme {
            return Err(UriError::Scheme { uri: uri.to_string(), scheme: head.to_string() });
        }
    }
    if uri.starts_with('/') {
        return Err(UriError::Absolute(uri.to_string()));
    }
    if uri.contains(['?', '#']) {
        return Err(UriError::QueryOrFragment(uri.to_string()));
    }
    let decoded = percent_decode(uri)?;
    if decoded.contains(&0) {
        return Err(UriError::Nul(uri.to_string()));
    }
    if decoded.contains(&b'\\') {
        return Err(UriError::Backslash(uri.to_string()));
    }
    if decoded.contains(&b':') {
        return Err(UriError::Colon(uri.to_string()));
    }
    if decoded.first() == Some(&b'/') {
        return Err(UriError::Absolute(uri.to_string()));
    }
    components(&decoded, uri)
}

#[cfg(unix)]
fn os_name(bytes: &[u8], _uri: &str) -> Result<std::ffi::OsString, UriError> {
    use std::os::unix::ffi::OsStrExt;
    Ok(std::ffi::OsStr::from_bytes(bytes).to_owned())
}

#[cfg(not(unix))]
fn os_name(bytes: &[u8], uri: &str) -> Result<std::ffi::OsString, UriError> {
    String::from_utf8(bytes.to_vec()).map(Into::into).map_err(|_| UriError::BadEscape { uri: uri.to_string(), at: 0 })
}

fn percent_decode(uri: &str) -> Result<Vec<u8>, UriError> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
            match hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                Some(v) => out.push(v),
                None => return Err(UriError::BadEscape { uri: uri.to_string(), at: i }),
            }
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Ok(out)
}

/// The relative path an FBX texture's file name stands for: the same rules as for a URI but
/// not percent-decoded, and a backslash (as Windows tools write) taken for '/'. Pure.
pub fn relative_path_of_file_name(name: &str) -> Result<PathBuf, UriError> {
    if name.is_empty() {
        return Err(UriError::Empty);
    }
    let slashed = name.replace('\\', "/");
    let bytes = slashed.as_bytes();
    if bytes.contains(&0) {
        return Err(UriError::Nul(name.to_string()));
    }
    if bytes.first() == Some(&b'/') {
        return Err(UriError::Absolute(name.to_string()));
    }
    if bytes.contains(&b':') {
        return Err(UriError::Colon(name.to_string()));
    }
    components(bytes, name)
}

/// A relative path of plain components (`.` dropped; empty and `..` refused).
fn components(path_bytes: &[u8], shown_as: &str) -> Result<PathBuf, UriError> {
    let mut path = PathBuf::new();
    for component in path_bytes.split(|b| *b == b'/') {
        match component {
            b"" => return Err(UriError::EmptyComponent(shown_as.to_string())),
            b"." => {}
            b".." => return Err(UriError::Parent(shown_as.to_string())),
            name => path.push(os_name(name, shown_as)?),
        }
    }
    if path.as_os_str().is_empty() {
        return Err(UriError::EmptyComponent(shown_as.to_string()));
    }
    Ok(path)
}

/// The folder a glTF file's references are resolved in: the folder of the path as given
/// (not of the file a symbolic link names), with its own links resolved.
pub fn document_folder(gltf_path: &Path) -> Result<PathBuf, FileError> {
    let dir = gltf_path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::canonicalize(dir).map_err(|cause| FileError::Io { path: dir.to_owned(), cause })
}

/// The file `uri` names inside `folder` (canonical, from [`document_folder`]), itself
/// canonical: every link on the way followed, and refused unless it stays inside `folder`.
pub fn resolve_in_folder(folder: &Path, uri: &str) -> Result<PathBuf, UriError> {
    resolve_relative(folder, &relative_path_of_uri(uri)?, uri)
}

/// The file at the checked relative path `relative` (shown as `uri`) inside `folder`.
fn resolve_relative(folder: &Path, relative: &Path, uri: &str) -> Result<PathBuf, UriError> {
    let target = std::fs::canonicalize(folder.join(relative)).map_err(|_| UriError::Missing(uri.to_string()))?;
    if !target.starts_with(folder) {
        return Err(UriError::Outside { uri: uri.to_string(), target });
    }
    Ok(target)
}

/// Reads the files one glTF document refers to: each URI resolved by [`resolve_in_folder`],
/// read as a regular file, checked again once open, at most [`MAX_REFERENCED_BYTES`]
/// together. Records every file it read.
pub struct References {
    folder: PathBuf,
    read_bytes: u64,
    /// The files read, canonical, each once.
    pub files: Vec<PathBuf>,
}

impl References {
    /// For the glTF file at `gltf_path`.
    pub fn new(gltf_path: &Path) -> Result<References, FileError> {
        Ok(References { folder: document_folder(gltf_path)?, read_bytes: 0, files: Vec::new() })
    }

    /// The bytes of the file `uri` names, or why it is not read (worded for a message).
    pub fn read(&mut self, uri: &str) -> Result<Vec<u8>, String> {
        let path = resolve_in_folder(&self.folder, uri).map_err(|e| e.to_string())?;
        self.read_resolved(path, uri)
    }

    /// The bytes of the file an FBX texture's file name names (see
    /// [`relative_path_of_file_name`]), by the same rules; worded for an FBX.
    pub fn read_file_name(&mut self, name: &str) -> Result<Vec<u8>, String> {
        let path = relative_path_of_file_name(name)
            .and_then(|relative| resolve_relative(&self.folder, &relative, name))
            .map_err(|e| e.to_string().replace("the glTF's folder", "the FBX's folder"))?;
        self.read_resolved(path, name).map_err(|e| e.replace("the glTF's folder", "the FBX's folder"))
    }

    fn read_resolved(&mut self, path: PathBuf, uri: &str) -> Result<Vec<u8>, String> {
        let m = check_input(&path).map_err(|e| e.to_string())?;
        if self.read_bytes + m.len() > MAX_REFERENCED_BYTES {
            return Err(UriError::TooMuch(uri.to_string()).to_string());
        }
        let file = open_regular(&path).map_err(|e| e.to_string())?;
        // The file opened is the one checked: a link swapped in on the way is caught here.
        if let Some(opened) = opened_path(&file)
            && !opened.starts_with(&self.folder)
        {
            return Err(UriError::Outside { uri: uri.to_string(), target: opened }.to_string());
        }
        let limit = (MAX_REFERENCED_BYTES - self.read_bytes).min(MAX_INPUT_BYTES);
        let mut bytes = Vec::with_capacity(m.len().min(limit) as usize);
        file.take(limit + 1)
            .read_to_end(&mut bytes)
            .map_err(|cause| FileError::Io { path: path.clone(), cause }.to_string())?;
        if bytes.len() as u64 > limit {
            return Err(UriError::TooMuch(uri.to_string()).to_string());
        }
        self.read_bytes += bytes.len() as u64;
        if !self.files.contains(&path) {
            self.files.push(path);
        }
        Ok(bytes)
    }
}

/// Where an open file really is (Linux: the link `/proc/self/fd/N` names it).
#[cfg(target_os = "linux")]
fn opened_path(file: &std::fs::File) -> Option<PathBuf> {
    use std::os::fd::AsRawFd;
    std::fs::read_link(format!("/proc/self/fd/{}", file.as_raw_fd())).ok()
}

#[cfg(not(target_os = "linux"))]
fn opened_path(_file: &std::fs::File) -> Option<PathBuf> {
    None
}

/// The files a glTF or GLB file refers to that exist inside its folder (canonical), found
/// without reading them; empty for other files and for files that cannot be read as glTF.
/// Outputs are checked against these before any work, as they are against the file itself.
pub fn referenced_files(path: &Path) -> Vec<PathBuf> {
    let Some(json) = document_json(path) else { return Vec::new() };
    let Ok(folder) = document_folder(path) else { return Vec::new() };
    let mut out = Vec::new();
    for list in ["buffers", "images"] {
        let entries = json.get(list).and_then(|v| v.as_array()).into_iter().flatten();
        for uri in entries.filter_map(|x| x.get("uri").and_then(|u| u.as_str())) {
            if let Ok(p) = resolve_in_folder(&folder, uri)
                && !out.contains(&p)
            {
                out.push(p);
            }
        }
    }
    out
}

/// The JSON of a `.gltf` or the JSON chunk of a `.glb`, read only as far as needed.
fn document_json(path: &Path) -> Option<serde_json::Value> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    if ext != "gltf" && ext != "glb" {
        return None;
    }
    let m = check_input(path).ok()?;
    let mut file = open_regular(path).ok()?;
    let mut head = [0u8; 20];
    let n = read_up_to(&mut file, &mut head).ok()?;
    if n == 20 && head.starts_with(b"glTF") {
        let json_len = u32::from_le_bytes([head[12], head[13], head[14], head[15]]) as u64;
        if &head[16..20] != b"JSON" || json_len > m.len() {
            return None;
        }
        let mut json = Vec::with_capacity(json_len as usize);
        file.take(json_len).read_to_end(&mut json).ok()?;
        return serde_json::from_slice(&json).ok();
    }
    let mut bytes = head[..n].to_vec();
    file.take(MAX_INPUT_BYTES).read_to_end(&mut bytes).ok()?;
    serde_json::from_slice(&bytes).ok()
}

fn read_up_to(file: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match file.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_relative_paths_are_accepted() {
        let ok = |uri: &str, path: &str| assert_eq!(relative_path_of_uri(uri), Ok(PathBuf::from(path)), "{uri}");
        ok("walk.bin", "walk.bin");
        ok("textures/skin%20base.png", "textures/skin base.png");
        ok("./walk.bin", "walk.bin");
        ok("a%25b.bin", "a%b.bin");
        ok("%C3%BC.bin", "ü.bin");
        let refused = [
            "",
            "../../../../etc/passwd",
            "..%2F..%2Fsecret.txt",
            "%2Fetc%2Fshadow",
            "%2Fproc%2Fself%2Fenviron",
            "/etc/passwd",
            "//server/share/a.bin",
            "file:///etc/passwd",
            "http://example.com/a.bin",
            "C:/Windows/win.ini",
            "C%3A/a.bin",
            "a\\..\\b.bin",
            "a%5Cb.bin",
            "a%00.bin",
            "a//b.bin",
            "a/./../b.bin",
            "a/%2E%2E/b.bin",
            "a.bin?x=1",
            "a.bin#frag",
            "a%zz.bin",
            "a%2",
            ".",
        ];
        for uri in refused {
            assert!(relative_path_of_uri(uri).is_err(), "{uri} was accepted");
        }
        assert!(matches!(relative_path_of_uri("..%2Fx"), Err(UriError::Parent(_))));
        assert!(matches!(relative_path_of_uri("http://x"), Err(UriError::Scheme { .. })));
    }

    #[test]
    fn fbx_file_names_are_plain_relative_paths_with_either_separator() {
        let ok =
            |name: &str, path: &str| assert_eq!(relative_path_of_file_name(name), Ok(PathBuf::from(path)), "{name}");
        ok("Body_BaseColor.png", "Body_BaseColor.png");
        ok("walk.fbm\\Body 50%.png", "walk.fbm/Body 50%.png");
        ok("./textures/a.png", "textures/a.png");
        for name in [
            "",
            "../a.png",
            "..\\a.png",
            "a\\..\\..\\b.png",
            "/etc/passwd",
            "\\\\server\\a.png",
            "C:\\a.png",
            "a\0.png",
            "a//b.png",
        ] {
            assert!(relative_path_of_file_name(name).is_err(), "{name} was accepted");
        }
    }

    #[test]
    fn messages_name_the_uri_with_hidden_characters_escaped() {
        let e = relative_path_of_uri("../\u{1b}[2J.bin").unwrap_err().to_string();
        assert!(e.contains("'../\\u{1b}[2J.bin'") && e.contains(".."), "{e}");
    }
}
