//! An ASCII FBX 7.4 written here (three limb nodes, one take with linear translation and
//! rotation curves, centimetres) reads to the joint positions its curves give, in metres.

use cyclify::formats::{SceneReadOptions, read_fbx};
use cyclify::kinematics::forward_kinematics;
use glam::Vec3;

/// One second in FBX time units.
const SECOND: i64 = 46_186_158_000;

fn curve(id: u32, values: [f32; 3]) -> String {
    let times = [0, SECOND / 2, SECOND].map(|t| t.to_string()).join(",");
    let values = values.map(|v| v.to_string()).join(",");
    format!(
        "\tAnimationCurve: {id}, \"AnimCurve::\", \"\" {{\n\t\tDefault: 0\n\t\tKeyVer: 4009\n\t\tKeyTime: *3 {{\n\t\t\ta: {times}\n\t\t}}\n\t\tKeyValueFloat: *3 {{\n\t\t\ta: {values}\n\t\t}}\n\t\tKeyAttrFlags: *1 {{\n\t\t\ta: 4\n\t\t}}\n\t\tKeyAttrDataFloat: *4 {{\n\t\t\ta: 0,0,0,0\n\t\t}}\n\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: 3\n\t\t}}\n\t}}\n"
    )
}

fn model(id: u32, name: &str, t: [f32; 3]) -> String {
    format!(
        "\tNodeAttribute: {}, \"NodeAttribute::\", \"LimbNode\" {{\n\t\tTypeFlags: \"Skeleton\"\n\t}}\n\tModel: {id}, \"Model::{name}\", \"LimbNode\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",{},{},{}\n\t\t}}\n\t}}\n",
        id + 10_000,
        t[0],
        t[1],
        t[2]
    )
}

fn curve_node(id: u32, name: &str, d: [f32; 3]) -> String {
    format!(
        "\tAnimationCurveNode: {id}, \"AnimCurveNode::{name}\", \"\" {{\n\t\tProperties70:  {{\n\t\t\tP: \"d|X\", \"Number\", \"\", \"A\",{}\n\t\t\tP: \"d|Y\", \"Number\", \"\", \"A\",{}\n\t\t\tP: \"d|Z\", \"Number\", \"\", \"A\",{}\n\t\t}}\n\t}}\n",
        d[0], d[1], d[2]
    )
}

/// Hips (at 1 m, walking 1 m along +Z in a second) > Leg (0.5 m below, turning 90 degrees
/// about X) > Foot (0.5 m below the leg).
fn scene() -> String {
    let settings = "GlobalSettings:  {\n\tVersion: 1000\n\tProperties70:  {\n\t\tP: \"UpAxis\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UpAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"FrontAxis\", \"int\", \"Integer\", \"\",2\n\t\tP: \"FrontAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"CoordAxis\", \"int\", \"Integer\", \"\",0\n\t\tP: \"CoordAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UnitScaleFactor\", \"double\", \"Number\", \"\",1\n\t}\n}\n";
    let objects = [
        model(1000, "Hips", [0.0, 100.0, 0.0]),
        model(1001, "Leg", [0.0, -50.0, 0.0]),
        model(1002, "Foot", [0.0, -50.0, 0.0]),
        "\tAnimationStack: 2000, \"AnimStack::Walk\", \"\" {\n\t}\n\tAnimationLayer: 2001, \"AnimLayer::Base\", \"\" {\n\t}\n".into(),
        curve_node(2002, "T", [0.0, 100.0, 0.0]),
        curve(2003, [0.0, 50.0, 100.0]),
        curve_node(2004, "R", [0.0, 0.0, 0.0]),
        curve(2005, [0.0, 45.0, 90.0]),
    ]
    .concat();
    let connections = [
        "C: \"OO\",1000,0",
        "C: \"OO\",1001,1000",
        "C: \"OO\",1002,1001",
        "C: \"OO\",11000,1000",
        "C: \"OO\",11001,1001",
        "C: \"OO\",11002,1002",
        "C: \"OO\",2001,2000",
        "C: \"OO\",2002,2001",
        "C: \"OP\",2002,1000, \"Lcl Translation\"",
        "C: \"OP\",2003,2002, \"d|Z\"",
        "C: \"OO\",2004,2001",
        "C: \"OP\",2004,1001, \"Lcl Rotation\"",
        "C: \"OP\",2005,2004, \"d|X\"",
    ]
    .map(|c| format!("\t{c}\n"))
    .concat();
    format!(
        "; FBX 7.4.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}}\n{settings}Objects:  {{\n{objects}}}\nConnections:  {{\n{connections}}}\n"
    )
}

#[test]
fn ascii_fbx_reads_to_the_positions_its_curves_give() {
    let text = scene();
    let file = read_fbx(text.as_bytes(), &SceneReadOptions::default()).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(file.animations.len(), 1);
    assert_eq!(file.animations[0].name, "Walk");
    assert_eq!(file.animations[0].joints, 2);
    // Its own key rate: keys half a second apart.
    assert_eq!(file.clip.frame_count(), 3);
    assert!((file.clip.frame_time_secs() - 0.5).abs() < 1e-9);
    let names: Vec<&str> = file.clip.skeleton().joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["Hips", "Leg", "Foot"]);
    let dense = read_fbx(text.as_bytes(), &SceneReadOptions { animation: None, fps: Some(10.0) }).unwrap();
    assert_eq!(dense.clip.frame_count(), 11);
    let poses = forward_kinematics(&dense.clip);
    let mut worst = 0f32;
    for k in 0..11 {
        let t = k as f32 / 10.0;
        let angle = (90.0 * t).to_radians();
        let hips = Vec3::new(0.0, 1.0, t);
        let leg = hips + Vec3::new(0.0, -0.5, 0.0);
        let foot = leg + Vec3::new(0.0, -0.5 * angle.cos(), -0.5 * angle.sin());
        for (j, want) in [hips, leg, foot].iter().enumerate() {
            worst = worst.max(poses.frame_positions(k)[j].distance(*want));
        }
    }
    assert!(worst < 1e-5, "joints are {worst} m from where the curves put them");
}
