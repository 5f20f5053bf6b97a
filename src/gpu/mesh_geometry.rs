//! The scene's meshes laid out for instanced drawing, shared by the bake's light pass
//! and the preview.

use super::resources::{Buffer, Pipeline};
use super::{Context, GpuError};
use crate::scene::Scene;
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;

/// One instanced draw: a mesh file's triangles at every placement of it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MeshDraw {
    pub(crate) index_count: u32,
    pub(crate) first_index: u32,
    pub(crate) vertex_offset: i32,
    pub(crate) first_instance: u32,
    pub(crate) instance_count: u32,
}

/// The scene's meshes laid out for instanced drawing: each distinct file's vertices and
/// indices once, one local → world transform (three rows of an affine 3×4) per
/// placement, grouped by file in order of first appearance.
#[derive(Debug, Default)]
pub(crate) struct MeshGeometry {
    pub(crate) vertices: Vec<f32>,
    pub(crate) indices: Vec<u32>,
    pub(crate) instances: Vec<f32>,
    pub(crate) draws: Vec<MeshDraw>,
    /// World-space corners of every placement's bounds, for the light views' depth.
    pub(crate) corners: Vec<Vec3>,
}

impl MeshGeometry {
    /// Device buffers for the vertices, indices and placements (to be filled by a
    /// copy); None without meshes, since Vulkan has no empty buffers.
    pub(crate) fn buffers<'c>(
        &self,
        ctx: &'c Context,
    ) -> Result<Option<[Buffer<'c>; 3]>, GpuError> {
        if self.draws.is_empty() {
            return Ok(None);
        }
        let vb = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let ib = vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let buf = |name: &str, bytes: &[u8], usage| {
            Buffer::new(
                ctx,
                name,
                bytes.len() as u64,
                usage,
                MemoryLocation::GpuOnly,
            )
        };
        Ok(Some([
            buf("mesh vertices", bytemuck::cast_slice(&self.vertices), vb)?,
            buf("mesh indices", bytemuck::cast_slice(&self.indices), ib)?,
            buf("mesh placements", bytemuck::cast_slice(&self.instances), vb)?,
        ]))
    }

    /// What to copy into [`MeshGeometry::buffers`]: (bytes, destination) pairs.
    pub(crate) fn uploads<'a, 'c>(
        &'a self,
        bufs: &'a [Buffer<'c>; 3],
    ) -> [(&'a [u8], &'a Buffer<'c>); 3] {
        [
            (bytemuck::cast_slice(&self.vertices), &bufs[0]),
            (bytemuck::cast_slice(&self.indices), &bufs[1]),
            (bytemuck::cast_slice(&self.instances), &bufs[2]),
        ]
    }

    /// Records one instanced draw per mesh file, every placement of it at once.
    ///
    /// # Safety
    /// `c` must be recording inside a render pass compatible with `pipe`, with the
    /// pipeline's push constants and descriptor sets bound; `bufs` filled.
    pub(crate) unsafe fn draw(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        pipe: &Pipeline,
        bufs: &[Buffer; 3],
    ) {
        // SAFETY: per the function's contract.
        unsafe {
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, pipe.raw);
            dev.cmd_bind_vertex_buffers(c, 0, &[bufs[0].buffer, bufs[2].buffer], &[0, 0]);
            dev.cmd_bind_index_buffer(c, bufs[1].buffer, 0, vk::IndexType::UINT32);
            for d in &self.draws {
                dev.cmd_draw_indexed(
                    c,
                    d.index_count,
                    d.instance_count,
                    d.first_index,
                    d.vertex_offset,
                    d.first_instance,
                );
            }
        }
    }

    pub(crate) fn new(scene: &Scene) -> Self {
        Self::of(scene, |_| true)
    }

    /// The meshes `keep(i)` selects (by index in the scene), e.g. the occluders that
    /// have no object texels.
    pub(crate) fn of(scene: &Scene, keep: impl Fn(usize) -> bool) -> Self {
        let mut g = MeshGeometry::default();
        let mut files: Vec<*const crate::geometry::mesh::MeshData> = Vec::new();
        let kept: Vec<&crate::scene::MeshSpec> = scene
            .meshes
            .iter()
            .enumerate()
            .filter(|(i, _)| keep(*i))
            .map(|(_, m)| m)
            .collect();
        for m in kept.iter().copied() {
            let key = std::sync::Arc::as_ptr(&m.mesh);
            if !files.contains(&key) {
                files.push(key);
            }
        }
        for key in files {
            let placed: Vec<_> = kept
                .iter()
                .copied()
                .filter(|m| std::sync::Arc::as_ptr(&m.mesh) == key)
                .collect();
            let mesh = &placed[0].mesh;
            let draw = MeshDraw {
                index_count: mesh.triangles.len() as u32 * 3,
                first_index: g.indices.len() as u32,
                vertex_offset: (g.vertices.len() / 3) as i32,
                first_instance: (g.instances.len() / 12) as u32,
                instance_count: placed.len() as u32,
            };
            g.vertices
                .extend(mesh.positions.iter().flat_map(|p| [p.x, p.y, p.z]));
            g.indices.extend(mesh.triangles.iter().flatten());
            for m in placed {
                let t = m.transform;
                let (x, y, z, w) = (
                    t.matrix3.x_axis,
                    t.matrix3.y_axis,
                    t.matrix3.z_axis,
                    t.translation,
                );
                g.instances.extend_from_slice(&[
                    x.x, y.x, z.x, w.x, x.y, y.y, z.y, w.y, x.z, y.z, z.z, w.z,
                ]);
                g.corners.extend(m.world_corners());
            }
            g.draws.push(draw);
        }
        g
    }
}
