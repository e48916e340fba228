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

mod assembly;
mod bin;
mod clip;
mod setup;
mod shade;
mod tile;
mod vertex;

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::quad::FragmentShader;
use crate::target::{Target, TileTarget};
pub use assembly::{clip_and_setup, AssemblyBuffers};
pub use bin::bin_triangles;
pub use setup::CullMode;
pub use setup::SetupTriangle;
pub use shade::{Blend, PipelineState, QuadStats, BATCH as QUAD_BATCH};
pub use vertex::{run_vertex_stage, ClipSpaceVertices, VertexBuffer, VertexShader};

/// A draw call the pipeline cannot run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DrawError {
    /// The index count is not a multiple of three.
    IndexCount(usize),
    /// An index refers past the last vertex.
    IndexOutOfRange {
        /// Position of the index in the index list.
        position: usize,
        /// The index.
        index: u32,
        /// Vertices in the draw.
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
    /// Triangles submitted.
    pub triangles_in: u64,
    /// Triangles after clipping, culling and setup.
    pub triangles_setup: u64,
    /// Triangle-tile pairs in the bins.
    pub bin_entries: u64,
    /// Quads shaded and their lanes.
    pub quads: QuadStats,
    /// Time in the vertex stage.
    pub time_vertex: Duration,
    /// Time in clipping and triangle setup.
    pub time_setup: Duration,
    /// Time binning triangles into tiles.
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

/// What a draw needs besides its inputs: the vertex buffer, the set-up triangles,
/// the assembly's chunk buffers and the bins. A caller that keeps one across draws
/// (the prepared [`crate::render::Renderer`] does) draws without allocating once the
/// buffers have grown to the largest draw: no fresh pages, no page faults.
#[derive(Default)]
pub struct DrawBuffers {
    vertices: VertexBuffer,
    assembly: AssemblyBuffers,
    triangles: Vec<SetupTriangle>,
    bins: bin::Bins,
    /// One tile's bin, for [`draw_tile`].
    tile_bin: Vec<u32>,
}

/// How a draw runs, besides its inputs: the working buffers to reuse and the progress
/// callback. `DrawOptions::default()` is a draw with fresh buffers and no progress.
#[derive(Default)]
pub struct DrawOptions<'a> {
    /// Buffers kept between draws (the prepared [`crate::render::Renderer`] keeps
    /// them); `None` makes a fresh set for this draw.
    pub buffers: Option<&'a mut DrawBuffers>,
    /// Called with (tiles done, tiles total) as tiles finish, from worker threads, in
    /// no particular order.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

/// Draws an indexed triangle list into `target`: the pipeline's one entry.
pub fn draw<VS: VertexShader + ?Sized, FS: FragmentShader + ?Sized>(
    target: &mut Target,
    state: &PipelineState,
    vs: &VS,
    vertex_count: u32,
    indices: &[u32],
    fs: &FS,
    opts: DrawOptions<'_>,
) -> Result<DrawStats, DrawError> {
    draw_then(target, state, vs, vertex_count, indices, fs, opts, None)
}

/// What a frame's last draw does with each tile once it is drawn, on the worker that
/// drew it while the tile is in its cache (the prepared renderer's fused tone map).
pub(crate) type TileFinish<'a> = &'a (dyn Fn(&TileTarget<'_>) + Sync);

/// [`draw`], then `finish` on every tile (drawn or not).
#[allow(clippy::too_many_arguments)]
pub(crate) fn draw_then<VS: VertexShader + ?Sized, FS: FragmentShader + ?Sized>(
    target: &mut Target,
    state: &PipelineState,
    vs: &VS,
    vertex_count: u32,
    indices: &[u32],
    fs: &FS,
    opts: DrawOptions<'_>,
    finish: Option<TileFinish<'_>>,
) -> Result<DrawStats, DrawError> {
    let mut own = DrawBuffers::default();
    let buffers = opts.buffers.unwrap_or(&mut own);
    let silent = |_: usize, _: usize| {};
    let progress = opts.progress.unwrap_or(&silent);
    let (width, height) = (target.width(), target.height());
    let mut stats = vertex_and_setup(
        width,
        height,
        state,
        vs,
        vertex_count,
        indices,
        buffers,
        None,
    )?;
    let DrawBuffers {
        vertices,
        triangles,
        bins,
        ..
    } = buffers;

    let t = Instant::now();
    bin::bin_triangles_into(triangles, target.width(), target.height(), bins);
    stats.bin_entries = bins.bins.iter().map(|b| b.len() as u64).sum();
    stats.time_binning = t.elapsed();

    let t = Instant::now();
    let draw = shade::DrawState {
        state: *state,
        shader: fs,
        triangles,
        vertices,
    };
    let total = bins.bins.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // A frame's only draw (its clear still pending) whose tiles go to a sink: each
    // tile is drawn in the worker's scratch tile (`TileTarget::with_scratch`) and the
    // target keeps its clear.
    let scratch = match (finish, target.pending_clear()) {
        (Some(_), Some(c)) if target.invocations.is_none() => Some(c),
        _ => None,
    };
    let mut tiles = target.tiles_mut();
    // Chosen once per draw, on the calling thread, so every tile runs the same copy.
    let level = crate::simd::level();
    stats.quads = tiles
        .par_iter_mut()
        .zip(bins.bins.par_iter())
        .map(|(tile, bin)| {
            let mut s = QuadStats::default();
            let mut run = |tile: &mut TileTarget<'_>| {
                tile.clear_if_pending();
                if !bin.is_empty() {
                    let job = tile::TileJob {
                        draw: &draw,
                        bin,
                        tile,
                        stats: &mut s,
                    };
                    crate::simd::dispatch(level, job);
                }
                if let Some(f) = finish {
                    f(tile);
                }
            };
            match scratch {
                Some(_) => tile.with_scratch(run),
                None => run(tile),
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            s
        })
        .reduce(QuadStats::default, |a, b| a + b);
    drop(tiles);
    if let Some(c) = scratch {
        target.restore_pending_clear(c);
    }
    stats.time_raster_shade = t.elapsed();
    Ok(stats)
}

/// The stages before binning, over the whole draw on a `width` x `height` target: the
/// checks of the index list, the vertex stage, clipping and triangle setup, into
/// `buffers`; with `region`, only the triangles that may reach it are set up
/// ([`assembly::Region`]).
#[allow(clippy::too_many_arguments)]
fn vertex_and_setup<VS: VertexShader + ?Sized>(
    width: u32,
    height: u32,
    state: &PipelineState,
    vs: &VS,
    vertex_count: u32,
    indices: &[u32],
    buffers: &mut DrawBuffers,
    region: Option<assembly::Region>,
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
    let DrawBuffers {
        vertices,
        assembly,
        triangles,
        ..
    } = buffers;

    let t = Instant::now();
    vertex::run_vertex_stage_into(vs, vertex_count, vertices);
    stats.time_vertex = t.elapsed();

    let t = Instant::now();
    assembly::clip_and_setup_region_into(
        width, height, state.cull, vertices, indices, assembly, triangles, region,
    );
    stats.triangles_setup = triangles.len() as u64;
    stats.time_setup = t.elapsed();
    Ok(stats)
}

/// [`draw`] into one tile of a `width` x `height` target: the same vertex stage,
/// clipping and setup (of the triangles that may reach the tile), then only `tile`'s bin
/// ([`bin::bin_tile_into`]: the triangles the frame's binning gives that tile, in the
/// same order), rasterized and shaded by the same per-level tile kernel. The tile
/// ends up with the pixels the frame's draw gives it, bit for bit, at the cost of one
/// tile's shading (the inspector's click).
#[allow(clippy::too_many_arguments)]
pub(crate) fn draw_tile<VS: VertexShader + ?Sized, FS: FragmentShader + ?Sized>(
    width: u32,
    height: u32,
    tile: &mut TileTarget<'_>,
    state: &PipelineState,
    vs: &VS,
    vertex_count: u32,
    indices: &[u32],
    fs: &FS,
    buffers: &mut DrawBuffers,
) -> Result<DrawStats, DrawError> {
    // Triangles that cannot reach the tile are not set up (nor binned).
    let region = assembly::Region::around(
        tile.x0,
        tile.y0,
        tile.x0 + tile.width,
        tile.y0 + tile.height,
    );
    let mut stats = vertex_and_setup(
        width,
        height,
        state,
        vs,
        vertex_count,
        indices,
        buffers,
        Some(region),
    )?;
    let DrawBuffers {
        vertices,
        triangles,
        tile_bin,
        ..
    } = buffers;
    let t = Instant::now();
    let tile_xy = (
        tile.x0 / crate::target::TILE_SIZE,
        tile.y0 / crate::target::TILE_SIZE,
    );
    bin::bin_tile_into(triangles, width, height, tile_xy, tile_bin);
    stats.bin_entries = tile_bin.len() as u64;
    stats.time_binning = t.elapsed();

    let t = Instant::now();
    let draw = shade::DrawState {
        state: *state,
        shader: fs,
        triangles,
        vertices,
    };
    tile.clear_if_pending();
    if !tile_bin.is_empty() {
        let job = tile::TileJob {
            draw: &draw,
            bin: tile_bin,
            tile,
            stats: &mut stats.quads,
        };
        crate::simd::dispatch(crate::simd::level(), job);
    }
    stats.time_raster_shade = t.elapsed();
    Ok(stats)
}
