//! The cross-check's `crosscheck/src/modes.rs`, the one file both crates compile
//! (the cross-check crate itself needs wgpu): what quadraster's Rust shaders write in
//! each mode of `shader.wgsl` (`pack`) and the executor's `Frame` and `Draw` uniforms
//! set from a scene (`frame_shader`, `draw_shader`; the cross-check holds their bytes
//! to what it uploads to lavapipe). Shared by the test and the timing example.

use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;

#[path = "../../../crosscheck/src/modes.rs"]
mod modes;
pub use modes::{draw_shader, frame_shader, pack};

/// The cross-check's scene edits (`crosscheck::frame`): no base-colour textures (the
/// WGSL has no sampler), ZK16 glints on the ported stable kernel, other glints off.
pub fn as_crosschecked(scene: &Scene, w: u32, h: u32) -> Scene {
    let mut s = scene.clone();
    (s.width, s.height) = (w, h);
    for m in &mut s.materials {
        m.base_color_texture = None;
        if let Some(g) = m.glints.as_mut() {
            if g.method == GlintMethod::ZirrKaplanyan16 {
                g.method = GlintMethod::ZirrKaplanyan16Stable;
            }
        }
        if m.glints
            .is_some_and(|g| g.method != GlintMethod::ZirrKaplanyan16Stable)
        {
            m.glints = None;
        }
    }
    s
}
