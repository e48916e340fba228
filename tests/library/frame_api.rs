//! The prepared renderer's frame calls against the one-shot `render::render` and the
//! documented tone map: the same bytes, whatever the reuse, layout or thread count.

use crate::common;

use quadraster::render::FrameOptions;
use quadraster::render::{render, PixelLayout, RenderOptions, Renderer};
use quadraster::resolve::{to_rgb8, Encoding};
use quadraster::scene::Scene;
use quadraster::target::Image;

/// Scenes that cover the original and general paths, textures, normal maps (Toksvig
/// and LEAN) and glints, at sizes that are not multiples of the 64-pixel tile.
fn scenes() -> Vec<(&'static str, Scene)> {
    let mut out = Vec::new();
    for name in [
        "default.toml",
        "checker_plane.toml",
        "specular/normal_mapped.toml",
        "perf/snow.toml",
        "perf/fullscreen_grazing.toml",
    ] {
        let mut s = common::load_scene(name);
        s.width = 150;
        s.height = 97;
        out.push((name, s));
    }
    out
}

#[test]
fn srgb8_frames_are_the_tone_map_of_render_bit_for_bit() {
    for (name, scene) in scenes() {
        for exposure in [1.0f32, 2.5] {
            let opts = RenderOptions {
                frame: FrameOptions {
                    exposure,
                    ..Default::default()
                },
                ..RenderOptions::default()
            };
            let want = to_rgb8(
                &render(&scene, &opts).unwrap().data,
                Encoding::Radiance { exposure },
            );
            let mut r = Renderer::new(&scene).unwrap();
            let (w, h) = (scene.width as usize, scene.height as usize);
            let mut rgb = vec![0u8; w * h * 3];
            let mut rgba = vec![7u8; w * h * 4];
            // Twice each: the second frame reuses the target and the draw buffers.
            for _ in 0..2 {
                r.render_srgb8_into(&opts, PixelLayout::Rgb8, &mut rgb)
                    .unwrap();
                assert!(
                    rgb == want.as_raw()[..],
                    "{name}: RGB8 frame differs from to_rgb8(render)"
                );
                r.render_srgb8_into(&opts, PixelLayout::Rgba8, &mut rgba)
                    .unwrap();
                for (px, (a, b)) in rgba
                    .chunks_exact(4)
                    .zip(want.as_raw().chunks_exact(3))
                    .enumerate()
                {
                    assert!(
                        a[..3] == b[..] && a[3] == 255,
                        "{name}: RGBA8 pixel {px}: {a:?} vs {b:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn float_frames_equal_render_and_survive_reuse() {
    for (name, scene) in scenes() {
        let want = render(&scene, &RenderOptions::default()).unwrap().data;
        let mut r = Renderer::new(&scene).unwrap();
        let mut img = Image::new(3, 2, [9.0; 4]);
        for round in 0..2 {
            let stats = r.render_into(&RenderOptions::default(), &mut img).unwrap();
            assert!(img == want, "{name}: frame {round} differs from render()");
            assert!(stats.quads.quads_shaded > 0, "{name}");
        }
        // A debug view in between leaves the colour frames as they were.
        let depth = RenderOptions {
            view: quadraster::views::View::Depth,
            ..RenderOptions::default()
        };
        r.render(&depth).unwrap();
        let helpers = RenderOptions {
            view: quadraster::views::View::Helpers,
            ..RenderOptions::default()
        };
        r.render(&helpers).unwrap();
        r.render_into(&RenderOptions::default(), &mut img).unwrap();
        assert!(img == want, "{name}: after debug views");
    }
}

#[test]
fn jitter_and_camera_changes_do_not_stick() {
    let (_, scene) = scenes().remove(0);
    let plain = render(&scene, &RenderOptions::default()).unwrap().data;
    let jittered = RenderOptions {
        frame: FrameOptions {
            jitter: [0.25, -0.125],
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    let want_jittered = render(&scene, &jittered).unwrap().data;
    assert!(want_jittered != plain, "the jitter moves the image");
    let mut r = Renderer::new(&scene).unwrap();
    let mut img = Image::new(1, 1, [0.0; 4]);
    r.render_into(&jittered, &mut img).unwrap();
    assert!(img == want_jittered);
    r.render_into(&RenderOptions::default(), &mut img).unwrap();
    assert!(img == plain, "a frame without jitter after a jittered one");
    // Another camera, then the scene's again.
    let mut moved = scene.camera;
    moved.eye += glam::Vec3::new(0.3, 0.1, 0.0);
    let mut other = scene.clone();
    other.camera = moved;
    let want_moved = render(&other, &RenderOptions::default()).unwrap().data;
    r.set_camera(moved);
    r.render_into(&RenderOptions::default(), &mut img).unwrap();
    assert!(
        img == want_moved,
        "set_camera draws what a scene with that camera draws"
    );
    r.set_camera(scene.camera);
    r.render_into(&RenderOptions::default(), &mut img).unwrap();
    assert!(img == plain);
}

#[test]
fn frames_are_identical_on_one_two_and_five_threads() {
    let (_, scene) = scenes().remove(3);
    let mut r = Renderer::new(&scene).unwrap();
    let n = scene.width as usize * scene.height as usize * 3;
    let mut frames = Vec::new();
    for threads in [1, 2, 5] {
        let mut rgb = vec![0u8; n];
        let opts = RenderOptions {
            frame: FrameOptions {
                threads: Some(threads),
                ..Default::default()
            },
            ..RenderOptions::default()
        };
        r.render_srgb8_into(&opts, PixelLayout::Rgb8, &mut rgb)
            .unwrap();
        frames.push(rgb);
    }
    assert!(frames[0] == frames[1] && frames[1] == frames[2]);
}

#[test]
fn bad_frame_calls_are_errors_naming_the_parameter() {
    let (_, scene) = scenes().remove(0);
    let mut r = Renderer::new(&scene).unwrap();
    let mut short = vec![0u8; 10];
    let e = r
        .render_srgb8_into(&RenderOptions::default(), PixelLayout::Rgba8, &mut short)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("out") && e.contains("58200") && e.contains("10"),
        "{e}"
    );
    let depth = RenderOptions {
        view: quadraster::views::View::Depth,
        ..RenderOptions::default()
    };
    let e = r
        .render_into(&depth, &mut Image::new(1, 1, [0.0; 4]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("view") && e.contains("depth"), "{e}");
    let zero = RenderOptions {
        frame: FrameOptions {
            threads: Some(0),
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    let e = r.render(&zero).unwrap_err().to_string();
    assert!(e.contains("threads"), "{e}");
    let mut rgb = vec![0u8; 150 * 97 * 3];
    let dark = RenderOptions {
        frame: FrameOptions {
            exposure: f32::NAN,
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    let e = r
        .render_srgb8_into(&dark, PixelLayout::Rgb8, &mut rgb)
        .unwrap_err()
        .to_string();
    assert!(e.contains("exposure"), "{e}");
}

#[test]
fn the_prepared_scene_lists_every_file_it_read() {
    let scene = common::load_scene("specular/normal_mapped.toml");
    let r = Renderer::new(&scene).unwrap();
    let files = r.prepared().files();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.contains(&"normal_mapped.toml".to_string()),
        "{names:?}"
    );
    assert!(names.contains(&"bumps_normal.png".to_string()), "{names:?}");
    assert!(files.iter().all(|f| f.is_file()), "{files:?}");
    assert_eq!(quadraster::render::scene_files(&scene), files);
}

#[test]
fn a_frame_with_nothing_to_draw_is_the_background() {
    let (_, mut scene) = scenes().remove(0);
    let mut r0 = Renderer::new(&scene).unwrap();
    let mut img = Image::new(1, 1, [0.0; 4]);
    // A drawn frame first, so the kept target holds something other than the clear.
    r0.render_into(&RenderOptions::default(), &mut img).unwrap();
    drop(r0);
    scene.objects.clear();
    let mut r = Renderer::new(&scene).unwrap();
    let bg = scene.background;
    let want = to_rgb8(
        &Image::new(scene.width, scene.height, [bg.x, bg.y, bg.z, 1.0]),
        Encoding::Radiance { exposure: 1.0 },
    );
    let mut rgb = vec![7u8; scene.width as usize * scene.height as usize * 3];
    for _ in 0..2 {
        r.render_into(&RenderOptions::default(), &mut img).unwrap();
        assert!(img.pixels.iter().all(|p| *p == [bg.x, bg.y, bg.z, 1.0]));
        // The 8-bit frame too: every tile is tone-mapped though none is drawn.
        r.render_srgb8_into(&RenderOptions::default(), PixelLayout::Rgb8, &mut rgb)
            .unwrap();
        assert!(rgb == want.as_raw()[..]);
    }
}

#[test]
fn the_loader_records_meshes_and_material_libraries_as_it_reads_them() {
    let dir = common::TempDir::new("scene-files");
    let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
    write("lib.mtl", "newmtl red\nKd 0.8 0.1 0.1\n");
    write(
        "tri.obj",
        "mtllib lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    );
    write("unused.mtl", "newmtl blue\nKd 0 0 1\n");
    write(
        "scene.toml",
        "width = 16\nheight = 16\n[[objects]]\nmesh = \"tri.obj\"\n",
    );
    let scene = quadraster::scene::load(&dir.path().join("scene.toml")).unwrap();
    let names: Vec<String> = scene
        .files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["lib.mtl", "scene.toml", "tri.obj"]);
    // A bare OBJ records itself and its library too.
    let bare = quadraster::scene::load(&dir.path().join("tri.obj")).unwrap();
    assert_eq!(bare.files.len(), 2, "{:?}", bare.files);
}
