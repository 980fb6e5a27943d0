//! The wgpu viewport: the skinned body rendered with real depth into an offscreen colour +
//! depth target inside egui's frame, then blitted into egui's pass (which has no depth
//! buffer). Works the same in a window and under egui_kittest on a software adapter.

use std::sync::Arc;

use egui_wgpu::wgpu;
use egui_wgpu::wgpu::util::DeviceExt as _;
use glam::{DMat4, DVec4, Mat4, Vec3};

const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

const SHADER: &str = r"
struct Uniforms {
    clip_from_world: mat4x4<f32>,
    light_dir: vec4<f32>,
};
@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) colour: vec3<f32>,
};

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec3<f32>,
) -> VsOut {
    var out: VsOut;
    out.clip = u.clip_from_world * vec4<f32>(position, 1.0);
    out.normal = normal;
    out.colour = colour;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let key = max(dot(n, u.light_dir.xyz), 0.0);
    let sky = 0.5 + 0.5 * n.y;
    return vec4<f32>(in.colour * (0.22 + 0.62 * key + 0.22 * sky), 1.0);
}

@group(0) @binding(0) var offscreen: texture_2d<f32>;
@group(0) @binding(1) var offscreen_sampler: sampler;

struct BlitOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn blit_vs(@builtin(vertex_index) i: u32) -> BlitOut {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: BlitOut;
    out.clip = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn blit_fs(in: BlitOut) -> @location(0) vec4<f32> {
    return textureSample(offscreen, offscreen_sampler, in.uv);
}
";

/// The GPU objects that live as long as the window: pipelines, buffers, the offscreen target.
struct SceneResources {
    mesh_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    uniform_buffer: wgpu::Buffer,
    uniform_bind_group: wgpu::BindGroup,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    vertices: Option<(wgpu::Buffer, usize)>,
    indices: Option<(wgpu::Buffer, usize)>,
    /// The index list last uploaded (it changes only with the character).
    uploaded_indices: Option<Arc<Vec<u32>>>,
    /// Offscreen colour view, depth view, blit bind group and their size in pixels.
    target: Option<(wgpu::TextureView, wgpu::TextureView, wgpu::BindGroup, [u32; 2])>,
    index_count: u32,
}

/// Registers the viewport's pipelines with egui's renderer; call once at start-up.
pub fn install(render_state: &egui_wgpu::RenderState) {
    let device = &render_state.device;
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("esk viewport"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("esk uniforms"),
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
    let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("esk blit"),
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
    let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("esk mesh"),
        bind_group_layouts: &[Some(&uniform_layout)],
        immediate_size: 0,
    });
    let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
    let mesh_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("esk mesh"),
        layout: Some(&mesh_layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            // Imported meshes are not always consistently wound: draw both sides.
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(COLOUR_FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("esk blit"),
        bind_group_layouts: &[Some(&blit_layout)],
        immediate_size: 0,
    });
    let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("esk blit"),
        layout: Some(&blit_pipeline_layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("blit_vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("blit_fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: render_state.target_format,
                // The offscreen image is premultiplied (cleared transparent): what the
                // painter drew beneath (background, grid) shows where the body is not.
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let uniform_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("esk uniforms"),
        size: size_of::<[f32; 20]>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let uniform_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("esk uniforms"),
        layout: &uniform_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: uniform_buffer.as_entire_binding(),
        }],
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor::default());
    render_state.renderer.write().callback_resources.insert(SceneResources {
        mesh_pipeline,
        blit_pipeline,
        uniform_buffer,
        uniform_bind_group,
        blit_layout,
        sampler,
        vertices: None,
        indices: None,
        uploaded_indices: None,
        target: None,
        index_count: 0,
    });
}

/// One frame of the viewport: the deformed body, the camera and the target size.
/// Position, normal and display colour (sRGB, 0–1) of one vertex.
pub type Vertex = [f32; 9];

pub struct SceneCallback {
    pub vertices: Arc<Vec<Vertex>>,
    /// Shared across frames: uploaded again only when the `Arc` changes.
    pub indices: Arc<Vec<u32>>,
    pub clip_from_world: Mat4,
    pub size_px: [u32; 2],
}

impl std::fmt::Debug for SceneCallback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneCallback")
            .field("vertices", &self.vertices.len())
            .field("size_px", &self.size_px)
            .finish_non_exhaustive()
    }
}

/// The clip-space transform matching [`esk_core::Camera::project`]: right-handed, looking
/// down −z in view space, wgpu depth 0 (near) to 1 (far).
pub fn clip_from_world(camera: &esk_core::Camera) -> Mat4 {
    let distance = (camera.target - camera.eye).length().max(1e-6);
    let (near, far) = (distance * 0.01, distance * 100.0);
    let aspect = camera.viewport_px.x / camera.viewport_px.y.max(1.0);
    let forward = (camera.target - camera.eye).normalize();
    let right = forward.cross(camera.up).normalize();
    let up = right.cross(forward);
    let eye = camera.eye;
    let view = DMat4::from_cols(
        DVec4::new(right.x, up.x, -forward.x, 0.0),
        DVec4::new(right.y, up.y, -forward.y, 0.0),
        DVec4::new(right.z, up.z, -forward.z, 0.0),
        DVec4::new(-right.dot(eye), -up.dot(eye), forward.dot(eye), 1.0),
    );
    let h = 1.0 / (0.5 * camera.fov_y_deg.to_radians()).tan();
    let r = far / (near - far);
    let projection = DMat4::from_cols(
        DVec4::new(h / aspect, 0.0, 0.0, 0.0),
        DVec4::new(0.0, h, 0.0, 0.0),
        DVec4::new(0.0, 0.0, r, -1.0),
        DVec4::new(0.0, 0.0, r * near, 0.0),
    );
    (projection * view).as_mat4()
}

fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    slot: &mut Option<(wgpu::Buffer, usize)>,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) {
    match slot {
        Some((buffer, capacity)) if *capacity >= bytes.len() => {
            queue.write_buffer(buffer, 0, bytes);
        }
        _ => {
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("esk mesh"),
                contents: bytes,
                usage: usage | wgpu::BufferUsages::COPY_DST,
            });
            *slot = Some((buffer, bytes.len()));
        }
    }
}

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(scene) = resources.get_mut::<SceneResources>() else { return Vec::new() };
        let [width, height] = self.size_px.map(|s| s.max(1));
        if scene.target.as_ref().is_none_or(|t| t.3 != [width, height]) {
            let texture = |format, usage, label| {
                device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some(label),
                        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            let colour = texture(
                COLOUR_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                "esk offscreen colour",
            );
            let depth = texture(
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
                "esk offscreen depth",
            );
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("esk blit"),
                layout: &scene.blit_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&colour),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Sampler(&scene.sampler),
                    },
                ],
            });
            scene.target = Some((colour, depth, bind_group, [width, height]));
        }
        let light = Vec3::new(0.4, 0.8, 0.45).normalize();
        let mut uniforms = [0.0f32; 20];
        uniforms[..16].copy_from_slice(&self.clip_from_world.to_cols_array());
        uniforms[16..20].copy_from_slice(&[light.x, light.y, light.z, 0.0]);
        queue.write_buffer(&scene.uniform_buffer, 0, bytemuck::cast_slice(&uniforms));
        let vertex_bytes: &[u8] = bytemuck::cast_slice(self.vertices.as_slice());
        let index_bytes: &[u8] = bytemuck::cast_slice(self.indices.as_slice());
        let drawable = !vertex_bytes.is_empty() && !index_bytes.is_empty();
        if drawable {
            upload(device, queue, &mut scene.vertices, vertex_bytes, wgpu::BufferUsages::VERTEX);
            if !scene.uploaded_indices.as_ref().is_some_and(|i| Arc::ptr_eq(i, &self.indices)) {
                upload(device, queue, &mut scene.indices, index_bytes, wgpu::BufferUsages::INDEX);
                scene.uploaded_indices = Some(Arc::clone(&self.indices));
            }
        }
        scene.index_count = if drawable { self.indices.len() as u32 } else { 0 };
        let Some((colour, depth, _, _)) = &scene.target else { return Vec::new() };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("esk viewport"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let (Some((vertices, _)), Some((indices, _)), true) =
            (&scene.vertices, &scene.indices, scene.index_count > 0)
        {
            pass.set_pipeline(&scene.mesh_pipeline);
            pass.set_bind_group(0, &scene.uniform_bind_group, &[]);
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..scene.index_count, 0, 0..1);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(scene) = resources.get::<SceneResources>() else { return };
        let Some((_, _, bind_group, _)) = &scene.target else { return };
        pass.set_pipeline(&scene.blit_pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
