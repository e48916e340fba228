//! Indexed triangle meshes and the vertex attributes the shaders need.
//!
//! A `Mesh` is flat arrays (structure of arrays), one entry per vertex, plus a
//! triangle index list, because that is what the vertex stage walks. The
//! attribute generators here never produce NaN: degenerate triangles are
//! skipped and a vertex with nothing to average gets a fixed fallback (+y for
//! normals, any perpendicular for tangents), since one NaN vertex would poison
//! every quad that touches it.

use glam::{Vec2, Vec3, Vec4};

/// An indexed triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Object-space positions.
    pub positions: Vec<Vec3>,
    /// Unit normals, one per position.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, one per position, origin top-left (wgpu);
    /// empty when the mesh has none.
    pub uvs: Vec<Vec2>,
    /// Tangents: xyz unit tangent along +u, w = bitangent sign, so that
    /// `bitangent = w * cross(normal, tangent)`; empty unless generated.
    pub tangents: Vec<Vec4>,
    /// Triangle list, three indices per triangle, counter-clockwise front faces.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Bytes the mesh holds, counting a tangent for every vertex whether it has one yet
    /// or not (the scene may attach them), for the memory budget.
    pub fn memory_bytes(&self) -> u64 {
        let vertices = self.positions.len() as u64;
        vertices * (12 + 12 + 8 + 16) + self.indices.len() as u64 * 4
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Axis-aligned bounds `(min, max)` of the positions; `None` when empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
        )
    }

    /// The corner indices of each triangle, skipping any with an index out of range.
    fn triangles(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        let n = self.positions.len();
        self.indices
            .chunks_exact(3)
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .filter(move |t| t.iter().all(|&i| i < n))
    }

    /// Replace `normals` with smooth vertex normals: each face adds its normal
    /// weighted by its area and by the corner angle at the vertex (so a vertex's
    /// normal does not depend on how the surface around it is triangulated).
    /// Degenerate faces are skipped; vertices no face reaches get +y.
    pub fn generate_smooth_normals(&mut self) {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for [a, b, c] in self.triangles() {
            let p = [self.positions[a], self.positions[b], self.positions[c]];
            // |cross| is twice the area: area weighting for free.
            let area_normal = (p[1] - p[0]).cross(p[2] - p[0]);
            if !area_normal.is_finite() || area_normal.length_squared() <= f32::MIN_POSITIVE {
                continue;
            }
            for (k, &v) in [a, b, c].iter().enumerate() {
                let e1 = p[(k + 1) % 3] - p[k];
                let e2 = p[(k + 2) % 3] - p[k];
                let angle = e1.angle_between(e2);
                if angle.is_finite() {
                    acc[v] += area_normal * angle;
                }
            }
        }
        self.normals = acc
            .into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
            .collect();
    }

    /// Unshare vertices so every triangle has its own three, all carrying the
    /// face normal (faceted shading). Tangents are dropped (regenerate them).
    pub fn make_flat(&mut self) {
        let has_uvs = self.uvs.len() == self.positions.len();
        let mut positions = Vec::with_capacity(self.indices.len());
        let mut normals = Vec::with_capacity(self.indices.len());
        let mut uvs = Vec::new();
        for [a, b, c] in self.triangles() {
            let p = [self.positions[a], self.positions[b], self.positions[c]];
            let n = (p[1] - p[0])
                .cross(p[2] - p[0])
                .try_normalize()
                .unwrap_or(Vec3::Y);
            positions.extend_from_slice(&p);
            normals.extend_from_slice(&[n; 3]);
            if has_uvs {
                uvs.extend_from_slice(&[self.uvs[a], self.uvs[b], self.uvs[c]]);
            }
        }
        self.indices = (0..positions.len() as u32).collect();
        self.positions = positions;
        self.normals = normals;
        self.uvs = uvs;
        self.tangents.clear();
    }

    /// Generate tangents from uv derivatives (Lengyel 2001): each triangle's
    /// dP/du and dP/dv are summed per vertex, then dP/du is Gram-Schmidt
    /// orthonormalised against the normal, and w records whether (T, B, N) is
    /// right- or left-handed (mirrored uvs). Vertices without usable uvs get
    /// any unit tangent perpendicular to the normal, with w = +1.
    pub fn generate_tangents(&mut self) {
        let n = self.positions.len();
        if self.normals.len() != n {
            self.generate_smooth_normals();
        }
        let has_uvs = self.uvs.len() == n;
        let mut tan = vec![Vec3::ZERO; n];
        let mut bit = vec![Vec3::ZERO; n];
        if has_uvs {
            for [a, b, c] in self.triangles() {
                let e1 = self.positions[b] - self.positions[a];
                let e2 = self.positions[c] - self.positions[a];
                let d1 = self.uvs[b] - self.uvs[a];
                let d2 = self.uvs[c] - self.uvs[a];
                let det = d1.x * d2.y - d2.x * d1.y;
                if !det.is_finite() || det.abs() <= 1e-20 {
                    continue;
                }
                let t = (e1 * d2.y - e2 * d1.y) / det;
                let s = (e2 * d1.x - e1 * d2.x) / det;
                if !t.is_finite() || !s.is_finite() {
                    continue;
                }
                for v in [a, b, c] {
                    tan[v] += t;
                    bit[v] += s;
                }
            }
        }
        self.tangents = (0..n)
            .map(|i| {
                let normal = self.normals[i].try_normalize().unwrap_or(Vec3::Y);
                let t = tan[i] - normal * normal.dot(tan[i]);
                match t.try_normalize() {
                    Some(t) => {
                        let w = if normal.cross(t).dot(bit[i]) < 0.0 {
                            -1.0
                        } else {
                            1.0
                        };
                        t.extend(w)
                    }
                    None => normal.any_orthonormal_vector().extend(1.0),
                }
            })
            .collect();
    }

    /// Generate tangents unless the mesh already has one per vertex.
    pub fn ensure_tangents(&mut self) {
        if self.tangents.len() != self.positions.len() {
            self.generate_tangents();
        }
    }

    /// Make the attribute arrays consistent: drop uvs and tangents that do not
    /// have one entry per position, renormalise normals (smooth ones if absent).
    pub(crate) fn tidy(&mut self) {
        let n = self.positions.len();
        if self.uvs.len() != n {
            self.uvs.clear();
        }
        if self.tangents.len() != n {
            self.tangents.clear();
        }
        if self.normals.len() != n {
            self.generate_smooth_normals();
        } else {
            for v in &mut self.normals {
                *v = v.try_normalize().unwrap_or(Vec3::Y);
            }
        }
    }
}
