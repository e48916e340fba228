//! Ear clipping: polygons of OBJ faces with more than three corners become `n - 2`
//! triangles in the plane of the polygon's Newell normal, keeping its winding, where
//! tobj's own triangulation is a fan from the first vertex that folds concave faces
//! over themselves.

use glam::{DVec2, DVec3, Vec3};

/// Triangulate a simple polygon (corners in order, possibly concave, possibly
/// with collinear corners) into `n - 2` triangles of local corner indices, by
/// ear clipping in the plane of its Newell normal. Triangles keep the
/// polygon's winding. Falls back to a fan if the polygon is degenerate or
/// self-intersecting so badly that no ear exists. Fewer than 3 corners: none.
pub fn triangulate_polygon(points: &[Vec3]) -> Vec<[u32; 3]> {
    let n = points.len();
    if n < 3 {
        return Vec::new();
    }
    if n == 3 {
        return vec![[0, 1, 2]];
    }
    ear_clip(points).unwrap_or_else(|| fan(n))
}

fn fan(n: usize) -> Vec<[u32; 3]> {
    (1..n as u32 - 1).map(|i| [0, i, i + 1]).collect()
}

/// Newell's normal: robust best-fit plane normal of a 3D polygon, with length
/// twice the polygon's area; it points so that the corners run counter-clockwise.
pub fn newell_normal(points: &[Vec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for (i, p) in points.iter().enumerate() {
        let a = p.as_dvec3();
        let b = points[(i + 1) % points.len()].as_dvec3();
        n += DVec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    n
}

fn cross2(o: DVec2, a: DVec2, b: DVec2) -> f64 {
    (a - o).perp_dot(b - o)
}

fn ear_clip(points: &[Vec3]) -> Option<Vec<[u32; 3]>> {
    let normal = newell_normal(points).try_normalize()?;
    let (u, v) = normal.any_orthonormal_pair();
    let origin = points[0].as_dvec3();
    // Project so the polygon runs counter-clockwise (u x v = normal).
    let p: Vec<DVec2> = points
        .iter()
        .map(|q| {
            let d = q.as_dvec3() - origin;
            DVec2::new(d.dot(u), d.dot(v))
        })
        .collect();
    let extent = p.iter().fold(0.0f64, |m, q| m.max(q.abs().max_element()));
    if !(extent.is_finite() && extent > 0.0) {
        return None;
    }
    // Twice-area below which a corner counts as collinear.
    let eps = extent * extent * 1e-12;

    let mut ring: Vec<usize> = (0..p.len()).collect();
    let mut tris = Vec::with_capacity(p.len() - 2);
    // Why each corner was last found not to be an ear, by corner vertex: its
    // neighbours then, and the remaining corner inside it (None: not convex). Removing
    // corners never turns an ear into a non-ear, so while the neighbours are the same
    // and the blocking corner remains, the answer stands and is not recomputed. The
    // search is the same first-ear-in-ring-order search as without the memo (the
    // triangles are identical); the memo turns its quadratic cost per clipped ear
    // into a near-constant one for the corners it has seen.
    let mut alive = vec![true; p.len()];
    let mut not_ear: Vec<Option<(usize, usize, Option<usize>)>> = vec![None; p.len()];
    while ring.len() > 3 {
        let m = ring.len();
        let corner = |i: usize| (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
        let mut is_ear = |i: usize| {
            let (a, b, c) = corner(i);
            if let Some((na, nc, blocker)) = not_ear[b] {
                if na == a && nc == c && blocker.is_none_or(|k| alive[k]) {
                    return false;
                }
            }
            if cross2(p[a], p[b], p[c]) <= eps {
                not_ear[b] = Some((a, c, None));
                return false;
            }
            // No other remaining corner may lie inside or on the candidate.
            let blocker = ring.iter().copied().find(|&k| {
                if k == a || k == b || k == c {
                    return false;
                }
                let q = p[k];
                if q == p[a] || q == p[b] || q == p[c] {
                    return false;
                }
                cross2(p[a], p[b], q) >= -eps
                    && cross2(p[b], p[c], q) >= -eps
                    && cross2(p[c], p[a], q) >= -eps
            });
            match blocker {
                Some(k) => {
                    not_ear[b] = Some((a, c, Some(k)));
                    false
                }
                None => true,
            }
        };
        // Prefer a real ear; else drop a collinear corner (a zero-area triangle).
        let pick = (0..m).find(|&i| is_ear(i)).or_else(|| {
            (0..m).find(|&i| {
                let (a, b, c) = corner(i);
                cross2(p[a], p[b], p[c]).abs() <= eps
            })
        })?;
        let (a, b, c) = corner(pick);
        tris.push([a as u32, b as u32, c as u32]);
        ring.remove(pick);
        alive[b] = false;
    }
    tris.push([ring[0] as u32, ring[1] as u32, ring[2] as u32]);
    Some(tris)
}

#[cfg(test)]
mod tests {
    //! n - 2 triangles, the polygon's area, the polygon's orientation.

    use std::path::Path;

    use super::{newell_normal, triangulate_polygon};
    use crate::scene::load_obj;
    use glam::{DVec2, Vec3};

    /// Polygons of an OBJ file as corner positions, resolving negative indices.
    fn read_polygons(path: &str) -> Vec<Vec<Vec3>> {
        let text = std::fs::read_to_string(path).unwrap();
        let mut v = Vec::new();
        let mut polys = Vec::new();
        for line in text.lines() {
            let w: Vec<&str> = line.split_whitespace().collect();
            match w.first() {
                Some(&"v") => v.push(Vec3::new(
                    w[1].parse().unwrap(),
                    w[2].parse().unwrap(),
                    w[3].parse().unwrap(),
                )),
                Some(&"f") => polys.push(
                    w[1..]
                        .iter()
                        .map(|c| {
                            let i: i64 = c.split('/').next().unwrap().parse().unwrap();
                            v[if i < 0 { v.len() as i64 + i } else { i - 1 } as usize]
                        })
                        .collect(),
                ),
                _ => {}
            }
        }
        polys
    }

    /// Project into the polygon's plane (basis u, v with u x v = unit Newell normal).
    fn project(points: &[Vec3]) -> Vec<DVec2> {
        let n = newell_normal(points).normalize();
        let (u, v) = n.any_orthonormal_pair();
        points
            .iter()
            .map(|p| DVec2::new(p.as_dvec3().dot(u), p.as_dvec3().dot(v)))
            .collect()
    }

    fn shoelace(p: &[DVec2]) -> f64 {
        (0..p.len())
            .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
            .sum::<f64>()
            * 0.5
    }

    fn is_concave(p: &[DVec2]) -> bool {
        let n = p.len();
        (0..n).any(|i| (p[i] - p[(i + n - 1) % n]).perp_dot(p[(i + 1) % n] - p[i]) < -1e-9)
    }

    /// Checks one polygon; returns its area.
    fn check(points: &[Vec3]) -> f64 {
        let tris = triangulate_polygon(points);
        assert_eq!(tris.len(), points.len() - 2);
        let p = project(points);
        let area = shoelace(&p);
        assert!(area > 0.0, "projection should be counter-clockwise");
        let scale = area.abs();
        let mut sum = 0.0;
        let mut used = vec![false; points.len()];
        for t in &tris {
            let [a, b, c] = t.map(|i| p[i as usize]);
            let signed = (b - a).perp_dot(c - a) * 0.5;
            assert!(
                signed >= -1e-9 * scale,
                "triangle {t:?} is inverted ({signed})"
            );
            sum += signed;
            for &i in t {
                used[i as usize] = true;
            }
        }
        assert!(used.iter().all(|&u| u), "every corner is used");
        assert!(
            (sum - area).abs() <= 1e-6 * scale,
            "triangles {sum} vs polygon {area}"
        );
        area
    }

    #[test]
    fn sponza_concave_polygons() {
        let polys = read_polygons("tests/fixtures/sponza_concave.obj");
        assert_eq!(polys.len(), 6);
        assert_eq!(polys[0].len(), 78);
        let mut total = 0.0;
        for poly in &polys {
            assert!(
                is_concave(&project(poly)),
                "fixture polygon should be concave"
            );
            total += check(poly);
        }

        // Through the loader: same triangle count and area, with negative indices.
        let parts = load_obj(Path::new("tests/fixtures/sponza_concave.obj")).unwrap();
        assert_eq!(parts.len(), 1);
        let mesh = &parts[0].mesh;
        let expected: usize = polys.iter().map(|p| p.len() - 2).sum();
        assert_eq!(mesh.triangle_count(), expected);
        let loaded: f64 = mesh
            .indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| mesh.positions[t[k] as usize].as_dvec3());
                (b - a).cross(c - a).length() * 0.5
            })
            .sum();
        assert!(
            (loaded - total).abs() <= 1e-4 * total,
            "{loaded} vs {total}"
        );
    }

    #[test]
    fn fan_would_fail_on_sponza() {
        // The reason tobj's fan is not used: on these polygons it folds over.
        let polys = read_polygons("tests/fixtures/sponza_concave.obj");
        let folded = polys.iter().any(|poly| {
            let p = project(poly);
            (1..p.len() - 1).any(|i| (p[i] - p[0]).perp_dot(p[i + 1] - p[0]) < -1e-9)
        });
        assert!(folded);
    }

    fn xy(points: &[(f32, f32)]) -> Vec<Vec3> {
        points.iter().map(|&(x, y)| Vec3::new(x, y, 0.0)).collect()
    }

    #[test]
    fn l_shape() {
        let l = xy(&[(0., 0.), (2., 0.), (2., 1.), (1., 1.), (1., 2.), (0., 2.)]);
        assert!((check(&l) - 3.0).abs() < 1e-9);
        // Same polygon tilted out of the xy plane and listed clockwise.
        let m = glam::Mat3::from_euler(glam::EulerRot::XYZ, 0.7, -0.3, 1.1);
        let mut tilted: Vec<Vec3> = l.iter().map(|&p| m * p).collect();
        tilted.reverse();
        assert!((check(&tilted) - 3.0).abs() < 1e-5);
    }

    #[test]
    fn star() {
        let star: Vec<Vec3> = (0..10)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / 10.0;
                let r = if i % 2 == 0 { 1.0 } else { 0.38 };
                Vec3::new(r * a.cos(), 0.0, -r * a.sin())
            })
            .collect();
        check(&star);
    }

    #[test]
    fn collinear_corners_and_degenerate_input() {
        // A square with extra corners on its edges and a repeated corner.
        let sq = xy(&[
            (0., 0.),
            (1., 0.),
            (2., 0.),
            (2., 1.),
            (2., 2.),
            (1., 2.),
            (1., 2.),
            (0., 2.),
            (0., 1.),
        ]);
        assert!((check(&sq) - 4.0).abs() < 1e-9);
        // A comb: many reflex corners.
        let mut comb = vec![(0.0, 0.0), (9.0, 0.0)];
        for i in (0..9).rev() {
            let x = i as f32;
            comb.push((x + 1.0, if i % 2 == 0 { 3.0 } else { 1.0 }));
            comb.push((x, if i % 2 == 0 { 3.0 } else { 1.0 }));
        }
        check(&xy(&comb));
        // Fully degenerate: all on a line, or all the same point. No panic, n - 2.
        let line = xy(&[(0., 0.), (1., 0.), (2., 0.), (3., 0.)]);
        assert_eq!(triangulate_polygon(&line).len(), 2);
        assert_eq!(triangulate_polygon(&[Vec3::ONE; 5]).len(), 3);
        assert!(triangulate_polygon(&[Vec3::ZERO, Vec3::X]).is_empty());
        let nan = [Vec3::NAN, Vec3::X, Vec3::Y, Vec3::ONE];
        assert_eq!(triangulate_polygon(&nan).len(), 2);
    }
}
