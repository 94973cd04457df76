//! An ASCII FBX 6.1 written here (three limb models, one take of linear curves keyed at 30 fps
//! in the old `Takes` layout; Y-up centimetres, or Z-up inches) reads to the joint positions its
//! curves give, in metres, +Y up, through the reader and through `io::read_clip`.

use cyclify::formats::{SceneReadOptions, read_fbx};
use cyclify::io::{Format, read_clip};
use cyclify::kinematics::forward_kinematics;
use glam::Vec3;

/// One second in FBX time units.
const SECOND: i64 = 46_186_158_000;
/// Keys every 1/30 s over one second.
const KEYS: i64 = 31;

/// `Channel: "X" { ... }` keyed linearly from `from` to `to` over the second.
fn channel(axis: &str, from: f64, to: f64) -> String {
    let keys: Vec<String> = (0..KEYS)
        .map(|k| {
            let value = from + (to - from) * k as f64 / (KEYS - 1) as f64;
            format!("{},{value},L", k * SECOND / (KEYS - 1))
        })
        .collect();
    format!(
        "\t\t\t\t\tChannel: \"{axis}\" {{\n\t\t\t\t\t\tDefault: {from}\n\t\t\t\t\t\tKeyVer: 4005\n\t\t\t\t\t\tKeyCount: {KEYS}\n\t\t\t\t\t\tKey: {}\n\t\t\t\t\t\tColor: 1,1,1\n\t\t\t\t\t}}\n",
        keys.join(",")
    )
}

/// `Channel: "T"` (or R, S) with its X, Y and Z curves, each `[from, to]`.
fn vector(name: &str, xyz: [[f64; 2]; 3]) -> String {
    let curves: String = ["X", "Y", "Z"].iter().zip(xyz).map(|(axis, [a, b])| channel(axis, a, b)).collect();
    format!("\t\t\t\tChannel: \"{name}\" {{\n{curves}\t\t\t\t\tLayerType: 1\n\t\t\t\t}}\n")
}

/// A take's `Model:` block animating translation and rotation (degrees).
fn animated(name: &str, t: [[f64; 2]; 3], r: [[f64; 2]; 3]) -> String {
    format!(
        "\t\tModel: \"Model::{name}\" {{\n\t\t\tVersion: 1.1\n\t\t\tChannel: \"Transform\" {{\n{}{}{}\t\t\t}}\n\t\t}}\n",
        vector("T", t),
        vector("R", r),
        vector("S", [[1.0, 1.0]; 3])
    )
}

fn model(name: &str, t: [f64; 3]) -> String {
    format!(
        "\tModel: \"Model::{name}\", \"Limb\" {{\n\t\tVersion: 232\n\t\tProperties60:  {{\n\t\t\tProperty: \"Lcl Translation\", \"Lcl Translation\", \"A+\",{},{},{}\n\t\t\tProperty: \"Lcl Rotation\", \"Lcl Rotation\", \"A+\",0,0,0\n\t\t\tProperty: \"Lcl Scaling\", \"Lcl Scaling\", \"A+\",1,1,1\n\t\t\tProperty: \"RotationOrder\", \"enum\", \"\",0\n\t\t}}\n\t\tMultiLayer: 0\n\t\tMultiTake: 1\n\t\tShading: Y\n\t\tCulling: \"CullingOff\"\n\t\tTypeFlags: \"Skeleton\"\n\t}}\n",
        t[0], t[1], t[2]
    )
}

/// How the file lays out space: its axes and unit, and where a point of the clip's space (metres,
/// +Y up, +Z forward) lies in the file's.
struct Space {
    /// (UpAxis, UpAxisSign, FrontAxis, FrontAxisSign) of the file's global settings.
    axes: [i32; 4],
    /// Centimetres per file unit (UnitScaleFactor).
    unit_cm: f64,
    to_file: fn([f64; 3]) -> [f64; 3],
}

/// Centimetres, +Y up, +Z forward (FBX's default layout).
const Y_UP_CM: Space = Space { axes: [1, 1, 2, 1], unit_cm: 1.0, to_file: |[x, y, z]| [x, y, z] };
/// Inches, +Z up, -Y forward (a right-handed Z-up layout): every axis and the unit converted.
const Z_UP_INCHES: Space = Space { axes: [2, 1, 1, -1], unit_cm: 2.54, to_file: |[x, y, z]| [x, -z, y] };

/// Hips (at 1 m, walking 1 m forward in a second) > Leg (0.5 m below, turning 90 degrees about
/// X) > Foot (0.5 m below the leg), laid out as `space` says.
fn scene(space: &Space) -> String {
    let file = |p: [f64; 3]| (space.to_file)(p.map(|v| v * 100.0 / space.unit_cm));
    let [up, up_sign, front, front_sign] = space.axes;
    let settings = format!(
        "\tGlobalSettings:  {{\n\t\tVersion: 1000\n\t\tProperties60:  {{\n\t\t\tProperty: \"UpAxis\", \"int\", \"\",{up}\n\t\t\tProperty: \"UpAxisSign\", \"int\", \"\",{up_sign}\n\t\t\tProperty: \"FrontAxis\", \"int\", \"\",{front}\n\t\t\tProperty: \"FrontAxisSign\", \"int\", \"\",{front_sign}\n\t\t\tProperty: \"CoordAxis\", \"int\", \"\",0\n\t\t\tProperty: \"CoordAxisSign\", \"int\", \"\",1\n\t\t\tProperty: \"UnitScaleFactor\", \"double\", \"\",{}\n\t\t\tProperty: \"TimeMode\", \"enum\", \"\",6\n\t\t}}\n\t}}\n",
        space.unit_cm
    );
    let (hips, leg) = (file([0.0, 1.0, 0.0]), file([0.0, -0.5, 0.0]));
    let objects = [model("Hips", hips), model("Leg", leg), model("Foot", leg), settings].concat();
    let connections = [
        "Connect: \"OO\", \"Model::Hips\", \"Model::Scene\"",
        "Connect: \"OO\", \"Model::Leg\", \"Model::Hips\"",
        "Connect: \"OO\", \"Model::Foot\", \"Model::Leg\"",
    ]
    .map(|c| format!("\t{c}\n"))
    .concat();
    let walked = file([0.0, 1.0, 1.0]);
    let still = [[0.0, 0.0]; 3];
    let takes = [
        animated("Hips", [0, 1, 2].map(|i| [hips[i], walked[i]]), still),
        animated("Leg", [0, 1, 2].map(|i| [leg[i], leg[i]]), [[0.0, 90.0], [0.0, 0.0], [0.0, 0.0]]),
    ]
    .concat();
    format!(
        "; FBX 6.1.0 project file\n; ----------------------------------------------------\n\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 6100\n\tCreator: \"cyclify test\"\n}}\n\nDefinitions:  {{\n\tVersion: 100\n\tCount: 4\n\tObjectType: \"Model\" {{\n\t\tCount: 3\n\t}}\n\tObjectType: \"GlobalSettings\" {{\n\t\tCount: 1\n\t}}\n}}\n\nObjects:  {{\n{objects}}}\n\nConnections:  {{\n{connections}}}\n\nTakes:  {{\n\tCurrent: \"walk\"\n\tTake: \"walk\" {{\n\t\tFileName: \"walk.tak\"\n\t\tLocalTime: 0,{SECOND}\n\t\tReferenceTime: 0,{SECOND}\n{takes}\t}}\n}}\n"
    )
}

/// Where the curves put Hips, Leg and Foot at `t` seconds, in metres.
fn expected(t: f32) -> [Vec3; 3] {
    let angle = (90.0 * t).to_radians();
    let hips = Vec3::new(0.0, 1.0, t);
    let leg = hips + Vec3::new(0.0, -0.5, 0.0);
    let foot = leg + Vec3::new(0.0, -0.5 * angle.cos(), -0.5 * angle.sin());
    [hips, leg, foot]
}

/// The largest distance, over the clip's frames, between a joint and where the curves put it.
fn worst_error(clip: &cyclify::model::Clip) -> f32 {
    let poses = forward_kinematics(clip);
    let mut worst = 0f32;
    for k in 0..clip.frame_count() {
        let t = (k as f64 * clip.frame_time_secs()) as f32;
        for (j, want) in expected(t).iter().enumerate() {
            worst = worst.max(poses.frame_positions(k)[j].distance(*want));
        }
    }
    worst
}

#[test]
fn ascii_fbx6_reads_to_the_positions_its_curves_give() {
    let text = scene(&Y_UP_CM);
    let file = read_fbx(text.as_bytes(), &SceneReadOptions::default()).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(file.animations.len(), 1);
    let take = &file.animations[0];
    assert_eq!(take.name, "walk");
    assert_eq!(take.joints, 2);
    assert!((take.duration_secs - 1.0).abs() < 1e-9, "the take lasts {} s", take.duration_secs);
    let fps = take.key_fps.expect("a key rate");
    assert!((fps - 30.0).abs() < 1e-9, "the take is keyed at {fps} fps");
    // Its own key rate: 31 frames 1/30 s apart.
    assert_eq!(file.clip.frame_count(), 31);
    assert!((file.clip.frame_time_secs() - 1.0 / 30.0).abs() < 1e-12);
    let names: Vec<&str> = file.clip.skeleton().joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["Hips", "Leg", "Foot"]);
    let worst = worst_error(&file.clip);
    assert!(worst < 1e-5, "joints are {worst} m from where the curves put them");

    // Between the keys (12 fps falls on every fifth key and between the others).
    let dense = read_fbx(text.as_bytes(), &SceneReadOptions { animation: None, fps: Some(12.0) }).unwrap();
    assert_eq!(dense.clip.frame_count(), 13);
    let worst = worst_error(&dense.clip);
    assert!(worst < 1e-5, "resampled at 12 fps, joints are {worst} m from where the curves put them");
}

#[test]
fn ascii_fbx6_opens_by_its_header() {
    let dir = std::env::temp_dir().join(format!("cyclify-fbx6-ascii-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("walk.fbx");
    std::fs::write(&path, scene(&Y_UP_CM)).unwrap();
    let loaded = read_clip(&path);
    let _ = std::fs::remove_dir_all(&dir);
    let loaded = loaded.unwrap();
    assert_eq!(loaded.format, Format::Fbx);
    assert_eq!(loaded.animation, Some(0));
    assert_eq!(loaded.animations[0].name, "walk");
    assert_eq!(loaded.meters_per_unit, Some(1.0));
    assert_eq!(loaded.clip.frame_count(), 31);
    let worst = worst_error(&loaded.clip);
    assert!(worst < 1e-5, "joints are {worst} m from where the curves put them");
}

#[test]
fn z_up_fbx6_in_inches_reads_in_metres_y_up() {
    let text = scene(&Z_UP_INCHES);
    let file = read_fbx(text.as_bytes(), &SceneReadOptions::default()).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(file.animations[0].name, "walk");
    assert_eq!(file.clip.frame_count(), 31);
    let worst = worst_error(&file.clip);
    assert!(worst < 1e-5, "joints are {worst} m from where the curves put them");
}
