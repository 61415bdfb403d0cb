//! WGSL sources, composed from files beside the Rust that drives them, with the constants
//! Rust owns injected at the top (so the shaders cannot disagree with the CPU on them).

use crate::lighting;
use crate::render::targets::OutputFormat;
use crate::systems::MAX_LIGHTS;

const TYPES: &str = include_str!("types.wgsl");
const LIGHTING: &str = include_str!("../lighting/lighting.wgsl");
const OPAQUE: &str = include_str!("passes/opaque.wgsl");

/// The constants every shader sees.
pub fn constants() -> String {
    format!(
        "const MAX_LIGHTS: u32 = {MAX_LIGHTS}u;\n\
         const LIGHT_KIND_POINT: u32 = {}u;\n\
         const LIGHT_KIND_DIRECTIONAL: u32 = {}u;\n\
         const LIGHT_KIND_SPOT: u32 = {}u;\n\
         const MIN_ATTENUATION_DENOMINATOR: f32 = {:e};\n\
         const NORMALIZE_MIN_LENGTH_SQUARED: f32 = {:e};\n",
        lighting::LIGHT_KIND_POINT,
        lighting::LIGHT_KIND_DIRECTIONAL,
        lighting::LIGHT_KIND_SPOT,
        lighting::MIN_ATTENUATION_DENOMINATOR,
        lighting::NORMALIZE_MIN_LENGTH_SQUARED,
    )
}

/// The constants, shared types and bindings, and the lighting function: what every shader
/// that lights something starts with (the lighting probe test adds its own entry point).
pub fn lighting_library() -> String {
    [constants().as_str(), TYPES, LIGHTING].join("\n")
}

/// How a fragment's colour is written: as float colour to an sRGB target, or as the bits of
/// the f32 colour to an Rgba32Uint target (renderable everywhere, unlike Rgba32Float on GL).
fn output_variant(format: OutputFormat) -> &'static str {
    match format {
        OutputFormat::Srgb8 => {
            "alias FragmentOutput = vec4<f32>;\n\
             fn encode_output(c: vec4<f32>) -> FragmentOutput { return c; }\n"
        }
        OutputFormat::Linear32 => {
            "alias FragmentOutput = vec4<u32>;\n\
             fn encode_output(c: vec4<f32>) -> FragmentOutput { return bitcast<vec4<u32>>(c); }\n"
        }
    }
}

/// The opaque pass: every shading path's entry points in one module, for one output format.
pub fn opaque_source(format: OutputFormat) -> String {
    [lighting_library().as_str(), output_variant(format), OPAQUE].join("\n")
}

/// Every composed shader variant, by name, for validation.
pub fn all_sources() -> Vec<(String, String)> {
    [OutputFormat::Srgb8, OutputFormat::Linear32]
        .into_iter()
        .map(|f| (format!("opaque ({f:?})"), opaque_source(f)))
        .collect()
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
            for entry in [
                "vs_phong",
                "fs_phong",
                "vs_gouraud",
                "fs_gouraud",
                "vs_flat",
                "fs_flat",
            ] {
                assert!(
                    module.entry_points.iter().any(|ep| ep.name == entry),
                    "{name} lacks {entry}"
                );
            }
        }
    }
}
