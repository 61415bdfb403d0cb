//! The window's output node: composes the rendered frame (or two frames, compared) and the
//! overlay into the surface texture, or into a screenshot's texture.
//!
//! The overlay is a texture the size of the box the overlay's drawing covers (grown in steps,
//! so that a changing line does not reallocate it), uploaded only when the overlay was drawn
//! again, and drawn as a quad over that box. Rejected: blending the quad over the frame with
//! fixed-function blending; on a target that is not sRGB the blend would happen in gamma space
//! and the overlay's edges would differ from the screenshots': the quad computes the whole
//! composite again in the shader (the full-window pass's function), so that every pixel is what
//! the former full-window overlay gave. The exception is a frame the renderer drew straight
//! into the window's sRGB texture (GL): a pass cannot read the texture it draws into, so there
//! the quad is blended by the fixed-function blend, which on an sRGB target mixes in linear
//! light as the shader does (the box's pixels came out equal to lavapipe's shader-mixed ones).

use glam::UVec2;

use super::overlay::{Canvas, Rect};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PresentRaw {
    mode: u32,
    split_x: u32,
    encode_srgb: u32,
    heat_gain: f32,
    overlay_min: [u32; 2],
    overlay_max: [u32; 2],
    target_size: [u32; 2],
    pad: [u32; 2],
}

/// How the frame is shown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compare {
    /// Just the frame.
    #[default]
    Off,
    /// Phong on the left, Gouraud on the right.
    Split,
    /// |Phong − Gouraud| per pixel, ×8, as a heat map.
    HeatMap,
}

impl Compare {
    pub const ALL: [Compare; 3] = [Compare::Off, Compare::Split, Compare::HeatMap];

    /// The code present.wgsl reads (`Present.mode`), injected there as `COMPARE_*`.
    pub const fn code(self) -> u32 {
        match self {
            Compare::Off => 0,
            Compare::Split => 1,
            Compare::HeatMap => 2,
        }
    }

    fn wgsl_name(self) -> &'static str {
        match self {
            Compare::Off => "COMPARE_OFF",
            Compare::Split => "COMPARE_SPLIT",
            Compare::HeatMap => "COMPARE_HEAT_MAP",
        }
    }
}

/// present.wgsl with the constants Rust owns injected at its top.
fn present_source() -> String {
    let constants: String = Compare::ALL
        .map(|c| format!("const {}: u32 = {}u;\n", c.wgsl_name(), c.code()))
        .concat();
    constants + include_str!("present.wgsl")
}

/// The overlay's texture steps up in sizes of this many pixels.
const OVERLAY_STEP: u32 = 128;

pub struct Presenter {
    /// One pipeline per target format (the surface's, the screenshot's).
    pipelines: Vec<(wgpu::TextureFormat, wgpu::RenderPipeline)>,
    /// fs_copy, by the plain format of the target's view.
    copy_pipelines: Vec<(wgpu::TextureFormat, wgpu::RenderPipeline)>,
    /// fs_overlay, blended, by the sRGB format of a window the frame is drawn straight into.
    blend_pipelines: Vec<(wgpu::TextureFormat, wgpu::RenderPipeline)>,
    layout: wgpu::BindGroupLayout,
    uniform: wgpu::Buffer,
    size: UVec2,
    /// Holds the overlay's box at its top-left corner.
    overlay: wgpu::Texture,
    /// Where the overlay's texture goes on the target; None: nothing to lay over.
    overlay_at: Option<Rect>,
    /// Overlay uploads and their bytes, for the log at exit.
    pub overlay_uploads: u64,
    pub overlay_bytes: u64,
    /// The second frame of a comparison.
    pub frame_b: wgpu::Texture,
    /// The frame's bytes in a plain texture ([`Presenter::copy_frame_bytes`]).
    frame_bytes: Option<wgpu::Texture>,
}

/// A 2D texture of one mip level and one sample.
pub fn texture(
    device: &wgpu::Device,
    label: &str,
    size: UVec2,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size.x.max(1),
            height: size.y.max(1),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn overlay_texture(device: &wgpu::Device, size: UVec2) -> wgpu::Texture {
    texture(
        device,
        "overlay",
        size,
        wgpu::TextureFormat::Rgba8UnormSrgb,
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
    )
}

impl Presenter {
    /// A presenter for targets of the given formats (the surface's and the screenshot's), byte
    /// copies into targets viewed as `copy_formats` (plain unorm views of the window's sRGB
    /// texture, where the adapter has them), and the overlay alone over frames drawn straight
    /// into windows of the sRGB `direct_formats`.
    pub fn new(
        device: &wgpu::Device,
        formats: &[wgpu::TextureFormat],
        copy_formats: &[wgpu::TextureFormat],
        direct_formats: &[wgpu::TextureFormat],
        size: UVec2,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("present.wgsl"),
            source: wgpu::ShaderSource::Wgsl(present_source().into()),
        });
        let tex = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("present layout"),
            entries: &[
                tex(0),
                tex(1),
                tex(2),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("present"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let build = |format, entry_point, blend| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("present"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_present"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(entry_point),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        let mut pipelines = Vec::new();
        for &format in formats {
            if !pipelines.iter().any(|(f, _)| *f == format) {
                pipelines.push((format, build(format, "fs_present", None)));
            }
        }
        let copy_pipelines = copy_formats
            .iter()
            .map(|&format| (format, build(format, "fs_copy", None)))
            .collect();
        // The overlay's colour over the frame's by its alpha; the frame's alpha kept.
        let over = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::SrcAlpha,
                dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let blend_pipelines = direct_formats
            .iter()
            .filter(|f| f.is_srgb())
            .map(|&format| (format, build(format, "fs_overlay", Some(over))))
            .collect();
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("present uniform"),
            size: std::mem::size_of::<PresentRaw>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            pipelines,
            copy_pipelines,
            blend_pipelines,
            layout,
            uniform,
            size,
            overlay: overlay_texture(device, UVec2::splat(OVERLAY_STEP)),
            overlay_at: None,
            overlay_uploads: 0,
            overlay_bytes: 0,
            frame_b: Self::frame_b(device, size),
            frame_bytes: None,
        }
    }

    fn frame_b(device: &wgpu::Device, size: UVec2) -> wgpu::Texture {
        texture(
            device,
            "frame b",
            size,
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC,
        )
    }

    pub fn resize(&mut self, device: &wgpu::Device, size: UVec2) {
        if size != self.size {
            self.frame_b = Self::frame_b(device, size);
            self.frame_bytes = None;
            self.overlay_at = None;
            self.size = size;
        }
    }

    /// A plain (`Rgba8Unorm`) copy of the sRGB `frame`'s bytes, recorded into `encoder`, for
    /// adapters that cannot view the frame itself as plain bytes (GL): a texture copy is a
    /// memory copy where a shader would decode every pixel.
    pub fn copy_frame_bytes(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        frame: &wgpu::Texture,
    ) -> wgpu::TextureView {
        let size = UVec2::new(frame.width(), frame.height());
        let fits = self
            .frame_bytes
            .as_ref()
            .is_some_and(|t| t.width() == size.x && t.height() == size.y);
        if !fits {
            self.frame_bytes = Some(texture(
                device,
                "frame bytes",
                size,
                wgpu::TextureFormat::Rgba8Unorm,
                wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            ));
        }
        let bytes = self.frame_bytes.as_ref().expect("made above");
        encoder.copy_texture_to_texture(frame.as_image_copy(), bytes.as_image_copy(), frame.size());
        bytes.create_view(&Default::default())
    }

    /// Uploads the box of `canvas` that holds its drawing (call it when the canvas was drawn
    /// again, not every frame).
    pub fn upload_overlay(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, canvas: &Canvas) {
        self.overlay_at = canvas.drawn();
        let Some(rect) = self.overlay_at else {
            return;
        };
        let size = rect.size();
        let have = UVec2::new(self.overlay.width(), self.overlay.height());
        if size.x > have.x || size.y > have.y {
            let step = |v: u32| v.div_ceil(OVERLAY_STEP) * OVERLAY_STEP;
            let grown = UVec2::new(step(size.x).max(have.x), step(size.y).max(have.y));
            self.overlay = overlay_texture(device, grown);
        }
        // The box's rows straight out of the canvas: the copy's rows are the canvas's rows.
        let start = (rect.min.y * canvas.width + rect.min.x) as usize;
        queue.write_texture(
            self.overlay.as_image_copy(),
            bytemuck::cast_slice(&canvas.pixels[start..]),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * canvas.width),
                rows_per_image: Some(size.y),
            },
            wgpu::Extent3d {
                width: size.x,
                height: size.y,
                depth_or_array_layers: 1,
            },
        );
        self.overlay_uploads += 1;
        self.overlay_bytes += 4 * size.x as u64 * size.y as u64;
    }

    /// Records the overlay's box alone, blended over the frame the renderer drew straight into
    /// `target` (a view of the window's texture, of the sRGB `format`); nothing without an
    /// overlay.
    pub fn draw_overlay_over(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) {
        let Some(overlay) = self.overlay_at else {
            return;
        };
        let Some((_, pipeline)) = self.blend_pipelines.iter().find(|(f, _)| *f == format) else {
            tracing::error!("the present pass has no overlay pipeline for {format:?}");
            return;
        };
        self.write_uniform(queue, Compare::Off, format, overlay);
        // The layout's frame textures are not read by fs_overlay: any bound will do.
        let frame = self.frame_b.create_view(&Default::default());
        let bind_group = self.bind_group(device, &frame);
        let mut pass = begin_pass(encoder, target, wgpu::LoadOp::Load);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..6, 1..2);
    }

    fn write_uniform(
        &self,
        queue: &wgpu::Queue,
        compare: Compare,
        format: wgpu::TextureFormat,
        overlay: Rect,
    ) {
        let raw = PresentRaw {
            mode: compare.code(),
            split_x: self.size.x / 2,
            encode_srgb: (!format.is_srgb()) as u32,
            heat_gain: 8.0,
            overlay_min: overlay.min.to_array(),
            overlay_max: overlay.max.to_array(),
            target_size: self.size.max(UVec2::ONE).to_array(),
            pad: [0; 2],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&raw));
    }

    /// The pass's bind group with `frame_a` as the frame.
    fn bind_group(&self, device: &wgpu::Device, frame_a: &wgpu::TextureView) -> wgpu::BindGroup {
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let (b, o) = (view(&self.frame_b), view(&self.overlay));
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("present"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(frame_a),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&b),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&o),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: self.uniform.as_entire_binding(),
                },
            ],
        })
    }

    /// Records the pass that writes `target` (the surface texture, or a screenshot), a view of
    /// a texture of `format` (one of those the presenter was made for). With `bytes` and no
    /// comparison, the frame is copied byte for byte through plain views instead, and only the
    /// overlay's box is drawn by the full pass.
    #[expect(
        clippy::too_many_arguments,
        reason = "the pass's inputs, each needed once"
    )]
    pub fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        frame_a: &wgpu::Texture,
        compare: Compare,
        bytes: Option<ByteCopy<'_>>,
    ) {
        let Some((_, pipeline)) = self.pipelines.iter().find(|(f, _)| *f == format) else {
            tracing::error!("the present pass has no pipeline for {format:?}");
            return;
        };
        let overlay = self.overlay_at.unwrap_or(Rect {
            min: UVec2::ZERO,
            max: UVec2::ZERO,
        });
        self.write_uniform(queue, compare, format, overlay);
        let frame = self.bind_group(device, &frame_a.create_view(&Default::default()));
        let copy = bytes.filter(|_| compare == Compare::Off).and_then(|bytes| {
            let (_, pipeline) = self
                .copy_pipelines
                .iter()
                .find(|(f, _)| *f == bytes.format)?;
            Some((bytes, pipeline))
        });
        let mut load = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        if let Some((bytes, copy_pipeline)) = copy {
            let mut pass = begin_pass(encoder, bytes.target, load);
            pass.set_pipeline(copy_pipeline);
            pass.set_bind_group(0, &self.bind_group(device, bytes.frame), &[]);
            pass.draw(0..3, 0..1);
            load = wgpu::LoadOp::Load;
        }
        let mut pass = begin_pass(encoder, target, load);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &frame, &[]);
        // The frame over the whole target (unless copied), then the overlay's box again with
        // the overlay.
        if copy.is_none() {
            pass.draw(0..3, 0..1);
        }
        if self.overlay_at.is_some() {
            pass.draw(0..6, 1..2);
        }
    }
}

/// The plain (unorm) views for [`Presenter::draw`]'s byte copy: of the frame, and of the
/// target with its format.
#[derive(Clone, Copy)]
pub struct ByteCopy<'a> {
    pub frame: &'a wgpu::TextureView,
    pub target: &'a wgpu::TextureView,
    pub format: wgpu::TextureFormat,
}

fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("present"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

#[cfg(test)]
mod tests {
    /// The uniform's layout as present.wgsl declares it (naga's offsets against Rust's).
    #[test]
    fn the_uniform_matches_the_shader() {
        let module = naga::front::wgsl::parse_str(&super::present_source()).expect("parses");
        naga::valid::Validator::new(Default::default(), naga::valid::Capabilities::all())
            .validate(&module)
            .expect("validates");
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Present"))
            .expect("the Present struct");
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("Present is a struct");
        };
        assert_eq!(*span as usize, std::mem::size_of::<super::PresentRaw>());
        let offsets: Vec<u32> = members.iter().map(|m| m.offset).collect();
        assert_eq!(offsets, [0, 4, 8, 12, 16, 24, 32, 40]);
        assert_eq!(std::mem::offset_of!(super::PresentRaw, overlay_min), 16);
        assert_eq!(std::mem::offset_of!(super::PresentRaw, target_size), 32);
    }
}
