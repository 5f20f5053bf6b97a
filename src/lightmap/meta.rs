//! What a lightmap file carries besides its lumels (docs/gis.md): one band or three, the
//! DEM's georeferencing moved onto the lumel grid, and which lumels are nodata. A
//! whole bake and `merge` of its parts build the same one, so both write the same
//! file.

use crate::lightmap::geotiff::lightmap_georeference;
use crate::scene::heightmap::{GeoReference, Heightmap};
use crate::scene::quantity::Quantity;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// How a lightmap is written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FileMeta {
    /// One band (the sky-view factor, insolation): the first channel, as grey.
    pub one_band: bool,
    /// The lumel grid's georeferencing (TIFF outputs).
    pub geo: Option<GeoReference>,
    /// The lumels whose patch touches a heightmap hole, and the value they are written
    /// as (TIFF outputs).
    pub nodata: Option<NodataLumels>,
}

/// Nodata lumels and their value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodataLumels {
    /// The input's GDAL_NODATA value; None: NaN.
    pub value: Option<f64>,
    /// Row-major, one flag a lumel.
    pub lumels: Vec<bool>,
}

impl NodataLumels {
    /// The value written: GDAL_NODATA's, else NaN.
    pub fn written(&self) -> f32 {
        self.value.map_or(f32::NAN, |v| v as f32)
    }
}

impl FileMeta {
    /// What a bake of `scene` with output `q` at `size` lumels writes.
    pub fn for_bake(scene: &Scene, q: Quantity, size: (u32, u32)) -> FileMeta {
        let hm = &scene.terrain.heightmap;
        let geo = hm
            .geo
            .as_ref()
            .and_then(|g| lightmap_georeference(g, [hm.width, hm.height], [size.0, size.1]));
        let nodata = (!hm.holes.is_empty()).then(|| NodataLumels {
            value: hm.nodata_value,
            lumels: hole_lumels(hm, size.0, size.1),
        });
        FileMeta {
            one_band: q.one_band(),
            geo,
            nodata,
        }
    }

    /// The nodata flags of the window `r` (U0, V0, W, H) of the `full_width`-wide
    /// lightmap this meta describes, row-major; empty without nodata.
    pub fn nodata_window(&self, full_width: u32, r: [u32; 4]) -> Vec<bool> {
        let Some(n) = &self.nodata else {
            return Vec::new();
        };
        let [u0, v0, w, h] = r;
        (v0..v0 + h)
            .flat_map(|v| (u0..u0 + w).map(move |u| (u, v)))
            .map(|(u, v)| n.lumels[(v * full_width + u) as usize])
            .collect()
    }
}

/// Which lumels of a W×H lightmap over `hm` have a patch touching a hole: lumel (u, v)
/// spans vertex columns [u·(n−1)/W, (u+1)·(n−1)/W] (docs/lumels.md), so its surface uses
/// the vertices from the floor of the first to the ceiling of the second.
pub fn hole_lumels(hm: &Heightmap, w: u32, h: u32) -> Vec<bool> {
    let (n, m) = (hm.width, hm.height);
    // Summed-area table of the hole mask: any rectangle's count in four lookups.
    let mut sat = vec![0u32; (n + 1) * (m + 1)];
    for j in 0..m {
        for i in 0..n {
            let hole = hm.holes.get(j * n + i).copied().unwrap_or(false) as u32;
            sat[(j + 1) * (n + 1) + i + 1] =
                hole + sat[j * (n + 1) + i + 1] + sat[(j + 1) * (n + 1) + i] - sat[j * (n + 1) + i];
        }
    }
    let span = |k: u32, cells: usize, lumels: u32| {
        let a = k as f64 * cells as f64 / lumels as f64;
        let b = (k + 1) as f64 * cells as f64 / lumels as f64;
        (a.floor() as usize, (b.ceil() as usize).min(cells))
    };
    let mut out = Vec::with_capacity((w * h) as usize);
    for v in 0..h {
        let (j0, j1) = span(v, m - 1, h);
        for u in 0..w {
            let (i0, i1) = span(u, n - 1, w);
            let at = |i: usize, j: usize| sat[j * (n + 1) + i];
            let count = at(i1 + 1, j1 + 1) + at(i0, j0) - at(i0, j1 + 1) - at(i1 + 1, j0);
            out.push(count > 0);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::heightmap::SampleKind;

    #[test]
    fn a_hole_marks_the_lumels_whose_patch_uses_it() {
        // 5×5 vertices (4×4 cells), a hole at vertex (2, 1); 4×4 lumels, a cell each:
        // the cells around that vertex are (1..=2, 0..=1).
        let mut holes = vec![false; 25];
        holes[5 + 2] = true;
        let hm = Heightmap {
            width: 5,
            height: 5,
            values: vec![0.0; 25],
            kind: SampleKind::Elevation,
            geo: None,
            nodata_value: None,
            holes,
        };
        let m = hole_lumels(&hm, 4, 4);
        let marked: Vec<(u32, u32)> = (0..16)
            .filter(|&k| m[k as usize])
            .map(|k| (k % 4, k / 4))
            .collect();
        assert_eq!(marked, vec![(1, 0), (2, 0), (1, 1), (2, 1)]);
    }
}
