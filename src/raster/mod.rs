//! The rasterization pipeline: [`draw`] runs the stages in order, and nothing else.
//!
//! ```text
//! vertex stage -> clip -> setup -> bin -> per tile (in parallel): blocks -> quads -> shade
//! ```
//!
//! Every stage that runs in parallel either maps items to results in their original
//! order (vertices, triangles) or owns a disjoint tile of the target, so the output is
//! bit-identical whatever the number of threads. Threads come from the current rayon
//! pool: run `draw` inside `ThreadPool::install` to choose their number.

pub mod bin;
pub mod clip;
pub mod setup;
pub mod shade;
pub mod tile;
pub mod vertex;

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::quad::FragmentShader;
use crate::target::Target;
use clip::{
    clip_triangle, frustum_outcode, inside_frustum_is_inside_planes, ClipPlanes, NewVertices,
};
pub use setup::CullMode;
pub use setup::SetupTriangle;
use setup::{setup_triangle, Viewport};
pub use shade::{Blend, PipelineState, QuadStats};
pub use vertex::{ClipSpaceVertices, VertexBuffer, VertexShader};

/// A draw call the pipeline cannot run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DrawError {
    /// The index count is not a multiple of three.
    IndexCount(usize),
    /// An index refers past the last vertex.
    IndexOutOfRange {
        position: usize,
        index: u32,
        vertex_count: u32,
    },
}

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DrawError::IndexCount(n) => write!(f, "index count {n} is not a multiple of 3"),
            DrawError::IndexOutOfRange {
                position,
                index,
                vertex_count,
            } => write!(
                f,
                "index {index} at position {position} is out of range ({vertex_count} vertices)"
            ),
        }
    }
}
impl std::error::Error for DrawError {}

/// What a draw did and how long each stage took.
#[derive(Clone, Copy, Debug, Default)]
pub struct DrawStats {
    pub triangles_in: u64,
    /// Triangles after clipping, culling and setup.
    pub triangles_setup: u64,
    /// Triangle-tile pairs in the bins.
    pub bin_entries: u64,
    pub quads: QuadStats,
    pub time_vertex: Duration,
    pub time_setup: Duration,
    pub time_binning: Duration,
    /// Rasterization and shading, which run interleaved per tile.
    pub time_raster_shade: Duration,
}

impl std::ops::AddAssign for DrawStats {
    fn add_assign(&mut self, o: DrawStats) {
        self.triangles_in += o.triangles_in;
        self.triangles_setup += o.triangles_setup;
        self.bin_entries += o.bin_entries;
        self.quads = self.quads + o.quads;
        self.time_vertex += o.time_vertex;
        self.time_setup += o.time_setup;
        self.time_binning += o.time_binning;
        self.time_raster_shade += o.time_raster_shade;
    }
}

/// Triangles a setup worker takes at a time.
const SETUP_CHUNK: usize = 2048;
/// Chunks set up between two copies into the output: their buffers (about 11 MB of
/// triangles) are reused from round to round, so they stay in cache and are paged in
/// once per draw, not once per chunk.
const SETUP_ROUND: usize = 32;

/// Draws an indexed triangle list into `target`.
pub fn draw<VS: VertexShader + ?Sized, FS: FragmentShader + ?Sized>(
    target: &mut Target,
    state: &PipelineState,
    vs: &VS,
    vertex_count: u32,
    indices: &[u32],
    fs: &FS,
) -> Result<DrawStats, DrawError> {
    draw_with_progress(target, state, vs, vertex_count, indices, fs, &|_, _| {})
}

/// [`draw`], calling `progress(tiles_done, tiles_total)` as tiles finish (from worker
/// threads, in no particular order).
pub fn draw_with_progress<VS: VertexShader + ?Sized, FS: FragmentShader + ?Sized>(
    target: &mut Target,
    state: &PipelineState,
    vs: &VS,
    vertex_count: u32,
    indices: &[u32],
    fs: &FS,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<DrawStats, DrawError> {
    if indices.len() % 3 != 0 {
        return Err(DrawError::IndexCount(indices.len()));
    }
    if let Some((position, &index)) = indices.iter().enumerate().find(|(_, &i)| i >= vertex_count) {
        return Err(DrawError::IndexOutOfRange {
            position,
            index,
            vertex_count,
        });
    }
    let mut stats = DrawStats {
        triangles_in: (indices.len() / 3) as u64,
        ..Default::default()
    };

    let t = Instant::now();
    let mut vertices = vertex::run_vertex_stage(vs, vertex_count);
    stats.time_vertex = t.elapsed();

    let t = Instant::now();
    let triangles = clip_and_setup(
        target.width(),
        target.height(),
        state.cull,
        &mut vertices,
        indices,
    );
    stats.triangles_setup = triangles.len() as u64;
    stats.time_setup = t.elapsed();

    let t = Instant::now();
    let bins = bin::bin_triangles(&triangles, target.width(), target.height());
    stats.bin_entries = bins.bins.iter().map(|b| b.len() as u64).sum();
    stats.time_binning = t.elapsed();

    let t = Instant::now();
    let draw = shade::DrawState {
        state: *state,
        shader: fs,
        triangles: &triangles,
        vertices: &vertices,
    };
    let total = bins.bins.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut tiles = target.tiles_mut();
    // Chosen once per draw, on the calling thread, so every tile runs the same copy.
    let level = crate::simd::level();
    stats.quads = tiles
        .par_iter_mut()
        .zip(bins.bins.par_iter())
        .map(|(tile, bin)| {
            let mut s = QuadStats::default();
            if !bin.is_empty() {
                let job = tile::TileJob {
                    draw: &draw,
                    bin,
                    tile,
                    stats: &mut s,
                };
                crate::simd::dispatch(level, job);
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            s
        })
        .reduce(QuadStats::default, |a, b| a + b);
    stats.time_raster_shade = t.elapsed();
    Ok(stats)
}

/// Clips and sets up every triangle of an indexed list for a `width` x `height`
/// target, keeping submission order; vertices made by clipping are appended to
/// `vertices`. Indices must be in range (as [`draw`] checks).
///
/// The list is cut into chunks of `SETUP_CHUNK` (2048) triangles, set up in parallel
/// `SETUP_ROUND` (32) chunks at a time into reused buffers, each round then copied (in
/// parallel too) to its place in the output. Writing every chunk to a fresh vector and
/// concatenating them afterwards cost more than the setup itself: two passes over
/// hundreds of megabytes at 1M triangles, each page faulted in on first touch, and
/// the concatenation serial.
pub fn clip_and_setup(
    width: u32,
    height: u32,
    cull: CullMode,
    vertices: &mut VertexBuffer,
    indices: &[u32],
) -> Vec<SetupTriangle> {
    let viewport = Viewport { width, height };
    let planes = ClipPlanes::new(width, height);
    let base = vertices.clip.len() as u32;
    let level = crate::simd::level();
    let chunk_count = indices.len().div_ceil(SETUP_CHUNK * 3);
    let mut buffers: Vec<(Vec<SetupTriangle>, NewVertices)> = (0..chunk_count.min(SETUP_ROUND))
        .map(|_| (Vec::new(), NewVertices::default()))
        .collect();
    // Without clipping a triangle gives at most one: enough room for the usual case.
    let mut triangles = Vec::with_capacity(indices.len() / 3);
    // Rows added so far to `vertices` (by earlier rounds), and within this round.
    let mut added = 0u32;
    let mut offsets = vec![0u32; buffers.len()];
    for (round, idx) in indices.chunks(SETUP_CHUNK * 3 * SETUP_ROUND).enumerate() {
        let vb: &VertexBuffer = vertices;
        let first_chunk = round * SETUP_ROUND;
        buffers
            .par_iter_mut()
            .zip(idx.par_chunks(SETUP_CHUNK * 3))
            .enumerate()
            .for_each(|(k, ((tris, new), idx))| {
                tris.clear();
                new.clip.clear();
                new.varyings.clear();
                // Rows are numbered from the input's end, renumbered on copy.
                new.base = base;
                let job = SetupChunk {
                    viewport: &viewport,
                    planes: &planes,
                    cull,
                    vb,
                    base,
                    first_id: ((first_chunk + k) * SETUP_CHUNK) as u32,
                    idx,
                    out: tris,
                    new,
                };
                crate::simd::dispatch(level, job)
            });
        let used = idx.len().div_ceil(SETUP_CHUNK * 3);
        let round = &buffers[..used];

        // Give each chunk's new vertices their final rows, in chunk order.
        for ((_, new), offset) in round.iter().zip(&mut offsets) {
            *offset = added;
            added += new.clip.len() as u32;
            vertices.clip.extend_from_slice(&new.clip);
            vertices.varyings.extend_from_slice(&new.varyings);
        }

        let count: usize = round.iter().map(|(t, _)| t.len()).sum();
        triangles.reserve(count);
        let mut rest = &mut triangles.spare_capacity_mut()[..count];
        let mut parts = Vec::with_capacity(used);
        for (tris, _) in round {
            let (part, tail) = rest.split_at_mut(tris.len());
            parts.push(part);
            rest = tail;
        }
        parts
            .into_par_iter()
            .zip(round.par_iter())
            .zip(offsets.par_iter())
            .for_each(|((part, (tris, _)), &offset)| {
                for (slot, t) in part.iter_mut().zip(tris) {
                    let mut t = *t;
                    if offset != 0 {
                        for v in &mut t.vertex {
                            if *v >= base {
                                *v += offset;
                            }
                        }
                    }
                    slot.write(t);
                }
            });
        let len = triangles.len() + count;
        // SAFETY: the parts tile the `count` slots after the initialized ones, and
        // each was written above (a part is exactly as long as its chunk's triangles).
        unsafe { triangles.set_len(len) };
    }
    triangles
}

/// One chunk of [`clip_and_setup`], compiled per [`crate::simd`] level (snapping's
/// `round` is a libm call on baseline x86-64).
struct SetupChunk<'a> {
    viewport: &'a Viewport,
    planes: &'a ClipPlanes,
    cull: CullMode,
    vb: &'a VertexBuffer,
    base: u32,
    first_id: u32,
    idx: &'a [u32],
    /// Empty on entry; the chunk's triangles, in order.
    out: &'a mut Vec<SetupTriangle>,
    /// Empty on entry, `base` set; rows made by clipping.
    new: &'a mut NewVertices,
}

impl crate::simd::Kernel for SetupChunk<'_> {
    type Output = ();
    #[inline(always)]
    fn run(self) -> Self::Output {
        let SetupChunk {
            viewport,
            planes,
            cull,
            vb,
            base,
            first_id,
            idx,
            out,
            new,
        } = self;
        out.reserve(idx.len() / 3);
        for (k, tri) in idx.chunks_exact(3).enumerate() {
            let primitive_id = first_id + k as u32;
            let rows = [tri[0], tri[1], tri[2]];
            let clip = [
                vb.clip[rows[0] as usize],
                vb.clip[rows[1] as usize],
                vb.clip[rows[2] as usize],
            ];
            let f = [
                frustum_outcode(clip[0]),
                frustum_outcode(clip[1]),
                frustum_outcode(clip[2]),
            ];
            if f[0] & f[1] & f[2] != 0 {
                continue; // wholly outside one plane of the view frustum
            }
            // Most triangles are wholly inside the frustum: no guard-band dots for them.
            let code = if f[0] | f[1] | f[2] == 0 && inside_frustum_is_inside_planes(&clip) {
                0
            } else {
                planes.outcode(clip[0]) | planes.outcode(clip[1]) | planes.outcode(clip[2])
            };
            if code == 0 {
                out.extend(setup_triangle(viewport, cull, clip, rows, primitive_id));
                continue;
            }
            let var = rows.map(|r| vb.row(r));
            for sub in clip_triangle(planes, code, clip, rows, var, vb.stride, new) {
                let c = sub.map(|r| {
                    if r >= base {
                        new.clip[(r - base) as usize]
                    } else {
                        vb.clip[r as usize]
                    }
                });
                out.extend(setup_triangle(viewport, cull, c, sub, primitive_id));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Kernel;
    use glam::Vec4;

    /// The whole list as one chunk, serially: what the rounds must reproduce.
    fn serial(width: u32, height: u32, vb: &mut VertexBuffer, idx: &[u32]) -> Vec<SetupTriangle> {
        let base = vb.clip.len() as u32;
        let (mut out, mut new) = (Vec::new(), NewVertices::default());
        new.base = base;
        SetupChunk {
            viewport: &Viewport { width, height },
            planes: &ClipPlanes::new(width, height),
            cull: CullMode::None,
            vb,
            base,
            first_id: 0,
            idx,
            out: &mut out,
            new: &mut new,
        }
        .run();
        vb.clip.extend_from_slice(&new.clip);
        vb.varyings.extend_from_slice(&new.varyings);
        out
    }

    #[test]
    fn rounds_and_chunks_match_one_serial_pass() {
        // More than two rounds of triangles; every 7th crosses the near plane (and
        // some the guard band), so new vertices are made in many chunks and rounds.
        let n = 2 * SETUP_ROUND * SETUP_CHUNK + 1000;
        let mut h = 1u32;
        let mut rnd = || {
            h = h.wrapping_mul(747796405).wrapping_add(2891336453);
            (h >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let mut clip = Vec::new();
        let mut varyings = Vec::new();
        for t in 0..n {
            let (cx, cy) = (rnd(), rnd());
            for _ in 0..3 {
                let z = if t % 7 == 0 { rnd() } else { 0.5 + 0.4 * rnd() };
                let x = if t % 61 == 0 {
                    40.0 * rnd()
                } else {
                    cx + 0.05 * rnd()
                };
                clip.push(Vec4::new(x, cy + 0.05 * rnd(), z, 1.0));
                varyings.extend([rnd(), rnd()]);
            }
        }
        let indices: Vec<u32> = (0..3 * n as u32).collect();
        let vb = VertexBuffer {
            clip,
            varyings,
            stride: 2,
        };
        let (mut a, mut b) = (vb.clone(), vb);
        let expected = serial(300, 200, &mut a, &indices);
        let got = clip_and_setup(300, 200, CullMode::None, &mut b, &indices);
        assert!(
            a.clip.len() > 3 * n + 1000,
            "the test clips: {}",
            a.clip.len()
        );
        assert_eq!(got, expected);
        assert_eq!(b.clip, a.clip);
        assert_eq!(b.varyings, a.varyings);
    }
}
