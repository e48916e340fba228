//! The WGSL executor's tests: one binary, one module per file.

mod control_flow;
mod crosscheck_bindings;
mod crosscheck_shader;
mod derivatives;
mod docs_example;
mod errors;
mod scene_materials;
mod textures;
mod uniforms;
mod vertex;

use quadraster::quad::{FragmentShader, LaneMask, Quad, F4};
use quadraster_wgsl::{Options, WgslShader};

/// Compiles `src` (file name "test.wgsl") with `@location(0)` reading varying 0 and
/// `@location(1)` varying 1.
pub fn shader(src: &str) -> WgslShader {
    shader_with(src, &Options::default())
}

pub fn shader_with(src: &str, opts: &Options) -> WgslShader {
    let mut s = WgslShader::with_options("test.wgsl", src, opts).unwrap_or_else(|e| panic!("{e}"));
    s.map_location(0, 0).unwrap();
    s.map_location(1, 1).unwrap();
    s
}

/// Runs `s` on one quad whose `@location(0)` is `x` and `@location(1)` is `y` lane
/// by lane (exactly: the barycentrics are the values, the vertex attributes 0 and 1),
/// with lanes `live` covered; returns the four lanes of the output and the kept mask.
pub fn run(s: &WgslShader, x: [f32; 4], y: [f32; 4], live: LaneMask) -> ([[f32; 4]; 4], LaneMask) {
    let v0 = [0.0f32, 0.0];
    let v1 = [1.0f32, 0.0];
    let v2 = [0.0f32, 1.0];
    let bx = F4(x);
    let by = F4(y);
    let q = Quad {
        x: 10,
        y: 20,
        live,
        coverage: live,
        bary_linear: [F4::ONE - bx - by, bx, by],
        bary: [F4::ONE - bx - by, bx, by],
        depth: F4::splat(0.5),
        inv_w: F4::splat(0.25),
        front_facing: true,
        primitive_id: 7,
        varyings: [&v0, &v1, &v2],
    };
    let (c, kept) = s.shade_kept(&q);
    s.take_error().unwrap_or_else(|e| panic!("{e}"));
    ([c.x.0, c.y.0, c.z.0, c.w.0], kept)
}

/// [`run`] with every lane live, returning the output's x channel per lane.
pub fn run_x(s: &WgslShader, x: [f32; 4]) -> [f32; 4] {
    run(s, x, [0.0; 4], LaneMask::ALL).0[0]
}
