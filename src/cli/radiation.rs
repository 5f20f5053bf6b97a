//! `lumel bake` of `output = radiation` (SPEC §11): the cpu bakes the five bands, written
//! as EXR channels or GeoTIFF bands with the DEM's georeferencing.

use super::bake::{print_phases, progress_bar, stage_stats};
use anyhow::{Context, Result};
use lumel::bake::region::Region;
use lumel::bake::{ms_since, Backend, BakeOptions, Phase};
use lumel::lightmap::meta::FileMeta;
use lumel::lightmap::output::Outputs;
use lumel::lightmap::part::{crop_bands, Lumels, Part};
use lumel::scene::Scene;
use std::path::Path;
use std::time::Instant;

/// One radiation bake as the command line asked for it.
pub struct Job<'a> {
    pub scene: &'a Scene,
    pub opts: &'a BakeOptions,
    pub out: &'a Path,
    /// EXR (else float TIFF).
    pub exr: bool,
    /// The bands' georeferencing and nodata.
    pub meta: &'a FileMeta,
    pub stats: Option<&'a Path>,
    /// `--region` or `--tiles` asked for a part: its window and the blur merge applies.
    pub part: Option<(Region, f32)>,
    pub quiet: bool,
    pub verbose: bool,
}

impl Job<'_> {
    /// Refuses what radiation does not do yet, bakes, writes and prints the summary.
    pub fn run(&self, start: Instant, load_ms: f64) -> Result<bool> {
        let o = self.opts;
        let refuse = |what: String| Err(lumel::Error::Usage(what).into());
        if o.backend == Backend::Vulkan {
            return refuse(format!(
                "{}: `output = radiation` is baked by the cpu alone in this version; expected --backend cpu or auto",
                self.scene.path.display()
            ));
        }
        let bar = progress_bar(self.quiet, o.size.1 as u64);
        if o.backend == Backend::Auto && !self.quiet {
            bar.suspend(|| eprintln!("note: auto: cpu baker (radiation is the cpu's alone)"));
        }
        let mut out = super::guarded("baking", || {
            lumel::radiation::bake(self.scene, o, load_ms, &bar).map_err(Into::into)
        })
        .context("baking")?;
        bar.finish_and_clear();
        let t = Instant::now();
        let mut outputs = Outputs::new();
        match self.part {
            Some((r, blur)) => {
                let header = super::bake::part_header(
                    self.scene,
                    o,
                    out.stats.backend_name(),
                    (r, blur),
                    self.meta,
                );
                let part = Part {
                    header,
                    lumels: Lumels::Bands(crop_bands(&out.bands, r)),
                };
                outputs
                    .stage(self.out, |tmp| lumel::lightmap::part::encode(&part, tmp))
                    .context("writing the part")?;
            }
            None => lumel::lightmap::bands::stage(
                &mut outputs,
                &out.bands,
                self.out,
                self.exr,
                self.meta,
            )
            .context("writing the radiation")?,
        }
        out.stats.phases_ms.set(Phase::Write, ms_since(t));
        out.stats.total_ms = ms_since(start);
        stage_stats(&mut outputs, self.stats, &out.stats)?;
        outputs.commit().context("writing the radiation")?;
        if self.verbose {
            print_phases(&out.stats);
        }
        if let Some((r, _)) = self.part {
            outln!(
                "{}: part {} of a {}x{} radiation bake, cpu backend, {:.0} ms, {} sun samples",
                self.out.display(),
                r.text(),
                o.size.0,
                o.size.1,
                out.stats.total_ms,
                out.stats.sun_samples
            );
            return Ok(true);
        }
        let mean = |b: usize| {
            let v = out.bands.band(b);
            v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
        };
        outln!(
            "{}: {}x{} lumels, radiation (global, beam, diffuse, reflected, hours), cpu backend, {:.0} ms, {} sun samples; mean global {:.0} Wh/m², {:.1} sun hours",
            self.out.display(),
            out.bands.width,
            out.bands.height,
            out.stats.total_ms,
            out.stats.sun_samples,
            mean(0),
            mean(4)
        );
        Ok(true)
    }
}
