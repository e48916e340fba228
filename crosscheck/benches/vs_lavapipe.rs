//! quadraster against the lean lavapipe peer on scenes/default.toml at 1920x1080, one
//! criterion group, so the report shows both and their ratio. Base-colour textures off
//! on both sides (the WGSL has none). quadraster: a kept `Renderer`'s
//! `render_srgb8_into` (RGBA8), what a host calls per frame. wgpu: the peer
//! (`crosscheck::peer`, specialised per material) into an rgba8unorm-srgb target, draw
//! plus full readback.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use crosscheck::gpu::GpuContext;
use crosscheck::peer::{PeerShader, PeerTarget};
use quadraster::render::{self, PixelLayout, RenderOptions, Renderer};

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/default.toml");
    let scene = quadraster::scene::load(&path).unwrap();
    let scene =
        crosscheck::frame::untextured(&crosscheck::frame::resized(&scene, Some(1920), Some(1080)));
    let gpu = GpuContext::new().unwrap();
    let ctx = render::PreparedScene::new(&scene).unwrap();
    let frame = crosscheck::frame::gpu_frame(&ctx);
    let peer = gpu
        .peer_frame(&frame, PeerShader::Specialised, PeerTarget::Rgba8Srgb, 1.0)
        .unwrap();
    let mut renderer = Renderer::new(&scene).unwrap();
    let mut rgba = vec![0u8; 1920 * 1080 * 4];
    let mut readback = Vec::new();
    let mut g = c.benchmark_group("default_1920x1080");
    g.sample_size(10);
    g.bench_function("quadraster", |b| {
        b.iter(|| {
            renderer
                .render_srgb8_into(&RenderOptions::default(), PixelLayout::Rgba8, &mut rgba)
                .unwrap()
        })
    });
    g.bench_function("wgpu_peer", |b| {
        b.iter(|| gpu.draw_peer(&peer, &mut readback).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
