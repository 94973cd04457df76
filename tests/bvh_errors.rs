//! One test per kind of malformed BVH: each is an error naming the line and what was expected,
//! never a panic.

use cyclify::formats::{BvhErrorKind, BvhWarning, read_bvh};
use proptest::prelude::*;

const GOOD: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Leg\n\t{\n\t\tOFFSET 0 -1 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -1 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 1 0 0 0 0 10 20 30\n0 1 1 0 0 0 11 21 31\n";

fn kind_of(text: &str) -> (usize, BvhErrorKind) {
    let e = read_bvh(text.as_bytes()).expect_err("should fail");
    (e.line, e.kind)
}

#[test]
fn good_file_reads() {
    let f = read_bvh(GOOD.as_bytes()).unwrap();
    assert_eq!(f.clip.frame_count(), 2);
    assert!(f.warnings.is_empty());
}

#[test]
fn crlf_tabs_namespaces_and_missing_end_sites_read() {
    let text = GOOD.replace("Hips", "Beta:Hips").replace('\n', "\r\n").replace("Frames: 2", "Frames:\t2");
    let text = text.replace("\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 -1 0\r\n\t\t}\r\n", "");
    let f = read_bvh(text.as_bytes()).unwrap();
    assert_eq!(f.clip.skeleton().joint(cyclify::model::JointId(0)).name, "Beta:Hips");
    assert!(f.clip.skeleton().joint(cyclify::model::JointId(1)).end_site.is_none());
}

#[test]
fn non_numeric_value() {
    let (line, kind) = kind_of(&GOOD.replace("11 21 31", "11 abc 31"));
    assert_eq!(line, 20);
    assert_eq!(kind, BvhErrorKind::BadNumber("abc".into()));
}

#[test]
fn wrong_number_of_values() {
    let (line, kind) = kind_of(&GOOD.replace("10 20 30", "10 20"));
    assert_eq!(line, 19);
    assert_eq!(kind, BvhErrorKind::WrongValueCount { expected: 9, got: 8 });
}

#[test]
fn missing_closing_brace() {
    let (_, kind) = kind_of(&GOOD.replacen("\t}\n}\n", "\t}\n", 1));
    assert!(matches!(kind, BvhErrorKind::UnclosedBrace(2)), "{kind:?}");
}

#[test]
fn extra_closing_brace() {
    let (line, kind) = kind_of(&GOOD.replace("}\nMOTION", "}\n}\nMOTION"));
    assert_eq!((line, kind), (16, BvhErrorKind::ExtraBrace));
}

#[test]
fn unknown_channel() {
    let (line, kind) = kind_of(&GOOD.replace("3 Zrotation Xrotation Yrotation", "3 Zrotation Wrotation Yrotation"));
    assert_eq!((line, kind), (9, BvhErrorKind::UnknownChannel("Wrotation".into())));
}

#[test]
fn nan_and_infinity() {
    for bad in ["nan", "NaN", "inf", "-infinity"] {
        let (line, kind) = kind_of(&GOOD.replace("11 21 31", &format!("11 {bad} 31")));
        assert_eq!((line, kind), (20, BvhErrorKind::NonFinite(bad.into())));
    }
    let (line, kind) = kind_of(&GOOD.replace("OFFSET 0 -1 0\n\t\tCHANNELS", "OFFSET 0 nan 0\n\t\tCHANNELS"));
    assert_eq!((line, kind), (8, BvhErrorKind::NonFinite("nan".into())));
}

#[test]
fn empty_and_blank_files() {
    assert_eq!(kind_of("").1, BvhErrorKind::Empty);
    assert_eq!(kind_of(" \n\t\r\n").1, BvhErrorKind::Empty);
}

#[test]
fn binary_file() {
    let mut bytes = b"HIERARCHY\n".to_vec();
    bytes.extend_from_slice(&[0, 159, 146, 150, 0xff]);
    let e = read_bvh(&bytes).unwrap_err();
    assert_eq!(e.kind, BvhErrorKind::Binary);
    let e = read_bvh(&[0x89, b'P', b'N', b'G', 13, 10, 26, 10]).unwrap_err();
    assert_eq!(e.kind, BvhErrorKind::Binary);
}

#[test]
fn frame_count_mismatch_is_a_warning_naming_both_numbers() {
    let f = read_bvh(GOOD.replace("Frames: 2", "Frames: 5").as_bytes()).unwrap();
    assert_eq!(f.clip.frame_count(), 2);
    assert_eq!(f.warnings, vec![BvhWarning::FrameCountMismatch { line: 17, declared: 5, found: 2 }]);
    let msg = f.warnings[0].to_string();
    assert!(msg.contains('5') && msg.contains('2'), "{msg}");
}

#[test]
fn absurd_frame_count_does_not_allocate_for_it() {
    // Were this honoured, 18 446 744 073 709 551 615 frames would not fit in any memory.
    let f = read_bvh(GOOD.replace("Frames: 2", "Frames: 18446744073709551615").as_bytes()).unwrap();
    assert_eq!(f.clip.frame_count(), 2);
    assert_eq!(f.warnings.len(), 1);
}

#[test]
fn no_frames() {
    let text = GOOD.split("0 1 0 0").next().unwrap();
    assert_eq!(kind_of(text).1, BvhErrorKind::NoFrames);
}

#[test]
fn bad_frame_time() {
    let (line, kind) = kind_of(&GOOD.replace("Frame Time: 0.033333", "Frame Time: 0"));
    assert_eq!((line, kind), (18, BvhErrorKind::BadFrameTime(0.0)));
    let (line, kind) = kind_of(&GOOD.replace("Frame Time: 0.033333", "Frame Time: fast"));
    assert_eq!((line, kind), (18, BvhErrorKind::BadNumber("fast".into())));
}

#[test]
fn missing_hierarchy_keyword() {
    let (line, kind) = kind_of(&GOOD.replace("HIERARCHY\n", "HIERARCH\n"));
    assert_eq!(line, 1);
    assert!(matches!(kind, BvhErrorKind::Expected { expected: "HIERARCHY", .. }));
}

#[test]
fn duplicate_joint_names() {
    let (line, kind) = kind_of(&GOOD.replace("JOINT Leg", "JOINT Hips"));
    assert_eq!(line, 2);
    assert!(matches!(kind, BvhErrorKind::Model(_)), "{kind:?}");
}

#[test]
fn absurd_channel_count() {
    let (line, kind) = kind_of(&GOOD.replace("CHANNELS 3", "CHANNELS 99999999"));
    assert_eq!(line, 9);
    assert!(matches!(kind, BvhErrorKind::Expected { .. }), "{kind:?}");
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let mut text = String::from("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
    for i in 0..5000 {
        text.push_str(&format!("JOINT J{i}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n"));
    }
    assert!(matches!(kind_of(&text).1, BvhErrorKind::TooDeep(_)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn no_mutation_of_a_good_file_panics(pos in 0usize..GOOD.len(), byte in any::<u8>(), cut in 0usize..GOOD.len()) {
        let mut bytes = GOOD.as_bytes().to_vec();
        bytes[pos] = byte;
        let _ = read_bvh(&bytes);
        let _ = read_bvh(&bytes[..cut]);
    }
}

#[test]
fn a_byte_order_mark_and_cr_only_line_ends_read() {
    let with_bom = format!("\u{feff}{GOOD}");
    assert_eq!(read_bvh(with_bom.as_bytes()).unwrap().clip.frame_count(), 2);
    let cr = GOOD.replace('\n', "\r");
    let f = read_bvh(cr.as_bytes()).unwrap();
    assert_eq!(f.clip.frame_count(), 2);
    // Line numbers count CR-only lines as lines.
    let (line, _) = kind_of(&cr.replace("11 21 31", "11 abc 31"));
    assert_eq!(line, 20);
}

#[test]
fn utf16_is_named() {
    let mut bytes = vec![0xff, 0xfe];
    bytes.extend(GOOD.encode_utf16().flat_map(|u| u.to_le_bytes()));
    assert_eq!(read_bvh(&bytes).unwrap_err().kind, BvhErrorKind::Utf16);
}

#[test]
fn frame_times_outside_the_plausible_range() {
    for bad in ["1e-300", "1e-9", "0.00005", "11", "1e300"] {
        let (line, kind) = kind_of(&GOOD.replace("Frame Time: 0.033333", &format!("Frame Time: {bad}")));
        assert_eq!((line, kind), (18, BvhErrorKind::FrameTimeOutOfRange(bad.into())), "{bad}");
    }
    let msg = read_bvh(GOOD.replace("0.033333", "1e-9").as_bytes()).unwrap_err().to_string();
    assert!(msg.contains("0.0001") && msg.contains("10 s"), "{msg}");
    for ok in ["0.0001", "10", "0.001"] {
        assert!(read_bvh(GOOD.replace("0.033333", ok).as_bytes()).is_ok(), "{ok}");
    }
}

#[test]
fn values_beyond_the_limits_are_refused_on_their_own_line() {
    // A translation that would overflow single precision in forward kinematics.
    let (line, kind) = kind_of(&GOOD.replace("0 1 1 0 0 0", "0 3e38 1 0 0 0"));
    assert_eq!((line, kind), (20, BvhErrorKind::PositionOutOfRange("3e38".into())));
    // One that overflows single precision itself (it once was reported on the frame time line).
    let (line, kind) = kind_of(&GOOD.replace("0 1 1 0 0 0", "0 1e39 1 0 0 0"));
    assert_eq!((line, kind), (20, BvhErrorKind::PositionOutOfRange("1e39".into())));
    let (line, kind) = kind_of(&GOOD.replace("11 21 31", "11 1e30 31"));
    assert_eq!((line, kind), (20, BvhErrorKind::RotationOutOfRange("1e30".into())));
    let (line, kind) = kind_of(&GOOD.replace("OFFSET 0 -1 0\n\t\tCHANNELS", "OFFSET 0 -1e7 0\n\t\tCHANNELS"));
    assert_eq!((line, kind), (8, BvhErrorKind::PositionOutOfRange("-1e7".into())));
    // Within the limits: many turns read as the same rotation as the angle less those turns.
    let turned = read_bvh(GOOD.replace("11 21 31", "11 360021 31").as_bytes()).unwrap().clip;
    let plain = read_bvh(GOOD.as_bytes()).unwrap().clip;
    let (a, b) = (turned.rotation(1, cyclify::model::JointId(1)), plain.rotation(1, cyclify::model::JointId(1)));
    assert!(a.dot(b).abs() > 1.0 - 1e-6, "{a} {b}");
}

#[test]
fn too_many_joints_frames_or_words() {
    let mut text = String::from("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
    for i in 0..1200 {
        text.push_str(&format!("JOINT J{i}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n}}\n"));
    }
    text.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n");
    let (line, kind) = kind_of(&text);
    assert_eq!(kind, BvhErrorKind::TooManyJoints);
    assert_eq!(line, 6 + 5 * 999);
    // Two million and one frames of a root with one channel: the frame beyond the limit is named.
    let mut text = GOOD
        .split("MOTION")
        .next()
        .unwrap()
        .replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation", "CHANNELS 1 Xposition")
        .replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 0");
    text.push_str("MOTION\nFrames: 2000001\nFrame Time: 0.01\n");
    text.push_str(&"0\n".repeat(2_000_001));
    let (line, kind) = kind_of(&text);
    assert_eq!(kind, BvhErrorKind::TooManyFrames(2_000_000, 2));
    assert_eq!(line, 18 + 2_000_001);
    let words = format!("HIERARCHY\nROOT A\n{}", "x ".repeat(1_000_001));
    assert_eq!(kind_of(&words).1, BvhErrorKind::HeaderTooLong);
}

#[test]
fn control_characters_are_escaped_in_messages_and_refused_in_names() {
    let mut text = GOOD.replace("11 21 31", "11 2\u{0}1 31");
    // Beyond the first 4 KiB a NUL is not taken for a binary file.
    text = text.replace("HIERARCHY\n", &format!("HIERARCHY\n{}", " \n".repeat(3000)));
    let msg = read_bvh(text.as_bytes()).unwrap_err().to_string();
    assert!(msg.contains("'2\\01'") && !msg.contains('\u{0}'), "{msg}");
    let (line, kind) = kind_of(&GOOD.replace("JOINT Leg", "JOINT Le\u{1b}[31mg"));
    assert_eq!((line, kind), (6, BvhErrorKind::ControlInName("Le\\u{1b}[31mg".into())));
    let msg = read_bvh(GOOD.replace("HIERARCHY", "HIER\u{200b}ARCHY").as_bytes()).unwrap_err().to_string();
    assert!(msg.contains("\\u{200b}"), "{msg}");
}
