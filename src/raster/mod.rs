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
use clip::{clip_triangle, frustum_outcode, ClipPlanes, NewVertices};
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
    let vb: &VertexBuffer = vertices;
    let level = crate::simd::level();
    let chunks: Vec<(Vec<SetupTriangle>, NewVertices)> = indices
        .par_chunks(SETUP_CHUNK * 3)
        .enumerate()
        .map(|(chunk, idx)| {
            let job = SetupChunk {
                viewport: &viewport,
                planes: &planes,
                cull,
                vb,
                base,
                first_id: (chunk * SETUP_CHUNK) as u32,
                idx,
            };
            crate::simd::dispatch(level, job)
        })
        .collect();

    // Give each chunk's new vertices their final rows, in chunk order.
    let mut triangles = Vec::with_capacity(indices.len() / 3);
    let mut offset = 0u32;
    for (mut tris, new) in chunks {
        if offset != 0 {
            for t in &mut tris {
                for v in &mut t.vertex {
                    if *v >= base {
                        *v += offset;
                    }
                }
            }
        }
        offset += new.clip.len() as u32;
        vertices.clip.extend_from_slice(&new.clip);
        vertices.varyings.extend_from_slice(&new.varyings);
        triangles.extend(tris);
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
}

impl crate::simd::Kernel for SetupChunk<'_> {
    type Output = (Vec<SetupTriangle>, NewVertices);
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
        } = self;
        let mut out = Vec::with_capacity(idx.len() / 3);
        let mut new = NewVertices {
            base,
            ..Default::default()
        };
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
            let code = planes.outcode(clip[0]) | planes.outcode(clip[1]) | planes.outcode(clip[2]);
            if code == 0 {
                out.extend(setup_triangle(viewport, cull, clip, rows, primitive_id));
                continue;
            }
            let var = rows.map(|r| vb.row(r));
            for sub in clip_triangle(planes, code, clip, rows, var, vb.stride, &mut new) {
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
        (out, new)
    }
}
