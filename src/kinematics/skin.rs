//! Linear blend skinning on the CPU: the matrices a skinned mesh is drawn with on a frame, and
//! the vertex positions they give. The editor's vertex shader (`shaders/mesh.wgsl`) does the
//! same on the GPU; this is the reference it and the mesh readers are checked against.

use super::ModelPoses;
use crate::model::{JointId, SkinnedMesh};
use glam::{Mat4, Vec3};

/// Per joint, `model_from_joint` on `frame` times the mesh's `joint_from_model` at the bind
/// pose: the matrix that carries a vertex bound to that joint to where the frame puts it.
pub fn skinning_matrices(mesh: &SkinnedMesh, poses: &ModelPoses, frame: usize) -> Vec<Mat4> {
    let frame = frame.min(poses.frame_count().saturating_sub(1));
    (0..poses.joint_count().min(mesh.inverse_bind().len()))
        .map(|j| {
            let id = JointId(j);
            Mat4::from_rotation_translation(poses.rotation(frame, id), poses.position(frame, id))
                * mesh.inverse_bind_of(id)
        })
        .collect()
}

/// Every vertex of `mesh` where the skinning `matrices` (see [`skinning_matrices`]) put it.
pub fn skin_vertices(mesh: &SkinnedMesh, matrices: &[Mat4]) -> Vec<Vec3> {
    mesh.positions()
        .iter()
        .zip(mesh.joints().iter().zip(mesh.weights()))
        .map(|(p, (joints, weights))| {
            joints
                .iter()
                .zip(weights)
                .filter(|(_, w)| **w > 0.0)
                .map(|(j, w)| *w * matrices.get(usize::from(*j)).map_or(*p, |m| m.transform_point3(*p)))
                .sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{bone_mesh, forward_kinematics};
    use crate::model::Clip;
    use glam::Quat;
    use std::sync::Arc;

    #[test]
    fn a_box_body_skinned_on_another_frame_moves_with_its_bones() {
        let sk = super::super::test_rigs::hips_and_leg();
        let bent = Quat::from_rotation_x(1.0);
        let clip = Clip::new(
            Arc::new(sk),
            0.1,
            vec![Quat::IDENTITY, Quat::IDENTITY, Quat::from_rotation_y(0.5), bent],
            vec![Vec3::new(0.0, 20.0, 0.0), Vec3::new(5.0, 20.0, 3.0)],
        )
        .unwrap();
        let mesh = bone_mesh(&clip, 0, 20.0).unwrap();
        let poses = forward_kinematics(&clip);
        // On the bind frame the mesh is where it was built.
        let at_bind = skin_vertices(&mesh, &skinning_matrices(&mesh, &poses, 0));
        assert!(at_bind.iter().zip(mesh.positions()).all(|(a, b)| a.distance(*b) < 1e-4));
        // On frame 1 every vertex keeps its place relative to its joint.
        let moved = skin_vertices(&mesh, &skinning_matrices(&mesh, &poses, 1));
        for (v, joints) in mesh.joints().iter().enumerate() {
            let j = JointId(usize::from(joints[0]));
            let local_bind = poses.rotation(0, j).inverse() * (mesh.positions()[v] - poses.position(0, j));
            let local_now = poses.rotation(1, j).inverse() * (moved[v] - poses.position(1, j));
            assert!(local_bind.distance(local_now) < 1e-4, "vertex {v}");
        }
    }
}
