//! quadraster and wgpu agree on every scene in `scenes/` within the tolerances of
//! `crosscheck::compare` (each justified there). Scenes render at 320x240 at most, so
//! the whole run stays within seconds on lavapipe.

use std::path::PathBuf;

use crosscheck::agreement::{test_size, MAX_SIZE};
use crosscheck::gpu::GpuContext;
use quadraster::shading::specular_aa::SpecularAa;

fn scenes() -> Vec<PathBuf> {
    let v = crosscheck::agreement::top_level_scenes().unwrap();
    assert!(!v.is_empty(), "no top-level scenes");
    v
}

/// Every specular antialiasing method (the general shading path: the matrix-form
/// NDF and Smith, the filters from fine derivatives, the per-quad tangent frame),
/// each set on every material of every top-level scene and of the two glossy
/// specular scenes. `SpecularAa::None` on these GGX isotropic materials is the
/// original path, which `every_scene_agrees_with_wgpu` covers.
#[test]
fn every_specular_aa_method_agrees_with_wgpu() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    // Every filter of the one list (None is the original path, covered above).
    let methods: Vec<SpecularAa> = SpecularAa::ALL
        .into_iter()
        .filter(|m| !m.is_none())
        .collect();
    assert_eq!(methods.len(), 5);
    let mut paths = scenes();
    let specular = paths[0].parent().unwrap().join("specular");
    paths.push(specular.join("glossy_teapot.toml"));
    paths.push(specular.join("far_spheres.toml"));
    let mut failed = Vec::new();
    let mut table = Vec::new();
    for path in &paths {
        let loaded = quadraster::scene::load(path).unwrap();
        let (w, h) = test_size(&loaded);
        let base = crosscheck::frame::resized(&loaded, Some(w), Some(h));
        let file = path.file_name().unwrap().to_string_lossy().into_owned();
        let methods: Vec<SpecularAa> = if file == "glossy_teapot.toml" || file == "far_spheres.toml"
        {
            // Their own original path too (not a top-level scene).
            std::iter::once(SpecularAa::None)
                .chain(methods.iter().copied())
                .collect()
        } else {
            methods.to_vec()
        };
        for method in methods {
            let mut scene = base.clone();
            // Smooth materials only: glint materials keep their own setting. Glints
            // combined with NDF filtering are not ported (docs/cross-check.md, "Known
            // gaps"): on the default scene's glitter sphere every filter exceeds the
            // glint budgets, while unfiltered it agrees (`every_scene_agrees_with_wgpu`).
            for m in &mut scene.materials {
                if m.glints.is_none() {
                    m.specular_aa = method;
                }
            }
            let name = format!("{file} [{}]", method.name());
            let (report, _) = crosscheck::check_loaded(&gpu, &name, &scene).unwrap();
            eprintln!("{report}");
            let c = &report.colour;
            table.push(format!(
                "| {} | {} | {} | {:.2e} | {:.3} | {} | {} | {} | {:.2e} | {} |",
                file,
                method.name(),
                c.pixels,
                c.max_rel,
                c.max_ratio,
                c.over_tol,
                c.off_by_one,
                c.off_by_more,
                c.max_filter_rel,
                c.branch_differs
            ));
            assert!(report.coverage.both > 1000, "{name}: too little drawn");
            for f in report.failures() {
                failed.push(format!("{name}: {f}"));
            }
        }
    }
    eprintln!(
        "| scene | method | px | max rel | max err/tol | over | 8-bit off by 1 | off by >1 | filter term rel | branch differs |"
    );
    eprintln!("|---|---|---|---|---|---|---|---|---|---|");
    for row in &table {
        eprintln!("{row}");
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}

#[test]
fn every_scene_agrees_with_wgpu() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let mut failed = Vec::new();
    for path in scenes() {
        let scene = quadraster::scene::load(&path).unwrap();
        // Keep the aspect: scale both sides down by the same factor.
        let (w, h) = test_size(&scene);
        let (report, _) = crosscheck::check_scene(&gpu, &path, Some(w), Some(h)).unwrap();
        eprintln!("{report}");
        assert!(
            report.coverage.both > 1000,
            "{}: too little drawn",
            report.scene
        );
        for f in report.failures() {
            failed.push(format!("{}: {f}", report.scene));
        }
    }
    // Edges through pixel centres, where only the fill rule decides.
    let (report, _) = crosscheck::check_scene(
        &gpu,
        std::path::Path::new(crosscheck::synthetic::FILL_RULE),
        Some(MAX_SIZE.0),
        Some(MAX_SIZE.1),
    )
    .unwrap();
    eprintln!("{report}");
    assert!(report.coverage.both > 3000, "fill-rule: too little drawn");
    for f in report.failures() {
        failed.push(format!("{}: {f}", report.scene));
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}
