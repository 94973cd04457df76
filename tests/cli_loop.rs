//! `cyclify loop` on the bundled walk: a closing frame ends a single loop and a stream alike.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-cli-loop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn walk() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/131_01.bvh")
}

/// Runs `cyclify loop WALK -o OUT ARGS..` and returns the written file's frame lines.
fn loop_lines(out: &Path, args: &[&str]) -> Vec<String> {
    let run = Command::new(env!("CARGO_BIN_EXE_cyclify"))
        .arg("loop")
        .arg(walk())
        .arg("-o")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = std::fs::read_to_string(out).unwrap();
    text.lines().skip_while(|l| !l.starts_with("Frame Time:")).skip(1).map(str::to_string).collect()
}

#[test]
fn a_closing_frame_ends_a_loop_and_a_stream_on_the_next_repetitions_first_pose() {
    let dir = scratch("closing");
    let three = loop_lines(&dir.join("three.bvh"), &["--repeat", "3"]);
    assert_eq!(three.len() % 3, 0);
    let l = three.len() / 3;
    assert!(l > 8, "a loop of {l} frames");

    let one = loop_lines(&dir.join("one.bvh"), &["--closing-frame"]);
    assert_eq!(one.len(), l + 1, "one loop of {l} frames and its closing frame");
    assert_eq!(one[..], three[..l + 1]);
    let two = loop_lines(&dir.join("two.bvh"), &["--repeat", "2", "--closing-frame"]);
    assert_eq!(two.len(), 2 * l + 1, "two loops of {l} frames and the closing frame");
    // The closing frame is the third repetition's first frame, as the stream of three has it.
    assert_eq!(two[..], three[..2 * l + 1]);
    let _ = std::fs::remove_dir_all(&dir);
}
