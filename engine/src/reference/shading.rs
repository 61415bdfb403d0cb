//! What the rasteriser shades with: the camera and the lights ([`ShadingContext`]), each
//! draw's lights ([`DrawLights`]), and the clipped triangles with their vertex terms.

use bevy_ecs::prelude::*;
use glam::{DVec3, DVec4};

use crate::lighting;
use crate::reference::clip;
use crate::reference::shadow;
use crate::reference::trace;
use crate::scene::{AmbientLight, Camera, CameraView, GatheredLights, Material};

/// An object's lights as its shading reads them: the lights, their indices among the
/// gathered lights, and the shadow slots.
#[derive(Clone, Debug, Default)]
pub(crate) struct DrawLights {
    pub lights: Vec<lighting::f64::Light>,
    pub ids: Vec<u16>,
    /// Whether shadows fall on the object.
    pub receives: bool,
    /// The places in `lights` of the first two shadow-casting ones: the Gouraud and flat
    /// paths apply their visibility per fragment, as the GPU's do (`ObjectRaw::flags.w`).
    pub slots: [Option<usize>; 2],
}

/// What shading needs about the camera and the lights.
pub(crate) struct ShadingContext {
    pub eye: DVec3,
    /// Some(forward) for an orthographic camera: V is then −forward everywhere.
    pub orthographic_forward: Option<DVec3>,
    pub ambient: DVec3,
    pub lights: Vec<lighting::f64::Light>,
    /// The casters, when some light casts shadows.
    pub shadows: Option<shadow::ShadowRays>,
    /// Every drawable surface, when some material shows its surroundings (kr, kt).
    pub surroundings: Option<trace::SceneRays>,
    /// What the GPU's approximations of those terms read, with them.
    pub gpu_optics: Option<crate::reference::approximations::GpuOptics>,
}

impl ShadingContext {
    /// The context of `camera` (after the pipeline schedule ran): its position and viewing
    /// direction, the ambient light and the gathered lights.
    pub(crate) fn for_camera(world: &World, camera: &Camera, view: &CameraView) -> Self {
        let forward = view.forward();
        Self {
            eye: view.origin,
            orthographic_forward: camera.projection.is_orthographic().then_some(forward),
            ambient: world.resource::<AmbientLight>().0.as_dvec3(),
            lights: world.resource::<GatheredLights>().lights.clone(),
            shadows: None,
            surroundings: None,
            gpu_optics: None,
        }
    }

    /// Whether light `id` (among the gathered lights) casts shadows.
    pub fn casts(&self, id: u16) -> bool {
        self.shadows.as_ref().is_some_and(|s| s.casts(id as usize))
    }

    /// S of `light` at `p` (1 without shadows).
    pub fn visibility(
        &self,
        light: &lighting::f64::Light,
        p: DVec3,
        geometric_normal: DVec3,
    ) -> f64 {
        match &self.shadows {
            Some(rays) => rays.visibility(light, p, geometric_normal, self.eye),
            None => 1.0,
        }
    }

    /// (ambient + diffuse, specular) at `p` over the object's lights, each shadow-casting
    /// light's term times its exact visibility at `p`: the Phong path's fragment.
    pub(crate) fn shade_visible(
        &self,
        p: DVec3,
        n: DVec3,
        geometric_normal: DVec3,
        m: &Material,
        lights: &DrawLights,
    ) -> (DVec3, DVec3) {
        let surface = m.surface_at(p, n, self.to_viewer(p));
        lighting::f64::illuminate_split_visible(self.ambient, &lights.lights, &surface, |k| {
            if lights.receives && self.casts(lights.ids[k]) {
                self.visibility(&lights.lights[k], p, geometric_normal)
            } else {
                1.0
            }
        })
    }

    /// The lit terms at `p` as the Gouraud and flat paths carry them: the base (ambient, the
    /// unshadowed lights, and shadow-casting lights past the two slots with their
    /// visibility at `p`), then the two slot lights' terms without their visibility, which
    /// is applied per fragment.
    pub(crate) fn shade_parts(
        &self,
        p: DVec3,
        n: DVec3,
        geometric_normal: DVec3,
        m: &Material,
        lights: &DrawLights,
    ) -> [(DVec3, DVec3); 3] {
        let surface = m.surface_at(p, n, self.to_viewer(p));
        let mut parts = [
            (self.ambient * surface.ka, DVec3::ZERO),
            Default::default(),
            Default::default(),
        ];
        for (k, light) in lights.lights.iter().enumerate() {
            let (d, s) = lighting::f64::light_terms(light, &surface);
            if let Some(slot) = lights.slots.iter().position(|&slot| slot == Some(k)) {
                parts[slot + 1] = (d, s);
                continue;
            }
            let v = if lights.receives
                && self.casts(lights.ids[k])
                && (d != DVec3::ZERO || s != DVec3::ZERO)
            {
                self.visibility(light, p, geometric_normal)
            } else {
                1.0
            };
            parts[0].0 += d * v;
            parts[0].1 += s * v;
        }
        parts
    }

    /// What a traced ray's hits are shaded with: this frame's eye, ambient light, lights and
    /// shadows.
    pub(crate) fn lighting(&self) -> trace::SceneLighting<'_> {
        trace::SceneLighting {
            eye: self.eye,
            ambient: self.ambient,
            lights: &self.lights,
            shadows: self.shadows.as_ref(),
        }
    }

    pub fn to_viewer(&self, p: DVec3) -> DVec3 {
        match self.orthographic_forward {
            Some(forward) => -forward,
            None => lighting::f64::safe_normalize(self.eye - p),
        }
    }

    /// (ambient + diffuse, specular) at `p` with normal `n`, over `lights`.
    pub fn shade_split(
        &self,
        p: DVec3,
        n: DVec3,
        m: &Material,
        lights: &[lighting::f64::Light],
    ) -> (DVec3, DVec3) {
        let surface = m.surface_at(p, n, self.to_viewer(p));
        lighting::f64::illuminate_split(self.ambient, lights, &surface)
    }

    /// The whole lit colour at `p` over every light of the frame, untextured.
    pub fn shade(&self, p: DVec3, n: DVec3, m: &Material) -> DVec3 {
        let (d, s) = self.shade_split(p, n, m, &self.lights);
        d + s
    }
}

/// A vertex on its way through clipping: clip position plus what shading interpolates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RefVertex {
    pub clip: DVec4,
    pub world: DVec3,
    pub normal: DVec3,
    pub uv: glam::DVec2,
    /// Gouraud's lit terms at the vertex, for its front and its back side: the base, then
    /// the two shadow slots' (see [`ShadingContext::shade_parts`]).
    pub front: [(DVec3, DVec3); 3],
    pub back: [(DVec3, DVec3); 3],
}

impl clip::ClipVertex for RefVertex {
    fn clip_position(&self) -> DVec4 {
        self.clip
    }
    fn lerp(&self, other: &Self, t: f64) -> Self {
        let mix = |a: DVec3, b: DVec3| a + (b - a) * t;
        Self {
            clip: self.clip + (other.clip - self.clip) * t,
            world: mix(self.world, other.world),
            normal: mix(self.normal, other.normal),
            uv: self.uv + (other.uv - self.uv) * t,
            front: std::array::from_fn(|k| {
                (
                    mix(self.front[k].0, other.front[k].0),
                    mix(self.front[k].1, other.front[k].1),
                )
            }),
            back: std::array::from_fn(|k| {
                (
                    mix(self.back[k].0, other.back[k].0),
                    mix(self.back[k].1, other.back[k].1),
                )
            }),
        }
    }
}

/// How a clipped triangle is coloured.
#[derive(Clone, Copy, Debug)]
#[expect(
    clippy::large_enum_variant,
    reason = "copied once per clipped triangle; a box would allocate per face instead"
)]
pub(crate) enum TriangleShading {
    /// Per pixel, from the interpolated position and normal, over the draw's lights.
    Phong,
    /// Interpolated vertex terms.
    Gouraud,
    /// One set of terms for the whole face (front side, back side).
    Flat(FlatTerms),
}

/// A flat face's lit terms, front side and back side (base, then the two shadow slots).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FlatTerms {
    pub front: [(DVec3, DVec3); 3],
    pub back: [(DVec3, DVec3); 3],
}

/// A triangle after clipping, ready to rasterise.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ClippedTriangle {
    pub vertices: [RefVertex; 3],
    pub shading: TriangleShading,
    /// Which side faces the camera (counter-clockwise on screen: the front).
    pub front_facing: bool,
    pub material: Material,
    pub object: u32,
    /// The draw-list item it belongs to (its lights are `DrawShading::lights[draw]`).
    pub draw: usize,
    /// The triangle's own unit normal (either side): where shadow rays step off.
    pub geometric_normal: DVec3,
    /// The object and the triangle's index in its mesh: the surface a reflected or
    /// refracted ray leaves.
    pub entity: Entity,
    pub mesh_triangle: u32,
}

/// Per draw, what the rasteriser needs to shade Phong fragments.
pub(crate) struct DrawShading<'a> {
    pub context: &'a ShadingContext,
    pub lights: Vec<DrawLights>,
}
