//! One test per kind of malformed FBX: each is an error that names the file and what is
//! wrong, never a panic; and a property test that no mutation of a real exported file panics.

mod common;
#[path = "support/validator.rs"]
mod validator;

use cyclify::formats::{AnimationChoice, SceneReadOptions, read_fbx};
use cyclify::io::{read_clip, read_clip_with};
use proptest::prelude::*;
use std::path::PathBuf;

fn fixture() -> Vec<u8> {
    std::fs::read(common::shared_clips().join("fbx/bandai-dataset-2_walk_normal_001.fbx")).unwrap()
}

/// An ASCII FBX 7.4 scene: `models` and `connections` inside the usual header.
fn ascii(models: &str, connections: &str, takes: &str) -> String {
    format!(
        "; FBX 7.4.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}}\nObjects:  {{\n{models}}}\nConnections:  {{\n{connections}}}\n{takes}"
    )
}

const LIMB: &str = "\tNodeAttribute: 3000, \"NodeAttribute::\", \"LimbNode\" {\n\t\tTypeFlags: \"Skeleton\"\n\t}\n\tNodeAttribute: 3001, \"NodeAttribute::\", \"LimbNode\" {\n\t\tTypeFlags: \"Skeleton\"\n\t}\n\tModel: 1000, \"Model::Hips\", \"LimbNode\" {\n\t\tVersion: 232\n\t}\n\tModel: 1001, \"Model::Leg\", \"LimbNode\" {\n\t\tVersion: 232\n\t}\n";
const LIMB_LINKS: &str = "\tC: \"OO\",1000,0\n\tC: \"OO\",1001,1000\n\tC: \"OO\",3000,1000\n\tC: \"OO\",3001,1001\n";

struct Case(PathBuf);

impl Case {
    fn new(name: &str) -> Case {
        Case(validator::scratch(&format!("fbx-errors-{name}")))
    }

    fn error_with(&self, name: &str, bytes: &[u8], options: &SceneReadOptions) -> String {
        let path = self.0.join(name);
        std::fs::write(&path, bytes).unwrap();
        let message = match read_clip_with(&path, options) {
            Ok(_) => panic!("{name}: read without an error"),
            Err(e) => e.to_string(),
        };
        assert!(message.contains(&path.display().to_string()), "{name}: the error does not name the file: {message}");
        message
    }

    fn error(&self, name: &str, bytes: &[u8]) -> String {
        self.error_with(name, bytes, &SceneReadOptions::default())
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn expect(message: &str, words: &[&str]) {
    for w in words {
        assert!(message.contains(w), "expected '{w}' in: {message}");
    }
}

#[test]
fn the_fixture_reads() {
    let path = common::shared_clips().join("fbx/bandai-dataset-2_walk_normal_001.fbx");
    assert_eq!(read_clip(&path).unwrap().clip.frame_count(), 273);
}

#[test]
fn empty_fbx() {
    expect(&Case::new("empty").error("empty.fbx", b""), &["corrupt or unreadable FBX", "empty"]);
}

#[test]
fn binary_header_only() {
    let bytes = fixture();
    expect(&Case::new("header").error("header.fbx", &bytes[..27]), &["corrupt or unreadable FBX"]);
}

#[test]
fn binary_cut_short() {
    let bytes = fixture();
    expect(&Case::new("cut").error("cut.fbx", &bytes[..bytes.len() / 3]), &["corrupt or unreadable FBX"]);
}

#[test]
fn binary_cut_inside_the_first_node() {
    let bytes = fixture();
    expect(&Case::new("cut2").error("cut.fbx", &bytes[..200]), &["corrupt or unreadable FBX"]);
}

#[test]
fn binary_node_lengths_scrambled() {
    // The node records after the header overwritten with garbage.
    let mut bytes = fixture();
    bytes[27..4096].fill(0xFF);
    expect(&Case::new("scrambled").error("scrambled.fbx", &bytes), &["corrupt or unreadable FBX"]);
}

#[test]
fn not_fbx_at_all() {
    expect(&Case::new("png").error("image.fbx", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"), &["corrupt or unreadable FBX"]);
}

#[test]
fn ascii_with_no_animation() {
    let text = ascii(LIMB, LIMB_LINKS, "");
    expect(&Case::new("noanim").error("still.fbx", text.as_bytes()), &["no animation (take)"]);
}

#[test]
fn ascii_with_no_bones() {
    let models = "\tModel: 1000, \"Model::Box\", \"Null\" {\n\t\tVersion: 232\n\t}\n\tAnimationStack: 2000, \"AnimStack::Take 001\", \"\" {\n\t}\n\tAnimationLayer: 2001, \"AnimLayer::Base\", \"\" {\n\t}\n";
    let links = "\tC: \"OO\",1000,0\n\tC: \"OO\",2001,2000\n";
    expect(&Case::new("nobones").error("nobones.fbx", ascii(models, links, "").as_bytes()), &["no bones"]);
}

#[test]
fn ascii_take_that_moves_no_bone() {
    let models = format!(
        "{LIMB}\tAnimationStack: 2000, \"AnimStack::Idle\", \"\" {{\n\t}}\n\tAnimationLayer: 2001, \"AnimLayer::Base\", \"\" {{\n\t}}\n"
    );
    let links = format!("{LIMB_LINKS}\tC: \"OO\",2001,2000\n");
    expect(
        &Case::new("still").error("idle.fbx", ascii(&models, &links, "").as_bytes()),
        &["'Idle' animates none of the skeleton's bones"],
    );
}

#[test]
fn unknown_take_lists_the_ones_there_are() {
    let options = SceneReadOptions { animation: Some(AnimationChoice::Name("run".into())), fps: None };
    let m = Case::new("choice").error_with("walk.fbx", &fixture(), &options);
    expect(&m, &["no take named 'run'", "0 'dataset-2_walk_normal_001|dataset-2_walk_normal_001'"]);
    let options = SceneReadOptions { animation: Some(AnimationChoice::Index(3)), fps: None };
    expect(&Case::new("choice2").error_with("walk.fbx", &fixture(), &options), &["no take number 3"]);
}

#[test]
fn ascii_cut_inside_a_block() {
    let text = ascii(LIMB, LIMB_LINKS, "");
    let cut = &text[..text.find("Version: 232").unwrap()];
    expect(&Case::new("asciicut").error("cut.fbx", cut.as_bytes()), &["FBX"]);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    /// Mutations of a real exported FBX (bytes anywhere, or cut short) read or fail, never panic.
    #[test]
    fn no_mutation_panics(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8), cut in proptest::option::of(any::<usize>())) {
        let mut bytes = fixture();
        for (at, v) in edits {
            let i = at % bytes.len();
            bytes[i] = v;
        }
        if let Some(c) = cut {
            bytes.truncate(c % (bytes.len() + 1));
        }
        let _ = read_fbx(&bytes, &SceneReadOptions::default());
    }
}
