//! What every importer does with a material's texture once the material is made.

use std::collections::HashMap;

use bevy_ecs::prelude::*;

use crate::scene::{Material, TextureHandle, TextureStore};

/// An opaque material samples its texture with alpha 1: the alpha a PNG carries is not
/// opacity for a material that says it is opaque (glTF's OPAQUE mode says the same), and
/// would otherwise write holes into the output image's alpha. The texture is copied once per
/// material that needs it, only when it has a texel that is not opaque.
pub(crate) fn opaque_texture(
    world: &mut World,
    material: &mut Material,
    copies: &mut HashMap<TextureHandle, TextureHandle>,
) {
    if material.opacity < 1.0 || material.alpha_cutoff.is_some() {
        return;
    }
    let Some(handle) = material.texture else {
        return;
    };
    if let Some(copy) = copies.get(&handle) {
        material.texture = Some(*copy);
        return;
    }
    let mut store = world.resource_mut::<TextureStore>();
    let Some(texture) = store.get(handle) else {
        return;
    };
    if texture.is_opaque() {
        return;
    }
    let opaque = texture.with_opaque_alpha();
    let copy = store.add(opaque);
    copies.insert(handle, copy);
    material.texture = Some(copy);
}
