//! Colour textures: sRGB-encoded RGBA8 texels, their mipmaps, and how they are sampled.
//!
//! Filtering happens in linear space, as GPUs do for sRGB formats: texels are decoded, then
//! blended. Mip levels are made once, by a 2×2 box filter in linear space, and both the GPU and
//! the reference renderer use the same levels.

use std::sync::OnceLock;

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec4};

use crate::colour::{linear_to_srgb, srgb_to_linear};
use crate::limits::{
    MAX_TEXTURE_PIXELS, MAX_TEXTURE_SIDE, check_texture_sides, check_texture_size,
};

/// What lies outside [0, 1] in texture coordinates (the scene file's `address: Repeat | Clamp`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize,
)]
pub enum AddressMode {
    /// The texture tiles.
    #[default]
    Repeat,
    /// The edge texels extend.
    Clamp,
}

/// One mip level: sRGB-encoded RGBA8 texels, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct MipLevel {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
}

/// A colour texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Where it came from, for messages.
    pub name: String,
    pub address: AddressMode,
    base: MipLevel,
    mips: OnceLock<Vec<MipLevel>>,
}

impl Texture {
    /// A texture of `width × height` sRGB-encoded RGBA8 texels.
    pub fn from_rgba8(
        name: impl Into<String>,
        width: u32,
        height: u32,
        texels: Vec<[u8; 4]>,
        address: AddressMode,
    ) -> Result<Self, String> {
        let name = name.into();
        check_texture_sides(width, height).map_err(|e| format!("texture {name}: {e}"))?;
        if texels.len() != (width * height) as usize {
            return Err(format!(
                "texture {name}: {} texels for {width}x{height}",
                texels.len()
            ));
        }
        Ok(Self {
            name,
            address,
            base: MipLevel {
                width,
                height,
                texels,
            },
            mips: OnceLock::new(),
        })
    }

    /// Decodes a PNG or JPEG file (see [`Texture::from_encoded`]).
    /// The file must be a regular file (a FIFO would block the read, `/dev/zero` never end it)
    /// of at most 64 MiB; the scene loaders check the same through `crate::limits`.
    pub fn load(path: &std::path::Path, address: AddressMode) -> Result<Self, String> {
        use std::io::Read;
        const MAX_FILE_BYTES: u64 = 64 << 20;
        let metadata =
            std::fs::metadata(path).map_err(|e| format!("texture {}: {e}", path.display()))?;
        if !metadata.is_file() || metadata.len() > MAX_FILE_BYTES {
            return Err(format!(
                "texture {}: not a regular file of at most {MAX_FILE_BYTES} bytes",
                path.display()
            ));
        }
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_FILE_BYTES).read_to_end(&mut bytes))
            .map_err(|e| format!("texture {}: {e}", path.display()))?;
        Self::from_encoded(&bytes, path.display().to_string(), address)
    }

    /// The width and height an encoded PNG or JPEG declares in its header, read without
    /// decoding the image, so that a caller can refuse a decompression bomb first.
    pub fn encoded_dimensions(bytes: &[u8]) -> Result<(u32, u32), String> {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| e.to_string())?
            .into_dimensions()
            .map_err(|e| e.to_string())
    }

    /// Decodes an encoded PNG or JPEG. The size in its header is checked before decoding
    /// ([`MAX_TEXTURE_SIDE`] per side, [`MAX_TEXTURE_PIXELS`] in all), and the decoder is given
    /// the same limits as [`image::Limits`], counting the RGBA8 conversion.
    pub fn from_encoded(
        bytes: &[u8],
        name: impl Into<String>,
        address: AddressMode,
    ) -> Result<Self, String> {
        let name = name.into();
        let (w, h) = Self::encoded_dimensions(bytes).map_err(|e| format!("texture {name}: {e}"))?;
        check_texture_size(w, h).map_err(|e| format!("texture {name}: {e}"))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_TEXTURE_SIDE);
        limits.max_image_height = Some(MAX_TEXTURE_SIDE);
        // The decoded image (up to 16 bytes a texel for 16-bit RGBA) and its RGBA8 copy.
        limits.max_alloc = Some(MAX_TEXTURE_PIXELS * 20);
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("texture {name}: {e}"))?;
        reader.limits(limits);
        let image = reader
            .decode()
            .map_err(|e| format!("texture {name}: {e}"))?
            .into_rgba8();
        let (w, h) = image.dimensions();
        let texels = image.pixels().map(|p| p.0).collect();
        Self::from_rgba8(name, w, h, texels, address)
    }

    /// The same texture with every texel's alpha set to 1: what an opaque material samples,
    /// so that the alpha a file carries can neither punch holes into the output image (the GPU
    /// writes the material's alpha) nor blend an opaque surface (the reference blends by it).
    pub fn with_opaque_alpha(&self) -> Self {
        let mut base = self.base.clone();
        for t in &mut base.texels {
            t[3] = 255;
        }
        Self {
            name: self.name.clone(),
            address: self.address,
            base,
            mips: OnceLock::new(),
        }
    }

    /// Whether every texel is opaque.
    pub fn is_opaque(&self) -> bool {
        self.base.texels.iter().all(|t| t[3] == 255)
    }

    /// A checkerboard of `squares × squares` cells of two colours, `texels` per side.
    pub fn checker(texels: u32, squares: u32, a: [u8; 4], b: [u8; 4]) -> Self {
        let cell = (texels / squares.max(1)).max(1);
        let data = (0..texels * texels)
            .map(|i| {
                if ((i % texels) / cell + (i / texels) / cell).is_multiple_of(2) {
                    a
                } else {
                    b
                }
            })
            .collect();
        Self::from_rgba8("checker", texels, texels, data, AddressMode::Repeat).expect("consistent")
    }

    pub fn width(&self) -> u32 {
        self.base.width
    }

    pub fn height(&self) -> u32 {
        self.base.height
    }

    /// Level 0 (the texture itself) down to 1×1.
    pub fn mip_levels(&self) -> &[MipLevel] {
        self.mips.get_or_init(|| {
            let mut levels = vec![self.base.clone()];
            while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
                levels.push(downsample(last));
            }
            levels
        })
    }

    /// Trilinear sample at `uv` and level of detail `lod` (log2 of texels per pixel), in linear
    /// RGBA: what the GPU's linear-mipmap-linear sampler computes.
    pub fn sample(&self, uv: DVec2, lod: f64) -> DVec4 {
        let levels = self.mip_levels();
        let max_level = (levels.len() - 1) as f64;
        let lod = if lod.is_finite() {
            lod.clamp(0.0, max_level)
        } else {
            0.0
        };
        let lower = lod.floor();
        let t = lod - lower;
        let a = bilinear(&levels[lower as usize], uv, self.address);
        if t == 0.0 {
            return a;
        }
        let b = bilinear(
            &levels[(lower as usize + 1).min(levels.len() - 1)],
            uv,
            self.address,
        );
        a + (b - a) * t
    }
}

fn decode(texel: [u8; 4]) -> DVec4 {
    let c = |v: u8| srgb_to_linear(v as f64 / 255.0);
    DVec4::new(
        c(texel[0]),
        c(texel[1]),
        c(texel[2]),
        texel[3] as f64 / 255.0,
    )
}

fn encode(c: DVec4) -> [u8; 4] {
    let e = |v: f64| (linear_to_srgb(v) * 255.0).round() as u8;
    [
        e(c.x),
        e(c.y),
        e(c.z),
        (c.w.clamp(0.0, 1.0) * 255.0).round() as u8,
    ]
}

fn downsample(level: &MipLevel) -> MipLevel {
    let (w, h) = ((level.width / 2).max(1), (level.height / 2).max(1));
    let at = |x: u32, y: u32| {
        decode(
            level.texels[(y.min(level.height - 1) * level.width + x.min(level.width - 1)) as usize],
        )
    };
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (2 * (i % w), 2 * (i / w));
            encode((at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1)) * 0.25)
        })
        .collect();
    MipLevel {
        width: w,
        height: h,
        texels,
    }
}

fn wrap(i: i64, n: u32, address: AddressMode) -> u32 {
    match address {
        AddressMode::Repeat => i.rem_euclid(n as i64) as u32,
        AddressMode::Clamp => i.clamp(0, n as i64 - 1) as u32,
    }
}

fn bilinear(level: &MipLevel, uv: DVec2, address: AddressMode) -> DVec4 {
    // Texel centres sit at (i + 0.5) / size.
    let x = uv.x * level.width as f64 - 0.5;
    let y = uv.y * level.height as f64 - 0.5;
    if !(x.is_finite() && y.is_finite()) {
        return decode(level.texels[0]);
    }
    let (x0, y0) = (x.floor(), y.floor());
    let (tx, ty) = (x - x0, y - y0);
    let texel = |dx: i64, dy: i64| {
        let xi = wrap(x0 as i64 + dx, level.width, address);
        let yi = wrap(y0 as i64 + dy, level.height, address);
        decode(level.texels[(yi * level.width + xi) as usize])
    };
    let top = texel(0, 0) * (1.0 - tx) + texel(1, 0) * tx;
    let bottom = texel(0, 1) * (1.0 - tx) + texel(1, 1) * tx;
    top * (1.0 - ty) + bottom * ty
}

/// Which texture in the [`TextureStore`] a material uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TextureHandle(pub u32);

/// Owns every texture of the world.
#[derive(Resource, Debug)]
pub struct TextureStore {
    textures: Vec<Texture>,
    id: u64,
}

impl Default for TextureStore {
    fn default() -> Self {
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Self {
            textures: Vec::new(),
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }
}

impl TextureStore {
    pub fn add(&mut self, texture: Texture) -> TextureHandle {
        self.textures.push(texture);
        TextureHandle(self.textures.len() as u32 - 1)
    }

    pub fn get(&self, handle: TextureHandle) -> Option<&Texture> {
        self.textures.get(handle.0 as usize)
    }

    pub fn len(&self) -> usize {
        self.textures.len()
    }

    pub fn is_empty(&self) -> bool {
        self.textures.is_empty()
    }

    /// Unique per store, so a renderer shared between worlds never mixes textures up.
    pub fn id(&self) -> u64 {
        self.id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mip_chain_halves_down_to_one_texel_and_averages_in_linear_space() {
        let t = Texture::checker(8, 8, [255, 255, 255, 255], [0, 0, 0, 255]);
        let levels = t.mip_levels();
        assert_eq!(
            levels.iter().map(|l| l.width).collect::<Vec<_>>(),
            vec![8, 4, 2, 1]
        );
        // Half white, half black in linear light is 0.5 linear, which sRGB encodes as 188.
        assert_eq!(levels[1].texels[0][0], 188);
        assert_eq!(levels[3].texels[0][0], 188);
    }

    #[test]
    fn sampling_decodes_srgb_and_respects_addressing() {
        let texels = vec![[0, 0, 0, 255], [188, 188, 188, 255]];
        let repeat = Texture::from_rgba8("t", 2, 1, texels.clone(), AddressMode::Repeat).unwrap();
        let clamp = Texture::from_rgba8("t", 2, 1, texels, AddressMode::Clamp).unwrap();
        // At a texel centre: that texel, decoded.
        let right = repeat.sample(DVec2::new(0.75, 0.5), 0.0);
        assert!((right.x - srgb_to_linear(188.0 / 255.0)).abs() < 1e-12);
        // Past the right edge: repeat wraps to black, clamp stays on the edge texel.
        assert!(repeat.sample(DVec2::new(1.25, 0.5), 0.0).x < 1e-12);
        assert!((clamp.sample(DVec2::new(1.25, 0.5), 0.0).x - right.x).abs() < 1e-12);
    }

    #[test]
    fn bad_texture_sizes_are_errors() {
        assert!(Texture::from_rgba8("t", 0, 4, vec![], AddressMode::Repeat).is_err());
        assert!(Texture::from_rgba8("t", 2, 2, vec![[0; 4]; 3], AddressMode::Repeat).is_err());
    }
}
