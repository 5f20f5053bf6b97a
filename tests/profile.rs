//! `lumel profile` on a tiny scene: every backend, sane phases, readback bytes.

use crate::common::*;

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
        for p in lumel::tools::profile::PHASES {
            let s = &b["phases_ms"][p.name()];
            assert!(s["min"].as_f64().unwrap() <= s["median"].as_f64().unwrap());
            assert!(s["median"].as_f64().unwrap() <= s["max"].as_f64().unwrap());
        }
    }
    assert_eq!(backends[0]["bytes_read_back"], 24 * 16 * 12);
    // Readback moves every frame: 4 bytes a pixel besides the lightmap.
    let rb = backends[1]["bytes_read_back"].as_u64().unwrap();
    assert_eq!(
        rb,
        backends[1]["pixels"].as_u64().unwrap() * 4 + 24 * 16 * 12
    );
    assert!(rb > 10 * 24 * 16 * 12, "{rb}");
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

/// The text of every `<text>` element of an SVG, trimmed.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let (_, rest) = t.split_once('>')?;
            Some(rest.split("</text>").next()?.trim().to_string())
        })
        .collect()
}

#[test]
fn sweeps_write_a_csv_row_per_backend_and_value_and_a_labelled_chart() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("h.png"), 17, 17, |i, j| {
        ((i * 5 + j * 3) % 7) as f64 / 6.0
    });
    let scene = write_scene(
        d,
        "tiny",
        "size = 32\nheightmap = h.png\nheight = 4",
        &(sky([90, 90, 90]) + &sun(40.0, 20.0, [255, 255, 255])),
    );
    let backends = if have_device() { "gpu,cpu" } else { "cpu" };
    for (sweep, values) in [
        ("meshes=0,3,12", [0u32, 3, 12]),
        ("terrain=9,17,33", [9, 17, 33]),
    ] {
        let csv = d.join("s.csv");
        let chart = d.join("s.svg");
        run_ok(&[
            "profile",
            scene.to_str().unwrap(),
            "--sweep",
            sweep,
            "--runs",
            "1",
            "--size",
            "16",
            "--sky-samples",
            "2",
            "--backends",
            backends,
            "--csv",
            csv.to_str().unwrap(),
            "--chart",
            chart.to_str().unwrap(),
        ]);
        let text = std::fs::read_to_string(&csv).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(&header[..3], ["param", "value", "backend"]);
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let n_backends = backends.split(',').count();
        assert_eq!(lines.len(), 1 + values.len() * n_backends, "{text}");
        let param = sweep.split('=').next().unwrap();
        for (k, v) in values.iter().enumerate() {
            for line in &lines[1 + k * n_backends..1 + (k + 1) * n_backends] {
                // The device column may hold commas (quoted): read it as CSV.
                let f = lumel::tools::csv::split(line);
                assert_eq!(f.len(), header.len(), "{line}");
                assert_eq!(f[0], param);
                assert_eq!(f[1], v.to_string());
                let total: f64 = f[col("total_median_ms")].parse().unwrap();
                assert!(total > 0.0, "{line}");
                // Mesh triangles: none in a terrain sweep; 152–320 per mesh in a mesh sweep.
                let tris: u64 = f[col("mesh_triangles")].parse().unwrap();
                if param == "meshes" {
                    assert!(tris >= 150 * *v as u64 && tris <= 400 * *v as u64, "{line}");
                } else {
                    assert_eq!(tris, 0, "{line}");
                }
            }
        }
        let svg = std::fs::read_to_string(&chart).unwrap();
        assert!(
            svg.starts_with("<svg") || svg.contains("<svg"),
            "not an SVG"
        );
        assert!(svg.contains("bake time, median (ms)"), "no y label");
        let x_label = if param == "meshes" {
            "meshes ("
        } else {
            "heightmap side"
        };
        assert!(svg.contains(x_label), "no x label");
        for v in values {
            assert!(
                svg_texts(&svg).contains(&v.to_string()),
                "no tick label {v}"
            );
        }
        // The chart drawn again from the CSV alone has the same ticks and series.
        let again = d.join("again.svg");
        run_ok(&[
            "profile",
            "--replot",
            csv.to_str().unwrap(),
            "--chart",
            again.to_str().unwrap(),
        ]);
        let svg2 = std::fs::read_to_string(&again).unwrap();
        for v in values {
            assert!(
                svg_texts(&svg2).contains(&v.to_string()),
                "replot: no tick label {v}"
            );
        }
        for b in backends.split(',') {
            let label = if b == "cpu" {
                "cpu".to_string()
            } else {
                format!("vulkan-{b}")
            };
            assert!(svg2.contains(&label), "replot: no series {label}");
        }
    }
    // A malformed sweep is a usage error.
    for bad in [
        "trees=1,2",
        "meshes=",
        "terrain=1",
        "meshes=a",
        "lamps=-1",
        "sun=0",
    ] {
        let o = run(&["profile", scene.to_str().unwrap(), "--sweep", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("expected terrain="));
    }
    // A sun sweep over a scene without a sun path is a usage error.
    let o = run(&["profile", scene.to_str().unwrap(), "--sweep", "sun=4,8"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs a scene with a sun path"));
}

#[test]
fn the_lamp_sweep_costs_more_rays_with_more_lamps() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_heightmap(&d.join("h.png"), 17, 17, |i, j| ((i + j) % 5) as f64 / 4.0);
    let scene = write_scene(
        d,
        "lamps",
        "size = 32\nheightmap = h.png\nheight = 4",
        "[light]\ntype = 3\nx = 16\ny = 8\nz = 16\n",
    );
    let csv = d.join("l.csv");
    run_ok(&[
        "profile",
        scene.to_str().unwrap(),
        "--sweep",
        "lamps=1,4",
        "--runs",
        "1",
        "--size",
        "8",
        "--backends",
        "cpu",
        "--csv",
        csv.to_str().unwrap(),
        "--chart",
        d.join("l.svg").to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let rays = |line: &str| -> u64 {
        lumel::tools::csv::split(line)[header.iter().position(|h| *h == "rays").unwrap()]
            .parse()
            .unwrap()
    };
    assert_eq!(lines.len(), 3, "{text}");
    // Four lamps trace about four times the segments of one (each lumel, every lamp;
    // shadows differ from lamp to lamp, so not exactly).
    let (one, four) = (rays(lines[1]), rays(lines[2]));
    assert!(four > 2 * one && four < 8 * one, "{one} {four}");
    assert!(std::fs::read_to_string(d.join("l.svg"))
        .unwrap()
        .contains("lamps (point lights)"));
}

#[test]
fn quality_sweep_reports_time_and_error_against_reference_per_backend_and_quality() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Steps: sharp shadow edges, so the qualities' errors differ.
    write_heightmap(&d.join("h.png"), 17, 17, |i, _| ((i / 4) % 2) as f64);
    let scene = write_scene(
        d,
        "steps",
        "size = 32\nheightmap = h.png\nheight = 3",
        &(sky([90, 90, 90]) + &sun(35.0, 80.0, [255, 255, 255])),
    );
    let backends = if have_device() {
        "gpu,readback,cpu"
    } else {
        "cpu"
    };
    let (csv, chart) = (d.join("q.csv"), d.join("q.svg"));
    run_ok(&[
        "profile",
        scene.to_str().unwrap(),
        "--sweep",
        "quality=draft,high",
        "--runs",
        "1",
        "--size",
        "24",
        "--backends",
        backends,
        "--csv",
        csv.to_str().unwrap(),
        "--chart",
        chart.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<&str>> = rows.map(|l| l.split(',').collect()).collect();
    let n = backends.split(',').count();
    assert_eq!(rows.len(), 2 * n, "{text}");
    let mae = |backend: &str, q: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| r[col("backend")] == backend && r[col("quality")] == q)
            .unwrap_or_else(|| panic!("no row {backend} {q}: {text}"));
        assert!(r[col("total_median_ms")].parse::<f64>().unwrap() > 0.0);
        // The bounds are promised on the shipped scenes at 256²; here the column must
        // say what the numbers say.
        let f = |c: &str| r[col(c)].parse::<f64>().unwrap();
        let within = f("mae") <= f("bound_mae") && f("p99") <= f("bound_p99");
        assert_eq!(r[col("within_bound")], within.to_string(), "{r:?}");
        f("mae")
    };
    for b in backends.split(',') {
        let label = if b == "cpu" {
            "cpu".to_string()
        } else {
            format!("vulkan-{b}")
        };
        let (draft, high) = (mae(&label, "draft"), mae(&label, "high"));
        // Against a converged reference, high is closer than draft, and not exact.
        assert!(
            high < draft && high > 0.0,
            "{label}: high {high} draft {draft}"
        );
    }
    if n == 3 {
        // The two reductions give identical lightmaps, so identical errors.
        assert_eq!(mae("vulkan-gpu", "draft"), mae("vulkan-readback", "draft"));
    }
    let svg = std::fs::read_to_string(&chart).unwrap();
    assert!(svg.contains("mean |Δ| against reference") || svg.contains("mean |&#916;|"));
    assert!(svg.contains("bake time, median (ms)"));
    for q in ["draft", "high"] {
        assert!(svg_texts(&svg).iter().any(|t| t == q), "no point label {q}");
    }
    // `reference` cannot be swept (it is what the others are measured against).
    let o = run(&[
        "profile",
        scene.to_str().unwrap(),
        "--sweep",
        "quality=reference",
    ]);
    assert_eq!(o.status.code(), Some(2));
}
