//! What the preview draws: the terrain grid (as the bake's light pass does), the meshes
//! with object texels as world-space triangles with their atlas UVs, the others (clay)
//! instanced, with the material (sRGB RGBA8), the lightmap and the lit object atlas
//! (RGBA16F: linear filtering of 16-bit floats is required of every device, of 32-bit
//! floats it is not), uploaded through one staging buffer in the render's own
//! submission.

use crate::error::Result;
use crate::geometry::terrain_mesh::{terrain_indices, terrain_points};
use crate::gpu::mesh_geometry::MeshGeometry;
use crate::gpu::resources::{Buffer, Image, Pipeline};
use crate::gpu::staging::Staging;
use crate::gpu::Context;
use crate::lightmap::Lightmap;
use crate::preview::PreviewScene;
use crate::scene::Scene;
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Device copies of the geometry and textures, and the staging buffer that fills them.
pub(super) struct Inputs<'c> {
    vertices: Buffer<'c>,
    indices: Buffer<'c>,
    index_count: u32,
    /// The meshes without object texels, as instanced draws.
    meshes: MeshGeometry,
    mesh_buffers: Option<[Buffer<'c>; 3]>,
    /// The meshes with object texels: (x, y, z, u, v) a vertex, three a triangle.
    objects: Option<Buffer<'c>>,
    object_vertices: u32,
    /// The material texture.
    pub(super) material: Image<'c>,
    /// The lightmap texture.
    pub(super) lightmap: Image<'c>,
    /// The lit object atlas (1×1 black without one).
    pub(super) lit_objects: Image<'c>,
    staging: Staging<'c>,
}

impl<'c> Inputs<'c> {
    /// Device objects for `p` (and `scene`'s meshes), their contents staged.
    pub(super) fn new(ctx: &'c Context, scene: &Scene, p: &PreviewScene) -> Result<Self> {
        let vertex_data: Vec<f32> = terrain_points(&p.terrain)
            .iter()
            .flat_map(|v| [v.x, v.y, v.z])
            .collect();
        let index_data = terrain_indices(&p.terrain);
        let meshes = match &p.objects {
            Some(o) => MeshGeometry::of(scene, |i| !o.has_texels(i)),
            None => MeshGeometry::new(scene),
        };
        let object_data = object_vertices(p);
        let lm = &p.lightmap;
        let lm_texels = half_texels(lm);
        let black = Lightmap::filled(1, 1, [0.0; 3]);
        let lit = p
            .objects
            .as_ref()
            .map(|o| &o.lit)
            .filter(|l| !l.data.is_empty())
            .unwrap_or(&black);
        let lit_texels = half_texels(lit);
        let gpu_buffer = |name: &str, bytes: usize, usage| {
            Buffer::new(
                ctx,
                name,
                bytes as u64,
                usage | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )
        };
        let vertices = gpu_buffer(
            "preview vertices",
            std::mem::size_of_val(&vertex_data[..]),
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        let indices = gpu_buffer(
            "preview indices",
            std::mem::size_of_val(&index_data[..]),
            vk::BufferUsageFlags::INDEX_BUFFER,
        )?;
        let mesh_buffers = meshes.buffers(ctx)?;
        let objects = match object_data.is_empty() {
            true => None,
            false => Some(gpu_buffer(
                "preview objects",
                std::mem::size_of_val(&object_data[..]),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?),
        };
        let texture = |name: &str, extent, format| {
            Image::new(
                ctx,
                name,
                extent,
                format,
                vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                vk::ImageAspectFlags::COLOR,
            )
        };
        let mat = &p.material;
        let material = texture(
            "material",
            [mat.width, mat.height],
            vk::Format::R8G8B8A8_SRGB,
        )?;
        let lightmap = texture(
            "lightmap",
            [lm.width, lm.height],
            vk::Format::R16G16B16A16_SFLOAT,
        )?;
        let lit_objects = texture(
            "lit objects",
            [lit.width, lit.height],
            vk::Format::R16G16B16A16_SFLOAT,
        )?;
        // Parts in the order `record_upload` copies them.
        let mut parts: Vec<&[u8]> = vec![
            bytemuck::cast_slice(&vertex_data),
            bytemuck::cast_slice(&index_data),
        ];
        if let Some(bufs) = &mesh_buffers {
            parts.extend(meshes.uploads(bufs).map(|u| u.0));
        }
        if objects.is_some() {
            parts.push(bytemuck::cast_slice(&object_data));
        }
        parts.push(&mat.rgba);
        parts.push(bytemuck::cast_slice(&lm_texels));
        parts.push(bytemuck::cast_slice(&lit_texels));
        let staging = Staging::new(ctx, &parts)?;
        Ok(Inputs {
            vertices,
            indices,
            index_count: index_data.len() as u32,
            meshes,
            mesh_buffers,
            objects,
            object_vertices: (object_data.len() / 5) as u32,
            material,
            lightmap,
            lit_objects,
            staging,
        })
    }

    fn destinations(&self) -> Vec<&Buffer<'c>> {
        let mut d = vec![&self.vertices, &self.indices];
        if let Some(bufs) = &self.mesh_buffers {
            d.extend(bufs.iter());
        }
        d.extend(self.objects.iter());
        d
    }

    /// Records the copies from the staging buffer and the barrier that makes the
    /// vertices and indices visible to the draws.
    ///
    /// # Safety
    /// `c` is recording outside a render pass.
    pub(super) unsafe fn record_upload(&self, dev: &ash::Device, c: vk::CommandBuffer) {
        let buffers = self.destinations();
        let n = buffers.len();
        // SAFETY: per the function's contract; every part fits its destination.
        unsafe {
            for (k, dst) in buffers.into_iter().enumerate() {
                self.staging.copy_to_buffer(dev, c, k, dst);
            }
            self.staging.copy_to_image(dev, c, n, &self.material);
            self.staging.copy_to_image(dev, c, n + 1, &self.lightmap);
            self.staging.copy_to_image(dev, c, n + 2, &self.lit_objects);
            let b = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(
                    vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ,
                );
            dev.cmd_pipeline_barrier(
                c,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::VERTEX_INPUT,
                vk::DependencyFlags::empty(),
                &[b],
                &[],
                &[],
            );
        }
    }

    /// Whether there are clay meshes to draw.
    pub(super) fn has_meshes(&self) -> bool {
        self.mesh_buffers.is_some()
    }

    /// Whether there are lit meshes to draw.
    pub(super) fn has_objects(&self) -> bool {
        self.objects.is_some()
    }

    /// Draws the terrain with `terrain`, the clay meshes with `mesh` and the lit ones
    /// with `object`.
    ///
    /// # Safety
    /// `c` is recording inside a render pass compatible with both pipelines, with their
    /// layout's descriptor set and push constants bound; the upload has been recorded.
    pub(super) unsafe fn draw(
        &self,
        dev: &ash::Device,
        c: vk::CommandBuffer,
        terrain: &Pipeline,
        mesh: Option<&Pipeline>,
        object: Option<&Pipeline>,
    ) {
        // SAFETY: per the function's contract.
        unsafe {
            dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, terrain.raw);
            dev.cmd_bind_vertex_buffers(c, 0, &[self.vertices.buffer], &[0]);
            dev.cmd_bind_index_buffer(c, self.indices.buffer, 0, vk::IndexType::UINT32);
            dev.cmd_draw_indexed(c, self.index_count, 1, 0, 0, 0);
            if let (Some(pipe), Some(bufs)) = (mesh, &self.mesh_buffers) {
                self.meshes.draw(dev, c, pipe, bufs);
            }
            if let (Some(pipe), Some(buf)) = (object, &self.objects) {
                dev.cmd_bind_pipeline(c, vk::PipelineBindPoint::GRAPHICS, pipe.raw);
                dev.cmd_bind_vertex_buffers(c, 0, &[buf.buffer], &[0]);
                dev.cmd_draw(c, self.object_vertices, 1, 0, 0);
            }
        }
    }
}

/// The lit meshes' triangles: world position and atlas UV over the atlas size, a
/// vertex; empty without object texels.
fn object_vertices(p: &PreviewScene) -> Vec<f32> {
    let Some(o) = &p.objects else {
        return Vec::new();
    };
    let size = glam::Vec2::new(o.lit.width as f32, o.lit.height as f32);
    o.triangles
        .iter()
        .flat_map(|t| {
            (0..3).flat_map(move |k| {
                let (w, uv) = (t.world[k], t.uv[k] / size);
                [w.x, w.y, w.z, uv.x, uv.y]
            })
        })
        .collect()
}

/// A lightmap as RGBA16F texels.
fn half_texels(lm: &Lightmap) -> Vec<u16> {
    lm.data
        .iter()
        .flat_map(|c| [c[0], c[1], c[2], 1.0].map(|v| half::f16::from_f32(v).to_bits()))
        .collect()
}
