//! The machine a compiled shader runs on: a file of lane-wide registers (four lanes,
//! one per pixel of the quad, as `u32` bits), the execution masks of the structured
//! control flow, and the closures the compiler built.

/// One register: four lanes of 32 bits (an `f32`, `i32` or `u32`, or a bool as 0/1).
pub(crate) type Reg = [u32; 4];

/// What a run reads besides its registers: the uniform buffers, in the order of the
/// program's uniform bindings.
pub(crate) struct Env<'a> {
    pub uniforms: &'a [Vec<u8>],
    /// Textures and samplers, in the order of the program's resource bindings (every
    /// one bound: a run with one missing does not start).
    pub resources: &'a [Option<Resource>],
}

/// A bound texture or sampler.
#[derive(Clone, Debug)]
pub(crate) enum Resource {
    Texture(std::sync::Arc<quadraster::texture::Texture>),
    Sampler(quadraster::texture::Sampler),
}

/// An expression's work: writes its result registers from its operands'. Runs on
/// all four lanes whatever the mask (lanes outside it compute values nobody stores).
pub(crate) type Op = Box<dyn Fn(&mut Machine, &Env<'_>) + Send + Sync>;

/// A statement: runs for the lanes of `mask` and returns the lanes that go on to the
/// next statement (lanes that `break`, `continue` or `return` leave the mask).
pub(crate) type St = Box<dyn Fn(&mut Machine, &Env<'_>, u8) -> u8 + Send + Sync>;

/// Per-thread state of a run.
pub(crate) struct Machine {
    pub r: Vec<Reg>,
    /// Lanes that `break` out of the innermost loop or switch.
    pub brk: u8,
    /// Lanes that `continue` the innermost loop.
    pub cont: u8,
    /// Lanes that executed `discard` (they run on as helpers).
    pub killed: u8,
    /// Loop iterations so far in this quad, against `budget`.
    pub iters: u64,
    pub budget: u64,
    /// The loop (index into the program's loop sites) that ran out of budget.
    pub abort: Option<u32>,
    /// What a trace compile's nodes recorded (a drawing compile has none).
    pub trace: Vec<Event>,
    /// A trace node found `trace` full.
    pub trace_truncated: bool,
}

/// A named value a trace node recorded: its site, the lanes that ran it, the lanes
/// discarded by then, and its registers.
pub(crate) struct Event {
    pub site: u32,
    pub active: u8,
    pub killed: u8,
    pub regs: Vec<Reg>,
}

impl Machine {
    pub fn new(regs: u32) -> Machine {
        Machine {
            r: vec![[0; 4]; regs as usize],
            brk: 0,
            cont: 0,
            killed: 0,
            iters: 0,
            budget: 0,
            abort: None,
            trace: Vec::new(),
            trace_truncated: false,
        }
    }
}

/// Runs a block's statements while any lane is active.
#[inline]
pub(crate) fn run_block(b: &[St], m: &mut Machine, e: &Env<'_>, mut mask: u8) -> u8 {
    for s in b {
        if mask == 0 || m.abort.is_some() {
            return 0;
        }
        mask = s(m, e, mask);
    }
    mask
}

/// The lanes where a bool register is true.
#[inline(always)]
pub(crate) fn lanes(x: Reg) -> u8 {
    (x[0] != 0) as u8
        | ((x[1] != 0) as u8) << 1
        | ((x[2] != 0) as u8) << 2
        | ((x[3] != 0) as u8) << 3
}

/// Copies `n` registers from `src` to `dst` in the lanes of `mask`.
#[inline]
pub(crate) fn copy_masked(r: &mut [Reg], dst: usize, src: usize, n: usize, mask: u8) {
    if mask == 0xF {
        for k in 0..n {
            r[dst + k] = r[src + k];
        }
        return;
    }
    for k in 0..n {
        let s = r[src + k];
        let d = &mut r[dst + k];
        for (l, (d, s)) in d.iter_mut().zip(s).enumerate() {
            if mask >> l & 1 != 0 {
                *d = s;
            }
        }
    }
}
