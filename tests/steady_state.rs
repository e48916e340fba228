//! A host's steady-state frame allocates nothing large: after the first frame the
//! prepared renderer reuses its target, vertex buffer, set-up triangles and bins.
//! This binary installs an allocator that records the largest single allocation and
//! the bytes allocated, and holds one test, so nothing else allocates meanwhile.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use quadraster::render::{PixelLayout, RenderOptions, Renderer};
use quadraster::target::Image;

struct Recording;
static LARGEST: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to `System` with the same layout; the counters are bookkeeping.
unsafe impl GlobalAlloc for Recording {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        BYTES.fetch_add(new_size, Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static A: Recording = Recording;

fn reset() {
    LARGEST.store(0, Ordering::Relaxed);
    BYTES.store(0, Ordering::Relaxed);
}

#[test]
fn steady_state_frames_allocate_nothing_large() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    // Two draws (a plane and the bunny): the buffers are reused across objects too.
    let mut scene = quadraster::scene::load(&root.join("scenes/default.toml")).unwrap();
    scene.width = 640;
    scene.height = 360;
    let mut r = Renderer::new(&scene).unwrap();
    let opts = RenderOptions::default();
    let mut img = Image::new(1, 1, [0.0; 4]);
    let mut rgba = vec![0u8; 640 * 360 * 4];
    // First frames: the target and buffers grow to this scene.
    r.render_into(&opts, &mut img).unwrap();
    r.render_srgb8_into(&opts, PixelLayout::Rgba8, &mut rgba)
        .unwrap();
    let frame_bytes = 640 * 360 * 16;
    for round in 0..3 {
        reset();
        r.render_into(&opts, &mut img).unwrap();
        r.render_srgb8_into(&opts, PixelLayout::Rgba8, &mut rgba)
            .unwrap();
        let (largest, bytes) = (
            LARGEST.load(Ordering::Relaxed),
            BYTES.load(Ordering::Relaxed),
        );
        // Small bookkeeping only (rayon jobs, per-draw tile lists of a few KB).
        assert!(
            largest < 64 * 1024 && bytes < frame_bytes / 16,
            "round {round}: largest allocation {largest} B, {bytes} B in all (a frame is {frame_bytes} B)"
        );
    }
    // The check can fail: a one-shot render allocates its target.
    reset();
    quadraster::render::render(&scene, &opts).unwrap();
    assert!(LARGEST.load(Ordering::Relaxed) >= frame_bytes);
}
