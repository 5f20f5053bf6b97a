//! `cargo bench --bench bvh`: lumel's own BVH against the obvhs crate (CWBVH, SIMD
//! traversal) on the occlusion rays a cpu bake of `scenes/forest.ini` traces: from
//! terrain points toward the sun and the 32 sky directions. Prints the median of 5
//! timings of each, and checks both give the same answer for every ray.

use glam::Vec3;
use lumel::bvh::Bvh;
use lumel::lighting::sky_directions;
use lumel::scene::Scene;
use lumel::terrain::Terrain;
use std::time::{Duration, Instant};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/forest.ini");
    let scene = Scene::load(&path).expect("scenes/forest.ini loads");
    let tris = scene.mesh_triangles();
    let terrain = Terrain::from_spec(&scene.terrain);
    // Rays: a 128² grid of surface points, each toward the sun and every sky direction.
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
    println!(
        "{} triangles ({} meshes), {} rays",
        tris.len(),
        scene.meshes.len(),
        rays.len()
    );

    let t = Instant::now();
    let ours = Bvh::build(&tris);
    let build_ours = t.elapsed().as_secs_f64() * 1e3;
    let otris: Vec<obvhs::triangle::Triangle> = tris
        .iter()
        .map(|t| obvhs::triangle::Triangle {
            v0: obvhs_vec(t[0]),
            v1: obvhs_vec(t[1]),
            v2: obvhs_vec(t[2]),
        })
        .collect();
    let t = Instant::now();
    let theirs = obvhs::cwbvh::builder::build_cwbvh_from_tris(
        &otris,
        obvhs::BvhBuildParams::medium_build(),
        &mut Duration::default(),
    );
    let build_theirs = t.elapsed().as_secs_f64() * 1e3;

    let occluded_theirs = |o: Vec3, d: Vec3| -> bool {
        let ray = obvhs::ray::Ray::new_inf(obvhs_vec(o), obvhs_vec(d));
        !theirs.ray_traverse_miss(ray, |r, id| {
            otris[theirs.primitive_indices[id] as usize].intersect(r)
        })
    };
    let mut disagree = 0;
    let mut hits = 0;
    for &(o, d) in &rays {
        let a = ours.occluded(o, d);
        hits += a as usize;
        if a != occluded_theirs(o, d) {
            disagree += 1;
        }
    }
    let time = |f: &dyn Fn(Vec3, Vec3) -> bool| -> f64 {
        median(
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    let n = rays.iter().filter(|(o, d)| f(*o, *d)).count();
                    std::hint::black_box(n);
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect(),
        )
    };
    let ms_ours = time(&|o, d| ours.occluded(o, d));
    let ms_theirs = time(&occluded_theirs);
    let m = rays.len() as f64 / 1e3;
    println!(
        "occluded: {hits} of {} rays; answers differ on {disagree}",
        rays.len()
    );
    println!(
        "lumel::bvh  build {build_ours:8.1} ms   trace {ms_ours:8.1} ms   {:6.2} M rays/s",
        m / ms_ours
    );
    println!(
        "obvhs CWBVH build {build_theirs:8.1} ms   trace {ms_theirs:8.1} ms   {:6.2} M rays/s",
        m / ms_theirs
    );
    println!("obvhs / lumel trace time: {:.2}", ms_theirs / ms_ours);
}

fn obvhs_vec(v: Vec3) -> glam034::Vec3A {
    glam034::Vec3A::new(v.x, v.y, v.z)
}
