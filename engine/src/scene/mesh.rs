//! Triangle meshes, the store that owns them, and the built-in primitives.

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};

use crate::scene::bounds::Aabb;

/// Indexed triangles with per-vertex normals and texture coordinates, in local space.
/// Triangles wind counter-clockwise seen from their front.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<[f32; 2]>,
    pub indices: Vec<u32>,
    pub bounds: Aabb,
}

impl Mesh {
    /// Builds a mesh and its bounds, checking that the arrays agree and indices are in range.
    pub fn new(
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        uvs: Vec<[f32; 2]>,
        indices: Vec<u32>,
    ) -> Result<Self, String> {
        let n = positions.len();
        if normals.len() != n || uvs.len() != n {
            return Err(format!(
                "mesh has {n} positions but {} normals and {} uvs",
                normals.len(),
                uvs.len()
            ));
        }
        if !indices.len().is_multiple_of(3) {
            return Err(format!(
                "mesh index count {} is not a multiple of 3",
                indices.len()
            ));
        }
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
            return Err(format!("mesh index {bad} is out of range for {n} vertices"));
        }
        if let Some(p) = positions.iter().find(|p| !p.is_finite()) {
            return Err(format!("mesh position {p} is not finite"));
        }
        let bounds = Aabb::from_points(positions.iter().map(|p| p.as_dvec3()));
        Ok(Self {
            positions,
            normals,
            uvs,
            indices,
            bounds,
        })
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// The unit geometric normal of triangle `t` (its index in the index list), oriented to
    /// agree with the vertex normals, so a mesh whose winding disagrees with its normals is
    /// still lit on the side its normals face. Zero for a zero-area triangle. The flat path,
    /// on the GPU and in the reference, lights each face with it.
    pub fn face_normal(&self, t: usize) -> DVec3 {
        let tri = &self.indices[3 * t..3 * t + 3];
        let [a, b, c] = [0, 1, 2].map(|k| self.positions[tri[k] as usize].as_dvec3());
        let cross = (b - a).cross(c - a);
        let shading: DVec3 = tri
            .iter()
            .map(|&i| self.normals[i as usize].as_dvec3())
            .sum();
        let face = if cross.dot(shading) < 0.0 {
            -cross
        } else {
            cross
        };
        crate::lighting::f64::safe_normalize(face)
    }

    /// The centroid of triangle `t`, where the flat path lights it.
    pub fn face_centroid(&self, t: usize) -> DVec3 {
        let tri = &self.indices[3 * t..3 * t + 3];
        tri.iter()
            .map(|&i| self.positions[i as usize].as_dvec3())
            .sum::<DVec3>()
            / 3.0
    }

    /// The (vertices, triangles) [`Mesh::plane`] builds for `subdivisions`, so a caller can
    /// refuse a size before paying for it.
    pub fn plane_size(subdivisions: u32) -> (u64, u64) {
        let s = subdivisions.max(1) as u64;
        ((s + 1) * (s + 1), 2 * s * s)
    }

    /// The (vertices, triangles) [`Mesh::uv_sphere`] builds for `sectors` and `stacks`.
    pub fn uv_sphere_size(sectors: u32, stacks: u32) -> (u64, u64) {
        let (m, k) = (sectors.max(3) as u64, stacks.max(2) as u64);
        ((m + 1) * (k + 1), 2 * m * (k - 1))
    }

    /// A square in the XZ plane centred on the origin, facing +Y, split into
    /// `subdivisions × subdivisions` quads.
    pub fn plane(size: f32, subdivisions: u32) -> Self {
        let s = subdivisions.max(1);
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        for iz in 0..=s {
            for ix in 0..=s {
                let u = ix as f32 / s as f32;
                let v = iz as f32 / s as f32;
                positions.push(Vec3::new((u - 0.5) * size, 0.0, (v - 0.5) * size));
                uvs.push([u, v]);
            }
        }
        let normals = vec![Vec3::Y; positions.len()];
        let row = s + 1;
        let mut indices = Vec::new();
        for iz in 0..s {
            for ix in 0..s {
                let i = iz * row + ix;
                // Counter-clockwise seen from +Y.
                indices.extend_from_slice(&[i, i + row, i + 1, i + 1, i + row, i + row + 1]);
            }
        }
        Self::new(positions, normals, uvs, indices).expect("the plane is built consistent")
    }

    /// An axis-aligned cube of edge `size` centred on the origin, with a normal per face.
    pub fn cube(size: f32) -> Self {
        let h = 0.5 * size;
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let mut uvs = Vec::new();
        let mut indices = Vec::new();
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let mut n = Vec3::ZERO;
                n[axis] = sign;
                // Two tangents such that t1 × t2 = n, so the quad winds counter-clockwise.
                let t1 = Vec3::from_array(std::array::from_fn(|i| {
                    if i == (axis + 1) % 3 { 1.0 } else { 0.0 }
                }));
                let t2 = n.cross(t1);
                let base = positions.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    positions.push((n + t1 * a + t2 * b) * h);
                    normals.push(n);
                    uvs.push([(a + 1.0) * 0.5, (b + 1.0) * 0.5]);
                }
                indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        Self::new(positions, normals, uvs, indices).expect("the cube is built consistent")
    }

    /// A UV sphere of `radius` with `sectors` slices around Y and `stacks` bands from pole to
    /// pole. Normals are the exact sphere normals at the vertices.
    pub fn uv_sphere(radius: f32, sectors: u32, stacks: u32) -> Self {
        let sectors = sectors.max(3);
        let stacks = stacks.max(2);
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let mut uvs = Vec::new();
        for j in 0..=stacks {
            let v = j as f64 / stacks as f64;
            let polar = v * std::f64::consts::PI;
            for i in 0..=sectors {
                let u = i as f64 / sectors as f64;
                let azimuth = u * std::f64::consts::TAU;
                // Computed in f64 so the seam and poles land exactly.
                let n = DVec3::new(
                    polar.sin() * azimuth.cos(),
                    polar.cos(),
                    -polar.sin() * azimuth.sin(),
                );
                normals.push(n.as_vec3());
                positions.push((n * radius as f64).as_vec3());
                uvs.push([u as f32, v as f32]);
            }
        }
        let row = sectors + 1;
        let mut indices = Vec::new();
        for j in 0..stacks {
            for i in 0..sectors {
                let a = j * row + i;
                let b = a + row;
                // Skip the triangles that collapse to a point at the poles.
                if j != 0 {
                    indices.extend_from_slice(&[a, b, a + 1]);
                }
                if j != stacks - 1 {
                    indices.extend_from_slice(&[a + 1, b, b + 1]);
                }
            }
        }
        Self::new(positions, normals, uvs, indices).expect("the sphere is built consistent")
    }
}

/// Which mesh in the [`MeshStore`] an entity draws.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[require(
    crate::scene::Transform,
    crate::scene::Material,
    crate::scene::ViewVisibility,
    crate::scene::WorldBounds,
    crate::scene::ObjectLights
)]
pub struct MeshHandle(pub u32);

/// Owns every mesh of the world; entities refer to them by [`MeshHandle`].
#[derive(Resource, Debug)]
pub struct MeshStore {
    meshes: Vec<Mesh>,
    /// Per mesh, how many times its vertices were rewritten ([`MeshStore::set_vertices`]):
    /// what a GPU copy or a kept shadow map was made from.
    revisions: Vec<u64>,
    /// Unique per store, so a renderer shared between worlds never mixes their meshes up.
    id: u64,
}

impl Default for MeshStore {
    fn default() -> Self {
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Self {
            meshes: Vec::new(),
            revisions: Vec::new(),
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }
}

impl MeshStore {
    pub fn id(&self) -> u64 {
        self.id
    }

    pub fn add(&mut self, mesh: Mesh) -> MeshHandle {
        self.meshes.push(mesh);
        self.revisions.push(0);
        MeshHandle(self.meshes.len() as u32 - 1)
    }

    /// Replaces a mesh's positions and normals (a posed mesh: same vertex count, same
    /// triangles), recomputing its bounds and counting a revision. `Err` when the handle is
    /// not in the store or the counts differ, or a position is not finite.
    pub fn set_vertices(
        &mut self,
        handle: MeshHandle,
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
    ) -> Result<(), String> {
        let i = handle.0 as usize;
        let mesh = self
            .meshes
            .get_mut(i)
            .ok_or_else(|| format!("mesh {} is not in the store", handle.0))?;
        if positions.len() != mesh.positions.len() || normals.len() != mesh.positions.len() {
            return Err(format!(
                "a pose of {} positions and {} normals for a mesh of {} vertices",
                positions.len(),
                normals.len(),
                mesh.positions.len()
            ));
        }
        if let Some(p) = positions.iter().find(|p| !p.is_finite()) {
            return Err(format!("posed position {p} is not finite"));
        }
        mesh.bounds = Aabb::from_points(positions.iter().map(|p| p.as_dvec3()));
        mesh.positions = positions;
        mesh.normals = normals;
        self.revisions[i] += 1;
        Ok(())
    }

    /// How many times the mesh's vertices were rewritten (0 for a mesh never posed).
    pub fn revision(&self, handle: MeshHandle) -> u64 {
        self.revisions.get(handle.0 as usize).copied().unwrap_or(0)
    }

    pub fn get(&self, handle: MeshHandle) -> Option<&Mesh> {
        self.meshes.get(handle.0 as usize)
    }

    pub fn len(&self) -> usize {
        self.meshes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_outward_ccw(mesh: &Mesh) {
        for tri in mesh.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| mesh.positions[tri[k] as usize]);
            let face = (b - a).cross(c - a);
            let n = mesh.normals[tri[0] as usize]
                + mesh.normals[tri[1] as usize]
                + mesh.normals[tri[2] as usize];
            assert!(
                face.dot(n) > 0.0,
                "triangle {tri:?} winds against its normals"
            );
        }
    }

    #[test]
    fn primitives_wind_counter_clockwise_towards_their_normals() {
        assert_outward_ccw(&Mesh::plane(2.0, 3));
        assert_outward_ccw(&Mesh::cube(1.0));
        assert_outward_ccw(&Mesh::uv_sphere(1.0, 16, 8));
    }

    #[test]
    fn uv_sphere_has_no_degenerate_triangles_and_expected_count() {
        let m = Mesh::uv_sphere(1.0, 32, 16);
        assert_eq!(m.triangle_count(), 2 * 32 * (16 - 1));
        for tri in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| m.positions[tri[k] as usize]);
            assert!((b - a).cross(c - a).length() > 1e-6);
        }
        assert!((m.bounds.max - DVec3::ONE).abs().max_element() < 1e-6);
    }

    #[test]
    fn predicted_sizes_are_what_the_primitives_build() {
        for s in [1, 2, 7] {
            let m = Mesh::plane(1.0, s);
            assert_eq!(
                Mesh::plane_size(s),
                (m.positions.len() as u64, m.triangle_count() as u64)
            );
        }
        for (a, b) in [(3, 2), (16, 8), (5, 9)] {
            let m = Mesh::uv_sphere(1.0, a, b);
            assert_eq!(
                Mesh::uv_sphere_size(a, b),
                (m.positions.len() as u64, m.triangle_count() as u64)
            );
        }
    }

    #[test]
    fn mesh_rejects_out_of_range_indices() {
        let err = Mesh::new(
            vec![Vec3::ZERO; 3],
            vec![Vec3::Y; 3],
            vec![[0.0; 2]; 3],
            vec![0, 1, 3],
        );
        assert!(err.unwrap_err().contains("out of range"));
    }
}
