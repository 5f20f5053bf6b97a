//! `lumel profile` on a tiny scene: every backend, sane phases, readback bytes.

mod common;
use common::*;

#[test]
fn profile_runs_every_backend_with_consistent_phases() {
    if !have_device() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(&dir.path().join("h.png"), 17, 17, |i, j| {
        ((i * 7 + j * 3) % 11) as f64 / 10.0
    });
    let scene = write_scene(
        dir.path(),
        "tiny",
        "size = 32\nheightmap = h.png\nheight = 4",
        &(sky([90, 90, 90]) + &sun(40.0, 20.0, [255, 255, 255])),
    );
    let o = run_ok(&[
        "profile",
        scene.to_str().unwrap(),
        "--runs",
        "2",
        "--size",
        "24x16",
        "--sky-samples",
        "4",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let backends = v["backends"].as_array().unwrap();
    let labels: Vec<&str> = backends
        .iter()
        .map(|b| b["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["vulkan-gpu", "vulkan-readback", "cpu"]);
    for b in backends {
        let runs = b["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 2);
        for r in runs {
            let phases = r["phases_ms"].as_object().unwrap();
            let sum: f64 = phases.values().map(|x| x.as_f64().unwrap()).sum();
            assert!(phases.values().all(|x| x.as_f64().unwrap() >= 0.0), "{r}");
            assert!(
                sum <= r["total_ms"].as_f64().unwrap() + 1e-6,
                "{} > {}",
                sum,
                r["total_ms"]
            );
        }
        for p in lumel::profile::PHASES {
            let s = &b["phases_ms"][p];
            assert!(s["min"].as_f64().unwrap() <= s["median"].as_f64().unwrap());
            assert!(s["median"].as_f64().unwrap() <= s["max"].as_f64().unwrap());
        }
    }
    assert_eq!(backends[0]["bytes_read_back"], 24 * 16 * 12);
    assert!(backends[1]["bytes_read_back"].as_u64().unwrap() > 100 * 24 * 16 * 12);
    assert!(backends[2]["rays"].as_u64().unwrap() > 0);
    assert!(v["ratio_readback_over_gpu"].as_f64().unwrap() > 0.0);
    // The table form names every phase.
    let o = run_ok(&[
        "profile",
        scene.to_str().unwrap(),
        "--runs",
        "1",
        "--size",
        "8",
        "--sky-samples",
        "2",
        "--backends",
        "cpu,gpu",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    for p in [
        "prepare",
        "render",
        "transfer",
        "evaluate",
        "write",
        "total",
        "cpu / gpu",
    ] {
        assert!(text.contains(p), "{p} missing in\n{text}");
    }
}
