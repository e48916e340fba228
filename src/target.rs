//! Render targets: linear float colour and 32-bit float depth, stored tile by tile,
//! and their resolve to ordinary row-major images.
//!
//! Each [`TILE_SIZE`]² tile is one contiguous slice of every buffer, so the tiles can be
//! handed to rayon workers as disjoint `&mut` slices: no locks, no unsafe, and each
//! worker's writes stay within a few cache-resident kilobytes. Because one tile is
//! always shaded by one worker in submission order, the result does not depend on how
//! many threads there are. The resolve copies tiles back into rows.

/// Width and height of a screen tile in pixels. llvmpipe uses 64 as well; quads
/// (2x2, even-aligned) never straddle a tile because 64 is even. 32 and 128 measured
/// no faster (the table is in `crate::raster::tile`).
pub const TILE_SIZE: u32 = 64;
/// Pixels in a tile.
pub const TILE_PIXELS: usize = (TILE_SIZE * TILE_SIZE) as usize;

/// Memory a frame or an input may ask for unless [`MEMORY_BUDGET_VAR`] says otherwise:
/// 4 GiB. Sizes and counts that come from files or options (the target, a zoomed
/// output, a texture, a mesh) are checked against it *before* anything is allocated,
/// so an over-large request is an error naming what was asked and what is allowed,
/// never an abort for want of memory halfway through.
pub const DEFAULT_MEMORY_BUDGET: u64 = 4 << 30;

/// The environment variable that sets the memory budget, in GiB (e.g. `16`, `0.5`).
pub const MEMORY_BUDGET_VAR: &str = "QUADRASTER_MEMORY_BUDGET_GIB";

/// Bytes a frame allocates per target pixel, counted generously over every path that
/// makes one: the tiled colour and depth (20, padded to whole tiles), invocation counts
/// of the debug views (8), the resolved raw image and the display image (16 each), the
/// 8-bit output (3) and a reference's f64 sum (32).
pub const FRAME_BYTES_PER_PIXEL: u64 = 96;

/// The memory budget in bytes: [`MEMORY_BUDGET_VAR`] if set, else
/// [`DEFAULT_MEMORY_BUDGET`]. A value that is not a positive number of GiB is an error
/// naming the variable.
pub fn memory_budget() -> Result<u64, String> {
    match std::env::var(MEMORY_BUDGET_VAR) {
        Err(std::env::VarError::NotPresent) => Ok(DEFAULT_MEMORY_BUDGET),
        Err(std::env::VarError::NotUnicode(v)) => Err(format!(
            "{MEMORY_BUDGET_VAR}: expected a positive number of GiB, got {v:?}"
        )),
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(g) if g.is_finite() && g > 0.0 && g <= 1e9 => Ok((g * (1u64 << 30) as f64) as u64),
            _ => Err(format!(
                "{MEMORY_BUDGET_VAR}: expected a positive number of GiB, got \"{v}\""
            )),
        },
    }
}

/// `bytes` as a short human figure: `512 MiB`, `9.7 GiB`.
pub fn format_bytes(bytes: u64) -> String {
    const MIB: f64 = (1u64 << 20) as f64;
    const GIB: f64 = (1u64 << 30) as f64;
    let b = bytes as f64;
    if b >= GIB {
        format!("{:.1} GiB", b / GIB)
    } else if b >= MIB {
        format!("{:.0} MiB", b / MIB)
    } else {
        format!("{bytes} bytes")
    }
}

/// Checks that `bytes` (an estimate of what is about to be allocated) fits the memory
/// budget; the error says how much was asked for and how much is allowed, for the
/// caller to prefix with what asked.
pub fn check_memory(bytes: u64) -> Result<(), String> {
    let budget = memory_budget()?;
    if bytes <= budget {
        Ok(())
    } else {
        Err(format!(
            "needs about {} of memory, more than the {} allowed (set {MEMORY_BUDGET_VAR} to \
             allow more)",
            format_bytes(bytes),
            format_bytes(budget)
        ))
    }
}

/// A depth comparison, as in WebGPU's `CompareFunction`: a fragment passes when
/// `fragment_depth OP stored_depth`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CompareFunction {
    /// Never passes.
    Never,
    /// Passes when nearer (the default).
    #[default]
    Less,
    /// Passes when nearer or equal.
    LessEqual,
    /// Passes when equal.
    Equal,
    /// Passes when farther.
    Greater,
    /// Passes when farther or equal.
    GreaterEqual,
    /// Passes when different.
    NotEqual,
    /// Always passes.
    Always,
}

impl CompareFunction {
    /// Whether `fragment OP stored` holds (NaN compares false except for `Always` and
    /// `NotEqual`, as IEEE comparisons do on GPUs).
    #[inline]
    pub fn passes(self, fragment: f32, stored: f32) -> bool {
        match self {
            CompareFunction::Never => false,
            CompareFunction::Less => fragment < stored,
            CompareFunction::LessEqual => fragment <= stored,
            CompareFunction::Equal => fragment == stored,
            CompareFunction::Greater => fragment > stored,
            CompareFunction::GreaterEqual => fragment >= stored,
            CompareFunction::NotEqual => fragment != stored,
            CompareFunction::Always => true,
        }
    }

    /// [`CompareFunction::passes`] of four lanes, as a lane mask (bit `l` for lane
    /// `l`). The function is matched once, not per lane, so each arm is one packed
    /// compare: on x86-64 one SSE compare and a sign mask, whose predicates are Rust's
    /// (ordered for `<`, `<=`, `==`, `>`, `>=`, false on a NaN; unordered for `!=`,
    /// true on one), where the compiler made four scalar compares and shifts.
    #[inline(always)]
    pub fn passes_mask(self, fragment: [f32; 4], stored: [f32; 4]) -> u8 {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE is part of x86-64; unaligned loads of four f32s from arrays
            // of four.
            unsafe {
                let (f, s) = (
                    _mm_loadu_ps(fragment.as_ptr()),
                    _mm_loadu_ps(stored.as_ptr()),
                );
                let m = match self {
                    CompareFunction::Never => return 0,
                    CompareFunction::Less => _mm_cmplt_ps(f, s),
                    CompareFunction::LessEqual => _mm_cmple_ps(f, s),
                    CompareFunction::Equal => _mm_cmpeq_ps(f, s),
                    CompareFunction::Greater => _mm_cmpgt_ps(f, s),
                    CompareFunction::GreaterEqual => _mm_cmpge_ps(f, s),
                    CompareFunction::NotEqual => _mm_cmpneq_ps(f, s),
                    CompareFunction::Always => return 0xF,
                };
                _mm_movemask_ps(m) as u8
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            #[inline(always)]
            fn mask(f: [f32; 4], s: [f32; 4], op: impl Fn(f32, f32) -> bool) -> u8 {
                let mut m = 0u8;
                for l in 0..4 {
                    m |= (op(f[l], s[l]) as u8) << l;
                }
                m
            }
            match self {
                CompareFunction::Never => 0,
                CompareFunction::Less => mask(fragment, stored, |f, s| f < s),
                CompareFunction::LessEqual => mask(fragment, stored, |f, s| f <= s),
                CompareFunction::Equal => mask(fragment, stored, |f, s| f == s),
                CompareFunction::Greater => mask(fragment, stored, |f, s| f > s),
                CompareFunction::GreaterEqual => mask(fragment, stored, |f, s| f >= s),
                CompareFunction::NotEqual => mask(fragment, stored, |f, s| f != s),
                CompareFunction::Always => 0xF,
            }
        }
    }
}

/// Per-pixel invocation counts, for the overdraw and helper-lane views.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Invocations {
    /// Fragments whose colour was written (covered and passed the depth test).
    pub written: u32,
    /// Times the pixel ran as a helper lane (uncovered or depth-failed, in a shaded quad).
    pub helper: u32,
}

/// Largest width or height a target may have. Window coordinates, guard band
/// included (`crate::raster::clip::GUARD_BAND_PIXELS`), must fit 24.8 fixed point.
pub const MAX_TARGET_SIZE: u32 = 16384;

/// A frame size [`Target::check_size`] refused: the parameter (`width`, `height` or
/// `width x height`) and why. Converts into [`crate::Error::Parameter`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SizeError {
    /// The parameter at fault.
    pub name: &'static str,
    /// Why it was refused.
    pub message: String,
}

impl std::fmt::Display for SizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.name, self.message)
    }
}

impl std::error::Error for SizeError {}

/// A colour and depth target of `width` x `height` pixels.
#[derive(Clone, Debug)]
pub struct Target {
    width: u32,
    height: u32,
    tiles_x: u32,
    tiles_y: u32,
    pub(crate) color: Vec<[f32; 4]>,
    pub(crate) depth: Vec<f32>,
    pub(crate) invocations: Option<Vec<Invocations>>,
    /// A clear not yet written: the next draw's tile workers write it, each into its
    /// own tile just before rasterizing it ([`Target::clear_in_next_draw`]).
    pending_clear: Option<[f32; 4]>,
}

/// The memory a `width x height` frame is counted for: [`FRAME_BYTES_PER_PIXEL`] per
/// pixel of whole tiles.
fn frame_bytes(width: u32, height: u32) -> u64 {
    let pixels = (width.div_ceil(TILE_SIZE) * TILE_SIZE) as u64
        * (height.div_ceil(TILE_SIZE) * TILE_SIZE) as u64;
    pixels * FRAME_BYTES_PER_PIXEL
}

impl Target {
    /// Checks a frame size before anything of that size is allocated: each side
    /// between 1 and [`MAX_TARGET_SIZE`], and the frame's memory
    /// ([`FRAME_BYTES_PER_PIXEL`] per pixel of whole tiles) within the memory budget.
    /// The one home of the size limit; the renderer and the CLI call it.
    pub fn check_size(width: u32, height: u32) -> Result<(), SizeError> {
        let max = MAX_TARGET_SIZE;
        for (name, v) in [("width", width), ("height", height)] {
            if v == 0 || v > max {
                return Err(SizeError {
                    name,
                    message: format!("must be between 1 and {max}, got {v}"),
                });
            }
        }
        check_memory(frame_bytes(width, height)).map_err(|m| SizeError {
            name: "width x height",
            message: format!("{width}x{height} {m}"),
        })
    }

    /// A target cleared to `clear_color` and depth 1.0.
    ///
    /// The size must be between 1 and [`MAX_TARGET_SIZE`] on each
    /// side; callers validate user input before (see [`crate::Error`]).
    pub fn new(width: u32, height: u32, clear_color: [f32; 4]) -> Target {
        assert!(
            (1..=MAX_TARGET_SIZE).contains(&width) && (1..=MAX_TARGET_SIZE).contains(&height),
            "target size {width}x{height} outside 1..=16384"
        );
        let tiles_x = width.div_ceil(TILE_SIZE);
        let tiles_y = height.div_ceil(TILE_SIZE);
        let n = (tiles_x * tiles_y) as usize * TILE_PIXELS;
        Target {
            width,
            height,
            tiles_x,
            tiles_y,
            color: vec![clear_color; n],
            depth: vec![1.0; n],
            invocations: None,
            pending_clear: None,
        }
    }

    /// Clears colour to `clear_color` and depth to 1.0, and stops counting invocations:
    /// afterwards the target is what `Target::new` of its size would give, without
    /// allocating (and page-faulting) its buffers again.
    pub fn clear(&mut self, clear_color: [f32; 4]) {
        self.clear_in_next_draw(clear_color);
        self.flush_clear();
    }

    /// [`Target::clear`], written by the next draw: each tile worker clears its tile
    /// just before rasterizing into it, while the tile is in its cache, instead of a
    /// pass over the whole target before the draw (41 MB at 1080p). The target must be
    /// drawn, or [`Target::flush_clear`]ed, before it is read.
    pub(crate) fn clear_in_next_draw(&mut self, clear_color: [f32; 4]) {
        self.pending_clear = Some(clear_color);
        self.invocations = None;
    }

    /// The clear the next draw writes, if one is pending.
    pub(crate) fn pending_clear(&self) -> Option<[f32; 4]> {
        self.pending_clear
    }

    /// Puts a clear back as pending: after a draw whose tiles went to a sink only
    /// ([`TileTarget::with_scratch`]), the target holds the clear, not the frame.
    pub(crate) fn restore_pending_clear(&mut self, clear: [f32; 4]) {
        self.pending_clear = Some(clear);
    }

    /// Writes a clear that no draw has written yet (a frame with no objects).
    pub(crate) fn flush_clear(&mut self) {
        use rayon::prelude::*;
        if let Some(c) = self.pending_clear.take() {
            self.color.par_iter_mut().for_each(|p| *p = c);
            self.depth.par_iter_mut().for_each(|d| *d = 1.0);
        }
    }

    /// Also count colour writes and helper invocations per pixel.
    pub fn with_invocation_counts(mut self) -> Target {
        self.count_invocations();
        self
    }

    /// Starts counting colour writes and helper invocations per pixel, from zero.
    pub fn count_invocations(&mut self) {
        self.invocations = Some(vec![Invocations::default(); self.color.len()]);
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Number of tiles across and down.
    pub fn tiles(&self) -> (u32, u32) {
        (self.tiles_x, self.tiles_y)
    }

    #[inline]
    fn index(&self, x: u32, y: u32) -> usize {
        let tile = (y / TILE_SIZE * self.tiles_x + x / TILE_SIZE) as usize;
        tile * TILE_PIXELS + ((y % TILE_SIZE) * TILE_SIZE + x % TILE_SIZE) as usize
    }

    /// The colour at pixel `(x, y)`.
    pub fn color_at(&self, x: u32, y: u32) -> [f32; 4] {
        debug_assert!(
            self.pending_clear.is_none(),
            "read before the clear was drawn"
        );
        self.color[self.index(x, y)]
    }
    /// The depth at pixel `(x, y)`.
    pub fn depth_at(&self, x: u32, y: u32) -> f32 {
        debug_assert!(
            self.pending_clear.is_none(),
            "read before the clear was drawn"
        );
        self.depth[self.index(x, y)]
    }
    /// The invocation counts at `(x, y)`, if they are being counted.
    pub fn invocations_at(&self, x: u32, y: u32) -> Option<Invocations> {
        self.invocations.as_ref().map(|v| v[self.index(x, y)])
    }

    /// Mutable views of every tile, in tile order, for the workers; a pending clear
    /// goes with them ([`TileTarget::clear_if_pending`]).
    pub(crate) fn tiles_mut(&mut self) -> Vec<TileTarget<'_>> {
        let (tx, w, h) = (self.tiles_x, self.width, self.height);
        let pending_clear = self.pending_clear.take();
        let mut inv: Box<dyn Iterator<Item = Option<&mut [Invocations]>>> =
            match self.invocations.as_mut() {
                Some(v) => Box::new(v.chunks_mut(TILE_PIXELS).map(Some)),
                None => Box::new(std::iter::repeat_with(|| None)),
            };
        self.color
            .chunks_mut(TILE_PIXELS)
            .zip(self.depth.chunks_mut(TILE_PIXELS))
            .enumerate()
            .map(|(i, (color, depth))| {
                let x0 = (i as u32 % tx) * TILE_SIZE;
                let y0 = (i as u32 / tx) * TILE_SIZE;
                TileTarget {
                    x0,
                    y0,
                    width: (w - x0).min(TILE_SIZE),
                    height: (h - y0).min(TILE_SIZE),
                    color,
                    depth,
                    invocations: inv.next().flatten(),
                    pending_clear,
                }
            })
            .collect()
    }

    /// Colour resolved to a row-major image (tile rows copied as slices).
    pub fn resolve_color(&self) -> Image {
        let mut out = Image {
            width: 0,
            height: 0,
            pixels: Vec::new(),
        };
        self.resolve_color_into(&mut out);
        out
    }

    /// [`Target::resolve_color`] into `out`, resized to the target (no allocation
    /// when it already has this size).
    pub fn resolve_color_into(&self, out: &mut Image) {
        debug_assert!(
            self.pending_clear.is_none(),
            "read before the clear was drawn"
        );
        use rayon::prelude::*;
        let w = self.width as usize;
        let n = w * self.height as usize;
        if out.pixels.len() != n {
            out.pixels.clear();
            out.pixels.resize(n, [0.0; 4]);
        }
        out.width = self.width;
        out.height = self.height;
        out.pixels
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(y, row)| {
                for (tx, chunk) in row.chunks_mut(TILE_SIZE as usize).enumerate() {
                    let base = self.index(tx as u32 * TILE_SIZE, y as u32);
                    chunk.copy_from_slice(&self.color[base..base + chunk.len()]);
                }
            });
    }
    /// Depth resolved to a row-major image (depth in every colour channel, alpha 1).
    pub fn resolve_depth(&self) -> Image {
        self.resolve(|i| {
            let d = self.depth[i];
            [d, d, d, 1.0]
        })
    }
    fn resolve(&self, f: impl Fn(usize) -> [f32; 4] + Sync) -> Image {
        debug_assert!(
            self.pending_clear.is_none(),
            "read before the clear was drawn"
        );
        use rayon::prelude::*;
        let w = self.width as usize;
        let mut pixels = vec![[0f32; 4]; w * self.height as usize];
        // Rows in parallel; within a row, one tile row slice at a time.
        pixels.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let y = y as u32;
            for (tx, chunk) in row.chunks_mut(TILE_SIZE as usize).enumerate() {
                let base = self.index(tx as u32 * TILE_SIZE, y);
                for (i, p) in chunk.iter_mut().enumerate() {
                    *p = f(base + i);
                }
            }
        });
        Image {
            width: self.width,
            height: self.height,
            pixels,
        }
    }
}

/// One tile's slice of a [`Target`], owned by one worker.
pub(crate) struct TileTarget<'a> {
    /// The tile's top-left pixel.
    pub x0: u32,
    pub y0: u32,
    /// Pixels of the tile inside the target (edge tiles are smaller).
    pub width: u32,
    pub height: u32,
    pub color: &'a mut [[f32; 4]],
    pub depth: &'a mut [f32],
    pub invocations: Option<&'a mut [Invocations]>,
    /// The target's clear, to write before anything else touches the tile.
    pub pending_clear: Option<[f32; 4]>,
}

/// A worker's own tile of colour and depth, reused from frame to frame.
struct ScratchTile {
    color: [[f32; 4]; TILE_PIXELS],
    depth: [f32; TILE_PIXELS],
}

thread_local! {
    // In the thread's static TLS block (zero-initialised, 80 KiB), not on the heap:
    // as a heap block, freed neighbours let the allocator return its pages between
    // frames, and every frame faulted them back in.
    static SCRATCH_TILE: std::cell::RefCell<ScratchTile> = const {
        std::cell::RefCell::new(ScratchTile {
            color: [[0.0; 4]; TILE_PIXELS],
            depth: [0.0; TILE_PIXELS],
        })
    };
}

impl TileTarget<'_> {
    /// Runs `f` on a tile at this one's place and size, with this one's pending clear,
    /// whose buffers are the calling thread's own (80 KiB of thread-local storage):
    /// a frame's only draw, whose tiles go to a sink and are never read back, clears,
    /// draws and hands over each tile in memory that stays in the core's cache, where
    /// the target's own tile is cold (a 1080p target is 41 MB, so each tile's clear
    /// read and later wrote back its memory). The pixels are the same: the same
    /// clear and the same draw.
    ///
    /// Should the thread's scratch tile be in use already (a worker that waits inside
    /// `f` may run another tile's job), `f` runs on this tile itself: the same pixels.
    pub fn with_scratch<R>(&mut self, f: impl FnOnce(&mut TileTarget<'_>) -> R) -> R {
        SCRATCH_TILE.with(|s| {
            let Ok(mut s) = s.try_borrow_mut() else {
                return f(self);
            };
            let ScratchTile { color, depth } = &mut *s;
            let mut tile = TileTarget {
                x0: self.x0,
                y0: self.y0,
                width: self.width,
                height: self.height,
                color,
                depth,
                invocations: None,
                pending_clear: self.pending_clear,
            };
            f(&mut tile)
        })
    }

    /// Writes the pending clear, if any (once).
    #[inline]
    pub fn clear_if_pending(&mut self) {
        if let Some(c) = self.pending_clear.take() {
            self.color.fill(c);
            self.depth.fill(1.0);
        }
    }
    /// Index of the tile-local pixel `(x, y)`.
    #[inline]
    pub fn index(x: u32, y: u32) -> usize {
        (y * TILE_SIZE + x) as usize
    }
}

/// A row-major image of linear RGBA floats.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels, `width * height` of them.
    pub pixels: Vec<[f32; 4]>,
}

impl Image {
    /// An image filled with one colour.
    pub fn new(width: u32, height: u32, fill: [f32; 4]) -> Image {
        Image {
            width,
            height,
            pixels: vec![fill; (width * height) as usize],
        }
    }
    /// The pixel at `(x, y)`.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[(y * self.width + x) as usize]
    }
    /// Sets the pixel at `(x, y)`.
    #[inline]
    pub fn set(&mut self, x: u32, y: u32, v: [f32; 4]) {
        self.pixels[(y * self.width + x) as usize] = v;
    }
}

#[cfg(test)]
mod tests {
    use super::CompareFunction::{self, *};
    use super::{frame_bytes, DEFAULT_MEMORY_BUDGET, MAX_TARGET_SIZE, TILE_SIZE};

    #[test]
    fn the_largest_square_frame_within_the_default_budget_is_the_readmes() {
        let fits = |s: u32| frame_bytes(s, s) <= DEFAULT_MEMORY_BUDGET;
        let largest = (1..=MAX_TARGET_SIZE).rev().find(|&s| fits(s)).unwrap();
        // Whole 64-pixel tiles at 96 bytes a pixel: 104 tiles fit 4 GiB, 105 do not.
        assert_eq!(largest, 104 * TILE_SIZE);
        assert!(!fits(largest + 1));
        let readme = include_str!("../README.md");
        let claim = format!("about {largest}x{largest} is the largest square");
        assert!(readme.contains(&claim), "README.md should say {claim:?}");
    }

    #[test]
    fn passes_mask_is_passes_per_lane() {
        let v = [0.0f32, -0.0, 0.5, 1.0, f32::NAN, f32::INFINITY];
        for cmp in [
            Never,
            Less,
            LessEqual,
            Equal,
            Greater,
            GreaterEqual,
            NotEqual,
            Always,
        ] {
            for a in 0..v.len() {
                for b in 0..v.len() {
                    let f = [v[a], v[b], v[(a + 1) % 6], v[(b + 2) % 6]];
                    let s = [v[b], v[a], v[(b + 3) % 6], v[(a + 4) % 6]];
                    let want = (0..4).fold(0u8, |m, l| m | (cmp.passes(f[l], s[l]) as u8) << l);
                    assert_eq!(CompareFunction::passes_mask(cmp, f, s), want, "{cmp:?}");
                }
            }
        }
    }
}
