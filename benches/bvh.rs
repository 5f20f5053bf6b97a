//! `cargo bench --bench bvh`: the cpu baker's mesh occlusion query on the rays a bake
//! of `scenes/forest.ini` traces (128² terrain points toward the sun and the 32 sky
//! directions): build time and the median of 5 traces, checked against testing every
//! triangle on a sample of the rays.

use lumel::cpu::bvh::{any_triangle_hit, Bvh};
use lumel::geometry::terrain::Terrain;
use lumel::scene::lighting::sky_directions;
use lumel::scene::Scene;
use std::time::Instant;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/forest.ini");
    let scene = Scene::load(&path).expect("scenes/forest.ini loads");
    let tris = scene.mesh_triangles();
    let terrain = Terrain::from_spec(&scene.terrain);
    let sun = scene
        .lights
        .iter()
        .find_map(|l| l.toward_light())
        .expect("a sun");
    let mut dirs = sky_directions(32);
    dirs.push(sun);
    let mut rays = Vec::new();
    for j in 0..128 {
        for i in 0..128 {
            let (x, z) = ((i as f32 + 0.5) * 2.0, (j as f32 + 0.5) * 2.0);
            terrain.for_each_piece(x, z, |p, _| {
                for d in &dirs {
                    if p.normal.dot(*d) > 0.0 {
                        rays.push((p.position + p.normal * 1e-3, *d));
                    }
                }
            });
        }
    }
    let t = Instant::now();
    let bvh = Bvh::build(&tris);
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    let sample: Vec<_> = rays.iter().step_by(97).collect();
    let wrong = sample
        .iter()
        .filter(|(o, d)| bvh.occluded(*o, *d) != any_triangle_hit(&tris, *o, *d))
        .count();
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            let n = rays.iter().filter(|(o, d)| bvh.occluded(*o, *d)).count();
            std::hint::black_box(n);
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let hits = rays.iter().filter(|(o, d)| bvh.occluded(*o, *d)).count();
    println!(
        "{} triangles ({} meshes), {} rays, {hits} occluded by meshes",
        tris.len(),
        scene.meshes.len(),
        rays.len()
    );
    println!(
        "build {build_ms:.1} ms, trace median {:.1} ms (min {:.1}, max {:.1}): {:.2} M rays/s, one thread",
        times[2],
        times[0],
        times[4],
        rays.len() as f64 / times[2] / 1e3
    );
    println!(
        "brute-force check on {} rays: {wrong} disagree",
        sample.len()
    );
    assert_eq!(wrong, 0);
}
