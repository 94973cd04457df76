// Bones: a unit box (x, y in [-1, 1], z in [0, 1]) stretched from `start` to `end` per
// instance, tapering to half its radius at the child end, lit by one directional light.

struct Globals {
    view_proj: mat4x4<f32>,
    // xyz: direction towards the light (unit), w: unused.
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // xyz: start, w: radius.
    @location(2) start: vec4<f32>,
    // xyz: end, w: unused.
    @location(3) end: vec4<f32>,
    @location(4) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let axis = v.end.xyz - v.start.xyz;
    let len = max(length(axis), 1e-6);
    let dir = axis / len;
    var up = vec3<f32>(0.0, 1.0, 0.0);
    if (abs(dir.y) > 0.99) {
        up = vec3<f32>(1.0, 0.0, 0.0);
    }
    let u = normalize(cross(up, dir));
    let w = cross(dir, u);
    let radius = v.start.w * mix(1.0, 0.5, v.position.z);
    let world = v.start.xyz + dir * (v.position.z * len) + (u * v.position.x + w * v.position.y) * radius;
    var out: VertexOut;
    out.clip = globals.view_proj * vec4<f32>(world, 1.0);
    out.normal = normalize(u * v.normal.x + w * v.normal.y + dir * v.normal.z);
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    let lambert = max(dot(normalize(f.normal), globals.light.xyz), 0.0);
    return vec4<f32>(f.color.rgb * (0.35 + 0.65 * lambert), f.color.a);
}
