//! Every struct the GPU reads, `#[repr(C)]` and padded on purpose to WGSL's layout rules.
//!
//! `types.wgsl` declares the same structs; a test parses it with naga and compares each
//! field's offset and each struct's size with these, so the two cannot drift apart.

use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3};

use crate::lighting;
use crate::limits::{MAX_LIGHTS, MAX_LIGHTS_PER_OBJECT};
use crate::scene::{Material, SpecularModel, VISIBILITY_LIGHTS};
use crate::systems::clusters::{LIGHT_MASK_VECTORS, light_mask, listed_lights};

/// Per-frame camera data (group 0, binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct ViewRaw {
    /// Clip space from camera-relative world space (world minus the camera's position).
    pub clip_from_camera_relative: [[f32; 4]; 4],
    /// Ia, the ambient intensity (w unused).
    pub ambient: [f32; 4],
    /// The camera's viewing direction; V = −forward under orthographic projection.
    pub forward: [f32; 3],
    /// 1 for orthographic projection, 0 for perspective.
    pub orthographic: u32,
    /// How many lights the frame has (the shaders read it from `ObjectRaw::flags.x`).
    pub light_count: u32,
    /// The shadow atlas's side in texels.
    pub shadow_atlas_size: f32,
    pub _pad: [u32; 2],
    /// The first four shadow-casting lights (indices into the lights; [`NO_LIGHT`] past the
    /// last): what the visibility output writes, one per channel.
    pub shadow_lights: [u32; VISIBILITY_LIGHTS],
    /// The light clusters' grid: tiles across, tiles down, depth slices, tile side in pixels
    /// (render/clusters.rs).
    pub cluster_dims: [u32; 4],
    /// The clusters' depth slicing: the first slice's end, 1 / ln(slice ratio).
    pub cluster_depth: [f32; 4],
    /// Where the viewer is, camera-relative (w unused): the origin for the camera itself,
    /// the camera reflected in the mirror's plane for a planar reflection's view.
    pub eye: [f32; 4],
}

/// An unused entry of [`ViewRaw::shadow_lights`] or of an object's shadow slots.
pub const NO_LIGHT: u32 = 0xffff;

/// One shadow map as the lookup reads it (an element of group 0, binding 2).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct ShadowViewRaw {
    /// Clip space of the light's view from camera-relative world space.
    pub clip_from_camera_relative: [[f32; 4]; 4],
    /// x: cascades: the view depth where this one ends; y: a texel's world size (perspective
    /// maps: at unit distance); z: the normal offset in texels; w: the share of an atlas
    /// layer's side the map uses.
    pub params: [f32; 4],
    /// x: the atlas layer ([`NO_SHADOW_LAYER`]: nothing casts into it, lookups are lit);
    /// y: the filter's code; z: 1 for an orthographic map; w: the map's size in texels.
    pub info: [u32; 4],
}

/// The layer of a shadow view that draws nothing.
pub const NO_SHADOW_LAYER: u32 = u32::MAX;
pub use crate::limits::MAX_SHADOW_VIEWS;

/// One light (an element of group 0, binding 1), camera-relative.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct LightRaw {
    pub position: [f32; 3],
    pub kind: u32,
    pub direction: [f32; 3],
    pub range: f32,
    pub intensity: [f32; 3],
    pub cos_cutoff: f32,
    pub attenuation: [f32; 3],
    pub exponent: f32,
    pub right: [f32; 3],
    /// Its first shadow view (an index into the shadow views).
    pub shadow_first: u32,
    pub flaps_min: [f32; 3],
    /// How many shadow views it has: 0 (no shadows), its cascades, 1 (a cone) or 6 (a cube).
    pub shadow_count: u32,
    pub flaps_max: [f32; 3],
    pub _pad2: f32,
}

impl LightRaw {
    /// The GPU copy of `light`, its position taken relative to `origin` in f64 first.
    pub fn from_light(light: &lighting::f64::Light, origin: DVec3) -> Self {
        Self {
            position: (light.position - origin).as_vec3().to_array(),
            kind: light.kind.code(),
            direction: light.direction.as_vec3().to_array(),
            range: light.range.min(f32::MAX as f64) as f32,
            intensity: light.intensity.as_vec3().to_array(),
            cos_cutoff: light.cos_cutoff as f32,
            attenuation: light.attenuation.as_vec3().to_array(),
            exponent: light.exponent as f32,
            right: light.right.as_vec3().to_array(),
            shadow_first: 0,
            // Flaps are relative to the light, so they need no camera offset.
            flaps_min: light
                .flaps_min
                .clamp(
                    DVec3::splat(-(f32::MAX as f64)),
                    DVec3::splat(f32::MAX as f64),
                )
                .as_vec3()
                .to_array(),
            shadow_count: 0,
            flaps_max: light
                .flaps_max
                .clamp(
                    DVec3::splat(-(f32::MAX as f64)),
                    DVec3::splat(f32::MAX as f64),
                )
                .as_vec3()
                .to_array(),
            _pad2: 0.0,
        }
    }
}

/// Per-object data: one element of the storage buffer at group 1, binding 0, in draw order
/// (an instanced draw reads a run of them by `instance_index`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct ObjectRaw {
    /// Camera-relative world from local.
    pub world_from_local: [[f32; 4]; 4],
    /// The normal matrix, as three padded columns (WGSL `mat3x3<f32>`).
    pub normal_from_local: [[f32; 4]; 3],
    pub ka: [f32; 4],
    /// kd in xyz, opacity in w.
    pub kd_opacity: [f32; 4],
    /// ks in xyz, shininess n in w.
    pub ks_shininess: [f32; 4],
    /// x: how many of `lights` to evaluate, or [`ALL_LIGHTS`]; y: `MATERIAL_*` bits; z: the
    /// alpha cutoff's f32 bits; w: the Gouraud and flat paths' two shadow slots, the light
    /// indices whose visibility is applied per fragment (low and high 16 bits, [`NO_LIGHT`]
    /// for none).
    pub flags: [u32; 4],
    /// The object's light indices, four to an element.
    pub lights: [[u32; 4]; LIGHT_INDEX_VECTORS],
    /// The same lights as bits (light i: bit i % 32 of word i / 32): a clustered fragment
    /// keeps its cluster's lights that are also its object's.
    pub light_mask: [[u32; 4]; LIGHT_MASK_VECTORS],
}

const _: () = assert!(MAX_LIGHTS.is_multiple_of(128));

/// `ObjectRaw::flags.x` bit meaning "evaluate every light of the frame" (light culling off),
/// the frame's light count in the bits below it. The count sits here, in the storage buffer,
/// and not in the view uniform, because lavapipe (Mesa 22.3) inlines a uniform that bounds a
/// loop into the shader and compiles the shader again with LLVM at every bind: the Gouraud
/// and flat vertex stages, which hold the lighting loop, were compiled anew every frame that
/// way (docs/PERFORMANCE.md, "The lavapipe slowdown in light_kinds"). Storage values are
/// never inlined.
pub const ALL_LIGHTS: u32 = 1 << 31;
/// Room for [`MAX_LIGHTS_PER_OBJECT`] indices, four per `vec4<u32>`.
pub const LIGHT_INDEX_VECTORS: usize = MAX_LIGHTS_PER_OBJECT / 4;
/// Material flag: Blinn–Phong highlight.
pub const MATERIAL_BLINN: u32 = 1;
/// Material flag: lit on both sides.
pub const MATERIAL_TWO_SIDED: u32 = 2;
/// Material flag: alpha-tested against the cutoff in `flags.z` (f32 bits).
pub const MATERIAL_ALPHA_MASK: u32 = 4;
/// Object flag: no shadow falls on it.
pub const MATERIAL_NO_SHADOWS: u32 = 8;
/// Object flag: the frame's planar mirror: kr (in `ka.w`) times the reflection pass's picture
/// at the mirrored pixel is added to its colour.
pub const MATERIAL_MIRROR: u32 = 16;
/// Object flag: a curved mirror or glass with an environment probe: its reflected and
/// refracted terms are read from probe number `(flags.y >> PROBE_INDEX_SHIFT) & 0xf`.
pub const MATERIAL_PROBE: u32 = 32;
/// Where an object's probe number sits in its material flags (see [`MATERIAL_PROBE`]).
pub const PROBE_INDEX_SHIFT: u32 = 8;
/// Both shadow slots empty.
pub const NO_SHADOW_SLOTS: u32 = NO_LIGHT | (NO_LIGHT << 16);

impl ObjectRaw {
    /// `lights`: the object's light indices, or `None` for all `frame_lights` of the frame.
    pub fn new(
        world_from_local: DMat4,
        normal_matrix: DMat3,
        origin: DVec3,
        material: &Material,
        lights: Option<&[u16]>,
        frame_lights: usize,
    ) -> Self {
        let relative = DMat4::from_translation(-origin) * world_from_local;
        let column = |v: DVec3| {
            let v = v.as_vec3();
            [v.x, v.y, v.z, 0.0]
        };
        Self {
            world_from_local: relative.as_mat4().to_cols_array_2d(),
            normal_from_local: [
                column(normal_matrix.x_axis),
                column(normal_matrix.y_axis),
                column(normal_matrix.z_axis),
            ],
            ka: material.ka.extend(0.0).to_array(),
            kd_opacity: material.kd.extend(material.opacity).to_array(),
            ks_shininess: material.ks.extend(material.shininess).to_array(),
            flags: [
                listed_lights(lights, frame_lights) | if lights.is_none() { ALL_LIGHTS } else { 0 },
                ((material.specular == SpecularModel::BlinnPhong) as u32 * MATERIAL_BLINN)
                    | (material.two_sided as u32 * MATERIAL_TWO_SIDED)
                    | (material.alpha_cutoff.is_some() as u32 * MATERIAL_ALPHA_MASK),
                material.alpha_cutoff.unwrap_or(0.0).to_bits(),
                NO_SHADOW_SLOTS,
            ],
            lights: {
                let mut packed = [[0u32; 4]; LIGHT_INDEX_VECTORS];
                for (k, &index) in lights
                    .unwrap_or(&[])
                    .iter()
                    .take(MAX_LIGHTS_PER_OBJECT)
                    .enumerate()
                {
                    packed[k / 4][k % 4] = index as u32;
                }
                packed
            },
            light_mask: light_mask(lights, frame_lights),
        }
    }
}

/// A vertex of the smooth (Phong and Gouraud) paths.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

/// A vertex of the flat path: triangles are unshared, each vertex carrying its face's
/// geometric normal and centroid, where the face is lit.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct FlatVertex {
    pub position: [f32; 3],
    pub face_normal: [f32; 3],
    pub centroid: [f32; 3],
    pub uv: [f32; 2],
}

/// One environment probe as the shading reads it: where it stands, the room it is corrected
/// against, and its object's optics (one object per probe).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ProbeRaw {
    /// xyz: the cube's centre, camera-relative; w: 1 when the room's box is given.
    pub centre: [f32; 4],
    /// The room's box, camera-relative (xyz); room_min.w: the tangent of the half-angle each
    /// face is drawn over (a little past 1: a texel of guard band around the face, so that
    /// the bilinear filter at a face's edge reads the scene, not a clamped border).
    pub room_min: [f32; 4],
    /// room_max.w: the object's radius when it is a sphere about the centre (0: a thin
    /// surface), for the refracted ray's way out of it.
    pub room_max: [f32; 4],
    /// kr, kt, the index of refraction, and 1 for Fresnel (Schlick) weights.
    pub optics: [f32; 4],
}

/// The six faces of a probe's cube, in its texture array's layer order (+X, −X, +Y, −Y, +Z,
/// −Z, the major axis of the direction looked along): each face's forward, right and up, a
/// right-handed camera (right = forward × up). The probe pass draws face k looking along
/// `forward` with `up` at the top of the picture, and the shading reads direction d on face
/// k at (d·right, d·up) / (d·forward): the same table on both sides, injected into WGSL.
pub const PROBE_FACES: [[[f32; 3]; 3]; 6] = [
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
    [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]],
    [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
];

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn each_probe_face_is_a_right_handed_camera_on_its_axis() {
        for (k, [forward, right, up]) in PROBE_FACES.iter().enumerate() {
            let (f, r, u) = (
                glam::Vec3::from(*forward),
                glam::Vec3::from(*right),
                glam::Vec3::from(*up),
            );
            assert_eq!(f.cross(u), r, "face {k}: right = forward × up");
            // Layer k looks along +axis k/2 for even k, −axis for odd.
            let axis = glam::Vec3::AXES[k / 2] * if k % 2 == 0 { 1.0 } else { -1.0 };
            assert_eq!(f, axis, "face {k}");
        }
    }

    /// (WGSL struct name, Rust size, [(field, Rust offset)]).
    type Layout = (&'static str, usize, Vec<(&'static str, usize)>);

    fn rust_layouts() -> Vec<Layout> {
        vec![
            (
                "View",
                size_of::<ViewRaw>(),
                vec![
                    (
                        "clip_from_camera_relative",
                        offset_of!(ViewRaw, clip_from_camera_relative),
                    ),
                    ("ambient", offset_of!(ViewRaw, ambient)),
                    ("forward", offset_of!(ViewRaw, forward)),
                    ("orthographic", offset_of!(ViewRaw, orthographic)),
                    ("light_count", offset_of!(ViewRaw, light_count)),
                    ("shadow_atlas_size", offset_of!(ViewRaw, shadow_atlas_size)),
                    ("shadow_lights", offset_of!(ViewRaw, shadow_lights)),
                    ("cluster_dims", offset_of!(ViewRaw, cluster_dims)),
                    ("cluster_depth", offset_of!(ViewRaw, cluster_depth)),
                ],
            ),
            (
                "Light",
                size_of::<LightRaw>(),
                vec![
                    ("position", offset_of!(LightRaw, position)),
                    ("kind", offset_of!(LightRaw, kind)),
                    ("direction", offset_of!(LightRaw, direction)),
                    ("range", offset_of!(LightRaw, range)),
                    ("intensity", offset_of!(LightRaw, intensity)),
                    ("cos_cutoff", offset_of!(LightRaw, cos_cutoff)),
                    ("attenuation", offset_of!(LightRaw, attenuation)),
                    ("exponent", offset_of!(LightRaw, exponent)),
                    ("right", offset_of!(LightRaw, right)),
                    ("shadow_first", offset_of!(LightRaw, shadow_first)),
                    ("flaps_min", offset_of!(LightRaw, flaps_min)),
                    ("shadow_count", offset_of!(LightRaw, shadow_count)),
                    ("flaps_max", offset_of!(LightRaw, flaps_max)),
                ],
            ),
            (
                "ShadowView",
                size_of::<ShadowViewRaw>(),
                vec![
                    (
                        "clip_from_camera_relative",
                        offset_of!(ShadowViewRaw, clip_from_camera_relative),
                    ),
                    ("params", offset_of!(ShadowViewRaw, params)),
                    ("info", offset_of!(ShadowViewRaw, info)),
                ],
            ),
            (
                "Object",
                size_of::<ObjectRaw>(),
                vec![
                    ("world_from_local", offset_of!(ObjectRaw, world_from_local)),
                    (
                        "normal_from_local",
                        offset_of!(ObjectRaw, normal_from_local),
                    ),
                    ("ka", offset_of!(ObjectRaw, ka)),
                    ("kd_opacity", offset_of!(ObjectRaw, kd_opacity)),
                    ("ks_shininess", offset_of!(ObjectRaw, ks_shininess)),
                    ("flags", offset_of!(ObjectRaw, flags)),
                    ("lights", offset_of!(ObjectRaw, lights)),
                    ("light_mask", offset_of!(ObjectRaw, light_mask)),
                ],
            ),
            (
                "Probe",
                size_of::<ProbeRaw>(),
                vec![
                    ("centre", offset_of!(ProbeRaw, centre)),
                    ("room_min", offset_of!(ProbeRaw, room_min)),
                    ("room_max", offset_of!(ProbeRaw, room_max)),
                    ("optics", offset_of!(ProbeRaw, optics)),
                ],
            ),
        ]
    }

    #[test]
    fn gpu_structs_match_the_wgsl_layout() {
        let source = crate::render::shaders::opaque_source(
            crate::render::OutputFormat::Srgb8,
            crate::render::shaders::LightKinds::ALL,
            crate::render::shaders::MaterialVariant::ALL,
        );
        let module = naga::front::wgsl::parse_str(&source).expect("WGSL parses");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout computes");
        for (name, size, fields) in rust_layouts() {
            let (handle, ty) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("struct {name} missing from the WGSL"));
            let naga::TypeInner::Struct { members, span } = &ty.inner else {
                panic!("{name} is not a struct in the WGSL");
            };
            assert_eq!(*span as usize, size, "size of {name}");
            assert_eq!(
                layouter[handle].size as usize, size,
                "layout size of {name}"
            );
            for (field, offset) in fields {
                let member = members
                    .iter()
                    .find(|m| m.name.as_deref() == Some(field))
                    .unwrap_or_else(|| panic!("{name}.{field} missing from the WGSL"));
                assert_eq!(member.offset as usize, offset, "offset of {name}.{field}");
            }
        }
    }
}
