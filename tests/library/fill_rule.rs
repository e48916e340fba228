//! Fill rule and watertightness, in the spirit of dEQP-VK.rasterization.fill_rules and
//! piglit's triangle-rasterization: shared-edge meshes drawn with additive blending must
//! cover every pixel inside exactly once, and random triangles must cover exactly the
//! pixels a brute-force model of the top-left rule says they own.

use glam::{Vec2, Vec4};
use quadraster::quad::{Quad, F4, V4};
use quadraster::raster::{draw, Blend, ClipSpaceVertices, CullMode, DrawOptions, PipelineState};
use quadraster::target::{CompareFunction, Target};

const W: u32 = 96;
const H: u32 = 80;

fn additive() -> PipelineState {
    PipelineState {
        cull: CullMode::None,
        depth_compare: CompareFunction::Always,
        depth_write: false,
        blend: Blend::Add,
    }
}

fn count_shader(_q: &Quad) -> V4 {
    V4::new(F4::ONE, F4::ZERO, F4::ZERO, F4::ZERO)
}

/// Window position to clip space (w = 1, or a given w for projected variants).
fn clip_of(p: Vec2, w: f32) -> Vec4 {
    let ndc_x = p.x / W as f32 * 2.0 - 1.0;
    let ndc_y = 1.0 - p.y / H as f32 * 2.0;
    Vec4::new(ndc_x * w, ndc_y * w, 0.5 * w, w)
}

fn counts(tris: &[[Vec2; 3]], w_of: impl Fn(usize) -> f32) -> Vec<u32> {
    let mut clip = Vec::new();
    for (i, t) in tris.iter().enumerate() {
        for (k, p) in t.iter().enumerate() {
            clip.push(clip_of(*p, w_of(i * 3 + k)));
        }
    }
    let vs = ClipSpaceVertices {
        clip,
        varyings: vec![],
        stride: 0,
    };
    let idx: Vec<u32> = (0..tris.len() as u32 * 3).collect();
    let mut target = Target::new(W, H, [0.0; 4]);
    draw(
        &mut target,
        &additive(),
        &vs,
        idx.len() as u32,
        &idx,
        &count_shader,
        DrawOptions::default(),
    )
    .unwrap();
    let img = target.resolve_color();
    img.pixels.iter().map(|p| p[0] as u32).collect()
}

/// A grid of quads (two triangles each) rotated by `angle` about the centre, extending
/// beyond the viewport so every pixel is inside the mesh.
fn rotated_grid(angle: f32, cells: i32, reverse: bool, offset: Vec2) -> Vec<[Vec2; 3]> {
    let c = Vec2::new(W as f32 / 2.0, H as f32 / 2.0) + offset;
    let (s, co) = angle.sin_cos();
    let rot = |p: Vec2| c + Vec2::new(p.x * co - p.y * s, p.x * s + p.y * co);
    let step = 160.0 / cells as f32;
    let mut tris = Vec::new();
    for j in -cells..cells {
        for i in -cells..cells {
            let p = |a: i32, b: i32| rot(Vec2::new((i + a) as f32 * step, (j + b) as f32 * step));
            let (p00, p10, p01, p11) = (p(0, 0), p(1, 0), p(0, 1), p(1, 1));
            let mut t1 = [p00, p10, p11];
            let mut t2 = [p00, p11, p01];
            if reverse {
                t1.swap(1, 2);
                t2.swap(1, 2);
            }
            tris.push(t1);
            tris.push(t2);
        }
    }
    tris
}

#[test]
fn rotated_grids_cover_every_pixel_exactly_once() {
    for (k, angle) in [
        0.0f32,
        0.1,
        0.5,
        std::f32::consts::FRAC_PI_4,
        1.0,
        1.3,
        std::f32::consts::FRAC_PI_2,
        2.2,
        3.0,
    ]
    .iter()
    .enumerate()
    {
        for reverse in [false, true] {
            let offset = Vec2::new(0.37 * k as f32, 0.11 * k as f32);
            let c = counts(&rotated_grid(*angle, 7, reverse, offset), |_| 1.0);
            let bad: Vec<_> = c
                .iter()
                .enumerate()
                .filter(|(_, &n)| n != 1)
                .take(5)
                .collect();
            assert!(
                bad.is_empty(),
                "angle {angle} reverse {reverse}: pixels with count != 1: {bad:?}"
            );
        }
    }
}

#[test]
fn grid_with_vertices_on_pixel_centres_is_watertight() {
    // Every vertex and every axis-aligned edge sits exactly on pixel centres: only the
    // top-left rule decides who owns them.
    let mut tris = Vec::new();
    for j in -1..11 {
        for i in -1..13 {
            let p =
                |a: i32, b: i32| Vec2::new((i + a) as f32 * 8.0 + 0.5, (j + b) as f32 * 8.0 + 0.5);
            tris.push([p(0, 0), p(1, 0), p(1, 1)]);
            tris.push([p(0, 0), p(1, 1), p(0, 1)]);
        }
    }
    let c = counts(&tris, |_| 1.0);
    assert!(
        c.iter().all(|&n| n == 1),
        "holes or overdraw on a centre-aligned grid"
    );
}

#[test]
fn projected_grid_is_watertight() {
    // Same grid with each vertex given its own w: projection changes nothing of the
    // window positions but goes through the divide.
    let tris = rotated_grid(0.3, 6, false, Vec2::ZERO);
    let c = counts(&tris, |i| 1.0 + (i % 7) as f32 * 0.5);
    assert!(c.iter().all(|&n| n == 1));
}

#[test]
fn grid_partly_clipped_by_near_plane_is_watertight() {
    // A plane receding from the eye and crossing the near plane: clipped triangles must
    // still share their new edges exactly.
    use glam::{Mat4, Vec3};
    let proj = Mat4::perspective_rh(1.2, W as f32 / H as f32, 0.5, 50.0);
    let view = Mat4::look_at_rh(Vec3::new(0.3, 1.0, 2.0), Vec3::new(0.0, 0.0, -5.0), Vec3::Y);
    let m = proj * view;
    let mut clip = Vec::new();
    let n = 12;
    for j in 0..n {
        for i in 0..n {
            let p = |a: i32, b: i32| {
                m * Vec4::new(
                    (i + a - n / 2) as f32 * 1.7,
                    0.0,
                    (j + b - n + 2) as f32 * 1.7,
                    1.0,
                )
            };
            clip.extend([p(0, 0), p(1, 0), p(1, 1), p(0, 0), p(1, 1), p(0, 1)]);
        }
    }
    // Check the premise: some vertices are behind the near plane.
    assert!(clip.iter().any(|c| c.z < 0.0));
    let vs = ClipSpaceVertices {
        clip,
        varyings: vec![],
        stride: 0,
    };
    let idx: Vec<u32> = (0..vs.clip.len() as u32).collect();
    let mut target = Target::new(W, H, [0.0; 4]);
    draw(
        &mut target,
        &additive(),
        &vs,
        idx.len() as u32,
        &idx,
        &count_shader,
        DrawOptions::default(),
    )
    .unwrap();
    let img = target.resolve_color();
    // Below the horizon every pixel is covered once; above it none.
    let mut covered = 0;
    for y in 0..H {
        for x in 0..W {
            let v = img.get(x, y)[0];
            assert!(v == 0.0 || v == 1.0, "pixel {x},{y} counted {v}");
            covered += (v == 1.0) as u32;
        }
    }
    assert!(
        covered > W * H / 4,
        "the plane should fill the lower part ({covered})"
    );
    for x in 0..W {
        assert_eq!(img.get(x, H - 1)[0], 1.0, "bottom row pixel {x} is a hole");
    }
}

#[test]
fn fully_clipped_triangles_draw_nothing() {
    let tris = [
        // Entirely behind the eye (z < 0 everywhere).
        [
            Vec4::new(-0.5, -0.5, -0.5, 1.0),
            Vec4::new(0.5, -0.5, -0.5, 1.0),
            Vec4::new(0.0, 0.5, -0.2, 1.0),
        ],
        // Entirely left of the viewport.
        [
            Vec4::new(-3.0, -0.5, 0.5, 1.0),
            Vec4::new(-2.0, -0.5, 0.5, 1.0),
            Vec4::new(-2.5, 0.5, 0.5, 1.0),
        ],
        // Beyond the far plane.
        [
            Vec4::new(-0.5, -0.5, 1.5, 1.0),
            Vec4::new(0.5, -0.5, 1.5, 1.0),
            Vec4::new(0.0, 0.5, 1.5, 1.0),
        ],
    ];
    let clip: Vec<Vec4> = tris.iter().flatten().copied().collect();
    let vs = ClipSpaceVertices {
        clip,
        varyings: vec![],
        stride: 0,
    };
    let idx: Vec<u32> = (0..9).collect();
    let mut target = Target::new(W, H, [0.0; 4]);
    let stats = draw(
        &mut target,
        &additive(),
        &vs,
        9,
        &idx,
        &count_shader,
        DrawOptions::default(),
    )
    .unwrap();
    assert_eq!(stats.quads.quads_shaded, 0);
    assert!(target.resolve_color().pixels.iter().all(|p| p[0] == 0.0));
}

#[test]
fn huge_triangle_covers_the_screen_once() {
    // Far beyond the guard band: clipped to it, never overflowing the fixed point.
    let clip = vec![
        Vec4::new(-1e6, -1e6, 0.5, 1.0),
        Vec4::new(1e6, -1e6, 0.5, 1.0),
        Vec4::new(0.0, 1e6, 0.5, 1.0),
    ];
    let vs = ClipSpaceVertices {
        clip,
        varyings: vec![],
        stride: 0,
    };
    let mut target = Target::new(W, H, [0.0; 4]);
    draw(
        &mut target,
        &additive(),
        &vs,
        3,
        &[0, 1, 2],
        &count_shader,
        DrawOptions::default(),
    )
    .unwrap();
    assert!(target.resolve_color().pixels.iter().all(|p| p[0] == 1.0));
}

/// The strict edge-ownership model: a pixel centre is inside when it is strictly inside
/// all edges, or on an edge that is top or left and inside the others. Computed from
/// the same 8-bit snapped coordinates, in i128, independently of the rasterizer.
fn model_covers(v: [(i64, i64); 3], px: i64, py: i64) -> bool {
    let area = (v[1].0 - v[0].0) as i128 * (v[2].1 - v[0].1) as i128
        - (v[2].0 - v[0].0) as i128 * (v[1].1 - v[0].1) as i128;
    if area == 0 {
        return false;
    }
    let v = if area < 0 { [v[0], v[2], v[1]] } else { v };
    let p = (px * 256, py * 256);
    (0..3).all(|i| {
        let a = v[i];
        let b = v[(i + 1) % 3];
        // Cross product of (b - a) and (p - a): positive means p is on the inside.
        let e =
            (b.0 - a.0) as i128 * (p.1 - a.1) as i128 - (b.1 - a.1) as i128 * (p.0 - a.0) as i128;
        let dx = b.0 - a.0;
        let dy = b.1 - a.1;
        // In y-down window space with this orientation, a top edge runs in +x with
        // the interior below; a left edge runs in -y (upwards) with the interior right.
        let top = dy == 0 && dx > 0;
        let left = dy < 0;
        e > 0 || (e == 0 && (top || left))
    })
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn unit(&mut self) -> f32 {
        self.next() as f32 / (1u64 << 31) as f32
    }
}

#[test]
fn random_triangles_match_the_edge_ownership_model() {
    let mut rng = Lcg(12345);
    let mut mismatches = Vec::new();
    for n in 0..300 {
        // Mix of free positions, pixel centres and pixel corners.
        let pick = |rng: &mut Lcg| -> Vec2 {
            let x = rng.unit() * (W as f32 + 20.0) - 10.0;
            let y = rng.unit() * (H as f32 + 20.0) - 10.0;
            match n % 3 {
                0 => Vec2::new(x, y),
                1 => Vec2::new(x.floor() + 0.5, y.floor() + 0.5),
                _ => Vec2::new(x.floor(), y.floor()),
            }
        };
        let t = [pick(&mut rng), pick(&mut rng), pick(&mut rng)];
        let c = counts(&[t], |_| 1.0);
        // Window coordinates are exactly representable here, so the snap is exact.
        let fixed = t.map(|p| {
            (
                ((p.x - 0.5) * 256.0).round() as i64,
                ((p.y - 0.5) * 256.0).round() as i64,
            )
        });
        for y in 0..H {
            for x in 0..W {
                let want = model_covers(fixed, x as i64, y as i64) as u32;
                let got = c[(y * W + x) as usize];
                if want != got {
                    mismatches.push((n, x, y, want, got));
                }
            }
        }
    }
    assert!(
        mismatches.is_empty(),
        "{} mismatches, first: {:?}",
        mismatches.len(),
        &mismatches[..mismatches.len().min(5)]
    );
}

#[test]
fn top_left_rule_on_a_pixel_centred_square() {
    // Square with corners on pixel centres (2,2)..(6,6): the top and left sides belong
    // to it, the bottom and right sides do not: exactly 4x4 pixels.
    let p = |x: f32, y: f32| Vec2::new(x + 0.5, y + 0.5);
    let tris = [
        [p(2.0, 2.0), p(6.0, 2.0), p(6.0, 6.0)],
        [p(2.0, 2.0), p(6.0, 6.0), p(2.0, 6.0)],
    ];
    let c = counts(&tris, |_| 1.0);
    for y in 0..H {
        for x in 0..W {
            let want = (2..6).contains(&x) && (2..6).contains(&y);
            assert_eq!(c[(y * W + x) as usize], want as u32, "pixel {x},{y}");
        }
    }
}
