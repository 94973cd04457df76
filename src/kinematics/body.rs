use super::ModelPoses;
use crate::model::skeleton_base_name as base_name;
use crate::model::{Clip, JointId, Skeleton};
use glam::Vec3;

/// The left and right foot joints (ankles) used for key events and contacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Feet {
    pub left: JointId,
    pub right: JointId,
}

/// How the feet are to be found.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum FootChoice {
    /// By name across the common conventions, else by topology.
    #[default]
    Auto,
    /// These joints, by name (exact, or ignoring case and namespace).
    Named { left: String, right: String },
}

/// Why the feet or the body measure could not be found.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BodyError {
    #[error("no joint named '{0}' in the skeleton")]
    NoSuchJoint(String),
    #[error("the left and right foot are the same joint '{0}'")]
    SameFoot(String),
    #[error(
        "the skeleton has no legs: no joints are named as feet and no two leg chains branch below \
         the hips (arms are not taken for legs); a prop, a face rig or a tail cannot be looped by \
         its steps; name the foot joints explicitly if it has feet"
    )]
    NoFeet,
}

/// The unit a file's lengths are most likely in, guessed from the body's height.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum LengthUnit {
    Meters,
    /// CMU's ASF units: 1 unit = 1/0.45 inch.
    CmuUnits,
    Inches,
    Centimeters,
    Millimeters,
}

impl LengthUnit {
    /// Meters per file unit.
    pub fn meters_per_unit(self) -> f32 {
        match self {
            LengthUnit::Meters => 1.0,
            LengthUnit::CmuUnits => 0.0254 / 0.45,
            LengthUnit::Inches => 0.0254,
            LengthUnit::Centimeters => 0.01,
            LengthUnit::Millimeters => 0.001,
        }
    }
}

/// Measures of the body in a clip: its feet and pelvis, its up axis and its height. Every
/// figure the tool reports is a fraction of `height`, so it means the same in any unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub feet: Feet,
    /// The deepest joint above both feet (Hips, hip, root, ...).
    pub pelvis: JointId,
    /// The top joint of each leg that sits apart from the pelvis (left, right): their
    /// difference is the body's left-right axis.
    pub hips: (JointId, JointId),
    /// The first child of each foot (the toe joint), if the feet have children.
    pub toes: Option<(JointId, JointId)>,
    /// A joint named like a head, if there is one.
    pub head: Option<JointId>,
    /// Unit vector pointing up in model space (a signed model axis).
    pub up: Vec3,
    /// Standing height in file units: leg chain plus pelvis-to-head-top chain, from rest offsets
    /// (independent of how the rest pose is oriented).
    pub height: f32,
    pub unit: LengthUnit,
    /// The fore legs of a four-legged rig (`feet`, `hips` and `toes` are then its hind legs);
    /// `None` for a biped.
    pub fore: Option<ForeLegs>,
}

/// The front pair of a four-legged rig's legs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForeLegs {
    pub feet: Feet,
    /// The top joint of each fore leg (below the chest), as [`Body::hips`].
    pub hips: (JointId, JointId),
    /// The first child of each fore foot, if the feet have children.
    pub toes: Option<(JointId, JointId)>,
}

const LEFT_FEET: &[&str] = &["leftfoot", "footl", "lfoot", "leftankle", "anklel", "lankle", "lefttalus"];
const RIGHT_FEET: &[&str] = &["rightfoot", "footr", "rfoot", "rightankle", "ankler", "rankle", "righttalus"];

fn normalised(name: &str) -> String {
    base_name(name).chars().filter(|c| c.is_ascii_alphanumeric()).map(|c| c.to_ascii_lowercase()).collect()
}

impl Body {
    /// Finds feet, pelvis and head, and measures up axis and height from the clip's poses.
    pub fn measure(clip: &Clip, poses: &ModelPoses, choice: &FootChoice) -> Result<Body, BodyError> {
        let skeleton = clip.skeleton();
        if *choice == FootChoice::Auto
            && let Some((hind, fore)) = find_quadruped(skeleton)
        {
            return Ok(measure_quadruped(skeleton, poses, hind, fore));
        }
        let feet = find_feet(skeleton, poses, choice)?;
        let pelvis = skeleton.common_ancestor(feet.left, feet.right);
        let head = find_head(skeleton);
        let frames = poses.frame_count();
        let mut up_sum = Vec3::ZERO;
        for f in 0..frames {
            let mid_feet = 0.5 * (poses.position(f, feet.left) + poses.position(f, feet.right));
            let top = head.map_or(poses.position(f, pelvis), |h| poses.position(f, h));
            up_sum += top - mid_feet;
        }
        let up = dominant_axis(up_sum);
        let leg = 0.5 * (skeleton.chain_length(feet.left, pelvis) + skeleton.chain_length(feet.right, pelvis));
        let upper = head.map(|h| {
            let top = skeleton.joint(h).end_site.map_or(0.0, |e| e.length());
            skeleton.chain_length(h, pelvis) + top
        });
        // Without a head the upper body is about as long as the leg chain.
        let height = (leg + upper.unwrap_or(0.9 * leg)).max(1e-6);
        let hip_of = |foot: JointId| {
            skeleton
                .ancestors(foot)
                .take_while(|j| *j != pelvis)
                .filter(|j| skeleton.joint(*j).offset.length() > 1e-6)
                .last()
                .unwrap_or(foot)
        };
        let hips = (hip_of(feet.left), hip_of(feet.right));
        let toe = |foot: JointId| skeleton.children(foot).first().copied();
        let toes = toe(feet.left).zip(toe(feet.right));
        Ok(Body { feet, pelvis, hips, toes, head, up, height, unit: guess_unit(height), fore: None })
    }

    /// Whether the rig walks on four legs.
    pub fn is_quadruped(&self) -> bool {
        self.fore.is_some()
    }

    /// The same body with its fore legs taken as its feet (hips and toes with them), for the
    /// measures that the hind legs get (foot distance, contacts, foot lock); `None` for a biped.
    pub fn fore_body(&self) -> Option<Body> {
        let fore = self.fore?;
        Some(Body { feet: fore.feet, hips: fore.hips, toes: fore.toes, fore: None, ..self.clone() })
    }

    /// Every foot with its toe, if any: the hind (or only) pair, then the fore pair.
    pub fn all_feet(&self) -> Vec<JointId> {
        let mut out = vec![self.feet.left, self.feet.right];
        if let Some(f) = self.fore {
            out.extend([f.feet.left, f.feet.right]);
        }
        out
    }

    /// The component of `v` along the ground plane.
    pub fn ground(&self, v: Vec3) -> Vec3 {
        v - self.up * v.dot(self.up)
    }

    /// Forward direction in the ground plane at a frame, `cross(left - right, up)` of the hip
    /// axis (unit length, or zero if the hips coincide).
    pub fn facing(&self, poses: &ModelPoses, frame: usize) -> Vec3 {
        let frame = frame.min(poses.frame_count().saturating_sub(1));
        let lr = self.ground(poses.position(frame, self.hips.0) - poses.position(frame, self.hips.1));
        lr.cross(self.up).normalize_or_zero()
    }

    /// Height of `p` above the model origin along the up axis.
    pub fn height_of(&self, p: Vec3) -> f32 {
        p.dot(self.up)
    }
}

fn dominant_axis(v: Vec3) -> Vec3 {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        Vec3::X * v.x.signum()
    } else if a.z > a.y {
        Vec3::Z * v.z.signum()
    } else if v.y == 0.0 {
        Vec3::Y
    } else {
        Vec3::Y * v.y.signum()
    }
}

fn guess_unit(height: f32) -> LengthUnit {
    match height {
        h if h < 4.0 => LengthUnit::Meters,
        h if h < 45.0 => LengthUnit::CmuUnits,
        h if h < 95.0 => LengthUnit::Inches,
        h if h < 400.0 => LengthUnit::Centimeters,
        _ => LengthUnit::Millimeters,
    }
}

fn find_head(skeleton: &Skeleton) -> Option<JointId> {
    let names: Vec<String> = skeleton.joints().iter().map(|j| normalised(&j.name)).collect();
    names
        .iter()
        .position(|n| n == "head")
        .or_else(|| names.iter().position(|n| n.contains("head") && !n.contains("end")))
        .map(JointId)
}

/// The feet by the given choice: an explicit pair, else by name, else by topology (the lowest
/// end of each of two branches below the first joint that branches).
pub fn find_feet(skeleton: &Skeleton, poses: &ModelPoses, choice: &FootChoice) -> Result<Feet, BodyError> {
    if let FootChoice::Named { left, right } = choice {
        let l = skeleton.find_loose(left).ok_or_else(|| BodyError::NoSuchJoint(left.clone()))?;
        let r = skeleton.find_loose(right).ok_or_else(|| BodyError::NoSuchJoint(right.clone()))?;
        if l == r {
            return Err(BodyError::SameFoot(left.clone()));
        }
        return Ok(Feet { left: l, right: r });
    }
    let names: Vec<String> = skeleton.joints().iter().map(|j| normalised(&j.name)).collect();
    let by_list = |list: &[&str]| list.iter().find_map(|want| names.iter().position(|n| n == want)).map(JointId);
    if let (Some(left), Some(right)) = (by_list(LEFT_FEET), by_list(RIGHT_FEET)) {
        return Ok(Feet { left, right });
    }
    topology_feet(skeleton, poses).ok_or(BodyError::NoFeet)
}

/// The first joint with two or more children is taken as the pelvis; in each of its branches
/// the leaf that sits lowest on average (along model Y, which BVH files use as up) is a leg's
/// end; if that leaf points forward more than down it is a toe and its parent is the foot.
fn topology_feet(skeleton: &Skeleton, poses: &ModelPoses) -> Option<Feet> {
    let mut pelvis = JointId(0);
    while skeleton.children(pelvis).len() == 1 {
        pelvis = skeleton.children(pelvis)[0];
    }
    let frames = poses.frame_count().max(1);
    let mean_y = |j: JointId| (0..poses.frame_count()).map(|f| poses.position(f, j).y).sum::<f32>() / frames as f32;
    let mut ends: Vec<(f32, JointId)> = Vec::new();
    for &branch in skeleton.children(pelvis) {
        let mut lowest: Option<(f32, JointId)> = None;
        let mut stack = vec![branch];
        while let Some(j) = stack.pop() {
            stack.extend_from_slice(skeleton.children(j));
            if skeleton.children(j).is_empty() {
                let y = mean_y(j);
                if lowest.is_none_or(|(ly, _)| y < ly) {
                    lowest = Some((y, j));
                }
            }
        }
        ends.extend(lowest);
    }
    ends.sort_by(|a, b| a.0.total_cmp(&b.0));
    if ends.len() < 2 {
        return None;
    }
    let foot_of = |leaf: JointId| {
        let off = skeleton.joint(leaf).offset;
        match skeleton.parent(leaf) {
            Some(p) if p != pelvis && off.y.abs() < off.length() * 0.7 => p,
            _ => leaf,
        }
    };
    let (a, b) = (foot_of(ends[0].1), foot_of(ends[1].1));
    // The lowest ends of an upper body (or of a skeleton hanging its arms below the first
    // branching joint) are hands: a chain named like an arm is not a leg.
    let arm_like = |j: JointId| {
        skeleton.ancestors(j).take_while(|x| *x != pelvis).any(|x| {
            let n = normalised(&skeleton.joint(x).name);
            ["arm", "hand", "wrist", "elbow", "shoulder", "clavicle", "collar", "finger", "thumb"]
                .iter()
                .any(|w| n.contains(w))
        })
    };
    if arm_like(a) || arm_like(b) {
        return None;
    }
    // The foot on the +X side of the pelvis in the first frame is taken as the left one.
    let px = poses.position(0, pelvis).x;
    let (left, right) = if poses.position(0, a).x - px >= poses.position(0, b).x - px { (a, b) } else { (b, a) };
    Some(Feet { left, right })
}

/// A joint's model position in the rest pose (its offsets summed up the hierarchy, every
/// rotation at identity: the file's rest pose in the clip's convention).
fn rest_position(skeleton: &Skeleton, j: JointId) -> Vec3 {
    skeleton.ancestors(j).map(|a| skeleton.joint(a).offset).sum()
}

/// The top joint of the leg that ends at `foot` below `from` (the last joint with a length
/// on the way up).
fn leg_top(skeleton: &Skeleton, foot: JointId, from: JointId) -> JointId {
    skeleton
        .ancestors(foot)
        .take_while(|j| *j != from)
        .filter(|j| skeleton.joint(*j).offset.length() > 1e-6)
        .last()
        .unwrap_or(foot)
}

/// A four-legged rig, found from the hierarchy in the rest pose (model +Y up, as glTF and FBX
/// give it and BVH files hold it): the leaf chains that end lowest (within 15% of the rest
/// extent above the lowest point) end at exactly four feet (a toe's foot is its parent, as in
/// [`topology_feet`]), none above another, in two pairs that are left and right of each other
/// (the rig's left/right map, else the two nearest each other across the body) and lie well
/// apart along the body (at least half a leg). Hind is the pair farther from the head (without
/// a head, the pair branching nearer the root); left is the foot on the left of the body
/// facing from hind to fore (`up x forward`). Returns (hind, fore).
pub fn find_quadruped(skeleton: &Skeleton) -> Option<(Feet, Feet)> {
    let n = skeleton.len();
    if n < 9 {
        return None;
    }
    let rest: Vec<Vec3> = (0..n).map(|j| rest_position(skeleton, JointId(j))).collect();
    let tip = |j: usize| rest[j] + skeleton.joint(JointId(j)).end_site.unwrap_or(Vec3::ZERO);
    let heights = (0..n).flat_map(|j| [rest[j].y, tip(j).y]);
    let (lo, hi) = heights.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), y| (l.min(y), h.max(y)));
    let extent = hi - lo;
    if extent.is_nan() || extent <= 1e-6 {
        return None;
    }
    let mut feet: Vec<JointId> = Vec::new();
    for j in (0..n).filter(|&j| skeleton.children(JointId(j)).is_empty()) {
        if tip(j).y > lo + 0.15 * extent {
            continue;
        }
        let leaf = JointId(j);
        let off = skeleton.joint(leaf).offset;
        let foot = match skeleton.parent(leaf) {
            Some(p) if off.y.abs() < off.length() * 0.7 => p,
            _ => leaf,
        };
        if !feet.contains(&foot) {
            feet.push(foot);
        }
    }
    if feet.len() != 4 {
        return None;
    }
    let above = |a: JointId, b: JointId| skeleton.ancestors(b).skip(1).any(|x| x == a);
    if feet.iter().any(|&a| feet.iter().any(|&b| above(a, b))) {
        return None;
    }
    // The pairs: by the left/right map when it pairs all four, else by position.
    let mut pairs: Vec<(JointId, JointId)> = Vec::new();
    for &f in &feet {
        let m = skeleton.mirror_of(f);
        if m != f && feet.contains(&m) && !pairs.iter().any(|p| p.0 == m) {
            pairs.push((f, m));
        }
    }
    if pairs.len() != 2 {
        let (a, rest_three) = (feet[0], &feet[1..]);
        let nearest = rest_three
            .iter()
            .copied()
            .min_by(|x, y| rest[a.0].distance(rest[x.0]).total_cmp(&rest[a.0].distance(rest[y.0])))?;
        let others: Vec<JointId> = rest_three.iter().copied().filter(|x| *x != nearest).collect();
        pairs = vec![(a, nearest), (others[0], others[1])];
    }
    let flat = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
    let centre = |p: (JointId, JointId)| 0.5 * (rest[p.0.0] + rest[p.1.0]);
    let legs = |p: (JointId, JointId)| {
        let top = skeleton.common_ancestor(p.0, p.1);
        0.5 * (skeleton.chain_length(p.0, top) + skeleton.chain_length(p.1, top))
    };
    let (mut hind, mut fore) = (pairs[0], pairs[1]);
    let apart = flat(centre(fore) - centre(hind)).length();
    // Two pairs of one pair of legs (heel and toe leaves) sit close together.
    if apart < 0.5 * legs(hind).min(legs(fore)) {
        return None;
    }
    // Across a pair, the legs stand side by side rather than one behind the other.
    for p in [hind, fore] {
        let across = flat(rest[p.0.0] - rest[p.1.0]);
        let along = flat(centre(fore) - centre(hind)).normalize_or_zero();
        if across.dot(along).abs() > 0.5 * across.length() {
            return None;
        }
    }
    let swap = match find_head(skeleton) {
        Some(h) => rest[h.0].distance(centre(hind)) < rest[h.0].distance(centre(fore)),
        None => {
            let depth = |p: (JointId, JointId)| skeleton.ancestors(skeleton.common_ancestor(p.0, p.1)).count();
            depth(fore) < depth(hind)
        }
    };
    if swap {
        std::mem::swap(&mut hind, &mut fore);
    }
    let forward = flat(centre(fore) - centre(hind));
    let left_axis = Vec3::Y.cross(forward);
    let sided = |p: (JointId, JointId)| {
        let mid = centre(p);
        if (rest[p.0.0] - mid).dot(left_axis) >= 0.0 {
            Feet { left: p.0, right: p.1 }
        } else {
            Feet { left: p.1, right: p.0 }
        }
    };
    Some((sided(hind), sided(fore)))
}

/// The body measure of a four-legged rig: feet, hips and toes are the hind legs', the pelvis
/// where they meet; up is the direction from the four feet to the tops of their legs over the
/// clip (the file's up for a standing animal); height is the rest pose's extent along up
/// (the nose-to-tail length is not a height).
fn measure_quadruped(skeleton: &Skeleton, poses: &ModelPoses, hind: Feet, fore: Feet) -> Body {
    let pelvis = skeleton.common_ancestor(hind.left, hind.right);
    let chest = skeleton.common_ancestor(fore.left, fore.right);
    let hips = (leg_top(skeleton, hind.left, pelvis), leg_top(skeleton, hind.right, pelvis));
    let fore_hips = (leg_top(skeleton, fore.left, chest), leg_top(skeleton, fore.right, chest));
    let feet = [hind.left, hind.right, fore.left, fore.right];
    let tops = [hips.0, hips.1, fore_hips.0, fore_hips.1];
    let mut up_sum = Vec3::ZERO;
    for f in 0..poses.frame_count() {
        for (&foot, &top) in feet.iter().zip(&tops) {
            up_sum += poses.position(f, top) - poses.position(f, foot);
        }
    }
    let up = dominant_axis(up_sum);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for j in 0..skeleton.len() {
        let p = rest_position(skeleton, JointId(j));
        for q in [p, p + skeleton.joint(JointId(j)).end_site.unwrap_or(Vec3::ZERO)] {
            lo = lo.min(q.dot(up));
            hi = hi.max(q.dot(up));
        }
    }
    let height = (hi - lo).max(1e-6);
    let toe = |foot: JointId| skeleton.children(foot).first().copied();
    Body {
        feet: hind,
        pelvis,
        hips,
        toes: toe(hind.left).zip(toe(hind.right)),
        head: find_head(skeleton),
        up,
        height,
        unit: guess_unit(height),
        fore: Some(ForeLegs { feet: fore, hips: fore_hips, toes: toe(fore.left).zip(toe(fore.right)) }),
    }
}
