//! The 3-D renderer (wgpu): skinned meshes (linear blend skinning in the vertex shader,
//! `shaders/mesh.wgsl`, each part with its material's base colour and base-colour texture),
//! bones as tapered boxes drawn instanced, and lines (grid, trajectories), into a texture of
//! its own with its own depth buffer and 4x MSAA, resolved and shown as an egui image.
//! Pipelines are built once; a mesh's vertices and textures (with their mipmaps) are uploaded
//! once per document; per frame only the uniforms, the joint matrices and the instance and
//! line buffers are written (grown when a frame needs more).

use crate::model::{Image, SkinnedMesh, Wrap};
use glam::{Mat4, Vec3};
use std::sync::Arc;

/// Multisampling on a GPU; on a CPU adapter (lavapipe, llvmpipe) 4x costs about seven
/// times the frame, so it draws single-sampled there.
const GPU_SAMPLES: u32 = 4;
const CPU_SAMPLES: u32 = 1;
/// egui takes native textures in this format.
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// One bone: from `start` to `end`, `radius` at the start, RGBA colour (linear 0..1).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BoneInstance {
    pub start: [f32; 4],
    pub end: [f32; 4],
    pub color: [f32; 4],
}

impl BoneInstance {
    pub fn new(start: Vec3, end: Vec3, radius: f32, color: [f32; 4]) -> BoneInstance {
        BoneInstance { start: [start.x, start.y, start.z, radius], end: [end.x, end.y, end.z, 0.0], color }
    }
}

/// One end of a grid line.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LineVertex {
    pub position: [f32; 4],
    pub color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    light: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CubeVertex {
    position: [f32; 3],
    normal: [f32; 3],
}

/// Samples per pixel for an adapter: 4x on a GPU, 1x on a CPU adapter.
pub fn samples_for(info: &wgpu::AdapterInfo) -> u32 {
    if info.device_type == wgpu::DeviceType::Cpu { CPU_SAMPLES } else { GPU_SAMPLES }
}

/// One vertex of a skinned mesh as the shader reads it.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshVertex {
    position: [f32; 3],
    normal: [f32; 3],
    joints: [u16; 4],
    weights: [f32; 4],
    uv: [f32; 2],
}

/// One avatar's draw: per mesh, the skinning matrices of every joint
/// (`model_from_joint * inverse_bind`), and its tint (alpha below 1: drawn translucent,
/// after the opaque ones).
pub struct MeshDraw {
    pub skinning: Vec<Vec<Mat4>>,
    pub tint: [f32; 4],
    /// Draw the meshes' material colours and textures (with a wash of the tint, so that the
    /// avatars stay told apart); false: the tint alone.
    pub materials: bool,
}

/// How much of the avatar's tint is laid over its materials: a little over a texture, more
/// over a plain material colour (a file's default grey would leave the two avatars alike).
pub const MATERIAL_TINT: f32 = 0.18;
pub const PLAIN_MATERIAL_TINT: f32 = 0.4;

/// What a frame draws.
pub struct Frame<'a> {
    pub size: [u32; 2],
    pub view_proj: Mat4,
    pub light: Vec3,
    pub background: [f64; 3],
    pub bones: &'a [BoneInstance],
    /// Bones over everything (through the mesh) rather than depth-tested.
    pub bones_on_top: bool,
    pub lines: &'a [LineVertex],
    pub meshes: &'a [MeshDraw],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct AvatarUniform {
    tint: [f32; 4],
    /// The part's material colour (in the display's gamma, as the tint).
    base: [f32; 4],
    first_joint: [u32; 4],
    /// x: how much of the tint replaces the material colour (1: the tint alone).
    params: [f32; 4],
}

/// At most this many avatars are drawn in one frame.
const MAX_AVATARS: usize = 4;
/// At most this many (part, avatar) draws in one frame: the size of the shader's table.
const MAX_DRAWS: usize = 256;

/// One run of a mesh's triangles and what it is drawn with.
struct GpuPart {
    first_index: u32,
    index_count: u32,
    base: [f32; 4],
    /// Whether the part has a material of the file's (else it is drawn in the tint alone),
    /// and a texture.
    has_material: bool,
    textured: bool,
    material: wgpu::BindGroup,
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    parts: Vec<GpuPart>,
    joints: usize,
}

struct Target {
    size: [u32; 2],
    /// The multisampled colour target (none single-sampled: drawn into `resolve` itself).
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    resolve: wgpu::TextureView,
    texture_id: Option<egui::TextureId>,
}

/// The renderer; one per window.
pub struct SkeletonRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// egui's renderer, to show the view texture; none for drawing off screen (benchmarks).
    egui_renderer: Option<Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>>,
    bones: wgpu::RenderPipeline,
    bones_on_top: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    mesh_opaque: wgpu::RenderPipeline,
    mesh_translucent: wgpu::RenderPipeline,
    mesh_layout: wgpu::BindGroupLayout,
    material_layout: wgpu::BindGroupLayout,
    /// The texture of parts without one (white).
    white: wgpu::TextureView,
    mesh_bind_group: Option<wgpu::BindGroup>,
    joint_buffer: Option<wgpu::Buffer>,
    avatar_buffer: wgpu::Buffer,
    meshes: Vec<GpuMesh>,
    /// Which set of meshes is uploaded (see [`SkeletonRenderer::set_meshes`]).
    mesh_key: Option<u64>,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    cube: wgpu::Buffer,
    cube_vertices: u32,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    line_buffer: wgpu::Buffer,
    line_capacity: usize,
    target: Option<Target>,
    samples: u32,
}

/// A box with x, y in [-1, 1] and z in [0, 1]: 6 faces of 2 triangles, with face normals.
fn cube() -> Vec<CubeVertex> {
    let mut out = Vec::with_capacity(36);
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for (n, a, b) in faces {
        let (n, a, b) = (Vec3::from(n), Vec3::from(a), Vec3::from(b));
        let corner = |s: f32, t: f32| {
            let p = n + a * s + b * t;
            // Map z from [-1, 1] to [0, 1].
            CubeVertex { position: [p.x, p.y, 0.5 * (p.z + 1.0)], normal: n.to_array() }
        };
        out.extend([corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0)]);
        out.extend([corner(-1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)]);
    }
    out
}

impl SkeletonRenderer {
    /// A renderer drawing for egui's wgpu renderer (the window's, or the test harness's).
    pub fn new(rs: &egui_wgpu::RenderState) -> SkeletonRenderer {
        let samples = samples_for(&rs.adapter.get_info());
        let mut r = SkeletonRenderer::offscreen(rs.device.clone(), rs.queue.clone(), samples);
        r.egui_renderer = Some(rs.renderer.clone());
        r
    }

    /// A renderer that draws into its own texture only (benchmarks; [`SkeletonRenderer::draw`]),
    /// with `samples` per pixel (1 or 4; see [`samples_for`]).
    pub fn offscreen(device: wgpu::Device, queue: wgpu::Queue, samples: u32) -> SkeletonRenderer {
        use wgpu::util::DeviceExt;
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cyclify globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cyclify globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cyclify globals"),
            layout: &bind_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("cyclify"),
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        let mesh_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cyclify skinning"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cyclify material"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let skinned_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("cyclify skinned"),
            bind_group_layouts: &[Some(&bind_layout), Some(&mesh_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let pipeline = |label: &str,
                        source: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology,
                        layout: &wgpu::PipelineLayout,
                        depth_write: bool,
                        depth_compare: wgpu::CompareFunction,
                        cull: Option<wgpu::Face>| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState { topology, cull_mode: cull, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(depth_compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let cube_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<CubeVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
        };
        let instance_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<BoneInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4, 4 => Float32x4],
        };
        let line_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
        };
        let mesh_vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint16x4, 3 => Float32x4, 4 => Float32x2],
        };
        use wgpu::CompareFunction::{Always, Less, LessEqual};
        let tri = wgpu::PrimitiveTopology::TriangleList;
        let bones_src = include_str!("../../shaders/bones.wgsl");
        let bone_buffers = [Some(cube_layout), Some(instance_layout)];
        let bones = pipeline("cyclify bones", bones_src, &bone_buffers, tri, &layout, true, Less, None);
        let bones_on_top =
            pipeline("cyclify bones on top", bones_src, &bone_buffers, tri, &layout, false, Always, None);
        let lines = pipeline(
            "cyclify lines",
            include_str!("../../shaders/lines.wgsl"),
            &[Some(line_layout)],
            wgpu::PrimitiveTopology::LineList,
            &layout,
            true,
            Less,
            None,
        );
        let mesh_src = include_str!("../../shaders/mesh.wgsl");
        let mesh_buffers = [Some(mesh_vertex_layout)];
        // Characters are closed surfaces: their back faces are never seen.
        let back = Some(wgpu::Face::Back);
        let mesh_opaque = pipeline("cyclify mesh", mesh_src, &mesh_buffers, tri, &skinned_layout, true, Less, back);
        // A ghost: its front faces only, showing where it is level with or in front of the
        // opaque avatar.
        let mesh_translucent =
            pipeline("cyclify mesh ghost", mesh_src, &mesh_buffers, tri, &skinned_layout, false, LessEqual, back);
        let avatar_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cyclify avatars"),
            size: (MAX_DRAWS * std::mem::size_of::<AvatarUniform>()) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let cube_data = cube();
        let cube = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cyclify cube"),
            contents: bytemuck::cast_slice(&cube_data),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let buffer = |label: &str, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let (instance_capacity, line_capacity) = (512, 4096);
        let instances = buffer("cyclify bones", (instance_capacity * std::mem::size_of::<BoneInstance>()) as u64);
        let line_buffer = buffer("cyclify lines", (line_capacity * std::mem::size_of::<LineVertex>()) as u64);
        let white = upload_texture(&device, &queue, &Image::solid([255; 4]), "cyclify white");
        SkeletonRenderer {
            material_layout,
            white,
            queue,
            egui_renderer: None,
            bones,
            bones_on_top,
            lines,
            mesh_opaque,
            mesh_translucent,
            mesh_layout,
            mesh_bind_group: None,
            joint_buffer: None,
            avatar_buffer,
            meshes: Vec::new(),
            mesh_key: None,
            globals,
            bind_group,
            cube,
            cube_vertices: cube_data.len() as u32,
            instances,
            instance_capacity,
            line_buffer,
            line_capacity,
            target: None,
            samples,
            device,
        }
    }

    fn ensure_target(&mut self, size: [u32; 2]) -> &Target {
        let size = [size[0].max(1), size[1].max(1)];
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            let texture = |label: &str, format, samples, usage| {
                self.device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some(label),
                        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                        mip_level_count: 1,
                        sample_count: samples,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
            let msaa = (self.samples > 1).then(|| texture("cyclify msaa", COLOR_FORMAT, self.samples, attachment));
            let depth = texture("cyclify depth", DEPTH_FORMAT, self.samples, attachment);
            let resolve = texture("cyclify view", COLOR_FORMAT, 1, attachment | wgpu::TextureUsages::TEXTURE_BINDING);
            let texture_id = self.egui_renderer.as_ref().map(|r| {
                let mut egui_renderer = r.write();
                match self.target.as_ref().and_then(|t| t.texture_id) {
                    Some(old) => {
                        egui_renderer.update_egui_texture_from_wgpu_texture(
                            &self.device,
                            &resolve,
                            wgpu::FilterMode::Linear,
                            old,
                        );
                        old
                    }
                    None => egui_renderer.register_native_texture(&self.device, &resolve, wgpu::FilterMode::Linear),
                }
            });
            self.target = Some(Target { size, msaa, depth, resolve, texture_id });
        }
        self.target.as_ref().expect("target just made")
    }

    /// Uploads the meshes drawn from now on, with their materials' textures; `key` names the
    /// set, so that the same set is uploaded once.
    pub fn set_meshes(&mut self, key: u64, meshes: &[SkinnedMesh]) {
        use wgpu::util::DeviceExt;
        if self.mesh_key == Some(key) {
            return;
        }
        self.mesh_key = Some(key);
        // Textures shared by several parts are uploaded once.
        let mut textures: Vec<(*const Image, wgpu::TextureView)> = Vec::new();
        let mut meshes_out = Vec::new();
        for m in meshes.iter().filter(|m| m.triangle_count() > 0) {
            let uvs = m.uvs();
            let vertices: Vec<MeshVertex> = (0..m.positions().len())
                .map(|v| MeshVertex {
                    position: m.positions()[v].to_array(),
                    normal: m.normals()[v].to_array(),
                    joints: m.joints()[v],
                    weights: m.weights()[v],
                    uv: uvs.get(v).map_or([0.0; 2], |uv| uv.to_array()),
                })
                .collect();
            let parts = m
                .parts()
                .iter()
                .map(|part| {
                    let material = m.material_of(part);
                    let texture = material.and_then(|mt| mt.base_color_texture.as_ref());
                    let view = texture.map(|t| {
                        let ptr = std::sync::Arc::as_ptr(&t.image);
                        if let Some((_, v)) = textures.iter().find(|(p, _)| *p == ptr) {
                            v.clone()
                        } else {
                            let v = upload_texture(&self.device, &self.queue, &t.image, &t.name);
                            textures.push((ptr, v.clone()));
                            v
                        }
                    });
                    let wrap = texture.map_or([Wrap::Repeat; 2], |t| t.wrap);
                    let base = material.map_or([1.0; 4], |mt| {
                        let c = mt.base_color;
                        // Linear factors in the display's gamma, as the tints and texels are.
                        [
                            c[0].max(0.0).powf(1.0 / 2.2),
                            c[1].max(0.0).powf(1.0 / 2.2),
                            c[2].max(0.0).powf(1.0 / 2.2),
                            c[3],
                        ]
                    });
                    GpuPart {
                        first_index: part.first_index,
                        index_count: part.index_count,
                        base,
                        has_material: material.is_some(),
                        textured: texture.is_some(),
                        material: self.material_group(view.as_ref().unwrap_or(&self.white), wrap),
                    }
                })
                .collect();
            meshes_out.push(GpuMesh {
                vertices: self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&m.name),
                    contents: bytemuck::cast_slice(&vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                indices: self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&m.name),
                    contents: bytemuck::cast_slice(m.indices()),
                    usage: wgpu::BufferUsages::INDEX,
                }),
                parts,
                joints: m.inverse_bind().len(),
            });
        }
        self.meshes = meshes_out;
    }

    /// A texture and its sampler, bound for a part.
    fn material_group(&self, view: &wgpu::TextureView, wrap: [Wrap; 2]) -> wgpu::BindGroup {
        let mode = |w: Wrap| match w {
            Wrap::Repeat => wgpu::AddressMode::Repeat,
            Wrap::Clamp => wgpu::AddressMode::ClampToEdge,
            Wrap::Mirror => wgpu::AddressMode::MirrorRepeat,
        };
        let sampler = self.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("cyclify material"),
            address_mode_u: mode(wrap[0]),
            address_mode_v: mode(wrap[1]),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cyclify material"),
            layout: &self.material_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(view) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&sampler) },
            ],
        })
    }

    /// How many parts (runs of triangles with one material) the meshes uploaded hold, and how
    /// many of them are textured.
    pub fn part_count(&self) -> usize {
        self.meshes.iter().map(|m| m.parts.len()).sum()
    }

    /// How many meshes are uploaded.
    pub fn mesh_count(&self) -> usize {
        self.meshes.len()
    }

    /// Writes the joint matrices of every avatar and mesh; returns, per avatar and mesh, the
    /// index of its first matrix.
    fn write_skinning(&mut self, draws: &[MeshDraw]) -> Vec<Vec<u32>> {
        // Each matrix as the three rows of its affine part (the shader reads three vectors a
        // joint, not four: on a CPU adapter the vertex stage is most of a frame).
        let rows = |m: Mat4| -> [[f32; 4]; 3] { [m.row(0).to_array(), m.row(1).to_array(), m.row(2).to_array()] };
        let mut all: Vec<[[f32; 4]; 3]> = Vec::new();
        let mut firsts = Vec::new();
        for d in draws {
            let mut per_mesh = Vec::new();
            for (k, mesh) in self.meshes.iter().enumerate() {
                per_mesh.push(all.len() as u32);
                let m = d.skinning.get(k);
                for j in 0..mesh.joints {
                    let matrix = m.and_then(|m| m.get(j)).copied().unwrap_or(Mat4::IDENTITY);
                    all.push(rows(matrix));
                }
            }
            firsts.push(per_mesh);
        }
        if all.is_empty() {
            all.push(rows(Mat4::IDENTITY));
        }
        let bytes = (all.len() * 48) as u64;
        if self.joint_buffer.as_ref().is_none_or(|b| b.size() < bytes) {
            let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cyclify joints"),
                size: bytes.next_power_of_two().max(4096),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.mesh_bind_group = Some(self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cyclify skinning"),
                layout: &self.mesh_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: self.avatar_buffer.as_entire_binding() },
                ],
            }));
            self.joint_buffer = Some(buffer);
        }
        if let Some(b) = &self.joint_buffer {
            self.queue.write_buffer(b, 0, bytemuck::cast_slice(&all));
        }
        firsts
    }

    /// Draws a frame into the view texture and returns its egui id (none off screen).
    pub fn render(&mut self, frame: &Frame) -> Option<egui::TextureId> {
        self.draw(frame);
        self.target.as_ref().and_then(|t| t.texture_id)
    }

    /// Draws a frame into the view texture and submits the work.
    pub fn draw(&mut self, frame: &Frame) {
        self.reserve(frame.bones.len(), frame.lines.len());
        let bones = &frame.bones[..frame.bones.len().min(self.instance_capacity)];
        let lines = &frame.lines[..frame.lines.len().min(self.line_capacity)];
        let draws = &frame.meshes[..frame.meshes.len().min(MAX_AVATARS)];
        let globals = Globals {
            view_proj: frame.view_proj.to_cols_array_2d(),
            light: frame.light.normalize().extend(0.0).to_array(),
        };
        self.queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        self.queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(bones));
        self.queue.write_buffer(&self.line_buffer, 0, bytemuck::cast_slice(lines));
        // One entry of the avatar table per mesh and avatar: its tint and first matrix; the
        // instance index of a draw picks the entry.
        let firsts = if draws.is_empty() || self.meshes.is_empty() { Vec::new() } else { self.write_skinning(draws) };
        let zero = AvatarUniform { tint: [0.0; 4], base: [0.0; 4], first_joint: [0; 4], params: [0.0; 4] };
        let mut table = vec![zero; MAX_DRAWS];
        let mut entries = Vec::new();
        for (k, mesh) in self.meshes.iter().enumerate() {
            for (p, part) in mesh.parts.iter().enumerate() {
                for (a, d) in draws.iter().enumerate() {
                    let slot = entries.len();
                    if slot < MAX_DRAWS && !firsts.is_empty() {
                        let mix = match (d.materials && part.has_material, part.textured) {
                            (true, true) => MATERIAL_TINT,
                            (true, false) => PLAIN_MATERIAL_TINT,
                            (false, _) => 1.0,
                        };
                        table[slot] = AvatarUniform {
                            tint: d.tint,
                            base: part.base,
                            first_joint: [firsts[a][k], 0, 0, 0],
                            params: [mix, 0.0, 0.0, 0.0],
                        };
                        entries.push((k, p, slot as u32, d.tint[3] < 0.999));
                    }
                }
            }
        }
        if !entries.is_empty() {
            self.queue.write_buffer(&self.avatar_buffer, 0, bytemuck::cast_slice(&table));
        }
        self.ensure_target(frame.size);
        let target = self.target.as_ref().expect("target");
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cyclify view") });
        let bg = frame.background;
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cyclify view"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target.msaa.as_ref().unwrap_or(&target.resolve),
                    depth_slice: None,
                    resolve_target: target.msaa.as_ref().map(|_| &target.resolve),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: bg[0], g: bg[1], b: bg[2], a: 1.0 }),
                        // Multisampled: only the resolved texture is kept.
                        store: if target.msaa.is_some() { wgpu::StoreOp::Discard } else { wgpu::StoreOp::Store },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_pipeline(&self.lines);
            pass.set_vertex_buffer(0, self.line_buffer.slice(..));
            pass.draw(0..lines.len() as u32, 0..1);
            if let Some(group) = &self.mesh_bind_group
                && !entries.is_empty()
            {
                pass.set_bind_group(1, group, &[]);
                // Opaque avatars first, translucent ones over them.
                for translucent in [false, true] {
                    pass.set_pipeline(if translucent { &self.mesh_translucent } else { &self.mesh_opaque });
                    for &(k, p, slot, is_translucent) in &entries {
                        if is_translucent != translucent {
                            continue;
                        }
                        let mesh = &self.meshes[k];
                        let part = &mesh.parts[p];
                        pass.set_bind_group(2, &part.material, &[]);
                        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                        let range = part.first_index..part.first_index + part.index_count;
                        pass.draw_indexed(range, 0, slot..slot + 1);
                    }
                }
            }
            if !bones.is_empty() {
                pass.set_pipeline(if frame.bones_on_top { &self.bones_on_top } else { &self.bones });
                pass.set_vertex_buffer(0, self.cube.slice(..));
                pass.set_vertex_buffer(1, self.instances.slice(..));
                pass.draw(0..self.cube_vertices, 0..bones.len() as u32);
            }
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Room in the instance and line buffers for a frame of `bones` bones and `lines` line
    /// vertices (grown to the next power of two).
    fn reserve(&mut self, bones: usize, lines: usize) {
        let make = |device: &wgpu::Device, label: &str, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        if bones > self.instance_capacity {
            self.instance_capacity = bones.next_power_of_two();
            let size = (self.instance_capacity * std::mem::size_of::<BoneInstance>()) as u64;
            self.instances = make(&self.device, "cyclify bones", size);
        }
        if lines > self.line_capacity {
            self.line_capacity = lines.next_power_of_two();
            let size = (self.line_capacity * std::mem::size_of::<LineVertex>()) as u64;
            self.line_buffer = make(&self.device, "cyclify lines", size);
        }
    }

    /// Samples per pixel of the view texture.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Waits until the GPU has finished the work submitted (benchmarks).
    pub fn wait(&self) {
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}

/// Uploads an image with its mipmaps (each level half the last, averaged on the CPU), as
/// `Rgba8Unorm`: texels are shaded in the display's gamma, as the tints are.
fn upload_texture(device: &wgpu::Device, queue: &wgpu::Queue, image: &Image, label: &str) -> wgpu::TextureView {
    let levels = 32 - image.width().max(image.height()).leading_zeros();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: image.width(), height: image.height(), depth_or_array_layers: 1 },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut level = std::borrow::Cow::Borrowed(image);
    for mip in 0..levels {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: mip,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            level.pixels(),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * level.width()), rows_per_image: None },
            wgpu::Extent3d { width: level.width(), height: level.height(), depth_or_array_layers: 1 },
        );
        if mip + 1 < levels {
            level = std::borrow::Cow::Owned(level.halved());
        }
    }
    texture.create_view(&Default::default())
}
