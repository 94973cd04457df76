//! The 3-D skeleton renderer (wgpu): bones as tapered boxes, drawn instanced, and grid lines,
//! into a texture of its own with its own depth buffer and 4x MSAA, resolved and shown as an
//! egui image. Pipelines are built once; per frame only the uniforms and the instance and line
//! buffers are written.

use glam::{Mat4, Vec3};
use std::sync::Arc;

const SAMPLES: u32 = 4;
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

struct Target {
    size: [u32; 2],
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolve: wgpu::TextureView,
    texture_id: egui::TextureId,
}

/// The renderer; one per window.
pub struct SkeletonRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    bones: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    cube: wgpu::Buffer,
    cube_vertices: u32,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    line_buffer: wgpu::Buffer,
    line_capacity: usize,
    target: Option<Target>,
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
    pub fn new(rs: &egui_wgpu::RenderState) -> SkeletonRenderer {
        use wgpu::util::DeviceExt;
        let device = rs.device.clone();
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
        let pipeline = |label: &str, source: &str, buffers: &[Option<wgpu::VertexBufferLayout>], topology| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState { topology, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: SAMPLES, ..Default::default() },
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
        let bones = pipeline(
            "cyclify bones",
            include_str!("../../shaders/bones.wgsl"),
            &[Some(cube_layout), Some(instance_layout)],
            wgpu::PrimitiveTopology::TriangleList,
        );
        let lines = pipeline(
            "cyclify lines",
            include_str!("../../shaders/lines.wgsl"),
            &[Some(line_layout)],
            wgpu::PrimitiveTopology::LineList,
        );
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
        SkeletonRenderer {
            queue: rs.queue.clone(),
            egui_renderer: rs.renderer.clone(),
            bones,
            lines,
            globals,
            bind_group,
            cube,
            cube_vertices: cube_data.len() as u32,
            instances,
            instance_capacity,
            line_buffer,
            line_capacity,
            target: None,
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
            let msaa = texture("cyclify msaa", COLOR_FORMAT, SAMPLES, attachment);
            let depth = texture("cyclify depth", DEPTH_FORMAT, SAMPLES, attachment);
            let resolve = texture("cyclify view", COLOR_FORMAT, 1, attachment | wgpu::TextureUsages::TEXTURE_BINDING);
            let mut egui_renderer = self.egui_renderer.write();
            let texture_id = match &self.target {
                Some(old) => {
                    egui_renderer.update_egui_texture_from_wgpu_texture(
                        &self.device,
                        &resolve,
                        wgpu::FilterMode::Linear,
                        old.texture_id,
                    );
                    old.texture_id
                }
                None => egui_renderer.register_native_texture(&self.device, &resolve, wgpu::FilterMode::Linear),
            };
            drop(egui_renderer);
            self.target = Some(Target { size, msaa, depth, resolve, texture_id });
        }
        self.target.as_ref().expect("target just made")
    }

    /// Draws the bones and lines into the view texture of `size` pixels and returns its id.
    pub fn render(
        &mut self,
        size: [u32; 2],
        view_proj: Mat4,
        light: Vec3,
        background: [f64; 3],
        bones: &[BoneInstance],
        lines: &[LineVertex],
    ) -> egui::TextureId {
        let bones = &bones[..bones.len().min(self.instance_capacity)];
        let lines = &lines[..lines.len().min(self.line_capacity)];
        let globals =
            Globals { view_proj: view_proj.to_cols_array_2d(), light: light.normalize().extend(0.0).to_array() };
        self.queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        self.queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(bones));
        self.queue.write_buffer(&self.line_buffer, 0, bytemuck::cast_slice(lines));
        self.ensure_target(size);
        let target = self.target.as_ref().expect("target");
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cyclify view") });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cyclify view"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.msaa,
                    depth_slice: None,
                    resolve_target: Some(&target.resolve),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: background[0],
                            g: background[1],
                            b: background[2],
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Discard,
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
            pass.set_pipeline(&self.bones);
            pass.set_vertex_buffer(0, self.cube.slice(..));
            pass.set_vertex_buffer(1, self.instances.slice(..));
            pass.draw(0..self.cube_vertices, 0..bones.len() as u32);
        }
        self.queue.submit([encoder.finish()]);
        target.texture_id
    }
}
