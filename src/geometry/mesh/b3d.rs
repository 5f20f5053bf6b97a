//! The Blitz3D `.b3d` format that the 2007 program read ("Blitz3d file format V0.01",
//! Mark Sibly, 2002). No crate reads it dependably, so this is a small chunk parser that
//! checks every length against the bytes that are really there.
//!
//! A chunk is a four-byte tag, a little-endian i32 length and that many bytes; chunks
//! nest. The parts read here: `BB3D` (version, then children), `NODE` (name, position,
//! scale, rotation quaternion w x y z, then children), `MESH` (brush, then one `VRTS` and
//! any `TRIS`), `VRTS` (flags, UV set count and size, then vertices), `TRIS` (brush, then
//! index triples), `BRUS` (texture count, then brushes: name, colour r g b a, shininess,
//! blend, fx, texture ids), whose colours give the mesh's albedo: each `TRIS` takes its
//! own brush, else its `MESH`'s (−1: none). Other chunks (`TEXS`, `BONE`, `KEYS`,
//! `ANIM`, unknown ones) are skipped by their length.

use super::MeshData;
use glam::{Affine3A, Mat3, Quat, Vec2, Vec3};

/// Deeper node nesting than this is refused rather than recursed into.
const MAX_DEPTH: usize = 256;

/// Reads `.b3d` bytes into one triangle list, each mesh moved by its node transforms.
pub fn parse(bytes: &[u8]) -> Result<MeshData, String> {
    let mut r = Reader {
        data: bytes,
        pos: 0,
    };
    if bytes.len() < 8 {
        return Err(format!(
            "{} bytes is too short for a B3D file; expected a BB3D chunk header",
            bytes.len()
        ));
    }
    let top = r.chunk(bytes.len())?;
    if &top.tag != b"BB3D" {
        return Err(format!(
            "starts with chunk `{}`; expected BB3D (not a Blitz3D file)",
            tag_name(&top.tag)
        ));
    }
    let version = r.i32(top.end, "the BB3D version")?;
    if version / 100 > 0 {
        return Err(format!(
            "BB3D version {version}; expected version 1 (0.01), as Blitz3D writes"
        ));
    }
    let mut out = MeshData::collecting("b3d-set-1");
    let mut brushes = Brushes::default();
    while r.pos < top.end {
        let c = r.chunk(top.end)?;
        match &c.tag {
            b"BRUS" => brus(&mut r, &c, &mut brushes)?,
            b"NODE" => node(&mut r, &c, Affine3A::IDENTITY, 0, &mut out, &mut brushes)?,
            _ => {}
        }
        r.pos = c.end;
    }
    out.albedo = out.mean_colour(&brushes.parts);
    Ok(out)
}

/// The file's brush colours, and which triangles took which.
#[derive(Default)]
struct Brushes {
    colours: Vec<[f32; 3]>,
    /// (first triangle, end, colour), as [`MeshData::mean_colour`] takes them.
    parts: Vec<(usize, usize, [f32; 3])>,
}

impl Brushes {
    /// The colour of brush `id` (−1: none) for the chunk at byte `at`.
    fn colour(&self, id: i32, at: usize, what: &str) -> Result<Option<[f32; 3]>, String> {
        match id {
            -1 => Ok(None),
            _ => self.colours.get(id as usize).copied().map(Some).ok_or_else(|| {
                format!(
                    "{what} at byte {at} uses brush {id}, but the file's BRUS chunks hold {}; expected −1 or a brush index",
                    self.colours.len()
                )
            }),
        }
    }
}

/// A `BRUS`: the texture count, then brushes; each brush's colour is kept (clamped to
/// 0–1: an albedo above 1 would reflect more light than reaches it).
fn brus(r: &mut Reader, c: &Chunk, brushes: &mut Brushes) -> Result<(), String> {
    let textures = r.i32(c.end, "the BRUS texture count")?;
    if !(0..=8).contains(&textures) {
        return Err(format!(
            "BRUS at byte {} has {textures} textures a brush; expected 0–8",
            c.start - 8
        ));
    }
    while r.pos < c.end {
        r.string(c.end, "a brush name")?;
        let rgb = r.vec3(c.end, "a brush colour")?;
        super::check_albedo(
            &format!(
                "brush {} in BRUS at byte {}",
                brushes.colours.len(),
                c.start - 8
            ),
            "colour",
            &rgb.to_array(),
        )?;
        r.bytes(
            16 + 4 * textures as usize,
            c.end,
            "a brush's alpha, shininess, blend, fx and textures",
        )?;
        brushes.colours.push(rgb.to_array());
    }
    Ok(())
}

/// A chunk's tag and where its contents start and end.
struct Chunk {
    tag: [u8; 4],
    start: usize,
    end: usize,
}

/// A cursor over the file; every read is checked against a limit (the end of the
/// enclosing chunk), so a wrong length is reported, never read past.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn bytes(&mut self, n: usize, limit: usize, what: &str) -> Result<&[u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= limit);
        match end {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(format!(
                "truncated at byte {}: {what} needs {n} bytes, {} left in its chunk",
                self.pos,
                limit.saturating_sub(self.pos)
            )),
        }
    }

    fn i32(&mut self, limit: usize, what: &str) -> Result<i32, String> {
        let b = self.bytes(4, limit, what)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f32(&mut self, limit: usize, what: &str) -> Result<f32, String> {
        let b = self.bytes(4, limit, what)?;
        Ok(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn vec3(&mut self, limit: usize, what: &str) -> Result<Vec3, String> {
        Ok(Vec3::new(
            self.f32(limit, what)?,
            self.f32(limit, what)?,
            self.f32(limit, what)?,
        ))
    }

    /// A NUL-terminated string inside the chunk.
    fn string(&mut self, limit: usize, what: &str) -> Result<String, String> {
        let rest = &self.data[self.pos.min(limit)..limit];
        match rest.iter().position(|&b| b == 0) {
            Some(n) => {
                let s = String::from_utf8_lossy(&rest[..n]).into_owned();
                self.pos += n + 1;
                Ok(s)
            }
            None => Err(format!(
                "{what} at byte {} has no terminating NUL before its chunk ends at byte {limit}",
                self.pos
            )),
        }
    }

    /// A chunk header, with its length checked against `limit` (the parent's end).
    fn chunk(&mut self, limit: usize) -> Result<Chunk, String> {
        let at = self.pos;
        let head = self.bytes(8, limit, "a chunk header")?;
        let tag = [head[0], head[1], head[2], head[3]];
        let len = i32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        let start = self.pos;
        if len < 0 || start + len as usize > limit {
            return Err(format!(
                "chunk {} at byte {at} claims {len} bytes, but {} are left in {}",
                tag_name(&tag),
                limit - start,
                if limit == self.data.len() {
                    "the file"
                } else {
                    "its parent chunk"
                }
            ));
        }
        Ok(Chunk {
            tag,
            start,
            end: start + len as usize,
        })
    }
}

fn tag_name(tag: &[u8; 4]) -> String {
    tag.iter()
        .map(|&b| {
            if b.is_ascii_graphic() {
                (b as char).to_string()
            } else {
                format!("\\x{b:02x}")
            }
        })
        .collect()
}

/// A `NODE`: its transform, then its children (meshes and further nodes).
fn node(
    r: &mut Reader,
    c: &Chunk,
    parent: Affine3A,
    depth: usize,
    out: &mut MeshData,
    brushes: &mut Brushes,
) -> Result<(), String> {
    if depth >= MAX_DEPTH {
        return Err(format!(
            "NODE at byte {} is nested {depth} deep; expected at most {MAX_DEPTH}",
            c.start - 8
        ));
    }
    r.string(c.end, "the node name")?;
    let position = r.vec3(c.end, "the node position")?;
    let scale = r.vec3(c.end, "the node scale")?;
    let w = r.f32(c.end, "the node rotation")?;
    let v = r.vec3(c.end, "the node rotation")?;
    if !(position.is_finite() && scale.is_finite() && v.is_finite() && w.is_finite()) {
        return Err(format!(
            "NODE at byte {} has a non-finite position, scale or rotation",
            c.start - 8
        ));
    }
    // Blitz3D turns vectors by the conjugate of the stored quaternion (its matrix of
    // (w, v) is the transpose of the usual one), which is what makes a stored yaw turn
    // +z toward −x as its RotateEntity does.
    let q = Quat::from_xyzw(-v.x, -v.y, -v.z, w);
    let rot = if q.length_squared() > 0.0 {
        Mat3::from_quat(q.normalize())
    } else {
        Mat3::IDENTITY
    };
    let local = Affine3A::from_mat3_translation(rot * Mat3::from_diagonal(scale), position);
    let world = parent * local;
    while r.pos < c.end {
        let child = r.chunk(c.end)?;
        match &child.tag {
            b"MESH" => mesh(r, &child, world, out, brushes)?,
            b"NODE" => node(r, &child, world, depth + 1, out, brushes)?,
            _ => {}
        }
        r.pos = child.end;
    }
    Ok(())
}

/// A `MESH`: brush id, one `VRTS`, then `TRIS` chunks indexing it.
fn mesh(
    r: &mut Reader,
    c: &Chunk,
    world: Affine3A,
    out: &mut MeshData,
    brushes: &mut Brushes,
) -> Result<(), String> {
    let id = r.i32(c.end, "the mesh brush id")?;
    let brush = brushes.colour(id, c.start - 8, "MESH")?;
    let base = out.positions.len();
    let mut vertices: Option<usize> = None;
    while r.pos < c.end {
        let child = r.chunk(c.end)?;
        match &child.tag {
            b"VRTS" => {
                if vertices.is_some() {
                    return Err(format!(
                        "a second VRTS at byte {} in one MESH; expected one",
                        child.start - 8
                    ));
                }
                vertices = Some(vrts(r, &child, world, out)?);
            }
            b"TRIS" => {
                let Some(n) = vertices else {
                    return Err(format!(
                        "TRIS at byte {} comes before the mesh's VRTS; expected VRTS first",
                        child.start - 8
                    ));
                };
                let first = out.triangles.len();
                let id = r.i32(child.end, "the TRIS brush id")?;
                let own = brushes.colour(id, child.start - 8, "TRIS")?;
                tris(r, &child, base, n, out)?;
                if let Some(colour) = own.or(brush) {
                    brushes.parts.push((first, out.triangles.len(), colour));
                }
            }
            _ => {}
        }
        r.pos = child.end;
    }
    Ok(())
}

/// A `VRTS`: the vertices, moved to the node's frame. Returns how many there were.
fn vrts(r: &mut Reader, c: &Chunk, world: Affine3A, out: &mut MeshData) -> Result<usize, String> {
    let flags = r.i32(c.end, "the VRTS flags")?;
    let sets = r.i32(c.end, "the VRTS texture coordinate set count")?;
    let size = r.i32(c.end, "the VRTS texture coordinate set size")?;
    if !(0..=8).contains(&sets) || !(0..=4).contains(&size) {
        return Err(format!(
            "VRTS at byte {} has {sets} texture coordinate sets of {size} floats; expected 0–8 sets of 0–4",
            c.start - 8
        ));
    }
    let mut floats = 3 + (sets * size) as usize;
    if flags & 1 != 0 {
        floats += 3;
    }
    if flags & 2 != 0 {
        floats += 4;
    }
    let stride = floats * 4;
    let bytes = c.end - r.pos;
    if !bytes.is_multiple_of(stride) {
        return Err(format!(
            "VRTS at byte {} holds {bytes} bytes of vertices, not a whole number of {stride}-byte vertices",
            c.start - 8
        ));
    }
    let n = bytes / stride;
    out.positions.reserve(n);
    // The second texture-coordinate set is the lightmap set, as Blitz3D's own
    // lightmapped meshes use it; its first two floats are (u, v).
    let uv1 = (sets >= 2 && size >= 2).then(|| {
        let before = 3 + 3 * (flags & 1) as usize + 4 * ((flags >> 1) & 1) as usize;
        (before + size as usize) * 4
    });
    if uv1.is_none() {
        out.missing_uvs();
    }
    for _ in 0..n {
        let start = r.pos;
        let p = r.vec3(c.end, "a vertex")?;
        let rest = r.bytes(stride - 12, c.end, "a vertex")?;
        out.positions.push(world.transform_point3(p));
        if let (Some(at), Some(set)) = (uv1, out.lightmap_uvs.as_mut()) {
            let f = |k: usize| {
                let o = at - 12 + 4 * k;
                f32::from_le_bytes([rest[o], rest[o + 1], rest[o + 2], rest[o + 3]])
            };
            set.uvs.push(Vec2::new(f(0), f(1)));
        }
        debug_assert_eq!(r.pos, start + stride);
    }
    Ok(n)
}

/// A `TRIS`'s triangles (after its brush id) indexing this mesh's `n` vertices.
fn tris(
    r: &mut Reader,
    c: &Chunk,
    base: usize,
    n: usize,
    out: &mut MeshData,
) -> Result<(), String> {
    let bytes = c.end - r.pos;
    if !bytes.is_multiple_of(12) {
        return Err(format!(
            "TRIS at byte {} holds {bytes} bytes of indices, not a whole number of 12-byte triangles",
            c.start - 8
        ));
    }
    for t in 0..bytes / 12 {
        let mut tri = [0u32; 3];
        for v in &mut tri {
            let i = r.i32(c.end, "a triangle")?;
            if i < 0 || i as usize >= n {
                return Err(format!(
                    "TRIS at byte {}: triangle {t} uses vertex {i}, but its VRTS has {n}",
                    c.start - 8
                ));
            }
            *v = (base + i as usize) as u32;
        }
        out.triangles.push(tri);
    }
    Ok(())
}
