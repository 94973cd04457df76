//! The Khronos glTF-Validator (npm package `gltf-validator`), run through node on files the
//! tests wrote. A test that needs it fails, saying how to install it, when it cannot be run.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// One file's verdict.
#[derive(Debug)]
pub struct Verdict {
    pub file: String,
    pub errors: u64,
    pub warnings: u64,
    /// (code, severity, JSON pointer, message); severity 0 error, 1 warning, 2 info, 3 hint.
    pub messages: Vec<(String, u64, String, String)>,
}

fn module_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("GLTF_VALIDATOR_MODULE") {
        return PathBuf::from(dir);
    }
    let root = Command::new("npm").args(["root", "-g"]).output().unwrap_or_else(|e| {
        panic!("the glTF validator tests need node and npm (npm root -g failed: {e}); install node, then `npm install -g gltf-validator`")
    });
    PathBuf::from(String::from_utf8_lossy(&root.stdout).trim()).join("gltf-validator")
}

/// Validates every file (a `.gltf`'s `.bin` is read from beside it).
pub fn validate(files: &[PathBuf]) -> Vec<Verdict> {
    let module = module_dir();
    assert!(
        module.join("package.json").is_file(),
        "the glTF validator is not installed at {} (run `npm install -g gltf-validator`; .ci/run installs it)",
        module.display()
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/validate_gltf.js");
    let mut out = Vec::new();
    for chunk in files.chunks(200) {
        let run = Command::new("node")
            .arg(&script)
            .args(chunk)
            .env("GLTF_VALIDATOR_MODULE", &module)
            .output()
            .unwrap_or_else(|e| panic!("cannot run node for the glTF validator: {e}"));
        assert!(run.status.success(), "the glTF validator failed: {}", String::from_utf8_lossy(&run.stderr));
        for line in String::from_utf8_lossy(&run.stdout).lines() {
            let v: serde_json::Value = serde_json::from_str(line).expect("validator output is JSON");
            let messages = v["messages"]
                .as_array()
                .map(|m| {
                    m.iter()
                        .map(|x| {
                            (
                                x[0].as_str().unwrap_or("").to_string(),
                                x[1].as_u64().unwrap_or(0),
                                x[2].as_str().unwrap_or("").to_string(),
                                x[3].as_str().unwrap_or("").to_string(),
                            )
                        })
                        .collect()
                })
                .unwrap_or_default();
            out.push(Verdict {
                file: v["file"].as_str().unwrap_or("").to_string(),
                errors: v["errors"].as_u64().unwrap_or(1),
                warnings: v["warnings"].as_u64().unwrap_or(1),
                messages,
            });
        }
    }
    assert_eq!(out.len(), files.len(), "the validator reported on {} of {} files", out.len(), files.len());
    out
}

/// Fails unless every file passes with no error and no warning.
pub fn assert_clean(files: &[PathBuf]) {
    let verdicts = validate(files);
    let bad: Vec<String> = verdicts
        .iter()
        .filter(|v| v.errors > 0 || v.warnings > 0)
        .map(|v| {
            let shown: Vec<String> = v
                .messages
                .iter()
                .filter(|m| m.1 <= 1)
                .take(5)
                .map(|m| format!("{} at {}: {}", m.0, m.2, m.3))
                .collect();
            format!("{}: {} errors, {} warnings: {}", v.file, v.errors, v.warnings, shown.join("; "))
        })
        .collect();
    assert!(bad.is_empty(), "files the validator does not pass:\n{}", bad.join("\n"));
    println!("glTF validator: {} files, 0 errors, 0 warnings", verdicts.len());
}

/// [`assert_clean_beside`] for the files written back from a glTF source, [`assert_clean`] for
/// the others (`None`: not from a glTF).
pub fn assert_clean_from(files: &[(PathBuf, Option<PathBuf>)]) {
    let beside: Vec<(PathBuf, PathBuf)> =
        files.iter().filter_map(|(o, s)| s.as_ref().map(|s| (o.clone(), s.clone()))).collect();
    let alone: Vec<PathBuf> = files.iter().filter(|(_, s)| s.is_none()).map(|(o, _)| o.clone()).collect();
    if !beside.is_empty() {
        assert_clean_beside(&beside);
    }
    if !alone.is_empty() {
        assert_clean(&alone);
    }
}

/// The glTF a file in the shared clips was read from, if it is one (`None` for BVH and FBX).
pub fn gltf_source(path: &Path) -> Option<PathBuf> {
    path.extension().is_some_and(|e| e == "glb" || e == "gltf").then(|| path.to_owned())
}

/// Fails unless every written file passes with no error and no warning of its own: each
/// issue it has (by code) the source it was written back from has too.
pub fn assert_clean_beside(pairs: &[(PathBuf, PathBuf)]) {
    let files: Vec<PathBuf> = pairs.iter().flat_map(|(o, s)| [o.clone(), s.clone()]).collect();
    let verdicts = validate(&files);
    let mut bad = Vec::new();
    for pair in verdicts.chunks(2) {
        let (out, source) = (&pair[0], &pair[1]);
        let known: std::collections::HashSet<&str> = source.messages.iter().map(|m| m.0.as_str()).collect();
        let own: Vec<String> = out
            .messages
            .iter()
            .filter(|m| m.1 <= 1 && !known.contains(m.0.as_str()))
            .take(5)
            .map(|m| format!("{} at {}: {}", m.0, m.2, m.3))
            .collect();
        if !own.is_empty() {
            bad.push(format!("{}: {}", out.file, own.join("; ")));
        }
    }
    assert!(bad.is_empty(), "files with validator issues of their own:\n{}", bad.join("\n"));
    println!("glTF validator: {} files, no issue their sources do not have", pairs.len());
}

/// A fresh folder for a test's output files.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}
