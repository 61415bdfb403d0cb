//! Every limit on what a scene, a file or a render may ask for, each with its reason, and the
//! checks that apply them. The loaders (`assets`), the stages (`systems`), the renderer
//! (`render`) and the reference (`reference`) read them from here; docs/LIMITS.md lists them
//! for users. Every refusal names the value asked for and the limit.
//!
//! The memory limits keep the largest accepted scene within about 2 GiB on llvmpipe (the CI
//! machine), and every GPU buffer within wgpu's default `max_buffer_size` (256 MiB), which
//! every adapter offers: the flat path's unshared vertex buffer is the largest, 132 bytes per
//! triangle. Rejected: catching allocation failures and wgpu errors after the fact. An
//! allocation of 4 GB succeeds on Linux and then the machine swaps or the OOM killer strikes,
//! and wgpu panics on a buffer beyond its limit rather than returning an error.
//!
//! Not here: the tuning of an algorithm that no input can exceed (grid cells, BVH leaves, the
//! reference's band sizes); those stay beside their code.
//!
//! This module is the ground floor: it imports nothing of the crate.

// Files.

/// Bytes a scene (RON) or demo file may hold.
pub const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;
/// Bytes a `.gltf` (JSON) or `.glb` file may hold.
pub const MAX_GLTF_FILE_BYTES: u64 = 512 << 20;
/// Bytes of a glTF file's JSON (a `.gltf` file, or a `.glb` file's JSON chunk): parsed into
/// a document several times its size.
pub const MAX_GLTF_JSON_BYTES: u64 = 64 << 20;
/// Bytes all buffers of one glTF file may declare together.
pub const MAX_GLTF_BUFFER_BYTES: u64 = 512 << 20;
/// Bytes an image file (PNG or JPEG) may hold.
pub const MAX_IMAGE_FILE_BYTES: u64 = 64 << 20;

// Meshes.

/// Vertices in one mesh (a primitive, a glTF mesh merged, or a built-in primitive).
pub const MAX_VERTICES_PER_MESH: u64 = 1 << 21;
/// Triangles in one mesh (the flat path's buffer: 132 bytes each, 138 MB at the limit).
pub const MAX_TRIANGLES_PER_MESH: u64 = 1 << 20;
/// Vertices in all the meshes a scene loads (meshes shared by several entities count once).
pub const MAX_VERTICES_PER_SCENE: u64 = 1 << 22;
/// Triangles in all the meshes a scene loads.
pub const MAX_TRIANGLES_PER_SCENE: u64 = 1 << 22;
/// The most segments a built-in primitive may have along one direction (sphere sectors and
/// stacks, plane subdivisions); the vertex and triangle limits per mesh apply as well.
pub const MAX_SEGMENTS: u32 = 4096;

// Textures.

/// The longest side of a texture (what every wgpu adapter can hold).
pub const MAX_TEXTURE_SIDE: u32 = 16_384;
/// Texels of one texture decoded from a file (4096×4096, or 16384×1024): 64 MiB as RGBA8,
/// 85 MiB with its mip chain.
pub const MAX_TEXTURE_PIXELS: u64 = 1 << 24;
/// Estimated bytes of all the textures of a scene: RGBA8 with the mip chain (× 4/3).
pub const MAX_TEXTURE_BYTES_PER_SCENE: u64 = 512 << 20;

// Entities and transforms.

/// Entities one scene may spawn, its glTF models' nodes and primitives included.
pub const MAX_ENTITIES: u64 = 1_000_000;
/// Levels of parents in one file's hierarchy (a root is level 1). The transform propagation
/// follows at most 10 000 levels; a scene file's hierarchy with a glTF model under it stays
/// below that.
pub const MAX_HIERARCHY_DEPTH: u64 = 1_000;
/// The smallest magnitude of a scale factor. A zero or nearly zero scale makes the normal
/// matrix (the inverse) overflow f32, and an entity scaled by (1e-30, 1, 1e30) drew nothing on
/// the GPU while the reference showed it.
pub const MIN_SCALE: f64 = 1e-9;
/// The largest magnitude of a scale factor (the other side of [`MIN_SCALE`]'s reason).
pub const MAX_SCALE: f64 = 1e9;

/// The one check of a scale factor (scene files, demo keys, glTF nodes): its magnitude from
/// [`MIN_SCALE`] to [`MAX_SCALE`]. A glTF node may also be scaled by exactly 0, which hides
/// it.
pub fn is_scale_factor(v: f64) -> bool {
    (MIN_SCALE..=MAX_SCALE).contains(&v.abs())
}

// Cameras.

/// The narrowest vertical field of view, in degrees: narrower, the projection's scale
/// (1/tan) passes 10⁴ and f32 clip coordinates lose the picture.
pub const MIN_FOV_DEGREES: f64 = 0.01;

// Lights.

/// The most lights a frame evaluates (past it the first ones are used, with a warning); the
/// shaders, the GPU's light buffer and the per-object light masks are built with the same
/// number.
pub const MAX_LIGHTS: usize = 256;
/// The most lights one object evaluates; beyond it the strongest at the object are kept
/// (and a warning is logged once per object). Directional lights count too. It is the length
/// of the light list each object carries to the GPU.
pub const MAX_LIGHTS_PER_OBJECT: usize = 32;
/// The widest cone a spot or Warn light may have, as a half-angle in degrees: a hemisphere.
/// Wider, `−L·D ≥ cos θc` would also light what lies behind the light.
pub const MAX_CONE_DEGREES: f32 = 90.0;

/// The one check of a cone half-angle, in the radians (f32) a light holds: in
/// (0, [`MAX_CONE_DEGREES`]]. The scene file checks its degrees by converting them first.
pub fn is_cone_half_angle(radians: f32) -> bool {
    radians > 0.0 && radians <= MAX_CONE_DEGREES.to_radians()
}

// Shadows.

/// The most shadow maps a frame has (four cascades, or a cone's one, or six cube faces per
/// light); lights past it cast no shadow, with a warning.
pub const MAX_SHADOW_VIEWS: usize = 64;
/// The most memory the shadow atlas may take: 32 maps of 2048² (eight lights with three
/// cascades and a spot), or eight of 4096². Every layer is as large as the largest map, so a
/// light whose maps would take the atlas past it casts no shadow, with a warning (ten point
/// lights with 8192² cubes would be 15 GiB).
pub const MAX_SHADOW_ATLAS_BYTES: u64 = 512 << 20;
/// The most cascades a directional light's shadow has.
pub const MAX_CASCADES: u32 = 4;
/// The smallest shadow map side, in texels.
pub const MIN_SHADOW_MAP_SIZE: u32 = 16;
/// The largest shadow map side, in texels (the adapter may allow less): one 8192² map of f32
/// depth is 256 MiB, half of [`MAX_SHADOW_ATLAS_BYTES`].
pub const MAX_SHADOW_MAP_SIZE: u32 = 8192;

// Demos.

/// Frames a demo may have (at 240 fps, seven minutes).
pub const MAX_DEMO_FRAMES: u64 = 100_000;
/// The most frames per second a demo may have.
pub const MAX_FPS: u32 = 240;

// Renders.

/// Bytes a headless render may need for its frame (GPU targets, readback and the PNG) and,
/// with `--reference` or `--compare`, the f64 reference's buffers. 2 GiB: what a normal render
/// on llvmpipe fits in, with room for the scene.
pub const MAX_FRAME_BYTES: u64 = 2 << 30;
/// Estimated bytes per pixel of a GPU frame: colour and depth targets, the readback buffer,
/// the RGBA8 image and the PNG encoder's rows (docs/LIMITS.md has the peaks measured).
pub const GPU_BYTES_PER_PIXEL: u64 = 16;
/// Estimated bytes per pixel of the f64 reference: colour and unclamped colour (24 each),
/// the four lights' shadow visibility (32), depth (8), the object id (4), the sRGB image (4)
/// and which visibilities count (1), rounded up. Its per-sample buffers are rendered in
/// bands of bounded size (`reference::raster`), whatever the image's size.
pub const REFERENCE_BYTES_PER_PIXEL: u64 = 104;
/// The most samples per pixel side of the supersampled reference: 8 × 8 = 64 samples.
pub const MAX_SUPERSAMPLING_GRID: u32 = 8;

/// Checks a render size against [`MAX_FRAME_BYTES`]: the GPU frame, plus `references` f64
/// reference images rendered beside it (`--compare` holds two: one sample a pixel and the
/// supersampled one). The message names the size, the estimate and the limit.
pub fn check_frame_size(width: u32, height: u32, references: u64, gpu: bool) -> Result<(), String> {
    let pixels = width as u64 * height as u64;
    let per_pixel =
        if gpu { GPU_BYTES_PER_PIXEL } else { 0 } + references * REFERENCE_BYTES_PER_PIXEL;
    let bytes = pixels.saturating_mul(per_pixel);
    if bytes > MAX_FRAME_BYTES {
        let what = match (gpu, references) {
            (true, 0) | (false, 0) => "the GPU frame".to_string(),
            (true, 1) => "the GPU frame and the f64 reference".to_string(),
            (false, 1) => "the f64 reference".to_string(),
            (true, n) => format!("the GPU frame and {n} f64 references"),
            (false, n) => format!("{n} f64 references"),
        };
        return Err(format!(
            "render size {width}x{height} is not allowed: {what} would need about {} MiB \
             ({per_pixel} bytes a pixel); the limit is {} MiB",
            bytes >> 20,
            MAX_FRAME_BYTES >> 20
        ));
    }
    Ok(())
}

/// The sides of a texture: each 1 to [`MAX_TEXTURE_SIDE`].
pub fn check_texture_sides(width: u32, height: u32) -> Result<(), String> {
    if width == 0 || height == 0 || width > MAX_TEXTURE_SIDE || height > MAX_TEXTURE_SIDE {
        return Err(format!(
            "the image is {width}x{height}; each side must be 1 to {MAX_TEXTURE_SIDE}"
        ));
    }
    Ok(())
}

/// The size limits of a texture decoded from a file: its sides, and at most
/// [`MAX_TEXTURE_PIXELS`] texels.
pub fn check_texture_size(width: u32, height: u32) -> Result<(), String> {
    check_texture_sides(width, height)?;
    let pixels = width as u64 * height as u64;
    if pixels > MAX_TEXTURE_PIXELS {
        return Err(format!(
            "the image is {width}x{height} ({pixels} texels, {} MiB as RGBA8 with mipmaps); \
             the limit is {MAX_TEXTURE_PIXELS} texels",
            texture_bytes(width, height) >> 20
        ));
    }
    Ok(())
}

/// The estimated bytes of a texture: RGBA8, and a third more for the mip chain.
pub fn texture_bytes(width: u32, height: u32) -> u64 {
    width as u64 * height as u64 * 4 * 4 / 3
}

/// Keyframes in all the animation channels of one glTF file: each key holds up to 3 × 4
/// numbers (a cubic rotation), so this is at most 48 MiB of keys, and sampling is a binary
/// search in each channel, so any count plays; the limit is what a file may make us read.
pub const MAX_KEYFRAMES_PER_FILE: u64 = 1 << 20;

/// Joints of one skin: posing a vertex reads at most eight of them, but every joint's matrix
/// is computed each frame the skeleton moves (a few hundred in the largest rigs in use).
pub const MAX_JOINTS_PER_SKIN: usize = 1024;

/// Morph targets of one mesh primitive, and their vertices together: each target is a copy of
/// the mesh's positions (and normals), so the product bounds memory (2²² × 24 bytes ≈ 100 MB).
pub const MAX_MORPH_TARGETS: usize = 256;
pub const MAX_MORPH_TARGET_VERTICES: u64 = 1 << 22;

/// What a load has spent so far against the per-scene limits (a scene and the models it
/// places).
#[derive(Clone, Copy, Debug, Default)]
pub struct Budget {
    pub entities: u64,
    pub vertices: u64,
    pub triangles: u64,
    pub texture_bytes: u64,
}

impl Budget {
    /// Adds a mesh of `vertices` and `triangles`; the error names what passed which limit.
    pub fn add_mesh(&mut self, vertices: u64, triangles: u64) -> Result<(), String> {
        if vertices > MAX_VERTICES_PER_MESH {
            return Err(format!(
                "the mesh has {vertices} vertices; the limit per mesh is {MAX_VERTICES_PER_MESH}"
            ));
        }
        if triangles > MAX_TRIANGLES_PER_MESH {
            return Err(format!(
                "the mesh has {triangles} triangles; the limit per mesh is {MAX_TRIANGLES_PER_MESH}"
            ));
        }
        let (v, t) = (self.vertices + vertices, self.triangles + triangles);
        if v > MAX_VERTICES_PER_SCENE {
            return Err(format!(
                "the scene's meshes would hold {v} vertices; the limit per scene is {MAX_VERTICES_PER_SCENE}"
            ));
        }
        if t > MAX_TRIANGLES_PER_SCENE {
            return Err(format!(
                "the scene's meshes would hold {t} triangles; the limit per scene is {MAX_TRIANGLES_PER_SCENE}"
            ));
        }
        (self.vertices, self.triangles) = (v, t);
        Ok(())
    }

    /// Adds `count` entities.
    pub fn add_entities(&mut self, count: u64) -> Result<(), String> {
        let total = self.entities.saturating_add(count);
        if total > MAX_ENTITIES {
            return Err(format!(
                "the scene would spawn {total} entities; the limit is {MAX_ENTITIES}"
            ));
        }
        self.entities = total;
        Ok(())
    }

    /// Checks a texture's size from its header, before it is decoded, and adds its cost.
    pub fn add_texture(&mut self, width: u32, height: u32) -> Result<(), String> {
        check_texture_size(width, height)?;
        let total = self.texture_bytes + texture_bytes(width, height);
        if total > MAX_TEXTURE_BYTES_PER_SCENE {
            return Err(format!(
                "the scene's textures would take {} MiB (RGBA8 with mipmaps); the limit is {} MiB",
                total >> 20,
                MAX_TEXTURE_BYTES_PER_SCENE >> 20
            ));
        }
        self.texture_bytes = total;
        Ok(())
    }
}

/// The most bounces a scene may ask the reference to follow along reflected and refracted
/// rays: two facing mirrors of kr 0.9 still show a tenth of the light after 16 (0.9¹⁶ ≈ 0.19),
/// where the images are a few pixels across in any picture of them.
pub const MAX_RAY_DEPTH: u32 = 16;

/// The most reflected and refracted rays the reference follows for one pixel's surface. Each
/// glass surface both reflects and refracts, so the rays could double at every level (2¹⁶ at
/// the deepest): past this many the remaining branches bring black, so a pixel's work is
/// bounded whatever the scene. 64 holds the whole tree of the default depth 5 (63 rays) and a
/// mirror chain of any allowed depth. Branches whose weight has fallen below
/// [`MIN_RAY_WEIGHT`] are not followed at all, so the budget is rarely what stops a ray.
pub const MAX_RAYS_PER_PIXEL: u32 = 64;

/// A branch weighing less than this (the product of the weights along it) is not followed:
/// 2⁻¹⁴ of the light is a fifth of an 8-bit sRGB level at its darkest and less elsewhere.
pub const MIN_RAY_WEIGHT: f64 = 1.0 / 16_384.0;

/// The most environment probes a frame draws (curved mirrors and glass that see the scene
/// through a cube map of it, `render/probes.rs`): the nearest this many such objects get
/// one, the rest show their local terms only. Each costs six passes over the scene when
/// what it sees changes, and its faces are bound in every frame's view group.
pub const MAX_PROBES: usize = 4;

/// The largest side of a probe's cube face a scene may ask for (`settings.optics.probe_size`):
/// six faces of 1024² RGBA8 are 24 MiB per probe, twice (the drawings alternate between two
/// textures), 192 MiB for [`MAX_PROBES`].
pub const MAX_PROBE_SIZE: u32 = 1024;

/// The most times a frame's probes may be drawn, each drawing reading the last
/// (`settings.optics.probe_bounces`): a mirror seen in a mirror seen in a probe, four deep,
/// weighs kr⁴ of what it shows, and each drawing costs six passes a probe.
pub const MAX_PROBE_BOUNCES: u32 = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_refuse_past_their_limits() {
        let mut b = Budget::default();
        assert!(b.add_mesh(MAX_VERTICES_PER_MESH + 1, 1).is_err());
        assert!(b.add_mesh(10, 10).is_ok());
        assert!(b.add_texture(16_384, 16_384).is_err());
        assert!(b.add_texture(4096, 4096).is_ok());
        assert!(b.add_entities(MAX_ENTITIES + 1).is_err());
    }

    #[test]
    fn the_cone_check_takes_a_hemisphere_and_no_more() {
        assert!(is_cone_half_angle(90f32.to_radians()));
        assert!(is_cone_half_angle(std::f32::consts::FRAC_PI_2));
        assert!(!is_cone_half_angle(90.001f32.to_radians()));
        assert!(!is_cone_half_angle(0.0));
        assert!(!is_cone_half_angle(f32::NAN));
    }
}
