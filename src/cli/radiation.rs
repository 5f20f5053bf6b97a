//! `lumel bake` of `output = radiation` (SPEC §11): the cpu bakes the five bands, written
//! as EXR channels or GeoTIFF bands with the DEM's georeferencing.

use super::bake::{print_phases, progress_bar, stage_stats};
use anyhow::{Context, Result};
use lumel::bake::{ms_since, Backend, BakeOptions, Phase};
use lumel::lightmap::meta::FileMeta;
use lumel::lightmap::output::Outputs;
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
    /// `--region` or `--tiles` asked for a part.
    pub part: bool,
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
        if self.part {
            return refuse(format!(
                "{}: `output = radiation` is not baked in parts (--region, --tiles) in this version; expected a whole bake",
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
        lumel::lightmap::bands::stage(&mut outputs, &out.bands, self.out, self.exr, self.meta)
            .context("writing the radiation")?;
        out.stats.phases_ms.set(Phase::Write, ms_since(t));
        out.stats.total_ms = ms_since(start);
        stage_stats(&mut outputs, self.stats, &out.stats)?;
        outputs.commit().context("writing the radiation")?;
        if self.verbose {
            print_phases(&out.stats);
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
