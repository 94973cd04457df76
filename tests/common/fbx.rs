//! ASCII FBX 7.4 files written in the tests: limb nodes in a hierarchy, one take, linear
//! curves on their translations and rotations.

/// One second in FBX time units.
pub const SECOND: i64 = 46_186_158_000;

/// A limb node.
pub struct Limb {
    pub name: String,
    pub parent: Option<usize>,
    /// `Lcl Translation`, in the file's units (centimetres here).
    pub translation: [f64; 3],
    /// `Lcl Scaling`, when not 1.
    pub scaling: Option<[f64; 3]>,
}

/// A curve on one component of a limb's translation or rotation.
pub struct Curve {
    pub limb: usize,
    /// `"T"` (Lcl Translation) or `"R"` (Lcl Rotation, degrees).
    pub property: &'static str,
    /// 0, 1 or 2 (X, Y, Z).
    pub axis: usize,
    pub times_secs: Vec<f64>,
    pub values: Vec<f64>,
}

/// A scene: limbs, curves, one take.
pub struct AsciiFbx {
    pub limbs: Vec<Limb>,
    pub curves: Vec<Curve>,
    pub take: String,
}

impl AsciiFbx {
    /// A chain of limbs, each `length` units below its parent.
    pub fn chain(names: &[&str], length: f64) -> Vec<Limb> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| Limb {
                name: n.to_string(),
                parent: i.checked_sub(1),
                translation: if i == 0 { [0.0, 100.0, 0.0] } else { [0.0, -length, 0.0] },
                scaling: None,
            })
            .collect()
    }

    /// The file's text.
    pub fn text(&self) -> String {
        let settings = "GlobalSettings:  {\n\tVersion: 1000\n\tProperties70:  {\n\t\tP: \"UpAxis\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UpAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"FrontAxis\", \"int\", \"Integer\", \"\",2\n\t\tP: \"FrontAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"CoordAxis\", \"int\", \"Integer\", \"\",0\n\t\tP: \"CoordAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UnitScaleFactor\", \"double\", \"Number\", \"\",1\n\t}\n}\n";
        let mut objects = String::new();
        let mut connections = String::new();
        let model = |i: usize| 1_000_000 + i as u64;
        for (i, l) in self.limbs.iter().enumerate() {
            let id = model(i);
            let [x, y, z] = l.translation;
            let scaling = l
                .scaling
                .map(|[a, b, c]| format!("\t\t\tP: \"Lcl Scaling\", \"Lcl Scaling\", \"\", \"A\",{a:e},{b:e},{c:e}\n"))
                .unwrap_or_default();
            objects.push_str(&format!(
                "\tNodeAttribute: {}, \"NodeAttribute::\", \"LimbNode\" {{\n\t\tTypeFlags: \"Skeleton\"\n\t}}\n\tModel: {id}, \"Model::{}\", \"LimbNode\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",{x},{y},{z}\n{scaling}\t\t}}\n\t}}\n",
                id + 500_000,
                l.name
            ));
            connections.push_str(&format!("\tC: \"OO\",{id},{}\n", l.parent.map_or(0, model)));
            connections.push_str(&format!("\tC: \"OO\",{},{id}\n", id + 500_000));
        }
        objects.push_str(&format!(
            "\tAnimationStack: 2000, \"AnimStack::{}\", \"\" {{\n\t}}\n\tAnimationLayer: 2001, \"AnimLayer::Base\", \"\" {{\n\t}}\n",
            self.take
        ));
        connections.push_str("\tC: \"OO\",2001,2000\n");
        // One curve node per (limb, property), its curves on the axes.
        let mut nodes: Vec<(usize, &str)> = Vec::new();
        for (k, c) in self.curves.iter().enumerate() {
            let node = match nodes.iter().position(|n| *n == (c.limb, c.property)) {
                Some(n) => n,
                None => {
                    nodes.push((c.limb, c.property));
                    nodes.len() - 1
                }
            };
            let node_id = 3_000_000 + node as u64;
            let curve_id = 4_000_000 + k as u64;
            let n = c.times_secs.len();
            let times: Vec<String> =
                c.times_secs.iter().map(|t| ((t * SECOND as f64).round() as i64).to_string()).collect();
            let values: Vec<String> = c.values.iter().map(|v| format!("{v:e}")).collect();
            objects.push_str(&format!(
                "\tAnimationCurve: {curve_id}, \"AnimCurve::\", \"\" {{\n\t\tDefault: 0\n\t\tKeyVer: 4009\n\t\tKeyTime: *{n} {{\n\t\t\ta: {}\n\t\t}}\n\t\tKeyValueFloat: *{n} {{\n\t\t\ta: {}\n\t\t}}\n\t\tKeyAttrFlags: *1 {{\n\t\t\ta: 4\n\t\t}}\n\t\tKeyAttrDataFloat: *4 {{\n\t\t\ta: 0,0,0,0\n\t\t}}\n\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: {n}\n\t\t}}\n\t}}\n",
                times.join(","),
                values.join(",")
            ));
            connections.push_str(&format!("\tC: \"OP\",{curve_id},{node_id}, \"d|{}\"\n", ["X", "Y", "Z"][c.axis]));
        }
        for (node, (limb, property)) in nodes.iter().enumerate() {
            let node_id = 3_000_000 + node as u64;
            let (name, prop) = if *property == "T" { ("T", "Lcl Translation") } else { ("R", "Lcl Rotation") };
            let rest = if *property == "T" { self.limbs[*limb].translation } else { [0.0; 3] };
            objects.push_str(&format!(
                "\tAnimationCurveNode: {node_id}, \"AnimCurveNode::{name}\", \"\" {{\n\t\tProperties70:  {{\n\t\t\tP: \"d|X\", \"Number\", \"\", \"A\",{}\n\t\t\tP: \"d|Y\", \"Number\", \"\", \"A\",{}\n\t\t\tP: \"d|Z\", \"Number\", \"\", \"A\",{}\n\t\t}}\n\t}}\n",
                rest[0], rest[1], rest[2]
            ));
            connections.push_str(&format!("\tC: \"OO\",{node_id},2001\n"));
            connections.push_str(&format!("\tC: \"OP\",{node_id},{}, \"{prop}\"\n", model(*limb)));
        }
        format!(
            "; FBX 7.4.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}}\n{settings}Objects:  {{\n{objects}}}\nConnections:  {{\n{connections}}}\n"
        )
    }
}

/// A two-legged walk as an FBX: hips travelling along +Z, thighs swinging in opposition,
/// `seconds` long at `fps`.
pub fn walker(seconds: f64, fps: f64) -> AsciiFbx {
    let names = [
        "Hips",
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftToeBase",
        "RightUpLeg",
        "RightLeg",
        "RightFoot",
        "RightToeBase",
        "Spine",
        "Head",
    ];
    let parents = [None, Some(0), Some(1), Some(2), Some(3), Some(0), Some(5), Some(6), Some(7), Some(0), Some(9)];
    let offsets = [
        [0.0, 95.0, 0.0],
        [9.0, -5.0, 0.0],
        [0.0, -43.0, 0.0],
        [0.0, -43.0, 0.0],
        [0.0, -5.0, 12.0],
        [-9.0, -5.0, 0.0],
        [0.0, -43.0, 0.0],
        [0.0, -43.0, 0.0],
        [0.0, -5.0, 12.0],
        [0.0, 20.0, 0.0],
        [0.0, 45.0, 0.0],
    ];
    let limbs = names
        .iter()
        .zip(parents)
        .zip(offsets)
        .map(|((n, parent), translation)| Limb { name: n.to_string(), parent, translation, scaling: None })
        .collect();
    let frames = (seconds * fps).round() as usize + 1;
    let times: Vec<f64> = (0..frames).map(|k| k as f64 / fps).collect();
    let swing = |phase: f64| times.iter().map(|t| 30.0 * (std::f64::consts::TAU * t + phase).sin()).collect::<Vec<_>>();
    let knee =
        |phase: f64| times.iter().map(|t| 25.0 * (1.0 + (std::f64::consts::TAU * t + phase).cos())).collect::<Vec<_>>();
    let curves = vec![
        Curve {
            limb: 0,
            property: "T",
            axis: 2,
            times_secs: times.clone(),
            values: times.iter().map(|t| 120.0 * t).collect(),
        },
        Curve { limb: 1, property: "R", axis: 0, times_secs: times.clone(), values: swing(0.0) },
        Curve { limb: 5, property: "R", axis: 0, times_secs: times.clone(), values: swing(std::f64::consts::PI) },
        Curve { limb: 2, property: "R", axis: 0, times_secs: times.clone(), values: knee(0.0) },
        Curve { limb: 6, property: "R", axis: 0, times_secs: times.clone(), values: knee(std::f64::consts::PI) },
    ];
    AsciiFbx { limbs, curves, take: "Walk".into() }
}
