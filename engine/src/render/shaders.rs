//! WGSL sources, composed from files beside the Rust that drives them, with the constants
//! Rust owns injected at the top (so the shaders cannot disagree with the CPU on them).

use crate::lighting;
use crate::limits::{MAX_LIGHTS, MAX_LIGHTS_PER_OBJECT};
use crate::render::formats::OutputFormat;

const TYPES: &str = include_str!("types.wgsl");
const LIGHTING: &str = include_str!("../lighting/lighting.wgsl");
const SHADOW_LOOKUP: &str = include_str!("shadow_lookup.wgsl");
const OPAQUE: &str = include_str!("passes/opaque.wgsl");
const SHADOWED: &str = include_str!("passes/shadowed.wgsl");
/// The shadow pass's own module: depth only, no lighting.
pub const SHADOW_PASS: &str = include_str!("passes/shadow.wgsl");
/// The hand resolve of the multisampled integer target.
pub const RESOLVE: &str = include_str!("passes/resolve.wgsl");

/// Which kinds of light a shader variant handles. Point and directional lights are always
/// compiled in; spot and Warn code is left out of variants for scenes without them, and
/// shadow lookups out of variants for frames without shadows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LightKinds {
    pub spot: bool,
    pub warn: bool,
    pub shadows: bool,
    /// Phong fragments evaluate their light cluster's lights (render/clusters.rs).
    pub clusters: bool,
}

impl LightKinds {
    pub const ALL: Self = Self {
        spot: true,
        warn: true,
        shadows: true,
        clusters: true,
    };

    /// The kinds present among `lights`, and whether any of them casts shadows.
    pub fn of(lights: &[lighting::f64::Light], shadows: bool) -> Self {
        let mut kinds = Self {
            shadows,
            ..Self::default()
        };
        for light in lights {
            match light.kind {
                lighting::LightKind::Point | lighting::LightKind::Directional => {}
                lighting::LightKind::Spot => kinds.spot = true,
                lighting::LightKind::Warn => kinds.warn = true,
            }
        }
        kinds
    }
}

/// The constants every shader sees, for one light-kind variant.
pub fn constants(kinds: LightKinds) -> String {
    use crate::limits::MAX_PROBES;
    use crate::render::gpu_types::{
        ALL_LIGHTS, LIGHT_INDEX_VECTORS, MATERIAL_ALPHA_MASK, MATERIAL_BLINN, MATERIAL_MIRROR,
        MATERIAL_NO_SHADOWS, MATERIAL_PROBE, MATERIAL_TWO_SIDED, MAX_SHADOW_VIEWS, NO_LIGHT,
        NO_SHADOW_LAYER, NO_SHADOW_SLOTS, PROBE_FACES, PROBE_INDEX_SHIFT,
    };
    let vec3 = |v: [f32; 3]| format!("vec3<f32>({:?}, {:?}, {:?})", v[0], v[1], v[2]);
    let faces = PROBE_FACES
        .map(|[f, r, u]| format!("mat3x3<f32>({}, {}, {})", vec3(f), vec3(r), vec3(u)))
        .join(", ");
    use crate::scene::{CASCADE_BLEND, ShadowFilter, VISIBILITY_LIGHTS};
    use crate::systems::clusters::LIGHT_MASK_VECTORS;
    format!(
        "const MAX_LIGHTS: u32 = {MAX_LIGHTS}u;\n\
         const MAX_LIGHTS_PER_OBJECT: u32 = {MAX_LIGHTS_PER_OBJECT}u;\n\
         const LIGHT_INDEX_VECTORS: u32 = {LIGHT_INDEX_VECTORS}u;\n\
         const LIGHT_MASK_VECTORS: u32 = {LIGHT_MASK_VECTORS}u;\n\
         const LIGHT_INDEX_WORDS: u32 = {}u;\n\
         const LIGHT_MASK_WORDS: u32 = {}u;\n\
         const ALL_LIGHTS: u32 = {ALL_LIGHTS}u;\n\
         const MATERIAL_BLINN: u32 = {MATERIAL_BLINN}u;\n\
         const MATERIAL_TWO_SIDED: u32 = {MATERIAL_TWO_SIDED}u;\n\
         const MATERIAL_ALPHA_MASK: u32 = {MATERIAL_ALPHA_MASK}u;\n\
         const MATERIAL_NO_SHADOWS: u32 = {MATERIAL_NO_SHADOWS}u;\n\
         const MATERIAL_MIRROR: u32 = {MATERIAL_MIRROR}u;\n\
         const MATERIAL_PROBE: u32 = {MATERIAL_PROBE}u;\n\
         const PROBE_INDEX_SHIFT: u32 = {PROBE_INDEX_SHIFT}u;\n\
         const MAX_PROBES: u32 = {MAX_PROBES}u;\n\
         const PROBE_FACES = array<mat3x3<f32>, 6>({faces});\n\
         const MAX_SHADOW_VIEWS: u32 = {MAX_SHADOW_VIEWS}u;\n\
         const NO_SHADOW_LAYER: u32 = {NO_SHADOW_LAYER}u;\n\
         const NO_LIGHT: u32 = {NO_LIGHT}u;\n\
         const NO_SHADOW_SLOTS: u32 = {NO_SHADOW_SLOTS}u;\n\
         const SHADOW_FILTER_HARDWARE: u32 = {}u;\n\
         const SHADOW_FILTER_PCF5: u32 = {}u;\n\
         const SHADOW_PCF3_RADIUS: i32 = {};\n\
         const SHADOW_PCF5_RADIUS: i32 = {};\n\
         const CASCADE_BLEND: f32 = {:?};\n\
         const VISIBILITY_LIGHTS: u32 = {VISIBILITY_LIGHTS}u;\n\
         {}\
         const HAS_SPOT: bool = {};\n\
         const HAS_WARN: bool = {};\n\
         const HAS_SHADOWS: bool = {};\n\
         const HAS_CLUSTERS: bool = {};\n\
         const MIN_ATTENUATION_DENOMINATOR: f32 = {:e};\n\
         const NORMALIZE_MIN_LENGTH_SQUARED: f32 = {:e};\n",
        4 * LIGHT_INDEX_VECTORS,
        4 * LIGHT_MASK_VECTORS,
        ShadowFilter::Hardware.code(),
        ShadowFilter::Pcf5.code(),
        ShadowFilter::Pcf3.tap_radius(),
        ShadowFilter::Pcf5.tap_radius(),
        CASCADE_BLEND as f32,
        lighting::LightKind::ALL
            .map(|kind| format!("const {}: u32 = {}u;\n", kind.wgsl_name(), kind.code()))
            .concat(),
        kinds.spot,
        kinds.warn,
        kinds.shadows,
        kinds.clusters,
        lighting::MIN_ATTENUATION_DENOMINATOR,
        lighting::NORMALIZE_MIN_LENGTH_SQUARED,
    )
}

/// The constants, shared types and bindings, and the lighting function: what every shader
/// that lights something starts with (the lighting probe test adds its own entry point).
pub fn lighting_library_for(kinds: LightKinds) -> String {
    [constants(kinds).as_str(), TYPES, LIGHTING, SHADOW_LOOKUP].join("\n")
}

/// [`lighting_library_for`] with every kind of light compiled in.
pub fn lighting_library() -> String {
    lighting_library_for(LightKinds::ALL)
}

/// What a draw's material and faces leave out of the shading pipeline's shaders. Each is
/// a constant the compiler folds, so a pipeline for the common case (opaque, untextured,
/// one-sided) neither samples, nor passes texture coordinates or back-face colours between
/// the stages, nor may discard: it does less work for the same picture, to the bit
/// (docs/PERFORMANCE.md, "Gouraud's vertex cost").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MaterialVariant {
    /// Alpha-tested (MASK) materials: the fragment stage may discard.
    pub cutout: bool,
    /// Under MSAA, a cut-out's alpha becomes coverage (only with `cutout`).
    pub alpha_to_coverage: bool,
    /// The material has a texture (untextured ones would sample a white texel).
    pub textured: bool,
    /// Back faces are drawn (two-sided materials, a transparent object's back-face pass):
    /// they need their own lighting.
    pub back_faces: bool,
    /// The draw holds the frame's planar mirror: its fragments add the reflection pass's
    /// picture. Left out of every other draw, as `probed`.
    pub planar_mirror: bool,
    /// The draw holds an object with an environment probe: its fragments read the probe and,
    /// in every path, the position and normal the vertex stage hands on (other variants'
    /// fragments do not read them, so the driver drops them). Left out of every other draw:
    /// llvmpipe runs a branch's code for every fragment of a draw that has it, taken or not.
    pub probed: bool,
}

impl MaterialVariant {
    /// Every feature in: what any material can be drawn with.
    pub const ALL: Self = Self {
        cutout: true,
        alpha_to_coverage: false,
        textured: true,
        back_faces: true,
        planar_mirror: true,
        probed: true,
    };
}

/// How a fragment's colour is written: as float colour to an sRGB target, or as the bits of
/// the f32 colour to an Rgba32Uint target (renderable everywhere, unlike Rgba32Float on GL).
/// With `alpha_to_coverage` (opaque pipelines under MSAA), alpha is the share of the pixel's
/// samples to cover: 1 for opaque materials, the cut-out's coverage for MASK ones.
fn output_variant(format: OutputFormat, variant: MaterialVariant) -> String {
    let encode = match format {
        OutputFormat::Srgb8 => {
            "alias FragmentOutput = vec4<f32>;\n\
             fn encode_output(c: vec4<f32>) -> FragmentOutput { return c; }\n"
        }
        OutputFormat::Linear32 => {
            "alias FragmentOutput = vec4<u32>;\n\
             fn encode_output(c: vec4<f32>) -> FragmentOutput { return bitcast<vec4<u32>>(c); }\n"
        }
    };
    format!(
        "const ALPHA_CUTOUT: bool = {};\n\
         const ALPHA_TO_COVERAGE: bool = {};\n\
         const TEXTURED: bool = {};\n\
         const BACK_FACES: bool = {};\n\
         const PLANAR_MIRROR: bool = {};\n\
         const PROBED: bool = {};\n{encode}",
        variant.cutout,
        variant.alpha_to_coverage,
        variant.textured,
        variant.back_faces,
        variant.planar_mirror,
        variant.probed
    )
}

/// The shading passes: every shading path's entry points in one module, for one output
/// format, one light-kind variant and one material variant.
pub fn opaque_source(format: OutputFormat, kinds: LightKinds, variant: MaterialVariant) -> String {
    let shadowed = if kinds.shadows { SHADOWED } else { "" };
    [
        lighting_library_for(kinds).as_str(),
        &output_variant(format, variant),
        OPAQUE,
        shadowed,
    ]
    .join("\n")
}

/// Every composed shader variant, by name, for validation.
pub fn all_sources() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for format in [OutputFormat::Srgb8, OutputFormat::Linear32] {
        for spot in [false, true] {
            for warn in [false, true] {
                for shadows in [false, true] {
                    for clusters in [false, true] {
                        let kinds = LightKinds {
                            spot,
                            warn,
                            shadows,
                            clusters,
                        };
                        for bits in 0..16u32 {
                            let variant = MaterialVariant {
                                cutout: bits & 1 != 0,
                                alpha_to_coverage: bits & 3 == 3,
                                textured: bits & 4 != 0,
                                back_faces: bits & 8 != 0,
                                // With and without each of the others, without doubling
                                // the variants validated.
                                planar_mirror: (bits & 4 != 0) != warn,
                                probed: (bits & 4 != 0) != spot,
                            };
                            // Alpha-to-coverage comes only with a cut-out.
                            if bits & 3 == 2 {
                                continue;
                            }
                            out.push((
                                format!("opaque ({format:?}, {kinds:?}, {variant:?})"),
                                opaque_source(format, kinds, variant),
                            ));
                        }
                    }
                }
            }
        }
    }
    out.push(("shadow pass".into(), SHADOW_PASS.into()));
    out.push(("hand resolve".into(), RESOLVE.into()));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shader_variant_passes_naga_validation() {
        for (name, source) in all_sources() {
            let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| {
                panic!("{name}.wgsl does not parse:\n{}", e.emit_to_string(&source))
            });
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| {
                panic!(
                    "{name}.wgsl does not validate:\n{}",
                    e.emit_to_string(&source)
                )
            });
            if name == "shadow pass" {
                assert!(module.entry_points.iter().any(|ep| ep.name == "vs_shadow"));
                continue;
            }
            if name == "hand resolve" {
                assert!(module.entry_points.iter().any(|ep| ep.name == "fs_resolve"));
                continue;
            }
            let shadowed = [
                "vs_gouraud_shadowed",
                "fs_gouraud_shadowed",
                "vs_flat_shadowed",
            ];
            for entry in shadowed
                .into_iter()
                .chain(["fs_flat_shadowed", "fs_visibility"])
            {
                assert_eq!(
                    module.entry_points.iter().any(|ep| ep.name == entry),
                    name.contains("shadows: true"),
                    "{name}: {entry}"
                );
            }
            for entry in [
                "vs_phong",
                "fs_phong",
                "vs_gouraud",
                "fs_gouraud",
                "vs_flat",
                "fs_flat",
                "vs_unlit",
                "fs_unlit",
            ] {
                assert!(
                    module.entry_points.iter().any(|ep| ep.name == entry),
                    "{name} lacks {entry}"
                );
            }
        }
    }
}
