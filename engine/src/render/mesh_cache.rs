//! GPU copies of the meshes in the [`MeshStore`], uploaded once each.

use std::collections::HashMap;

use wgpu::util::DeviceExt;

use crate::render::gpu_types::{FlatVertex, MeshVertex};
use crate::scene::{Mesh, MeshHandle, MeshStore};

pub struct GpuMesh {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    /// Unshared triangles for the flat path.
    pub flat_vertices: wgpu::Buffer,
    pub flat_vertex_count: u32,
}

#[derive(Default)]
pub struct GpuMeshes {
    /// The [`MeshStore::id`] the cached meshes came from.
    store: Option<u64>,
    meshes: HashMap<MeshHandle, GpuMesh>,
}

impl GpuMeshes {
    /// Uploads every mesh of the store not uploaded yet.
    pub fn sync(&mut self, device: &wgpu::Device, store: &MeshStore) {
        if self.store != Some(store.id()) {
            self.meshes.clear();
            self.store = Some(store.id());
        }
        for index in 0..store.len() as u32 {
            let handle = MeshHandle(index);
            self.meshes.entry(handle).or_insert_with(|| {
                let mesh = store.get(handle).expect("index within the store");
                upload(device, mesh)
            });
        }
    }

    pub fn get(&self, handle: MeshHandle) -> Option<&GpuMesh> {
        self.meshes.get(&handle)
    }
}

/// The flat path's vertices: three per triangle, with the face's normal and centroid.
pub fn flat_vertices(mesh: &Mesh) -> Vec<FlatVertex> {
    let mut out = Vec::with_capacity(mesh.indices.len());
    for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let face_normal = mesh.face_normal(t).as_vec3().to_array();
        let centroid = mesh.face_centroid(t).as_vec3().to_array();
        for &i in tri {
            out.push(FlatVertex {
                position: mesh.positions[i as usize].to_array(),
                face_normal,
                centroid,
                uv: mesh.uvs[i as usize],
            });
        }
    }
    out
}

fn upload(device: &wgpu::Device, mesh: &Mesh) -> GpuMesh {
    let vertices: Vec<MeshVertex> = (0..mesh.positions.len())
        .map(|i| MeshVertex {
            position: mesh.positions[i].to_array(),
            normal: mesh.normals[i].to_array(),
            uv: mesh.uvs[i],
        })
        .collect();
    let flat = flat_vertices(mesh);
    let buffer = |label, contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
    };
    GpuMesh {
        vertices: buffer(
            "mesh vertices",
            bytemuck::cast_slice(&vertices),
            wgpu::BufferUsages::VERTEX,
        ),
        indices: buffer(
            "mesh indices",
            bytemuck::cast_slice(&mesh.indices),
            wgpu::BufferUsages::INDEX,
        ),
        index_count: mesh.indices.len() as u32,
        flat_vertices: buffer(
            "flat vertices",
            bytemuck::cast_slice(&flat),
            wgpu::BufferUsages::VERTEX,
        ),
        flat_vertex_count: flat.len() as u32,
    }
}
