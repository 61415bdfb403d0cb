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
    /// Each GPU copy with the [`MeshStore::revision`] it holds.
    meshes: HashMap<MeshHandle, (GpuMesh, u64)>,
    /// Bytes written into vertex buffers by the last [`GpuMeshes::sync`] (new meshes and
    /// posed ones).
    pub uploaded_bytes: u64,
}

impl GpuMeshes {
    /// Uploads every mesh of the store not uploaded yet, and writes the vertices of those
    /// posed since (in place: a pose keeps the vertex count and the triangles).
    pub fn sync(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, store: &MeshStore) {
        if self.store != Some(store.id()) {
            self.meshes.clear();
            self.store = Some(store.id());
        }
        self.uploaded_bytes = 0;
        for index in 0..store.len() as u32 {
            let handle = MeshHandle(index);
            let mesh = store.get(handle).expect("index within the store");
            let revision = store.revision(handle);
            match self.meshes.get_mut(&handle) {
                Some((_, held)) if *held == revision => {}
                Some((gpu, held)) => {
                    let vertices = mesh_vertices(mesh);
                    let flat = flat_vertices(mesh);
                    queue.write_buffer(&gpu.vertices, 0, bytemuck::cast_slice(&vertices));
                    queue.write_buffer(&gpu.flat_vertices, 0, bytemuck::cast_slice(&flat));
                    self.uploaded_bytes += (std::mem::size_of_val(vertices.as_slice())
                        + std::mem::size_of_val(flat.as_slice()))
                        as u64;
                    *held = revision;
                }
                None => {
                    let gpu = upload(device, mesh);
                    self.uploaded_bytes += gpu.vertices.size() + gpu.flat_vertices.size();
                    self.meshes.insert(handle, (gpu, revision));
                }
            }
        }
    }

    pub fn get(&self, handle: MeshHandle) -> Option<&GpuMesh> {
        self.meshes.get(&handle).map(|(gpu, _)| gpu)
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

fn mesh_vertices(mesh: &Mesh) -> Vec<MeshVertex> {
    (0..mesh.positions.len())
        .map(|i| MeshVertex {
            position: mesh.positions[i].to_array(),
            normal: mesh.normals[i].to_array(),
            uv: mesh.uvs[i],
        })
        .collect()
}

fn upload(device: &wgpu::Device, mesh: &Mesh) -> GpuMesh {
    let vertices = mesh_vertices(mesh);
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
            wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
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
            wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        ),
        flat_vertex_count: flat.len() as u32,
    }
}
