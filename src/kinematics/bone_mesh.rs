//! A stand-in body for skeletons that come without a mesh (BVH): one box per bone, rigidly
//! bound to the joint the bone hangs from, so that a viewer or a game engine shows a moving
//! figure instead of an invisible armature.

use super::body::{FootChoice, find_feet};
use super::{forward_kinematics, pose_to_model};
use crate::model::{Clip, JointId, MeshError, SkinnedMesh};
use glam::{Mat4, Quat, Vec3};

/// Boxes around every bone of the clip's pose on `bind_frame` (which becomes the bind pose):
/// from each joint to each of its children, and to its end site. Each box is as thick as
/// `thickness` times its length, clamped to between 2% and 7% of `body_height`; bones shorter
/// than 1% of the body height get none. Joints above the pelvis (the deepest joint above both
/// feet) get none either: a reference joint on the floor, as studio rigs have, would otherwise
/// get a box reaching up to wherever the hips are on the bind frame. (Without feet found, every
/// joint gets its boxes.) The mesh's inverse bind matrices are the inverses of the joints'
/// model transforms on that frame.
pub fn bone_mesh(clip: &Clip, bind_frame: usize, body_height: f32) -> Result<SkinnedMesh, MeshError> {
    let sk = clip.skeleton();
    let frame = bind_frame.min(clip.frame_count() - 1);
    let (p, r) = pose_to_model(sk, &clip.pose(frame));
    let above_pelvis: Vec<bool> =
        match find_feet(sk, &forward_kinematics(&clip.slice(frame, frame + 1)), &FootChoice::Auto) {
            Ok(feet) => {
                let pelvis = sk.common_ancestor(feet.left, feet.right);
                (0..sk.len()).map(|j| !sk.ancestors(JointId(j)).any(|a| a == pelvis)).collect()
            }
            Err(_) => vec![false; sk.len()],
        };
    let model_from_joint: Vec<Mat4> = (0..sk.len()).map(|j| Mat4::from_rotation_translation(r[j], p[j])).collect();
    let inverse_bind: Vec<Mat4> = model_from_joint.iter().map(|m| m.inverse()).collect();
    let mut mesh = MeshBuilder::default();
    let min_len = 0.01 * body_height;
    for (j, joint) in sk.joints().iter().enumerate() {
        if above_pelvis[j] {
            continue;
        }
        let from = p[j];
        let mut ends: Vec<Vec3> = sk.children(JointId(j)).iter().map(|c| p[c.0]).collect();
        if let Some(e) = joint.end_site {
            ends.push(p[j] + r[j] * e);
        }
        for to in ends {
            let length = from.distance(to);
            if length < min_len {
                continue;
            }
            let half_width = 0.5 * (0.12 * length).max(0.02 * body_height).min(0.07 * body_height);
            mesh.add_box(from, to, half_width, j as u16);
        }
    }
    SkinnedMesh::new(
        "bones".into(),
        sk,
        mesh.positions,
        mesh.normals,
        mesh.joints,
        mesh.weights,
        mesh.indices,
        inverse_bind,
    )
}

#[derive(Default)]
struct MeshBuilder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
    indices: Vec<u32>,
}

impl MeshBuilder {
    /// A box along `from -> to` with a square cross-section, flat-shaded (four vertices a face
    /// so that each face has its own normal), counter-clockwise seen from outside.
    fn add_box(&mut self, from: Vec3, to: Vec3, half_width: f32, joint: u16) {
        let axis = (to - from).normalize();
        let frame = Quat::from_rotation_arc(Vec3::Y, axis);
        let (u, w) = (frame * Vec3::X * half_width, frame * Vec3::Z * half_width);
        let corner = |end: Vec3, su: f32, sw: f32| end + u * su + w * sw;
        let faces: [([Vec3; 4], Vec3); 6] = [
            ([corner(from, 1., -1.), corner(to, 1., -1.), corner(to, 1., 1.), corner(from, 1., 1.)], u),
            ([corner(from, -1., 1.), corner(to, -1., 1.), corner(to, -1., -1.), corner(from, -1., -1.)], -u),
            ([corner(from, 1., 1.), corner(to, 1., 1.), corner(to, -1., 1.), corner(from, -1., 1.)], w),
            ([corner(from, -1., -1.), corner(to, -1., -1.), corner(to, 1., -1.), corner(from, 1., -1.)], -w),
            ([corner(to, 1., -1.), corner(to, -1., -1.), corner(to, -1., 1.), corner(to, 1., 1.)], axis),
            ([corner(from, 1., 1.), corner(from, -1., 1.), corner(from, -1., -1.), corner(from, 1., -1.)], -axis),
        ];
        for (quad, normal) in faces {
            let n = normal.normalize();
            let base = self.positions.len() as u32;
            // Wind each quad so that it faces along its normal.
            let facing = (quad[1] - quad[0]).cross(quad[2] - quad[0]).dot(n) > 0.0;
            let order: [u32; 6] = if facing { [0, 1, 2, 0, 2, 3] } else { [0, 2, 1, 0, 3, 2] };
            for v in quad {
                self.positions.push(v);
                self.normals.push(n);
                self.joints.push([joint, 0, 0, 0]);
                self.weights.push([1.0, 0.0, 0.0, 0.0]);
            }
            self.indices.extend(order.iter().map(|k| base + k));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Channel, Joint, Skeleton};
    use std::sync::Arc;

    fn two_bone_clip() -> Clip {
        let sk = super::super::test_rigs::hips_and_leg();
        let q = Quat::from_rotation_x(0.5);
        Clip::new(Arc::new(sk), 0.1, vec![Quat::IDENTITY, q], vec![Vec3::new(1.0, 20.0, 0.0)]).unwrap()
    }

    #[test]
    fn one_box_per_bone_bound_to_its_joint() {
        let clip = two_bone_clip();
        let mesh = bone_mesh(&clip, 0, 20.0).unwrap();
        // Hips -> Leg and Leg -> end site: two boxes of 6 quads.
        assert_eq!(mesh.triangle_count(), 2 * 12);
        assert_eq!(mesh.positions().len(), 2 * 24);
        assert!(mesh.joints()[..24].iter().all(|j| j[0] == 0));
        assert!(mesh.joints()[24..].iter().all(|j| j[0] == 1));
    }

    /// A studio rig: a reference joint on the floor, the hips below it, two legs.
    fn rig_with_a_floor_joint() -> Clip {
        let joint = |name: &str, parent: Option<usize>, offset: Vec3, end: Option<Vec3>| Joint {
            name: name.into(),
            parent: parent.map(JointId),
            offset,
            channels: if parent.is_none() {
                vec![Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Yrotation]
            } else {
                vec![Channel::Xrotation]
            },
            end_site: end,
        };
        let sk = Skeleton::new(vec![
            joint("reference", None, Vec3::ZERO, None),
            joint("Hips", Some(0), Vec3::new(3.0, 90.0, -2.0), None),
            joint("LeftUpLeg", Some(1), Vec3::new(10.0, 0.0, 0.0), None),
            joint("LeftFoot", Some(2), Vec3::new(0.0, -85.0, 0.0), Some(Vec3::new(0.0, -5.0, 12.0))),
            joint("RightUpLeg", Some(1), Vec3::new(-10.0, 0.0, 0.0), None),
            joint("RightFoot", Some(4), Vec3::new(0.0, -85.0, 0.0), Some(Vec3::new(0.0, -5.0, 12.0))),
            joint("Spine", Some(1), Vec3::new(0.0, 20.0, 0.0), Some(Vec3::new(0.0, 60.0, 0.0))),
        ])
        .unwrap();
        let n = sk.len();
        Clip::new(Arc::new(sk), 0.1, vec![Quat::IDENTITY; n], vec![Vec3::new(40.0, 0.0, 25.0)]).unwrap()
    }

    #[test]
    fn a_reference_joint_above_the_pelvis_gets_no_box() {
        let clip = rig_with_a_floor_joint();
        let mesh = bone_mesh(&clip, 0, 180.0).unwrap();
        // Hips to its three children, each leg's two bones, the spine's end: 3 + 4 + 1 boxes;
        // none from the floor joint up to the hips.
        assert_eq!(mesh.triangle_count(), 8 * 12);
        assert!(mesh.joints().iter().all(|j| j[0] != 0), "a box is bound to the reference joint");
        // Nothing reaches down to the floor joint's place below the hips.
        let lowest_hips_box = mesh
            .positions()
            .iter()
            .zip(mesh.joints())
            .filter(|(_, j)| j[0] == 1)
            .map(|(p, _)| p.y)
            .fold(f32::INFINITY, f32::min);
        assert!(lowest_hips_box > 80.0, "the hips' boxes reach down to {lowest_hips_box}");
        // A skeleton whose root is the pelvis keeps every box.
        assert_eq!(bone_mesh(&two_bone_clip(), 0, 20.0).unwrap().triangle_count(), 2 * 12);
    }

    #[test]
    fn the_bind_pose_skins_to_itself_and_faces_point_outwards() {
        let clip = two_bone_clip();
        let mesh = bone_mesh(&clip, 0, 20.0).unwrap();
        let (p, r) = pose_to_model(clip.skeleton(), &clip.pose(0));
        for (v, (pos, joints)) in mesh.positions().iter().zip(mesh.joints()).enumerate() {
            let j = joints[0] as usize;
            let skinned = Mat4::from_rotation_translation(r[j], p[j]) * mesh.inverse_bind()[j];
            assert!(skinned.transform_point3(*pos).distance(*pos) < 1e-4, "vertex {v}");
        }
        for t in mesh.indices().chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| mesh.positions()[t[k] as usize]);
            let n = mesh.normals()[t[0] as usize];
            assert!((b - a).cross(c - a).dot(n) > 0.0, "triangle {t:?} faces inwards");
        }
    }
}
