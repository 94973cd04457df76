use super::ModelError;
use crate::math::{Axis, EulerOrder};
use glam::Vec3;
use std::collections::HashMap;

/// Index of a joint in its skeleton; parents always have smaller indices than their children.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub usize);

/// One animation channel as a BVH file names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// The channel's name in a BVH file.
    pub fn bvh_name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Parses a BVH channel name (case-insensitive).
    pub fn from_bvh_name(s: &str) -> Option<Channel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    /// The axis it acts along or about.
    pub fn axis(self) -> Axis {
        match self {
            Channel::Xposition | Channel::Xrotation => Axis::X,
            Channel::Yposition | Channel::Yrotation => Axis::Y,
            Channel::Zposition | Channel::Zrotation => Axis::Z,
        }
    }

    /// True for the three rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrotation | Channel::Yrotation | Channel::Zrotation)
    }
}

/// One joint as a file describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The name as written in the file, namespace included (`Beta:Hips`).
    pub name: String,
    /// `None` only for joint 0.
    pub parent: Option<JointId>,
    /// Rest translation from the parent, in file units.
    pub offset: Vec3,
    /// The joint's channels in the file's order.
    pub channels: Vec<Channel>,
    /// The offset of the `End Site` below this joint, if the file has one.
    pub end_site: Option<Vec3>,
}

/// A joint hierarchy with its channel layout and its left/right map.
///
/// # Invariants
/// - at least one joint; joint 0 is the only root; every parent precedes its children;
/// - joint names are unique; no joint lists a channel twice; offsets are finite;
/// - `mirror` is an involution: `mirror(mirror(j)) == j`; central joints map to themselves.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    joints: Vec<Joint>,
    children: Vec<Vec<JointId>>,
    rotation_axes: Vec<Vec<Axis>>,
    translation_slot: Vec<Option<usize>>,
    translated: Vec<JointId>,
    mirror: Vec<JointId>,
}

impl Skeleton {
    /// Validates the joints and derives the channel layout and the left/right map.
    pub fn new(joints: Vec<Joint>) -> Result<Skeleton, ModelError> {
        if joints.is_empty() {
            return Err(ModelError::NoJoints);
        }
        if joints[0].parent.is_some() {
            return Err(ModelError::RootHasParent(joints[0].name.clone()));
        }
        let mut by_name = HashMap::new();
        let mut children = vec![Vec::new(); joints.len()];
        let mut rotation_axes = Vec::with_capacity(joints.len());
        let mut translation_slot = Vec::with_capacity(joints.len());
        let mut translated = Vec::new();
        for (i, j) in joints.iter().enumerate() {
            if by_name.insert(j.name.clone(), i).is_some() {
                return Err(ModelError::DuplicateName(j.name.clone()));
            }
            match j.parent {
                Some(JointId(p)) if p >= i => {
                    return Err(ModelError::BadParent { joint: i, name: j.name.clone(), parent: p });
                }
                Some(JointId(p)) => children[p].push(JointId(i)),
                None if i > 0 => {
                    return Err(ModelError::BadParent { joint: i, name: j.name.clone(), parent: usize::MAX });
                }
                None => {}
            }
            if !j.offset.is_finite() || j.end_site.is_some_and(|e| !e.is_finite()) {
                return Err(ModelError::NonFiniteOffset(j.name.clone()));
            }
            for (k, c) in j.channels.iter().enumerate() {
                if j.channels[..k].contains(c) {
                    return Err(ModelError::DuplicateChannel { name: j.name.clone(), channel: *c });
                }
            }
            rotation_axes.push(j.channels.iter().filter(|c| c.is_rotation()).map(|c| c.axis()).collect());
            if j.channels.iter().any(|c| !c.is_rotation()) {
                translation_slot.push(Some(translated.len()));
                translated.push(JointId(i));
            } else {
                translation_slot.push(None);
            }
        }
        let mut skeleton = Skeleton {
            mirror: (0..joints.len()).map(JointId).collect(),
            joints,
            children,
            rotation_axes,
            translation_slot,
            translated,
        };
        skeleton.mirror = skeleton.pair_left_right();
        Ok(skeleton)
    }

    /// Whether this is `base` with a root joint added above it (as root motion makes it): one
    /// joint more, joint 0 the new top, every other joint `base`'s of the same name one index
    /// on, under the same parent (`base`'s top under joint 0).
    pub fn adds_root_to(&self, base: &Skeleton) -> bool {
        self.len() == base.len() + 1
            && base
                .joints()
                .iter()
                .zip(&self.joints()[1..])
                .all(|(b, s)| b.name == s.name && s.parent == Some(b.parent.map_or(JointId(0), |p| JointId(p.0 + 1))))
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false (a skeleton has at least one joint); present for the `len` convention.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// All joints in topological order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// One joint.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }

    /// The joint's parent.
    pub fn parent(&self, id: JointId) -> Option<JointId> {
        self.joints[id.0].parent
    }

    /// The most parent steps from a joint up to the root (0 for a lone root).
    pub fn max_depth(&self) -> usize {
        // Parents come before their children.
        let mut depth = vec![0usize; self.joints.len()];
        for (j, joint) in self.joints.iter().enumerate() {
            if let Some(p) = joint.parent {
                depth[j] = depth[p.0] + 1;
            }
        }
        depth.into_iter().max().unwrap_or(0)
    }

    /// The joint's children in file order.
    pub fn children(&self, id: JointId) -> &[JointId] {
        &self.children[id.0]
    }

    /// Looks a joint up by its exact name.
    pub fn find(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(JointId)
    }

    /// Looks a joint up by name ignoring case and namespace (`beta:leftfoot` finds `Beta:LeftFoot`).
    pub fn find_loose(&self, name: &str) -> Option<JointId> {
        self.find(name).or_else(|| {
            let want = base_name(name).to_ascii_lowercase();
            self.joints.iter().position(|j| base_name(&j.name).to_ascii_lowercase() == want).map(JointId)
        })
    }

    /// The rotation axes of the joint's channels in file order (0 to 3 of them).
    pub fn rotation_axes(&self, id: JointId) -> &[Axis] {
        &self.rotation_axes[id.0]
    }

    /// The Euler order of a joint with three rotation channels.
    pub fn euler_order(&self, id: JointId) -> Option<EulerOrder> {
        match self.rotation_axes[id.0].as_slice() {
            [a, b, c] => EulerOrder::new([*a, *b, *c]),
            _ => None,
        }
    }

    /// Joints that carry position channels, in order; a clip stores one translation per
    /// frame for each of them.
    pub fn translated_joints(&self) -> &[JointId] {
        &self.translated
    }

    /// Index of the joint among [`Skeleton::translated_joints`].
    pub fn translation_slot(&self, id: JointId) -> Option<usize> {
        self.translation_slot[id.0]
    }

    /// The joint's left/right counterpart (itself for central joints).
    pub fn mirror_of(&self, id: JointId) -> JointId {
        self.mirror[id.0]
    }

    /// The whole left/right map, indexed by joint.
    pub fn mirror_map(&self) -> &[JointId] {
        &self.mirror
    }

    /// Depth-first path from `id` up to the root (inclusive).
    pub fn ancestors(&self, id: JointId) -> impl Iterator<Item = JointId> + '_ {
        std::iter::successors(Some(id), |j| self.parent(*j))
    }

    /// The deepest joint that is an ancestor of both (or either of them).
    pub fn common_ancestor(&self, a: JointId, b: JointId) -> JointId {
        let up: Vec<JointId> = self.ancestors(a).collect();
        self.ancestors(b).find(|j| up.contains(j)).unwrap_or(JointId(0))
    }

    /// Sum of rest-offset lengths from `from` up to (not including) its ancestor `to`.
    pub fn chain_length(&self, from: JointId, to: JointId) -> f32 {
        self.ancestors(from).take_while(|j| *j != to).map(|j| self.joint(j).offset.length()).sum()
    }

    /// Pairs joints whose names differ only in a left/right marker, and keeps a pair only when
    /// its rest offsets agree in length (the symmetry check).
    fn pair_left_right(&self) -> Vec<JointId> {
        let lower: HashMap<String, usize> =
            self.joints.iter().enumerate().map(|(i, j)| (j.name.to_ascii_lowercase(), i)).collect();
        let mut mirror: Vec<JointId> = (0..self.joints.len()).map(JointId).collect();
        for (i, joint) in self.joints.iter().enumerate() {
            if mirror[i].0 != i {
                continue;
            }
            for candidate in swapped_names(&joint.name) {
                let Some(&k) = lower.get(&candidate.to_ascii_lowercase()) else {
                    continue;
                };
                if k == i || mirror[k].0 != k || !self.symmetric(i, k) {
                    continue;
                }
                mirror[i] = JointId(k);
                mirror[k] = JointId(i);
                break;
            }
        }
        mirror
    }

    fn symmetric(&self, a: usize, b: usize) -> bool {
        let (la, lb) = (self.joints[a].offset.length(), self.joints[b].offset.length());
        let scale = la.max(lb);
        scale < 1e-6 || (la - lb).abs() <= 0.25 * scale
    }
}

/// The name without a namespace prefix (`Beta:LeftFoot` -> `LeftFoot`).
pub(crate) fn base_name(name: &str) -> &str {
    name.rsplit(':').next().unwrap_or(name)
}

/// Names that a left/right counterpart of `name` could have, most specific first.
fn swapped_names(name: &str) -> Vec<String> {
    let (ns, base) = match name.rfind(':') {
        Some(p) => (&name[..=p], &name[p + 1..]),
        None => ("", name),
    };
    let mut out = Vec::new();
    let lower = base.to_ascii_lowercase();
    // "Left"/"Right" anywhere, keeping the case of the first letter.
    for (from, to) in [("left", "right"), ("right", "left")] {
        if let Some(p) = lower.find(from) {
            let orig = &base[p..p + from.len()];
            let rep = if orig.starts_with(|c: char| c.is_ascii_uppercase()) {
                let mut t = to.to_string();
                t[..1].make_ascii_uppercase();
                if orig.chars().all(|c| c.is_ascii_uppercase()) { to.to_ascii_uppercase() } else { t }
            } else {
                to.to_string()
            };
            out.push(format!("{ns}{}{rep}{}", &base[..p], &base[p + from.len()..]));
        }
    }
    // A one-letter marker at the start (lfoot, LHipJoint, l_foot) or the end (Foot_L, foot.l).
    let swap_letter = |c: char| match c {
        'l' => Some('r'),
        'r' => Some('l'),
        'L' => Some('R'),
        'R' => Some('L'),
        _ => None,
    };
    let chars: Vec<char> = base.chars().collect();
    if chars.len() >= 2 {
        if let Some(s) = swap_letter(chars[0]) {
            let rest: String = chars[1..].iter().collect();
            out.push(format!("{ns}{s}{rest}"));
        }
        let last = chars[chars.len() - 1];
        let before = chars[chars.len() - 2];
        if let Some(s) = swap_letter(last)
            && matches!(before, '_' | '.' | '-' | ' ')
        {
            let head: String = chars[..chars.len() - 1].iter().collect();
            out.push(format!("{ns}{head}{s}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(name: &str, parent: Option<usize>, offset: [f32; 3]) -> Joint {
        Joint {
            name: name.into(),
            parent: parent.map(JointId),
            offset: Vec3::from(offset),
            channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
            end_site: None,
        }
    }

    #[test]
    fn pairs_names_across_conventions() {
        for (l, r) in [
            ("LeftFoot", "RightFoot"),
            ("Foot_L", "Foot_R"),
            ("lfoot", "rfoot"),
            ("lFoot", "rFoot"),
            ("Beta:LeftFoot", "Beta:RightFoot"),
            ("LHipJoint", "RHipJoint"),
        ] {
            let s = Skeleton::new(vec![
                joint("Hips", None, [0.0; 3]),
                joint(l, Some(0), [1.0, -1.0, 0.0]),
                joint(r, Some(0), [-1.0, -1.0, 0.0]),
                joint("lowerback", Some(0), [0.0, 1.0, 0.0]),
            ])
            .unwrap();
            assert_eq!(s.mirror_of(JointId(1)), JointId(2), "{l}");
            assert_eq!(s.mirror_of(JointId(2)), JointId(1), "{r}");
            assert_eq!(s.mirror_of(JointId(3)), JointId(3));
        }
    }

    #[test]
    fn asymmetric_rest_offsets_are_not_paired() {
        let s = Skeleton::new(vec![
            joint("Hips", None, [0.0; 3]),
            joint("LeftFoot", Some(0), [1.0, -1.0, 0.0]),
            joint("RightFoot", Some(0), [-5.0, -1.0, 0.0]),
        ])
        .unwrap();
        assert_eq!(s.mirror_of(JointId(1)), JointId(1));
    }

    #[test]
    fn rejects_bad_hierarchies() {
        assert_eq!(Skeleton::new(vec![]), Err(ModelError::NoJoints));
        let dup = Skeleton::new(vec![joint("A", None, [0.0; 3]), joint("A", Some(0), [0.0; 3])]);
        assert!(matches!(dup, Err(ModelError::DuplicateName(_))));
        let fwd = Skeleton::new(vec![joint("A", None, [0.0; 3]), joint("B", Some(1), [0.0; 3])]);
        assert!(matches!(fwd, Err(ModelError::BadParent { .. })));
        let nan = Skeleton::new(vec![joint("A", None, [f32::NAN, 0.0, 0.0])]);
        assert!(matches!(nan, Err(ModelError::NonFiniteOffset(_))));
    }
}
