//! The vertex stage: positions to clip space, and the per-vertex varyings.
//!
//! A [`VertexShader`] is called once per vertex (not per index), in parallel over
//! chunks of vertices; it writes `varying_count()` floats and returns the clip-space
//! position. The results live in one flat [`VertexBuffer`] with a fixed stride, so the
//! rasterizer pays only for the varyings a shader declares.

use glam::Vec4;
use rayon::prelude::*;

/// A vertex shader: one vertex in, a clip-space position and its varyings out.
pub trait VertexShader: Sync {
    /// Number of `f32` varyings written per vertex.
    fn varying_count(&self) -> usize;
    /// Shades vertex `index`, writing exactly `varying_count()` floats to `varyings`.
    fn shade_vertex(&self, index: u32, varyings: &mut [f32]) -> Vec4;
}

/// Clip positions and varyings of every vertex of a draw.
#[derive(Clone, Debug, Default)]
pub struct VertexBuffer {
    /// Clip-space position of each vertex.
    pub clip: Vec<Vec4>,
    /// `stride` floats per vertex.
    pub varyings: Vec<f32>,
    /// Varyings per vertex.
    pub stride: usize,
}

impl VertexBuffer {
    /// Varyings of row `i`.
    #[inline]
    pub fn row(&self, i: u32) -> &[f32] {
        let s = self.stride;
        &self.varyings[i as usize * s..(i as usize + 1) * s]
    }
}

/// Vertices a worker takes at a time.
const CHUNK: usize = 1024;

/// Runs the vertex shader over `vertex_count` vertices.
pub fn run_vertex_stage<VS: VertexShader + ?Sized>(vs: &VS, vertex_count: u32) -> VertexBuffer {
    let mut out = VertexBuffer::default();
    run_vertex_stage_into(vs, vertex_count, &mut out);
    out
}

/// [`run_vertex_stage`] into `out`, reusing its vectors (every row is rewritten).
pub fn run_vertex_stage_into<VS: VertexShader + ?Sized>(
    vs: &VS,
    vertex_count: u32,
    out: &mut VertexBuffer,
) {
    let stride = vs.varying_count();
    let n = vertex_count as usize;
    let VertexBuffer {
        clip,
        varyings,
        stride: out_stride,
    } = out;
    clip.clear();
    clip.resize(n, Vec4::ZERO);
    // A zero stride still needs one chunk per vertex chunk for the zip below.
    let alloc = stride.max(1);
    varyings.clear();
    varyings.resize(n * alloc, 0.0);
    clip.par_chunks_mut(CHUNK)
        .zip(varyings.par_chunks_mut(CHUNK * alloc))
        .enumerate()
        .for_each(|(chunk, (clip, var))| {
            for (i, c) in clip.iter_mut().enumerate() {
                let index = (chunk * CHUNK + i) as u32;
                *c = vs.shade_vertex(index, &mut var[i * alloc..i * alloc + stride]);
            }
        });
    if stride == 0 {
        varyings.clear();
    }
    *out_stride = stride;
}

/// A vertex shader that returns positions already in clip space, with their varyings:
/// for tests, tools and callers that transform vertices themselves.
#[derive(Clone, Debug, Default)]
pub struct ClipSpaceVertices {
    /// Clip-space position of each vertex.
    pub clip: Vec<Vec4>,
    /// `stride` floats per vertex.
    pub varyings: Vec<f32>,
    /// Varyings per vertex.
    pub stride: usize,
}

impl VertexShader for ClipSpaceVertices {
    fn varying_count(&self) -> usize {
        self.stride
    }
    fn shade_vertex(&self, index: u32, varyings: &mut [f32]) -> Vec4 {
        let i = index as usize;
        varyings.copy_from_slice(&self.varyings[i * self.stride..(i + 1) * self.stride]);
        self.clip[i]
    }
}
