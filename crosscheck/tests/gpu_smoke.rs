//! Smoke tests of the wgpu side against hand-computed expectations.
//! They need a wgpu adapter; lavapipe (mesa-vulkan-drivers) is enough.

use std::sync::OnceLock;

use crosscheck::gpu::*;

fn ctx() -> &'static GpuContext {
    static CTX: OnceLock<Result<GpuContext, GpuError>> = OnceLock::new();
    match CTX.get_or_init(|| {
        let c = GpuContext::new();
        if let Ok(c) = &c {
            eprintln!("adapter: {}", c.adapter_info());
        }
        c
    }) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    }
}

const IDENTITY: [[f32; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

const MATERIAL: GpuMaterial = GpuMaterial::original([0.8, 0.5, 0.3], 0.3, 0.2, 0.04);

/// Framebuffer pixel coordinates (origin top-left, y down) to NDC (y up).
fn ndc(p: [f32; 2], w: u32, h: u32, z: f32) -> [f32; 3] {
    [p[0] / w as f32 * 2.0 - 1.0, 1.0 - p[1] / h as f32 * 2.0, z]
}

fn identity_draw(positions: Vec<[f32; 3]>, uvs: Vec<[f32; 2]>, indices: Vec<u32>) -> GpuDraw {
    GpuDraw {
        normals: vec![[0.0, 0.0, 1.0]; positions.len()],
        positions,
        uvs,
        tangents: Vec::new(),
        indices,
        mvp: IDENTITY,
        model: IDENTITY,
        normal_matrix: IDENTITY,
        material: MATERIAL,
    }
}

fn frame(w: u32, h: u32, draws: Vec<GpuDraw>, cull: bool) -> GpuFrame {
    GpuFrame {
        width: w,
        height: h,
        eye: [0.0, 0.0, 3.0],
        background: [0.0; 3],
        ambient: [0.03, 0.03, 0.03],
        lights: vec![GpuLight::Point {
            position: [0.3, 0.4, 2.0],
            color: [1.0, 0.9, 0.8],
            intensity: 4.0,
        }],
        draws,
        cull_back_faces: cull,
    }
}

/// Top-left rule in framebuffer space (y down), independent of winding:
/// an edge is "top" if horizontal with the interior below, "left" if the interior is to its right.
fn reference_coverage(tri: [[f32; 2]; 3], w: u32, h: u32) -> Vec<bool> {
    let mut out = vec![false; (w * h) as usize];
    let edges = [(0, 1, 2), (1, 2, 0), (2, 0, 1)];
    for y in 0..h {
        for x in 0..w {
            let p = [x as f64 + 0.5, y as f64 + 0.5];
            out[(y * w + x) as usize] = edges.iter().all(|&(i, j, k)| {
                let (a, b, c) = (tri[i], tri[j], tri[k]);
                let (ax, ay) = (a[0] as f64, a[1] as f64);
                let (dx, dy) = (b[0] as f64 - ax, b[1] as f64 - ay);
                // Normal perpendicular to the edge, flipped to point at the third vertex.
                let mut n = [-dy, dx];
                if n[0] * (c[0] as f64 - ax) + n[1] * (c[1] as f64 - ay) < 0.0 {
                    n = [dy, -dx];
                }
                let e = n[0] * (p[0] - ax) + n[1] * (p[1] - ay);
                let top = dy == 0.0 && n[1] > 0.0;
                let left = n[0] > 0.0;
                e > 0.0 || (e == 0.0 && (top || left))
            });
        }
    }
    out
}

fn mask_string(mask: &[bool], w: u32) -> String {
    mask.chunks(w as usize)
        .map(|r| {
            r.iter()
                .map(|&b| if b { '#' } else { '.' })
                .collect::<String>()
                + "\n"
        })
        .collect()
}

#[test]
fn triangle_coverage_follows_top_left_rule() {
    let (w, h) = (8, 8);
    let tris: [[[f32; 2]; 3]; 5] = [
        // Legs on pixel centres: top and left edges in, hypotenuse (right) out.
        [[0.5, 0.5], [6.5, 0.5], [0.5, 6.5]],
        // Hypotenuse is a left edge (in); bottom and right edges out.
        [[6.5, 0.5], [6.5, 6.5], [0.5, 6.5]],
        // Pixel corners.
        [[1.0, 1.0], [7.0, 3.0], [2.0, 7.0]],
        // Mixed centres, corners and half-way points, reversed winding.
        [[4.5, 0.0], [0.0, 7.5], [8.0, 4.0]],
        // Thin sliver along a row of centres.
        [[0.5, 3.5], [7.5, 3.5], [3.0, 4.0]],
    ];
    for tri in tris {
        let z = 0.25;
        let positions: Vec<[f32; 3]> = tri.iter().map(|&p| ndc(p, w, h, z)).collect();
        // Winding in NDC (y up): CCW is front.
        let (a, b, c) = (positions[0], positions[1], positions[2]);
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        let front = area > 0.0;
        let f = frame(
            w,
            h,
            vec![identity_draw(positions, vec![], vec![0, 1, 2])],
            false,
        );
        let px = ctx().render(&f, MODE_COVERAGE_DEPTH).unwrap();
        let got: Vec<bool> = px.iter().map(|t| t[0] == 1.0).collect();
        let want = reference_coverage(tri, w, h);
        assert_eq!(
            mask_string(&got, w),
            mask_string(&want, w),
            "triangle {tri:?}: got (left) vs top-left reference (right)"
        );
        for t in px.iter().filter(|t| t[0] == 1.0) {
            assert_eq!(t[1], z, "depth");
            assert_eq!(t[2], if front { 1.0 } else { 0.0 }, "front_facing");
        }
        for t in px.iter().filter(|t| t[0] != 1.0) {
            assert_eq!(*t, [0.0; 4], "uncovered pixels stay cleared");
        }

        // Culling drops exactly the back-facing ones.
        let mut culled = f.clone();
        culled.cull_back_faces = true;
        let px = ctx().render(&culled, MODE_COVERAGE_DEPTH).unwrap();
        let count = px.iter().filter(|t| t[0] == 1.0).count();
        let expected = if front {
            want.iter().filter(|&&b| b).count()
        } else {
            0
        };
        assert_eq!(count, expected, "culling, front = {front}");
    }
}

/// Full-target quad as two triangles sharing the (0,0)-(w,h) diagonal, with uv = pixel / size.
fn screen_quad(w: u32, h: u32) -> (Vec<[f32; 3]>, Vec<[f32; 2]>) {
    let corners = [
        [0.0, 0.0],
        [w as f32, 0.0],
        [w as f32, h as f32],
        [0.0, h as f32],
    ];
    let positions = corners.iter().map(|&p| ndc(p, w, h, 0.5)).collect();
    let uvs = corners
        .iter()
        .map(|p| [p[0] / w as f32, p[1] / h as f32])
        .collect();
    (positions, uvs)
}

#[test]
fn two_triangle_quad_covers_every_pixel_once() {
    // Square, so the shared diagonal runs through pixel centres.
    let (w, h) = (8, 8);
    let (pos, uvs) = screen_quad(w, h);
    // Both CCW in NDC.
    let halves = [vec![0u32, 3, 2], vec![0u32, 2, 1]];
    let masks: Vec<Vec<bool>> = halves
        .iter()
        .map(|ix| {
            let f = frame(
                w,
                h,
                vec![identity_draw(pos.clone(), uvs.clone(), ix.clone())],
                true,
            );
            let px = ctx().render(&f, MODE_COVERAGE_DEPTH).unwrap();
            px.iter().map(|t| t[0] == 1.0).collect()
        })
        .collect();
    for i in 0..(w * h) as usize {
        let n = masks[0][i] as u32 + masks[1][i] as u32;
        assert_eq!(
            n,
            1,
            "pixel {i} covered {n} times\n{}\n{}",
            mask_string(&masks[0], w),
            mask_string(&masks[1], w)
        );
    }
    // And the diagonal centres go to the half the top-left rule names.
    for (ix, mask) in halves.iter().zip(&masks) {
        let tri = [0, 1, 2].map(|k| {
            let c = [
                [0.0, 0.0],
                [w as f32, 0.0],
                [w as f32, h as f32],
                [0.0, h as f32],
            ];
            c[ix[k] as usize]
        });
        assert_eq!(
            mask_string(mask, w),
            mask_string(&reference_coverage(tri, w, h), w)
        );
    }
    // Together, in one draw.
    let f = frame(w, h, vec![identity_draw(pos, uvs, halves.concat())], true);
    let px = ctx().render(&f, MODE_COVERAGE_DEPTH).unwrap();
    assert!(px.iter().all(|t| t[0] == 1.0 && t[2] == 1.0));
}

#[test]
fn linear_uv_ramp_has_constant_analytic_derivatives() {
    let (w, h) = (16, 8);
    let (pos, uvs) = screen_quad(w, h);
    let f = frame(
        w,
        h,
        vec![identity_draw(pos, uvs, vec![0, 3, 2, 0, 2, 1])],
        true,
    );
    let out = ctx()
        .render_modes(&f, &[MODE_UV_DX, MODE_UV_DY_COARSE])
        .unwrap();
    let (du_dx, dv_dy) = (1.0 / w as f32, 1.0 / h as f32);
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-6;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let [u, v, ux, vx] = out[0][i];
            let [uy, vy, uxc, vyc] = out[1][i];
            let want_u = (x as f32 + 0.5) / w as f32;
            let want_v = (y as f32 + 0.5) / h as f32;
            assert!(
                close(u, want_u) && close(v, want_v),
                "uv at {x},{y}: {u},{v}"
            );
            assert!(
                close(ux, du_dx) && close(vx, 0.0),
                "dpdxFine at {x},{y}: {ux},{vx}"
            );
            assert!(
                close(uy, 0.0) && close(vy, dv_dy),
                "dpdyFine at {x},{y}: {uy},{vy}"
            );
            assert!(
                close(uxc, du_dx) && close(vyc, dv_dy),
                "coarse at {x},{y}: {uxc},{vyc}"
            );
        }
    }
}

/// A ground plane seen in perspective, so uv is nonlinear in screen space.
fn perspective_plane(w: u32, h: u32) -> GpuFrame {
    use glam::{Mat4, Vec3};
    let view = Mat4::look_at_rh(Vec3::new(0.0, 1.0, 2.0), Vec3::ZERO, Vec3::Y);
    let proj = Mat4::perspective_rh(60f32.to_radians(), w as f32 / h as f32, 0.1, 100.0);
    let mvp = proj * view;
    let positions = vec![
        [-3.0, 0.0, 1.5],
        [3.0, 0.0, 1.5],
        [3.0, 0.0, -6.0],
        [-3.0, 0.0, -6.0],
    ];
    let uvs = positions.iter().map(|p| [p[0], p[2]]).collect();
    // Normals fan out so they vary nonlinearly too.
    let normals = vec![
        [-0.3, 1.0, 0.2],
        [0.3, 1.0, 0.2],
        [0.2, 1.0, -0.3],
        [-0.2, 1.0, -0.3],
    ];
    GpuFrame {
        eye: [0.0, 1.0, 2.0],
        // High enough that h never grazes the surface: near hn = 1e-4, hpp is huge and
        // cut to zero, and llvmpipe's lane differences there stop matching bit for bit.
        lights: vec![GpuLight::Point {
            position: [0.3, 3.0, 0.0],
            color: [1.0, 0.9, 0.8],
            intensity: 4.0,
        }],
        draws: vec![GpuDraw {
            positions,
            normals,
            uvs,
            tangents: Vec::new(),
            indices: vec![0, 1, 2, 0, 2, 3],
            mvp: mvp.to_cols_array_2d(),
            model: IDENTITY,
            normal_matrix: IDENTITY,
            material: MATERIAL,
        }],
        ..frame(w, h, vec![], true)
    }
}

#[test]
fn nonlinear_uv_shows_fine_lane_pattern() {
    let (w, h) = (32, 32);
    let f = perspective_plane(w, h);
    let out = ctx()
        .render_modes(&f, &[MODE_COVERAGE_DEPTH, MODE_UV_DX, MODE_UV_DY_COARSE])
        .unwrap();
    let (cov, m1, m2) = (&out[0], &out[1], &out[2]);
    let at = |x: u32, y: u32| (y * w + x) as usize;
    let (mut quads, mut fine_rows_differ, mut coarse_rows_differ, mut coarse_ne_fine) =
        (0, 0, 0, 0);
    let mut max_err = 0f32;
    for qy in (0..h).step_by(2) {
        for qx in (0..w).step_by(2) {
            let lanes = [
                at(qx, qy),
                at(qx + 1, qy),
                at(qx, qy + 1),
                at(qx + 1, qy + 1),
            ];
            if !lanes.iter().all(|&i| cov[i][0] == 1.0) {
                continue;
            }
            quads += 1;
            let [tl, tr, bl, br] = lanes;
            // Fine derivatives are the lane differences of the same interpolated values.
            for (l, r) in [(tl, tr), (bl, br)] {
                let want = m1[r][0] - m1[l][0];
                let ulp = f32::EPSILON * m1[l][0].abs().max(m1[r][0].abs());
                for lane in [l, r] {
                    max_err = max_err.max((m1[lane][2] - want).abs() / ulp);
                }
            }
            for (t, b) in [(tl, bl), (tr, br)] {
                let want = m1[b][1] - m1[t][1];
                let ulp = f32::EPSILON * m1[t][1].abs().max(m1[b][1].abs());
                for lane in [t, b] {
                    max_err = max_err.max((m2[lane][1] - want).abs() / ulp);
                }
            }
            if m1[tl][2] != m1[bl][2] {
                fine_rows_differ += 1;
            }
            if m2[tl][2] != m2[bl][2] {
                coarse_rows_differ += 1;
            }
            if m2[bl][2] != m1[bl][2] {
                coarse_ne_fine += 1;
            }
        }
    }
    eprintln!(
        "perspective plane: {quads} full quads; dpdxFine top/bottom rows differ in {fine_rows_differ}, \
         dpdxCoarse rows differ in {coarse_rows_differ}, coarse != fine (bottom row) in {coarse_ne_fine}; \
         max |fine - lane difference| = {max_err} ulp of the values"
    );
    assert!(quads > 50, "plane should cover most of the target");
    assert!(
        fine_rows_differ > quads / 2,
        "fine dpdx should vary per row"
    );
    // Not bit-exact: the derivative need not come from the same rounding as the
    // interpolated values (llvmpipe differs by a few ulp).
    assert!(
        max_err <= 16.0,
        "fine derivative is {max_err} ulp off the lane difference"
    );
}

// f32 port of the shading definitions, evaluated at the pixel centre.
fn norm(v: [f32; 3]) -> [f32; 3] {
    let l = dot(v, v).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn reference_shade(
    f: &GpuFrame,
    m: &GpuMaterial,
    p: [f32; 3],
    n: [f32; 3],
) -> ([f32; 3], [f32; 2]) {
    use std::f32::consts::PI;
    let v = norm(sub(f.eye, p));
    let light = |lt: &GpuLight| match *lt {
        GpuLight::Point {
            position,
            color,
            intensity,
        } => {
            let to = sub(position, p);
            let d2 = dot(to, to);
            (norm(to), color.map(|c| c * intensity / d2))
        }
        GpuLight::Directional {
            direction,
            color,
            intensity,
        } => (norm(direction).map(|c| -c), color.map(|c| c * intensity)),
    };
    let h0 = norm(add(light(&f.lights[0]).0, v));
    // n = +z: the Duff frame is t = +x, b = +y.
    let hpp = [h0[0] / h0[2], h0[1] / h0[2]];
    let a2 = m.roughness * m.roughness;
    let mut c: [f32; 3] = std::array::from_fn(|k| f.ambient[k] * m.base_color[k]);
    for lt in &f.lights {
        let (l, e) = light(lt);
        let h = norm(add(l, v));
        let ndl = dot(n, l).max(0.0);
        let ndv = dot(n, v).max(1e-4);
        let ndh = dot(n, h).max(0.0);
        let vdh = dot(v, h).max(0.0);
        let dd = ndh * ndh * (a2 - 1.0) + 1.0;
        let d = a2 / (PI * dd * dd);
        let den =
            ndl * (ndv * ndv * (1.0 - a2) + a2).sqrt() + ndv * (ndl * ndl * (1.0 - a2) + a2).sqrt();
        let vis = if den > 0.0 { 0.5 / den } else { 0.0 };
        for k in 0..3 {
            let f0 = m.specular + (m.base_color[k] - m.specular) * m.metallic;
            let fr = f0 + (1.0 - f0) * (1.0 - vdh).powi(5);
            c[k] += (m.base_color[k] * (1.0 - m.metallic) / PI + d * vis * fr) * e[k] * ndl;
        }
    }
    (c, hpp)
}

#[test]
fn flat_shading_matches_cpu_reference() {
    let (w, h) = (16, 16);
    let (pos, uvs) = screen_quad(w, h);
    let mut f = frame(
        w,
        h,
        vec![identity_draw(pos, uvs, vec![0, 3, 2, 0, 2, 1])],
        true,
    );
    f.lights.push(GpuLight::Directional {
        direction: [0.2, -0.5, -1.0],
        color: [0.5, 0.6, 1.0],
        intensity: 1.5,
    });
    let out = ctx().render_modes(&f, &[MODE_SHADED, MODE_HPP_DX]).unwrap();
    let mut max_rel = 0f32;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let p = ndc([x as f32 + 0.5, y as f32 + 0.5], w, h, 0.5);
            let (c, hpp) = reference_shade(&f, &MATERIAL, p, [0.0, 0.0, 1.0]);
            let got = out[0][i];
            assert_eq!(got[3], 1.0);
            for k in 0..3 {
                max_rel = max_rel.max((got[k] - c[k]).abs() / c[k].abs().max(1e-3));
            }
            for k in 0..2 {
                max_rel = max_rel.max((out[1][i][k] - hpp[k]).abs() / hpp[k].abs().max(1e-3));
            }
        }
    }
    eprintln!("shading vs CPU f32 reference: max relative error {max_rel:e}");
    assert!(max_rel < 1e-4, "max relative error {max_rel}");
}

#[test]
fn every_mode_renders_and_times() {
    let f = perspective_plane(64, 64);
    let all: Vec<u32> = (0..MODE_COUNT).collect();
    let out = ctx().render_modes(&f, &all).unwrap();
    let covered: Vec<bool> = out[0].iter().map(|t| t[0] == 1.0).collect();
    for (mode, px) in out.iter().enumerate() {
        assert_eq!(px.len(), 64 * 64);
        for (t, &c) in px.iter().zip(&covered) {
            assert!(t.iter().all(|v| v.is_finite()), "mode {mode}: {t:?}");
            if !c {
                assert_eq!(*t, [0.0; 4], "mode {mode}: background must stay zero");
            }
        }
    }
    assert!(ctx().render(&f, MODE_COUNT).is_err());
    let t = ctx().time_frame(&f, MODE_SHADED, 5).unwrap();
    eprintln!("64x64 shaded frame, draw + readback: {t:?}");
    assert!(t.as_nanos() > 0);
}

/// Worst distance, in ulp of max(|operands|, `scale`), between fine derivatives and the
/// lane differences of the read-back values, over fully covered quads. `scale` is the
/// attribute's magnitude: near zero crossings the rounding of the interpolation, not
/// of the value, bounds the error.
fn fine_vs_lane_difference(
    w: u32,
    h: u32,
    covered: &[[f32; 4]],
    scale: f32,
    val: impl Fn(usize) -> f32,
    dx: impl Fn(usize) -> f32,
    dy: impl Fn(usize) -> f32,
) -> (usize, f32) {
    let at = |x: u32, y: u32| (y * w + x) as usize;
    let (mut quads, mut worst) = (0, 0f32);
    let mut check = |a: usize, b: usize, d: &dyn Fn(usize) -> f32| {
        let want = val(b) - val(a);
        let ulp = f32::EPSILON * val(a).abs().max(val(b).abs()).max(scale);
        for lane in [a, b] {
            worst = worst.max((d(lane) - want).abs() / ulp);
        }
    };
    for qy in (0..h).step_by(2) {
        for qx in (0..w).step_by(2) {
            let [tl, tr, bl, br] = [
                at(qx, qy),
                at(qx + 1, qy),
                at(qx, qy + 1),
                at(qx + 1, qy + 1),
            ];
            if ![tl, tr, bl, br].iter().all(|&i| covered[i][0] == 1.0) {
                continue;
            }
            quads += 1;
            check(tl, tr, &dx);
            check(bl, br, &dx);
            check(tl, bl, &dy);
            check(tr, br, &dy);
        }
    }
    (quads, worst)
}

#[test]
fn normal_and_hpp_modes_hold_their_fine_derivatives() {
    let (w, h) = (32, 32);
    // One triangle at a time: the fanned normals are not one affine function over the
    // plane, so a quad straddling the shared edge gets each lane's derivative from its
    // own triangle (helper lanes), which is not the difference of the visible values.
    for (name, indices) in [
        ("near triangle", vec![0, 1, 2]),
        ("far triangle", vec![0, 2, 3]),
        ("both", vec![0, 1, 2, 0, 2, 3]),
    ] {
        let mut f = perspective_plane(w, h);
        f.draws[0].indices = indices;
        let m = ctx()
            .render_modes(
                &f,
                &[
                    MODE_COVERAGE_DEPTH,
                    MODE_NORMAL,
                    MODE_NORMAL_DX,
                    MODE_NORMAL_DY,
                    MODE_HPP_DX,
                    MODE_HPP_DY_COARSE,
                ],
            )
            .unwrap();
        let mut worst = 0f32;
        let mut quads = 0;
        for k in 0..3 {
            let (q, ulp) = fine_vs_lane_difference(
                w,
                h,
                &m[0],
                1.0,
                |i| m[1][i][k],
                |i| m[2][i][k],
                |i| m[3][i][k],
            );
            quads = q;
            worst = worst.max(ulp);
        }
        for k in 0..2 {
            let (_, ulp) = fine_vs_lane_difference(
                w,
                h,
                &m[0],
                1.0,
                |i| m[4][i][k],
                |i| m[4][i][2 + k],
                |i| m[5][i][k],
            );
            worst = worst.max(ulp);
        }
        let covered: Vec<usize> = (0..m[0].len()).filter(|&i| m[0][i][0] == 1.0).collect();
        let coarse_eq_fine = covered
            .iter()
            .filter(|&&i| m[5][i][2] == m[4][i][2] && m[5][i][3] == m[5][i][1])
            .count();
        eprintln!(
            "{name}: {quads} full quads, normal/hpp fine derivatives within {worst} ulp of lane \
             differences; hpp coarse == fine in {coarse_eq_fine} of {} pixels",
            covered.len()
        );
        // The normal is unnormalized and fans out: it must vary.
        assert!(covered.iter().any(|&i| m[1][i] != m[1][covered[0]]));
        if name == "both" {
            assert!(
                worst > 16.0,
                "straddling quads should show per-triangle derivatives"
            );
        } else {
            assert!(quads > 20 && worst <= 16.0, "{name}: {worst} ulp");
        }
    }
}

/// Deterministic xorshift, so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

#[test]
fn random_triangles_follow_top_left_rule() {
    let (w, h) = (32, 32);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    // On a 1/16-pixel grid (exact in NDC for a power-of-two target, and within any
    // GPU's subpixel precision), so many edges and vertices land exactly on centres.
    let mut coord = |n: u32| (rng.next() % (n as u64 * 16 + 1)) as f32 / 16.0;
    let mut tested = 0;
    for t in 0..300 {
        let tri: [[f32; 2]; 3] = if t % 3 == 0 {
            // Snap to half pixels for more exact edge hits.
            std::array::from_fn(|_| {
                [
                    (coord(w) * 2.0).round() / 2.0,
                    (coord(h) * 2.0).round() / 2.0,
                ]
            })
        } else {
            std::array::from_fn(|_| [coord(w), coord(h)])
        };
        let positions: Vec<[f32; 3]> = tri.iter().map(|&p| ndc(p, w, h, 0.5)).collect();
        let f = frame(
            w,
            h,
            vec![identity_draw(positions, vec![], vec![0, 1, 2])],
            false,
        );
        let px = ctx().render(&f, MODE_COVERAGE_DEPTH).unwrap();
        let got: Vec<bool> = px.iter().map(|t| t[0] == 1.0).collect();
        let want = reference_coverage(tri, w, h);
        assert_eq!(
            mask_string(&got, w),
            mask_string(&want, w),
            "triangle {t}: {tri:?}"
        );
        tested += 1;
    }
    eprintln!("{tested} random triangles match the top-left reference");
}

#[test]
fn depth_test_is_less_across_draws_with_their_own_uniforms() {
    let (w, h) = (8, 8);
    let (pos, uvs) = screen_quad(w, h);
    let quad = |base: [f32; 3], dz: f32| {
        let mut d = identity_draw(pos.clone(), uvs.clone(), vec![0, 3, 2, 0, 2, 1]);
        d.mvp[3][2] = dz; // column 3 row 2: translate clip z
        d.material.base_color = base;
        d
    };
    let (red, green, blue) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let mut f = frame(w, h, vec![], true);
    f.lights.clear(); // colour is then exactly ambient * base
    f.ambient = [0.5, 0.5, 0.5];
    // Green is nearest though drawn last; red and blue tie, and Less keeps the first.
    f.draws = vec![quad(red, 0.0), quad(blue, 0.0), quad(green, -0.25)];
    let out = ctx()
        .render_modes(&f, &[MODE_COVERAGE_DEPTH, MODE_SHADED])
        .unwrap();
    assert!(out[0].iter().all(|t| t[1] == 0.25), "nearest depth wins");
    assert!(
        out[1].iter().all(|t| *t == [0.0, 0.5, 0.0, 1.0]),
        "green wins"
    );
    f.draws.pop();
    let out = ctx().render(&f, MODE_SHADED).unwrap();
    assert!(
        out.iter().all(|t| *t == [0.5, 0.0, 0.0, 1.0]),
        "equal depth: first draw wins"
    );
}

#[test]
fn bad_frames_are_errors_not_panics() {
    let (pos, uvs) = screen_quad(4, 4);
    let good = frame(4, 4, vec![identity_draw(pos, uvs, vec![0, 1, 2])], true);
    let mut f = good.clone();
    f.draws[0].indices = vec![0, 1, 9];
    assert!(matches!(
        ctx().render(&f, 0),
        Err(GpuError::InvalidFrame(_))
    ));
    let mut f = good.clone();
    f.draws[0].indices = vec![0, 1];
    assert!(matches!(
        ctx().render(&f, 0),
        Err(GpuError::InvalidFrame(_))
    ));
    let mut f = good.clone();
    f.draws[0].uvs.pop();
    assert!(matches!(
        ctx().render(&f, 0),
        Err(GpuError::InvalidFrame(_))
    ));
    let mut f = good.clone();
    f.lights = vec![f.lights[0]; MAX_LIGHTS + 1];
    assert!(matches!(
        ctx().render(&f, 0),
        Err(GpuError::InvalidFrame(_))
    ));
    let mut f = good.clone();
    f.width = 0;
    assert!(matches!(
        ctx().render(&f, 0),
        Err(GpuError::InvalidFrame(_))
    ));
    // Empty frames are fine: all background.
    let mut f = good;
    f.draws.clear();
    assert!(ctx().render(&f, 0).unwrap().iter().all(|t| *t == [0.0; 4]));
}
