use super::material::{Material, MeshPart};
use super::{JointId, Skeleton};
use glam::{Mat4, Vec2, Vec3};

/// How many joints may influence one vertex.
pub const INFLUENCES: usize = 4;

/// A triangle mesh bound to a clip's skeleton by linear blend skinning.
///
/// A vertex at bind position `p` is drawn at `sum_i w_i * model_from_joint(j_i) *
/// joint_from_model_at_bind(j_i) * p`, where `model_from_joint` is the joint's model-space
/// transform on the frame shown (forward kinematics of the clip) and `joint_from_model_at_bind`
/// is [`SkinnedMesh::inverse_bind`] of that joint.
///
/// # Invariants
/// - `positions`, `normals`, `joints` and `weights` have one entry per vertex; positions and
///   normals are finite and in the clip's model space and units at the bind pose;
/// - every joint index is a joint of the skeleton the mesh was built for, and each vertex's
///   weights are finite, non-negative and sum to 1 (within 1e-3);
/// - `indices` holds whole triangles (a multiple of 3), each index a vertex;
/// - `inverse_bind` holds one finite matrix per skeleton joint, `[joint]`;
/// - `uvs` is empty or holds one finite texture coordinate per vertex (u across, v down the
///   image, as glTF has them);
/// - `parts` is empty (no materials: the whole mesh is drawn alike) or covers `indices` with
///   consecutive runs of whole triangles, each naming one of `materials`.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinnedMesh {
    pub name: String,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    joints: Vec<[u16; INFLUENCES]>,
    weights: Vec<[f32; INFLUENCES]>,
    indices: Vec<u32>,
    inverse_bind: Vec<Mat4>,
    uvs: Vec<Vec2>,
    materials: Vec<Material>,
    parts: Vec<MeshPart>,
    /// The joint a mesh without a skin of its own moves with (every vertex weight 1 on it).
    rigid: Option<JointId>,
}

/// What is wrong with the parts of a mesh.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("mesh '{name}': {what} has {got} entries, expected {expected}")]
    WrongLength { name: String, what: &'static str, expected: usize, got: usize },
    #[error("mesh '{name}': vertex {vertex} is not finite or has bad skin weights")]
    BadVertex { name: String, vertex: usize },
    #[error("mesh '{name}': vertex {vertex} names joint {joint}, but the skeleton has {joints}")]
    BadJoint { name: String, vertex: usize, joint: u16, joints: usize },
    #[error("mesh '{name}': triangle index {index} is not a vertex (there are {vertices})")]
    BadIndex { name: String, index: u32, vertices: usize },
    #[error("mesh '{name}': the inverse bind matrix of joint {joint} is not finite")]
    BadInverseBind { name: String, joint: usize },
    #[error("mesh '{name}': texture coordinate {vertex} is not finite")]
    BadUv { name: String, vertex: usize },
    #[error("mesh '{name}': triangle {triangle} names material {material}, but there are {materials}")]
    BadMaterial { name: String, triangle: usize, material: usize, materials: usize },
}

impl SkinnedMesh {
    /// Checks the parts against the invariants and against the skeleton.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: String,
        skeleton: &Skeleton,
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        joints: Vec<[u16; INFLUENCES]>,
        weights: Vec<[f32; INFLUENCES]>,
        indices: Vec<u32>,
        inverse_bind: Vec<Mat4>,
    ) -> Result<SkinnedMesh, MeshError> {
        let n = positions.len();
        let length = |what, got: usize, expected: usize| {
            if got == expected {
                Ok(())
            } else {
                Err(MeshError::WrongLength { name: name.clone(), what, expected, got })
            }
        };
        length("normals", normals.len(), n)?;
        length("joints", joints.len(), n)?;
        length("weights", weights.len(), n)?;
        length("inverse bind matrices", inverse_bind.len(), skeleton.len())?;
        length("indices (whole triangles)", indices.len(), indices.len() / 3 * 3)?;
        for v in 0..n {
            let w = weights[v];
            let sum: f32 = w.iter().sum();
            if !positions[v].is_finite()
                || !normals[v].is_finite()
                || w.iter().any(|x| !x.is_finite() || *x < 0.0)
                || (sum - 1.0).abs() > 1e-3
            {
                return Err(MeshError::BadVertex { name, vertex: v });
            }
            if let Some(&j) = joints[v].iter().find(|j| usize::from(**j) >= skeleton.len()) {
                return Err(MeshError::BadJoint { name, vertex: v, joint: j, joints: skeleton.len() });
            }
        }
        if let Some(&index) = indices.iter().find(|i| **i as usize >= n) {
            return Err(MeshError::BadIndex { name, index, vertices: n });
        }
        if let Some(joint) = inverse_bind.iter().position(|m| !m.is_finite()) {
            return Err(MeshError::BadInverseBind { name, joint });
        }
        Ok(SkinnedMesh {
            name,
            positions,
            normals,
            joints,
            weights,
            indices,
            inverse_bind,
            uvs: Vec::new(),
            materials: Vec::new(),
            parts: Vec::new(),
            rigid: None,
        })
    }

    /// The mesh marked as a rigid part on `joint` (a mesh without a skin in its file, under
    /// that joint, bound to it with weight 1): [`SkinnedMesh::rigid_joint`] says so.
    pub fn rigid_under(mut self, joint: JointId) -> SkinnedMesh {
        self.rigid = Some(joint);
        self
    }

    /// The joint a rigid part moves with; `None` for a mesh skinned in its file.
    pub fn rigid_joint(&self) -> Option<JointId> {
        self.rigid
    }

    /// The mesh with texture coordinates (one per vertex, or none) and materials, triangle
    /// `t` drawn with `materials[triangle_material[t]]`. The triangles are regrouped by
    /// material (in the order of their first appearance, each keeping its order within), so
    /// that each material covers one run ([`SkinnedMesh::parts`]); the vertices stay as they
    /// are.
    pub fn with_materials(
        mut self,
        uvs: Vec<Vec2>,
        triangle_material: &[usize],
        materials: Vec<Material>,
    ) -> Result<SkinnedMesh, MeshError> {
        let name = self.name.clone();
        let triangles = self.triangle_count();
        if !uvs.is_empty() && uvs.len() != self.positions.len() {
            return Err(MeshError::WrongLength {
                name,
                what: "texture coordinates",
                expected: self.positions.len(),
                got: uvs.len(),
            });
        }
        if let Some(vertex) = uvs.iter().position(|uv| !uv.is_finite()) {
            return Err(MeshError::BadUv { name, vertex });
        }
        if triangle_material.len() != triangles {
            return Err(MeshError::WrongLength {
                name,
                what: "triangle materials",
                expected: triangles,
                got: triangle_material.len(),
            });
        }
        if let Some(t) = triangle_material.iter().position(|m| *m >= materials.len()) {
            return Err(MeshError::BadMaterial {
                name,
                triangle: t,
                material: triangle_material[t],
                materials: materials.len(),
            });
        }
        let mut order: Vec<usize> = Vec::new();
        for &m in triangle_material {
            if !order.contains(&m) {
                order.push(m);
            }
        }
        let mut indices = Vec::with_capacity(self.indices.len());
        let mut parts = Vec::with_capacity(order.len());
        for &m in &order {
            let first = indices.len() as u32;
            for (t, _) in triangle_material.iter().enumerate().filter(|(_, x)| **x == m) {
                indices.extend_from_slice(&self.indices[3 * t..3 * t + 3]);
            }
            parts.push(MeshPart { first_index: first, index_count: indices.len() as u32 - first, material: Some(m) });
        }
        self.indices = indices;
        self.uvs = uvs;
        self.materials = materials;
        self.parts = parts;
        Ok(self)
    }

    /// Per vertex, its texture coordinate; empty for a mesh without.
    pub fn uvs(&self) -> &[Vec2] {
        &self.uvs
    }

    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The runs of triangles and their materials: one run of the whole mesh without a
    /// material when it has none.
    pub fn parts(&self) -> Vec<MeshPart> {
        if self.parts.is_empty() {
            vec![MeshPart { first_index: 0, index_count: self.indices.len() as u32, material: None }]
        } else {
            self.parts.clone()
        }
    }

    /// The material of a part.
    pub fn material_of(&self, part: &MeshPart) -> Option<&Material> {
        part.material.and_then(|m| self.materials.get(m))
    }

    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Per vertex, the joints (indices of [`JointId`]s) that move it.
    pub fn joints(&self) -> &[[u16; INFLUENCES]] {
        &self.joints
    }

    /// Per vertex, the weight of each of its joints.
    pub fn weights(&self) -> &[[f32; INFLUENCES]] {
        &self.weights
    }

    /// Triangle list.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// `joint_from_model` at the bind pose, one per skeleton joint.
    pub fn inverse_bind(&self) -> &[Mat4] {
        &self.inverse_bind
    }

    /// The inverse bind matrix of one joint.
    pub fn inverse_bind_of(&self, joint: JointId) -> Mat4 {
        self.inverse_bind[joint.0]
    }
    /// The mesh bound to `skeleton`, the skeleton it was made for with a joint added as joint
    /// 0 above it (every joint one index on; the new joint at the origin at bind, binding no
    /// vertex).
    pub fn with_joint_added_above(&self, skeleton: &Skeleton) -> Result<SkinnedMesh, MeshError> {
        // An unused influence (weight 0) names joint 0, as readers and validators expect.
        let joints = self
            .joints
            .iter()
            .zip(&self.weights)
            .map(|(js, ws)| std::array::from_fn(|k| if ws[k] > 0.0 { js[k].saturating_add(1) } else { 0 }))
            .collect();
        let mut inverse_bind = Vec::with_capacity(self.inverse_bind.len() + 1);
        inverse_bind.push(Mat4::IDENTITY);
        inverse_bind.extend_from_slice(&self.inverse_bind);
        let mut mesh = SkinnedMesh::new(
            self.name.clone(),
            skeleton,
            self.positions.clone(),
            self.normals.clone(),
            joints,
            self.weights.clone(),
            self.indices.clone(),
            inverse_bind,
        )?;
        mesh.uvs = self.uvs.clone();
        mesh.materials = self.materials.clone();
        mesh.parts = self.parts.clone();
        mesh.rigid = self.rigid.map(|j| JointId(j.0 + 1));
        Ok(mesh)
    }
}
