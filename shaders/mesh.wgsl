// Skinned meshes: linear blend skinning of each vertex by up to four joints, whose matrices
// (model_from_joint on the frame shown times joint_from_model at the bind pose, affine: the
// three rows of each) are in a storage buffer, one block of joints per avatar; influences of
// zero weight are skipped. The instance index picks the draw's entry
// in a table: the avatar's first matrix for this mesh, its tint, the part's material colour
// and how much of the tint covers it. The part's base-colour texture (white without one) is
// read at the vertex's texture coordinate. Lit by one directional light, both faces.

struct Globals {
    view_proj: mat4x4<f32>,
    // xyz: direction towards the light (unit), w: unused.
    light: vec4<f32>,
};

struct Avatar {
    tint: vec4<f32>,
    // The part's material colour.
    base: vec4<f32>,
    // x: index of the avatar's first joint matrix; y, z, w: unused.
    first_joint: vec4<u32>,
    // x: how much of the tint replaces the material colour (1: the tint alone).
    params: vec4<f32>,
};

struct Avatars {
    avatars: array<Avatar, 256>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
struct Joint {
    rows: array<vec4<f32>, 3>,
};

@group(1) @binding(0) var<storage, read> joints: array<Joint>;
@group(1) @binding(1) var<uniform> draws: Avatars;
@group(2) @binding(0) var base_texture: texture_2d<f32>;
@group(2) @binding(1) var base_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) joint: vec4<u32>,
    @location(3) weight: vec4<f32>,
    @location(4) uv: vec2<f32>,
    @builtin(instance_index) avatar: u32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) base: vec4<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) tint_share: f32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let a = draws.avatars[v.avatar];
    let first = a.first_joint.x;
    // The weighted sum of the joints' rows.
    var r0 = joints[first + v.joint.x].rows[0] * v.weight.x;
    var r1 = joints[first + v.joint.x].rows[1] * v.weight.x;
    var r2 = joints[first + v.joint.x].rows[2] * v.weight.x;
    if (v.weight.y > 0.0) {
        let j = joints[first + v.joint.y];
        r0 += j.rows[0] * v.weight.y;
        r1 += j.rows[1] * v.weight.y;
        r2 += j.rows[2] * v.weight.y;
    }
    if (v.weight.z > 0.0) {
        let j = joints[first + v.joint.z];
        r0 += j.rows[0] * v.weight.z;
        r1 += j.rows[1] * v.weight.z;
        r2 += j.rows[2] * v.weight.z;
    }
    if (v.weight.w > 0.0) {
        let j = joints[first + v.joint.w];
        r0 += j.rows[0] * v.weight.w;
        r1 += j.rows[1] * v.weight.w;
        r2 += j.rows[2] * v.weight.w;
    }
    let p = vec4<f32>(v.position, 1.0);
    let n = vec4<f32>(v.normal, 0.0);
    var out: VertexOut;
    out.clip = globals.view_proj * vec4<f32>(dot(r0, p), dot(r1, p), dot(r2, p), 1.0);
    out.normal = vec3<f32>(dot(r0, n), dot(r1, n), dot(r2, n));
    out.color = a.tint;
    out.base = a.base;
    out.uv = v.uv;
    out.tint_share = a.params.x;
    return out;
}

@fragment
fn fs_main(f: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(f.normal);
    if (!front) {
        n = -n;
    }
    let lambert = max(dot(n, globals.light.xyz), 0.0);
    let material = f.base.rgb * textureSample(base_texture, base_sampler, f.uv).rgb;
    let albedo = mix(material, f.color.rgb, f.tint_share);
    return vec4<f32>(albedo * (0.3 + 0.7 * lambert), f.color.a);
}
