//! Meshes read out of a glTF file's accessors: each accessor checked against its buffer view,
//! the vertex data checked finite, a mesh's primitives merged into one engine mesh within the
//! limits.

use glam::Vec3;

use super::source::{Source, invalid};
use crate::assets::AssetError;
use crate::limits::{self, Budget};
use crate::scene::Mesh;

impl Source {
    /// Checks that an accessor's elements lie inside its view and the view inside its buffer.
    pub(super) fn check_accessor(
        &self,
        accessor: &gltf::Accessor,
        place: &str,
    ) -> Result<(), AssetError> {
        let place = format!("{place} (accessors[{}])", accessor.index());
        if accessor.sparse().is_some() {
            return Err(invalid(
                &self.file,
                place,
                "sparse accessors are not supported",
            ));
        }
        let view = accessor
            .view()
            .ok_or_else(|| invalid(&self.file, &place, "has no buffer view"))?;
        let buffer_len = self.buffers[view.buffer().index()].len();
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > buffer_len)
        {
            return Err(invalid(
                &self.file,
                &place,
                format!(
                    "its buffer view runs past the end of buffer {}",
                    view.buffer().index()
                ),
            ));
        }
        if accessor.count() == 0 {
            return Err(invalid(&self.file, place, "has no elements"));
        }
        let element = accessor.size();
        let stride = view.stride().unwrap_or(element);
        let end = accessor
            .offset()
            .checked_add(stride.saturating_mul(accessor.count() - 1))
            .and_then(|v| v.checked_add(element));
        if end.is_none_or(|end| end > view.length()) {
            return Err(invalid(
                &self.file,
                place,
                format!(
                    "{} elements of {element} bytes overrun the buffer view",
                    accessor.count()
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn expect_type(
        &self,
        accessor: &gltf::Accessor,
        place: &str,
        dimensions: gltf::accessor::Dimensions,
        types: &[gltf::accessor::DataType],
    ) -> Result<(), AssetError> {
        if accessor.dimensions() != dimensions || !types.contains(&accessor.data_type()) {
            return Err(invalid(
                &self.file,
                format!("{place} (accessors[{}])", accessor.index()),
                format!(
                    "is {:?} {:?}; expected {dimensions:?} of {types:?}",
                    accessor.dimensions(),
                    accessor.data_type()
                ),
            ));
        }
        self.check_accessor(accessor, place)
    }

    /// One primitive as an engine mesh (positions; normals, generated when missing; uvs;
    /// indices of any width, or none).
    pub(super) fn primitive_mesh(
        &self,
        primitive: &gltf::Primitive,
        place: &str,
        budget: &mut Budget,
    ) -> Result<Mesh, AssetError> {
        use gltf::accessor::{DataType, Dimensions};
        let positions = primitive
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| invalid(&self.file, place, "has no POSITION attribute"))?;
        let vertices = positions.count() as u64;
        let triangles = primitive.indices().map_or(vertices, |i| i.count() as u64) / 3;
        budget
            .add_mesh(vertices, triangles)
            .map_err(|e| invalid(&self.file, place, e))?;
        let position_place = format!("{place} POSITION (accessors[{}])", positions.index());
        self.expect_type(
            &positions,
            &format!("{place} POSITION"),
            Dimensions::Vec3,
            &[DataType::F32],
        )?;
        if let Some(n) = primitive.get(&gltf::Semantic::Normals) {
            self.expect_type(
                &n,
                &format!("{place} NORMAL"),
                Dimensions::Vec3,
                &[DataType::F32],
            )?;
        }
        if let Some(uv) = primitive.get(&gltf::Semantic::TexCoords(0)) {
            self.expect_type(
                &uv,
                &format!("{place} TEXCOORD_0"),
                Dimensions::Vec2,
                &[DataType::F32, DataType::U8, DataType::U16],
            )?;
        }
        if let Some(i) = primitive.indices() {
            self.expect_type(
                &i,
                &format!("{place} indices"),
                Dimensions::Scalar,
                &[DataType::U8, DataType::U16, DataType::U32],
            )?;
        }
        let reader = primitive.reader(|b| self.buffers.get(b.index()).map(|v| v.as_slice()));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| invalid(&self.file, place, "POSITION could not be read"))?
            .map(Vec3::from_array)
            .collect();
        self.check_finite(
            &position_place,
            positions.iter().map(|p| p.to_array().to_vec()),
        )?;
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(invalid(
                &self.file,
                format!("{place} indices"),
                format!(
                    "index {bad} is out of range for {} vertices",
                    positions.len()
                ),
            ));
        }
        let indices: Vec<u32> = indices[..indices.len() / 3 * 3].to_vec();
        let normals: Vec<Vec3> = match reader.read_normals() {
            Some(n) => n.map(Vec3::from_array).collect(),
            None => generated_normals(&positions, &indices),
        };
        if let Some(n) = primitive.get(&gltf::Semantic::Normals) {
            let place = format!("{place} NORMAL (accessors[{}])", n.index());
            self.check_finite(&place, normals.iter().map(|n| n.to_array().to_vec()))?;
        }
        let uvs: Vec<[f32; 2]> = match reader.read_tex_coords(0) {
            Some(uv) => uv.into_f32().collect(),
            None => vec![[0.0, 0.0]; positions.len()],
        };
        if let Some(uv) = primitive.get(&gltf::Semantic::TexCoords(0)) {
            let place = format!("{place} TEXCOORD_0 (accessors[{}])", uv.index());
            self.check_finite(&place, uvs.iter().map(|uv| uv.to_vec()))?;
        }
        if normals.len() != positions.len() || uvs.len() != positions.len() {
            return Err(invalid(
                &self.file,
                place,
                "attribute counts differ from POSITION's",
            ));
        }
        Mesh::new(positions, normals, uvs, indices).map_err(|e| invalid(&self.file, place, e))
    }

    /// Every vertex of an attribute finite: NaN or infinite data is an error naming the first
    /// bad vertex (the GPU drew such triangles black and transparent, the reference lit them).
    pub(super) fn check_finite(
        &self,
        place: &str,
        values: impl Iterator<Item = Vec<f32>>,
    ) -> Result<(), AssetError> {
        for (i, v) in values.enumerate() {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(
                    &self.file,
                    place,
                    format!("vertex {i} is {v:?}: vertex data must be finite"),
                ));
            }
        }
        Ok(())
    }

    /// A mesh's triangle primitives merged (for a scene file's `Gltf` mesh).
    pub(super) fn merged_mesh(
        &self,
        mesh: &gltf::Mesh,
        budget: &mut Budget,
    ) -> Result<Mesh, AssetError> {
        let (mut positions, mut normals, mut uvs, mut indices) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for primitive in mesh
            .primitives()
            .filter(|p| p.mode() == gltf::mesh::Mode::Triangles)
        {
            let place = format!("meshes[{}].primitives[{}]", mesh.index(), primitive.index());
            let part = self.primitive_mesh(&primitive, &place, budget)?;
            let base = positions.len() as u32;
            indices.extend(part.indices.iter().map(|i| i + base));
            positions.extend(part.positions);
            normals.extend(part.normals);
            uvs.extend(part.uvs);
        }
        if positions.len() as u64 > limits::MAX_VERTICES_PER_MESH
            || indices.len() as u64 / 3 > limits::MAX_TRIANGLES_PER_MESH
        {
            return Err(invalid(
                &self.file,
                format!("meshes[{}]", mesh.index()),
                format!(
                    "its primitives merged hold {} vertices and {} triangles; the limits per mesh \
                     are {} and {}",
                    positions.len(),
                    indices.len() / 3,
                    limits::MAX_VERTICES_PER_MESH,
                    limits::MAX_TRIANGLES_PER_MESH
                ),
            ));
        }
        Mesh::new(positions, normals, uvs, indices)
            .map_err(|e| invalid(&self.file, format!("meshes[{}]", mesh.index()), e))
    }
}

/// Area-weighted vertex normals, for meshes that come without.
fn generated_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals.iter().map(|n| n.normalize_or_zero()).collect()
}
