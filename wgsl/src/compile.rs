//! From naga's IR to closures, once per shader.
//!
//! Every expression gets its own registers (a function's frame is static: WGSL has no
//! recursion, so no function is ever live twice) and compiles to an [`Op`] writing
//! them from its operands'; a statement compiles to an [`St`] that runs for a lane
//! mask. Expressions naga does not emit (literals, constants, overrides) are computed
//! once, when a thread's machine is made.

use std::collections::HashMap;
use std::sync::Arc;

use naga::{
    BinaryOperator as B, Block, Expression as E, Function, Handle, Literal, MathFunction as M,
    Module, Statement as S, SwitchValue, UnaryOperator as U,
};

use crate::error::{Location, WgslError};
use crate::machine::{copy_masked, lanes, run_block, Env, Machine, Op, Reg, St};
use crate::ops::*;
use crate::shape::{shape_of, vsize, Kind, Shape};

/// Where a pointer points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Space {
    /// Registers (function and private variables); offsets count registers.
    Regs,
    /// Uniform buffer `i` of the program; offsets count bytes.
    Uniform(u32),
}

/// A pointer known at compile time up to a per-lane offset.
#[derive(Clone, Debug)]
pub(crate) struct Ptr {
    pub space: Space,
    pub base: u32,
    /// A register whose lanes add to `base` (dynamic indices, pointer arguments).
    pub dynamic: Option<u32>,
    pub shape: Shape,
}

/// What an expression evaluates to, at compile time.
#[derive(Clone, Debug)]
pub(crate) enum Val {
    Regs {
        at: u32,
        shape: Shape,
    },
    Ptr(Ptr),
    /// A texture or sampler: its resource slot.
    Resource(u32),
}

/// A texture or sampler the shader reads.
#[derive(Clone, Debug)]
pub(crate) struct ResourceSlot {
    pub group: u32,
    pub binding: u32,
    pub name: String,
    /// A `texture_2d<f32>` (else a `sampler`).
    pub texture: bool,
}

/// A function argument's registers.
#[derive(Clone, Debug)]
enum Arg {
    Value {
        at: u32,
        len: u32,
    },
    /// A pointer argument: a register of per-lane absolute register indices.
    Ptr {
        at: u32,
    },
}

/// A compiled function.
pub(crate) struct CompiledFn {
    args: Vec<Arg>,
    /// Result registers and count.
    pub ret: Option<(u32, u32)>,
    /// Zeroes (or initialises) the locals: run at every call.
    pub locals_init: Vec<Op>,
    pub body: Vec<St>,
}

/// A uniform buffer the shader reads.
#[derive(Clone, Debug)]
pub(crate) struct UniformSlot {
    pub group: u32,
    pub binding: u32,
    pub name: String,
    pub shape: Shape,
}

/// How an input of the entry point is fed.
#[derive(Clone, Debug)]
pub(crate) enum Input {
    Location {
        at: u32,
        location: u32,
        len: u32,
        interpolation: Interp,
    },
    Position {
        at: u32,
    },
    FrontFacing {
        at: u32,
    },
    PrimitiveIndex {
        at: u32,
    },
    Barycentric {
        at: u32,
        perspective: bool,
    },
    /// A vertex stage's `@builtin(vertex_index)`.
    VertexIndex {
        at: u32,
    },
    /// A vertex stage's `@builtin(instance_index)`.
    InstanceIndex {
        at: u32,
    },
}

/// A vertex stage's `@location` output: its registers.
#[derive(Clone, Debug)]
pub(crate) struct VertexOutput {
    pub location: u32,
    pub at: u32,
    pub len: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Interp {
    Perspective,
    Linear,
    Flat,
}

/// The compiled entry point and everything a run needs.
pub(crate) struct Compiled {
    pub nregs: u32,
    /// Writes the constants, once per machine.
    pub init: Vec<Op>,
    /// Initialises `var<private>` globals, at every run.
    pub private_init: Vec<Op>,
    pub entry: Arc<CompiledFn>,
    pub inputs: Vec<Input>,
    /// First register of the `@location(0)` output (4 f32); of a vertex stage, of its
    /// `@builtin(position)`.
    pub output: u32,
    /// A vertex stage's `@location` outputs, by location (empty for a fragment stage).
    pub vertex_outputs: Vec<VertexOutput>,
    pub uniforms: Vec<UniformSlot>,
    pub resources: Vec<ResourceSlot>,
    /// The source location of every loop, for the budget's error.
    pub loops: Vec<Option<Location>>,
    /// The named values a trace records (empty unless compiled to trace).
    pub trace_sites: Vec<TraceSite>,
}

/// A named value a trace compile records ([`Compiler::trace`]).
#[derive(Clone, Debug)]
pub(crate) struct TraceSite {
    pub name: String,
    pub kind: &'static str,
    pub line: u32,
    /// Byte offset in the source: orders the trace's rows.
    pub offset: u32,
    pub ty: String,
    pub kinds: Vec<Kind>,
}

struct FnCtx<'f> {
    fun: &'f Function,
    info: &'f naga::valid::FunctionInfo,
    vals: Vec<Option<Val>>,
    args: Vec<Val>,
    locals: Vec<(u32, Shape)>,
    ret: Option<(u32, Shape)>,
}

pub(crate) struct Compiler<'a> {
    pub module: &'a Module,
    pub info: &'a naga::valid::ModuleInfo,
    pub source: &'a str,
    pub file: &'a str,
    pub overrides: &'a HashMap<String, f64>,
    nregs: u32,
    init: Vec<Op>,
    private_init: Vec<Op>,
    funcs: HashMap<Handle<Function>, Arc<CompiledFn>>,
    uniforms: Vec<UniformSlot>,
    uniform_index: HashMap<Handle<naga::GlobalVariable>, u32>,
    resources: Vec<ResourceSlot>,
    resource_index: HashMap<Handle<naga::GlobalVariable>, u32>,
    privates: HashMap<Handle<naga::GlobalVariable>, (u32, Shape)>,
    loops: Vec<Option<Location>>,
    /// Compile trace nodes after every named value's statement (a separate compile:
    /// the drawing one has none).
    pub trace: bool,
    trace_sites: Vec<TraceSite>,
}

type R<T> = Result<T, WgslError>;

fn zero_op(at: u32, n: u32) -> Op {
    let (at, n) = (at as usize, n as usize);
    Box::new(move |m, _| m.r[at..at + n].fill([0; 4]))
}

fn consts_op(at: u32, vals: Vec<u32>) -> Op {
    let at = at as usize;
    Box::new(move |m, _| {
        for (k, v) in vals.iter().enumerate() {
            m.r[at + k] = [*v; 4];
        }
    })
}

fn literal(l: &Literal) -> Result<(Kind, u32), String> {
    Ok(match *l {
        Literal::F32(x) => (Kind::F32, x.to_bits()),
        Literal::I32(x) => (Kind::I32, x as u32),
        Literal::U32(x) => (Kind::U32, x),
        Literal::Bool(x) => (Kind::Bool, x as u32),
        Literal::AbstractInt(x) => (Kind::I32, x as i32 as u32),
        Literal::AbstractFloat(x) => (Kind::F32, (x as f32).to_bits()),
        Literal::F64(_) => return Err("f64".into()),
        Literal::F16(_) => return Err("f16".into()),
        Literal::I64(_) => return Err("i64".into()),
        Literal::U64(_) => return Err("u64".into()),
        Literal::I16(_) | Literal::U16(_) => return Err("16-bit integers".into()),
    })
}

/// The per-lane clamp of a dynamic index to `0..n`.
fn clamp_index(k: Kind, x: u32, n: u32) -> u32 {
    match k {
        Kind::I32 => (x as i32).clamp(0, n as i32 - 1) as u32,
        _ => x.min(n - 1),
    }
}

impl<'a> Compiler<'a> {
    pub fn new(
        module: &'a Module,
        info: &'a naga::valid::ModuleInfo,
        source: &'a str,
        file: &'a str,
        overrides: &'a HashMap<String, f64>,
    ) -> Self {
        Compiler {
            module,
            info,
            source,
            file,
            overrides,
            nregs: 0,
            init: Vec::new(),
            private_init: Vec::new(),
            funcs: HashMap::new(),
            uniforms: Vec::new(),
            uniform_index: HashMap::new(),
            resources: Vec::new(),
            resource_index: HashMap::new(),
            privates: HashMap::new(),
            loops: Vec::new(),
            trace: false,
            trace_sites: Vec::new(),
        }
    }

    /// A trace node: records registers `at..at + len` under site `kind name` at `span`
    /// for the lanes of the mask (None: a value the trace cannot show).
    fn trace_node(
        &mut self,
        name: &str,
        kind: &'static str,
        span: naga::Span,
        at: u32,
        shape: &Shape,
    ) -> St {
        let site = self.trace_sites.len() as u32;
        let mut kinds = Vec::new();
        shape.kinds(&mut kinds);
        let loc = Location::of(span, self.source);
        self.trace_sites.push(TraceSite {
            name: name.to_string(),
            kind,
            line: loc.map_or(0, |l| l.line),
            offset: if span.is_defined() {
                span.to_range().map_or(0, |r| r.start as u32)
            } else {
                0
            },
            ty: crate::UniformType::of(shape).to_string(),
            kinds,
        });
        let (at, len) = (at as usize, shape.len() as usize);
        Box::new(move |m, _, mask| {
            if m.trace.len() < crate::TRACE_LIMIT {
                let regs = m.r[at..at + len].to_vec();
                m.trace.push(crate::machine::Event {
                    site,
                    active: mask,
                    killed: m.killed,
                    regs,
                });
            } else {
                m.trace_truncated = true;
            }
            mask
        })
    }

    /// The trace node of named expression `h`, if it is a value.
    fn trace_expr(&mut self, cx: &FnCtx<'_>, h: Handle<E>) -> Option<St> {
        let name = cx.fun.named_expressions.get(&h)?;
        let Some(Val::Regs { at, shape }) = &cx.vals[h.index()] else {
            return None;
        };
        let kind = match cx.fun.expressions[h] {
            E::Constant(_) | E::Literal(_) | E::Override(_) => "const",
            E::FunctionArgument(_) => "arg",
            _ => "let",
        };
        let (at, shape) = (*at, shape.clone());
        Some(self.trace_node(name, kind, cx.fun.expressions.get_span(h), at, &shape))
    }

    /// The trace node of named local `i` (after a store to it).
    fn trace_local(&mut self, cx: &FnCtx<'_>, i: usize, span: naga::Span) -> Option<St> {
        let (h, lv) = cx.fun.local_variables.iter().nth(i)?;
        let name = lv.name.as_ref()?;
        let (at, shape) = cx.locals[i].clone();
        let span = if span.is_defined() {
            span
        } else {
            cx.fun.local_variables.get_span(h)
        };
        Some(self.trace_node(name, "var", span, at, &shape))
    }

    fn alloc(&mut self, n: u32) -> u32 {
        let at = self.nregs;
        self.nregs += n.max(1);
        at
    }

    fn unsupported(&self, feature: impl Into<String>, span: naga::Span) -> WgslError {
        WgslError::Unsupported {
            file: self.file.to_string(),
            at: Location::of(span, self.source),
            feature: feature.into(),
        }
    }

    fn interface(&self, message: impl Into<String>) -> WgslError {
        WgslError::Interface {
            file: self.file.to_string(),
            message: message.into(),
        }
    }

    fn shape(&self, ty: Handle<naga::Type>, span: naga::Span) -> R<Shape> {
        shape_of(self.module, &self.module.types[ty].inner).map_err(|f| self.unsupported(f, span))
    }

    /// A constant or override expression of the module, flattened to register bits.
    fn global_value(&self, h: Handle<E>) -> R<(Shape, Vec<u32>)> {
        let m = self.module;
        let span = m.global_expressions.get_span(h);
        Ok(match m.global_expressions[h] {
            E::Literal(ref l) => {
                let (k, v) = literal(l).map_err(|f| self.unsupported(f, span))?;
                (Shape::Scalar(k), vec![v])
            }
            E::Constant(c) => self.global_value(m.constants[c].init)?,
            E::Override(o) => self.override_value(o, span)?,
            E::ZeroValue(ty) => {
                let s = self.shape(ty, span)?;
                let n = s.len() as usize;
                (s, vec![0; n])
            }
            E::Compose { ty, ref components } => {
                let s = self.shape(ty, span)?;
                let mut v = Vec::new();
                for &c in components {
                    v.extend(self.global_value(c)?.1);
                }
                (s, v)
            }
            E::Splat { size, value } => {
                let (s, v) = self.global_value(value)?;
                let k = s.scalar_kind().unwrap_or(Kind::F32);
                (
                    Shape::Vector(vsize(size), k),
                    v.repeat(vsize(size) as usize),
                )
            }
            ref e => {
                return Err(
                    self.unsupported(format!("this constant expression ({})", expr_name(e)), span)
                )
            }
        })
    }

    fn override_value(&self, o: Handle<naga::Override>, span: naga::Span) -> R<(Shape, Vec<u32>)> {
        let ov = &self.module.overrides[o];
        let shape = self.shape(ov.ty, span)?;
        let given = ov
            .name
            .as_ref()
            .and_then(|n| self.overrides.get(n))
            .or_else(|| ov.id.and_then(|id| self.overrides.get(&id.to_string())));
        if let Some(&x) = given {
            let bits = match shape.scalar_kind() {
                Some(Kind::F32) => (x as f32).to_bits(),
                Some(Kind::I32) => x as i32 as u32,
                Some(Kind::U32) => x as u32,
                _ => (x != 0.0) as u32,
            };
            return Ok((shape, vec![bits]));
        }
        match ov.init {
            Some(init) => self.global_value(init),
            None => Err(self.interface(format!(
                "override `{}` has no default and no value was given",
                ov.name.as_deref().unwrap_or("?")
            ))),
        }
    }

    /// Compiles the fragment entry point `index`.
    pub fn entry(mut self, index: usize) -> R<Compiled> {
        let ep = &self.module.entry_points[index];
        let finfo = self.info.get_entry_point(index);
        let fun = &ep.function;
        let compiled = self.function(fun, finfo)?;
        // Inputs from the argument bindings.
        let mut inputs = Vec::new();
        for (i, arg) in fun.arguments.iter().enumerate() {
            let Arg::Value { at, .. } = compiled.args[i] else {
                unreachable!("entry point arguments are values")
            };
            let span = naga::Span::default();
            match &arg.binding {
                Some(b) => {
                    let s = self.shape(arg.ty, span)?;
                    inputs.push(self.input(b, at, &s)?);
                }
                None => {
                    let naga::TypeInner::Struct { members, .. } = &self.module.types[arg.ty].inner
                    else {
                        return Err(self.interface("an entry point argument without a binding"));
                    };
                    let mut off = at;
                    for mem in members {
                        let s = self.shape(mem.ty, span)?;
                        let b = mem
                            .binding
                            .as_ref()
                            .ok_or_else(|| self.interface("an input member without a binding"))?;
                        inputs.push(self.input(b, off, &s)?);
                        off += s.len();
                    }
                }
            }
        }
        // The output: @location(0) vec4<f32>, alone or as a struct member.
        let result = fun
            .result
            .as_ref()
            .ok_or_else(|| self.interface("the fragment entry point returns nothing"))?;
        let (ret_at, _) = compiled.ret.expect("a result");
        let output = match &result.binding {
            Some(b) => {
                self.output_binding(b)?;
                self.check_vec4(result.ty)?;
                ret_at
            }
            None => {
                let naga::TypeInner::Struct { members, .. } = &self.module.types[result.ty].inner
                else {
                    return Err(self.interface("an entry point result without a binding"));
                };
                let mut off = ret_at;
                let mut out = None;
                for mem in members {
                    let s = self.shape(mem.ty, naga::Span::default())?;
                    if let Some(b) = &mem.binding {
                        self.output_binding(b)?;
                        self.check_vec4(mem.ty)?;
                        out = Some(off);
                    }
                    off += s.len();
                }
                out.ok_or_else(|| self.interface("no @location(0) output"))?
            }
        };
        Ok(Compiled {
            nregs: self.nregs,
            init: self.init,
            private_init: self.private_init,
            entry: compiled,
            inputs,
            output,
            vertex_outputs: Vec::new(),
            uniforms: self.uniforms,
            resources: self.resources,
            loops: self.loops,
            trace_sites: self.trace_sites,
        })
    }

    /// Compiles the vertex entry point `index`: inputs `@builtin(vertex_index)`,
    /// `@builtin(instance_index)` and `@location` attributes; outputs
    /// `@builtin(position)` and `@location` varyings (scalars or vectors).
    pub fn vertex_entry(mut self, index: usize) -> R<Compiled> {
        use naga::BuiltIn as Bi;
        let ep = &self.module.entry_points[index];
        let finfo = self.info.get_entry_point(index);
        let fun = &ep.function;
        let compiled = self.function(fun, finfo)?;
        let span = naga::Span::default();
        // (binding, type, first register) of every input and output.
        let flat = |ty: Handle<naga::Type>,
                    binding: &Option<naga::Binding>,
                    at: u32,
                    what: &str|
         -> R<Vec<(naga::Binding, Shape, u32)>> {
            if let Some(b) = binding {
                return Ok(vec![(b.clone(), self.shape(ty, span)?, at)]);
            }
            let naga::TypeInner::Struct { members, .. } = &self.module.types[ty].inner else {
                return Err(self.interface(format!("a vertex {what} without a binding")));
            };
            let mut v = Vec::new();
            let mut off = at;
            for mem in members {
                let s = self.shape(mem.ty, span)?;
                let b = mem.binding.clone().ok_or_else(|| {
                    self.interface(format!("a vertex {what} member without a binding"))
                })?;
                let n = s.len();
                v.push((b, s, off));
                off += n;
            }
            Ok(v)
        };
        let mut inputs = Vec::new();
        for (i, arg) in fun.arguments.iter().enumerate() {
            let Arg::Value { at, .. } = compiled.args[i] else {
                unreachable!("entry point arguments are values")
            };
            for (b, s, at) in flat(arg.ty, &arg.binding, at, "input")? {
                inputs.push(match b {
                    naga::Binding::BuiltIn(Bi::VertexIndex) => Input::VertexIndex { at },
                    naga::Binding::BuiltIn(Bi::InstanceIndex) => Input::InstanceIndex { at },
                    naga::Binding::Location { location, .. } => {
                        if !matches!(s, Shape::Scalar(_) | Shape::Vector(..)) {
                            return Err(self.interface(format!(
                                "@location({location}) is not a scalar or vector"
                            )));
                        }
                        Input::Location {
                            at,
                            location,
                            len: s.len(),
                            interpolation: Interp::Flat,
                        }
                    }
                    naga::Binding::BuiltIn(ref bi) => {
                        return Err(self.unsupported(
                            format!("vertex input @builtin({})", builtin_name(bi)),
                            span,
                        ))
                    }
                });
            }
        }
        let result = fun
            .result
            .as_ref()
            .ok_or_else(|| self.interface("the vertex entry point returns nothing"))?;
        let (ret_at, _) = compiled.ret.expect("a result");
        let mut position = None;
        let mut vertex_outputs = Vec::new();
        for (b, s, at) in flat(result.ty, &result.binding, ret_at, "output")? {
            match b {
                naga::Binding::BuiltIn(Bi::Position { .. }) => position = Some(at),
                naga::Binding::Location { location, .. } => {
                    if !matches!(s, Shape::Scalar(_) | Shape::Vector(..)) {
                        return Err(self.interface(format!(
                            "@location({location}) is not a scalar or vector"
                        )));
                    }
                    vertex_outputs.push(VertexOutput {
                        location,
                        at,
                        len: s.len(),
                    });
                }
                naga::Binding::BuiltIn(ref bi) => {
                    return Err(self.unsupported(
                        format!("vertex output @builtin({})", builtin_name(bi)),
                        span,
                    ))
                }
            }
        }
        vertex_outputs.sort_by_key(|o| o.location);
        let output = position.ok_or_else(|| self.interface("no @builtin(position) output"))?;
        Ok(Compiled {
            nregs: self.nregs,
            init: self.init,
            private_init: self.private_init,
            entry: compiled,
            inputs,
            output,
            vertex_outputs,
            uniforms: self.uniforms,
            resources: self.resources,
            loops: self.loops,
            trace_sites: self.trace_sites,
        })
    }

    fn check_vec4(&self, ty: Handle<naga::Type>) -> R<()> {
        match self.module.types[ty].inner {
            naga::TypeInner::Vector {
                size: naga::VectorSize::Quad,
                scalar: naga::Scalar::F32,
            } => Ok(()),
            _ => Err(self.unsupported(
                "a @location(0) output other than vec4<f32>",
                naga::Span::default(),
            )),
        }
    }

    fn output_binding(&self, b: &naga::Binding) -> R<()> {
        match b {
            naga::Binding::Location { location: 0, .. } => Ok(()),
            naga::Binding::Location { location, .. } => Err(self.unsupported(
                format!("@location({location}) outputs (one colour target only)"),
                naga::Span::default(),
            )),
            naga::Binding::BuiltIn(bi) => Err(self.unsupported(
                format!("output @builtin({})", builtin_name(bi)),
                naga::Span::default(),
            )),
        }
    }

    fn input(&self, b: &naga::Binding, at: u32, s: &Shape) -> R<Input> {
        use naga::BuiltIn as Bi;
        Ok(match *b {
            naga::Binding::Location {
                location,
                interpolation,
                ..
            } => {
                if !matches!(s, Shape::Scalar(_) | Shape::Vector(..)) {
                    return Err(
                        self.interface(format!("@location({location}) is not a scalar or vector"))
                    );
                }
                let interpolation = match interpolation {
                    None | Some(naga::Interpolation::Perspective) => Interp::Perspective,
                    Some(naga::Interpolation::Linear) => Interp::Linear,
                    Some(naga::Interpolation::Flat) => Interp::Flat,
                    Some(naga::Interpolation::PerVertex) => {
                        return Err(
                            self.unsupported("@interpolate(per_vertex)", naga::Span::default())
                        )
                    }
                };
                Input::Location {
                    at,
                    location,
                    len: s.len(),
                    interpolation,
                }
            }
            naga::Binding::BuiltIn(Bi::Position { .. }) => Input::Position { at },
            naga::Binding::BuiltIn(Bi::FrontFacing) => Input::FrontFacing { at },
            naga::Binding::BuiltIn(Bi::PrimitiveIndex) => Input::PrimitiveIndex { at },
            naga::Binding::BuiltIn(Bi::Barycentric { perspective }) => {
                Input::Barycentric { at, perspective }
            }
            naga::Binding::BuiltIn(ref bi) => {
                return Err(self.unsupported(
                    format!("input @builtin({})", builtin_name(bi)),
                    naga::Span::default(),
                ))
            }
        })
    }

    fn function(&mut self, fun: &Function, info: &naga::valid::FunctionInfo) -> R<Arc<CompiledFn>> {
        let m = self.module;
        let mut cx = FnCtx {
            fun,
            info,
            vals: vec![None; fun.expressions.len()],
            args: Vec::new(),
            locals: Vec::new(),
            ret: None,
        };
        let mut args = Vec::new();
        for a in &fun.arguments {
            match m.types[a.ty].inner {
                naga::TypeInner::Pointer { base, .. } => {
                    let at = self.alloc(1);
                    args.push(Arg::Ptr { at });
                    cx.args.push(Val::Ptr(Ptr {
                        space: Space::Regs,
                        base: 0,
                        dynamic: Some(at),
                        shape: self.shape(base, naga::Span::default())?,
                    }));
                }
                _ => {
                    let shape = self.shape(a.ty, naga::Span::default())?;
                    let at = self.alloc(shape.len());
                    args.push(Arg::Value {
                        at,
                        len: shape.len(),
                    });
                    cx.args.push(Val::Regs { at, shape });
                }
            }
        }
        let mut locals_init = Vec::new();
        for (h, lv) in fun.local_variables.iter() {
            let span = fun.local_variables.get_span(h);
            let shape = self.shape(lv.ty, span)?;
            let at = self.alloc(shape.len());
            locals_init.push(zero_op(at, shape.len()));
            cx.locals.push((at, shape));
        }
        if let Some(r) = &fun.result {
            let shape = self.shape(r.ty, naga::Span::default())?;
            let at = self.alloc(shape.len());
            cx.ret = Some((at, shape));
        }
        // Expressions outside any Emit: constants (computed once), arguments,
        // variables and call results.
        let mut emitted = vec![false; fun.expressions.len()];
        mark_emitted(&fun.body, &mut emitted);
        for (h, _) in fun.expressions.iter() {
            if emitted[h.index()] {
                continue;
            }
            let mut ops = Vec::new();
            match self.expr(&mut cx, h, &mut ops) {
                Ok(v) => {
                    cx.vals[h.index()] = Some(v);
                    self.init.extend(ops);
                }
                // An un-emitted expression over runtime values is dead code.
                Err(Skip::Missing) => {}
                Err(Skip::Error(e)) => return Err(e),
            }
        }
        // Locals with an initialiser copy it in at every call (naga's initialisers are
        // constant expressions; one naga emits is computed at the call's start). A
        // local nothing writes (a constant table indexed at run time) is initialised
        // once, with the machine, and never again.
        let mut written = vec![false; fun.local_variables.len()];
        mark_written(fun, &fun.body, &mut written);
        let mut once = Vec::new();
        for (i, (h, lv)) in fun.local_variables.iter().enumerate() {
            if !written[i] && lv.init.is_none() {
                // Machine registers start at zero.
                locals_init[i] = Box::new(|_, _| {});
                once.push(i);
            }
            if let Some(init) = lv.init {
                let mut ops = Vec::new();
                self.force(&mut cx, init, &mut ops).map_err(|_| {
                    self.unsupported(
                        "a local initialiser that is not a constant",
                        fun.local_variables.get_span(h),
                    )
                })?;
                let (at, len) = (cx.locals[i].0, cx.locals[i].1.len());
                let Some(Val::Regs { at: src, .. }) = cx.vals[init.index()] else {
                    return Err(self.unsupported(
                        "a local initialiser that is not a value",
                        fun.local_variables.get_span(h),
                    ));
                };
                ops.push(copies(vec![(src, at, len)]));
                if written[i] {
                    locals_init[i] = Box::new(move |m, e| {
                        for op in &ops {
                            op(m, e);
                        }
                    });
                } else {
                    self.init.extend(ops);
                    once.push(i);
                }
            }
        }
        let locals_init = locals_init
            .into_iter()
            .enumerate()
            .filter(|(i, _)| !once.contains(i))
            .map(|(_, op)| op)
            .collect();
        let mut body = Vec::new();
        if self.trace {
            // Values no statement computes: named constants and initialised locals,
            // recorded as the call starts (the rows sort by source position).
            for h in fun.named_expressions.keys() {
                if !emitted[h.index()] && !matches!(fun.expressions[*h], E::CallResult(_)) {
                    body.extend(self.trace_expr(&cx, *h));
                }
            }
            for (i, (h, lv)) in fun.local_variables.iter().enumerate() {
                if lv.init.is_some() {
                    let span = fun.local_variables.get_span(h);
                    body.extend(self.trace_local(&cx, i, span));
                }
            }
        }
        body.extend(self.block(&mut cx, &fun.body)?);
        Ok(Arc::new(CompiledFn {
            args,
            ret: cx.ret.as_ref().map(|(at, s)| (*at, s.len())),
            locals_init,
            body,
        }))
    }

    /// Compiles `h` and the operands it needs that are not compiled yet into `ops`.
    fn force(&mut self, cx: &mut FnCtx<'_>, h: Handle<E>, ops: &mut Vec<Op>) -> Result<(), Skip> {
        if cx.vals[h.index()].is_some() {
            return Ok(());
        }
        let operands: Vec<Handle<E>> = match cx.fun.expressions[h] {
            E::Compose { ref components, .. } => components.clone(),
            E::Splat { value, .. } => vec![value],
            E::Swizzle { vector, .. } => vec![vector],
            E::Unary { expr, .. } | E::As { expr, .. } => vec![expr],
            E::Binary { left, right, .. } => vec![left, right],
            E::Select {
                condition,
                accept,
                reject,
            } => vec![condition, accept, reject],
            E::Math {
                arg,
                arg1,
                arg2,
                arg3,
                ..
            } => [Some(arg), arg1, arg2, arg3]
                .into_iter()
                .flatten()
                .collect(),
            E::AccessIndex { base, .. } => vec![base],
            E::Access { base, index } => vec![base, index],
            _ => vec![],
        };
        for o in operands {
            self.force(cx, o, ops)?;
        }
        let v = self.expr(cx, h, ops)?;
        cx.vals[h.index()] = Some(v);
        Ok(())
    }

    fn callee(&mut self, h: Handle<Function>) -> R<Arc<CompiledFn>> {
        if let Some(f) = self.funcs.get(&h) {
            return Ok(f.clone());
        }
        let f = self.function(&self.module.functions[h], &self.info[h])?;
        self.funcs.insert(h, f.clone());
        Ok(f)
    }

    fn block(&mut self, cx: &mut FnCtx<'_>, block: &Block) -> R<Vec<St>> {
        let mut out: Vec<St> = Vec::new();
        for (stmt, span) in block.span_iter() {
            let span = *span;
            match *stmt {
                S::Emit(ref range) => {
                    let mut ops = Vec::new();
                    for h in range.clone() {
                        let v = self.expr(cx, h, &mut ops).map_err(|e| match e {
                            Skip::Error(e) => e,
                            Skip::Missing => self.unsupported(
                                "an expression used before it is computed",
                                cx.fun.expressions.get_span(h),
                            ),
                        })?;
                        cx.vals[h.index()] = Some(v);
                    }
                    if ops.len() == 1 {
                        let op = ops.pop().unwrap();
                        out.push(Box::new(move |m, e, mask| {
                            op(m, e);
                            mask
                        }));
                    } else if !ops.is_empty() {
                        out.push(Box::new(move |m, e, mask| {
                            for op in &ops {
                                op(m, e);
                            }
                            mask
                        }));
                    }
                    if self.trace {
                        for h in range.clone() {
                            out.extend(self.trace_expr(cx, h));
                        }
                    }
                }
                S::Block(ref b) => {
                    let b = self.block(cx, b)?;
                    out.push(Box::new(move |m, e, mask| run_block(&b, m, e, mask)));
                }
                S::If {
                    condition,
                    ref accept,
                    ref reject,
                } => {
                    let c = self.regs(cx, condition)?.0 as usize;
                    let a = self.block(cx, accept)?;
                    let r = self.block(cx, reject)?;
                    out.push(Box::new(move |m, e, mask| {
                        let t = mask & lanes(m.r[c]);
                        let f = mask & !t;
                        let x = if t != 0 { run_block(&a, m, e, t) } else { 0 };
                        let y = if f != 0 { run_block(&r, m, e, f) } else { 0 };
                        x | y
                    }));
                }
                S::Switch {
                    selector,
                    ref cases,
                } => {
                    let s = self.regs(cx, selector)?.0 as usize;
                    let mut values = Vec::new();
                    let mut bodies = Vec::new();
                    for c in cases {
                        values.push(match c.value {
                            SwitchValue::I32(v) => Some(v as u32),
                            SwitchValue::U32(v) => Some(v),
                            SwitchValue::Default => None,
                        });
                        bodies.push((self.block(cx, &c.body)?, c.fall_through));
                    }
                    out.push(Box::new(move |m, e, mask| {
                        let sel = m.r[s];
                        let hit =
                            |v: u32| (0..4).fold(0u8, |acc, l| acc | ((sel[l] == v) as u8) << l);
                        let mut any = 0u8;
                        for v in values.iter().flatten() {
                            any |= hit(*v);
                        }
                        let saved = m.brk;
                        m.brk = 0;
                        let (mut exit, mut carry) = (0u8, 0u8);
                        for (v, (body, fall)) in values.iter().zip(&bodies) {
                            let sel_mask = match v {
                                Some(v) => hit(*v),
                                None => !any & 0xF,
                            };
                            let entry = (mask & sel_mask) | carry;
                            let o = if entry != 0 {
                                run_block(body, m, e, entry)
                            } else {
                                0
                            };
                            if *fall {
                                carry = o;
                            } else {
                                carry = 0;
                                exit |= o;
                            }
                        }
                        exit |= carry | m.brk;
                        m.brk = saved;
                        exit
                    }));
                }
                S::Loop {
                    ref body,
                    ref continuing,
                    break_if,
                } => {
                    let site = self.loops.len() as u32;
                    self.loops.push(Location::of(span, self.source));
                    let body = self.block(cx, body)?;
                    let cont = self.block(cx, continuing)?;
                    let bi = match break_if {
                        Some(h) => Some(self.regs(cx, h)?.0 as usize),
                        None => None,
                    };
                    out.push(Box::new(move |m, e, mask| {
                        let (sb, sc) = (m.brk, m.cont);
                        let (mut live, mut exit) = (mask, 0u8);
                        loop {
                            m.brk = 0;
                            m.cont = 0;
                            let o = run_block(&body, m, e, live);
                            exit |= m.brk;
                            let c = o | m.cont;
                            let mut next = if c != 0 { run_block(&cont, m, e, c) } else { 0 };
                            if let Some(bi) = bi {
                                let t = next & lanes(m.r[bi]);
                                exit |= t;
                                next &= !t;
                            }
                            live = next;
                            if live == 0 || m.abort.is_some() {
                                break;
                            }
                            m.iters += 1;
                            if m.iters > m.budget {
                                m.abort = Some(site);
                                break;
                            }
                        }
                        m.brk = sb;
                        m.cont = sc;
                        exit
                    }));
                }
                S::Break => out.push(Box::new(|m, _, mask| {
                    m.brk |= mask;
                    0
                })),
                S::Continue => out.push(Box::new(|m, _, mask| {
                    m.cont |= mask;
                    0
                })),
                S::Kill => out.push(Box::new(|m, _, mask| {
                    // discard demotes the lane to a helper: it keeps running.
                    m.killed |= mask;
                    mask
                })),
                S::Return { value } => {
                    let copy = match (value, &cx.ret) {
                        (Some(v), Some((at, s))) => {
                            let src = self.regs(cx, v)?.0;
                            Some((*at as usize, src as usize, s.len() as usize))
                        }
                        _ => None,
                    };
                    out.push(Box::new(move |m, _, mask| {
                        if let Some((d, s, n)) = copy {
                            copy_masked(&mut m.r, d, s, n, mask);
                        }
                        0
                    }));
                }
                S::Store { pointer, value } => {
                    let p = self.ptr(cx, pointer)?;
                    let (src, _) = self.regs(cx, value)?;
                    out.push(self.store(p, src, span)?);
                    if self.trace {
                        if let Some(i) = local_root(cx.fun, pointer) {
                            out.extend(self.trace_local(cx, i, span));
                        }
                    }
                }
                S::Call {
                    function,
                    ref arguments,
                    result,
                } => {
                    let f = self.callee(function)?;
                    let mut arg_ops: Vec<Op> = Vec::new();
                    for (a, &h) in f.args.iter().zip(arguments) {
                        match (a, cx.vals[h.index()].clone()) {
                            (Arg::Value { at, len }, Some(Val::Regs { at: src, .. })) => {
                                arg_ops.push(copies(vec![(src, *at, *len)]))
                            }
                            (Arg::Ptr { at }, Some(Val::Ptr(p))) if p.space == Space::Regs => {
                                let (at, base) = (*at as usize, p.base);
                                match p.dynamic {
                                    None => arg_ops.push(Box::new(move |m, _| m.r[at] = [base; 4])),
                                    Some(d) => {
                                        let d = d as usize;
                                        arg_ops.push(Box::new(move |m, _| {
                                            m.r[at] = m.r[d].map(|x| x + base)
                                        }))
                                    }
                                }
                            }
                            _ => return Err(self.unsupported("this function argument", span)),
                        }
                    }
                    let res = match (result, f.ret) {
                        (Some(h), Some((at, n))) => {
                            let Some(Val::Regs { at: dst, .. }) = cx.vals[h.index()] else {
                                return Err(self.unsupported("this call result", span));
                            };
                            Some((dst as usize, at as usize, n as usize))
                        }
                        _ => None,
                    };
                    out.push(Box::new(move |m, e, mask| {
                        for op in &arg_ops {
                            op(m, e);
                        }
                        for op in &f.locals_init {
                            op(m, e);
                        }
                        let (sb, sc) = (m.brk, m.cont);
                        run_block(&f.body, m, e, mask);
                        (m.brk, m.cont) = (sb, sc);
                        if let Some((d, s, n)) = res {
                            for k in 0..n {
                                m.r[d + k] = m.r[s + k];
                            }
                        }
                        mask
                    }));
                    if let (true, Some(h)) = (self.trace, result) {
                        out.extend(self.trace_expr(cx, h));
                    }
                }
                S::ControlBarrier(_) | S::MemoryBarrier(_) => {
                    return Err(self.unsupported("barriers", span))
                }
                S::ImageStore { .. } => return Err(self.unsupported("textureStore", span)),
                S::Atomic { .. } | S::ImageAtomic { .. } => {
                    return Err(self.unsupported("atomics", span))
                }
                S::WorkGroupUniformLoad { .. } => {
                    return Err(self.unsupported("workgroupUniformLoad", span))
                }
                S::RayQuery { .. } | S::RayPipelineFunction(_) => {
                    return Err(self.unsupported("ray tracing", span))
                }
                S::SubgroupBallot { .. }
                | S::SubgroupGather { .. }
                | S::SubgroupCollectiveOperation { .. } => {
                    return Err(self.unsupported("subgroup operations", span))
                }
                S::CooperativeStore { .. } => {
                    return Err(self.unsupported("cooperative matrices", span))
                }
            }
        }
        Ok(out)
    }

    fn store(&self, p: Ptr, src: u32, span: naga::Span) -> R<St> {
        let n = p.shape.len() as usize;
        let (src, base) = (src as usize, p.base as usize);
        match (p.space, p.dynamic) {
            (Space::Regs, None) => Ok(Box::new(move |m, _, mask| {
                copy_masked(&mut m.r, base, src, n, mask);
                mask
            })),
            (Space::Regs, Some(d)) => {
                let d = d as usize;
                Ok(Box::new(move |m, _, mask| {
                    let off = m.r[d];
                    for l in 0..4 {
                        if mask >> l & 1 != 0 {
                            let at = base + off[l] as usize;
                            for k in 0..n {
                                m.r[at + k][l] = m.r[src + k][l];
                            }
                        }
                    }
                    mask
                }))
            }
            (Space::Uniform(_), _) => Err(self.unsupported("stores to a uniform", span)),
        }
    }

    /// The registers and shape of a value operand.
    fn regs(&self, cx: &FnCtx<'_>, h: Handle<E>) -> R<(u32, Shape)> {
        match &cx.vals[h.index()] {
            Some(Val::Regs { at, shape }) => Ok((*at, shape.clone())),
            Some(Val::Ptr(_)) => {
                Err(self.unsupported("a pointer used as a value", cx.fun.expressions.get_span(h)))
            }
            Some(Val::Resource(_)) => Err(self.unsupported(
                "a texture or sampler used as a value",
                cx.fun.expressions.get_span(h),
            )),
            None => Err(self.unsupported(
                "an expression used before it is computed",
                cx.fun.expressions.get_span(h),
            )),
        }
    }

    fn ptr(&self, cx: &FnCtx<'_>, h: Handle<E>) -> R<Ptr> {
        match &cx.vals[h.index()] {
            Some(Val::Ptr(p)) => Ok(p.clone()),
            _ => Err(self.unsupported("a value used as a pointer", cx.fun.expressions.get_span(h))),
        }
    }

    /// The shape naga resolved for expression `h`.
    fn res_shape(&self, cx: &FnCtx<'_>, h: Handle<E>) -> R<Shape> {
        let ty = cx.info[h].ty.inner_with(&self.module.types);
        shape_of(self.module, ty).map_err(|f| self.unsupported(f, cx.fun.expressions.get_span(h)))
    }

    fn expr(&mut self, cx: &mut FnCtx<'_>, h: Handle<E>, ops: &mut Vec<Op>) -> Result<Val, Skip> {
        let span = cx.fun.expressions.get_span(h);
        let get = |cx: &FnCtx<'_>, o: Handle<E>| -> Result<Val, Skip> {
            cx.vals[o.index()].clone().ok_or(Skip::Missing)
        };
        let val = |cx: &FnCtx<'_>, o: Handle<E>| -> Result<(u32, Shape), Skip> {
            match get(cx, o)? {
                Val::Regs { at, shape } => Ok((at, shape)),
                Val::Ptr(_) | Val::Resource(_) => Err(Skip::Missing),
            }
        };
        let resource = |cx: &FnCtx<'_>, o: Handle<E>| -> Result<u32, Skip> {
            match get(cx, o)? {
                Val::Resource(i) => Ok(i),
                _ => Err(Skip::Error(self.unsupported(
                    "a texture or sampler that is not a module variable",
                    span,
                ))),
            }
        };
        Ok(match cx.fun.expressions[h] {
            E::Literal(ref l) => {
                let (k, v) = literal(l).map_err(|f| self.unsupported(f, span))?;
                let at = self.alloc(1);
                ops.push(consts_op(at, vec![v]));
                Val::Regs {
                    at,
                    shape: Shape::Scalar(k),
                }
            }
            E::Constant(c) => {
                let (shape, v) = self.global_value(self.module.constants[c].init)?;
                let at = self.alloc(shape.len());
                ops.push(consts_op(at, v));
                Val::Regs { at, shape }
            }
            E::Override(o) => {
                let (shape, v) = self.override_value(o, span)?;
                let at = self.alloc(shape.len());
                ops.push(consts_op(at, v));
                Val::Regs { at, shape }
            }
            E::ZeroValue(ty) => {
                let shape = self.shape(ty, span)?;
                let at = self.alloc(shape.len());
                ops.push(zero_op(at, shape.len()));
                Val::Regs { at, shape }
            }
            E::Compose { ty, ref components } => {
                let shape = self.shape(ty, span)?;
                let at = self.alloc(shape.len());
                let mut list = Vec::new();
                let mut off = at;
                for &c in components {
                    let (src, s) = val(cx, c)?;
                    list.push((src, off, s.len()));
                    off += s.len();
                }
                ops.push(copies(list));
                Val::Regs { at, shape }
            }
            E::Splat { size, value } => {
                let (src, s) = val(cx, value)?;
                let n = vsize(size);
                let at = self.alloc(n);
                ops.push(copies((0..n).map(|i| (src, at + i, 1)).collect()));
                Val::Regs {
                    at,
                    shape: Shape::Vector(n, s.scalar_kind().unwrap_or(Kind::F32)),
                }
            }
            E::Swizzle {
                size,
                vector,
                pattern,
            } => {
                let (src, s) = val(cx, vector)?;
                let n = vsize(size);
                let at = self.alloc(n);
                ops.push(copies(
                    (0..n)
                        .map(|i| (src + pattern[i as usize] as u32, at + i, 1))
                        .collect(),
                ));
                Val::Regs {
                    at,
                    shape: Shape::Vector(n, s.scalar_kind().unwrap_or(Kind::F32)),
                }
            }
            E::AccessIndex { base, index } => match get(cx, base)? {
                Val::Regs { at, shape } => {
                    let (sub, roff, _) = shape
                        .element(index)
                        .ok_or_else(|| self.unsupported("this index", span))?;
                    Val::Regs {
                        at: at + roff,
                        shape: sub,
                    }
                }
                Val::Ptr(p) => {
                    let (sub, roff, boff) = p
                        .shape
                        .element(index)
                        .ok_or_else(|| self.unsupported("this index", span))?;
                    Val::Ptr(Ptr {
                        base: p.base + if p.space == Space::Regs { roff } else { boff },
                        shape: sub,
                        ..p
                    })
                }
                Val::Resource(_) => {
                    return Err(Skip::Error(
                        self.unsupported("an index into a texture", span),
                    ))
                }
            },
            E::Access { base, index } => {
                let (ix, is) = val(cx, index)?;
                let ik = is.scalar_kind().unwrap_or(Kind::U32);
                let ix = ix as usize;
                match get(cx, base)? {
                    Val::Regs { at, shape } => {
                        let (sub, stride, _, n) = shape
                            .indexed()
                            .ok_or_else(|| self.unsupported("this index", span))?;
                        let len = sub.len();
                        let d = self.alloc(len);
                        let (at, d, len, stride) =
                            (at as usize, d as usize, len as usize, stride as usize);
                        ops.push(Box::new(move |m, _| {
                            let idx = m.r[ix];
                            for l in 0..4 {
                                let i = clamp_index(ik, idx[l], n) as usize;
                                for k in 0..len {
                                    m.r[d + k][l] = m.r[at + i * stride + k][l];
                                }
                            }
                        }));
                        Val::Regs {
                            at: d as u32,
                            shape: sub,
                        }
                    }
                    Val::Ptr(p) => {
                        let (sub, rstride, bstride, n) = p
                            .shape
                            .indexed()
                            .ok_or_else(|| self.unsupported("this index", span))?;
                        let stride = if p.space == Space::Regs {
                            rstride
                        } else {
                            bstride
                        };
                        let d = self.alloc(1);
                        let old = p.dynamic.map(|o| o as usize);
                        let du = d as usize;
                        ops.push(Box::new(move |m, _| {
                            let idx = m.r[ix];
                            let prev = old.map_or([0; 4], |o| m.r[o]);
                            m.r[du] = std::array::from_fn(|l| {
                                prev[l] + clamp_index(ik, idx[l], n) * stride
                            });
                        }));
                        Val::Ptr(Ptr {
                            dynamic: Some(d),
                            shape: sub,
                            ..p
                        })
                    }
                    Val::Resource(_) => {
                        return Err(Skip::Error(
                            self.unsupported("an index into a texture", span),
                        ))
                    }
                }
            }
            E::FunctionArgument(i) => cx.args[i as usize].clone(),
            E::GlobalVariable(g)
                if self.module.global_variables[g].space == naga::AddressSpace::Handle =>
            {
                Val::Resource(self.resource(g)?)
            }
            E::GlobalVariable(g) => Val::Ptr(self.global(g)?),
            E::LocalVariable(l) => {
                let (at, shape) = cx.locals[l.index()].clone();
                Val::Ptr(Ptr {
                    space: Space::Regs,
                    base: at,
                    dynamic: None,
                    shape,
                })
            }
            E::Load { pointer } => {
                let p = match get(cx, pointer)? {
                    Val::Ptr(p) => p,
                    _ => return Err(Skip::Missing),
                };
                let n = p.shape.len();
                let at = self.alloc(n);
                ops.push(load(&p, at));
                Val::Regs { at, shape: p.shape }
            }
            E::CallResult(_) => {
                let shape = self.res_shape(cx, h)?;
                let at = self.alloc(shape.len());
                Val::Regs { at, shape }
            }
            E::Unary { op, expr } => {
                let (a, s) = val(cx, expr)?;
                let n = s.len();
                let d = self.alloc(n);
                let k = s.scalar_kind().unwrap_or(Kind::F32);
                ops.push(match (op, k) {
                    (U::Negate, Kind::F32) => map1(a, d, n, |x| b(-f(x))),
                    (U::Negate, _) => map1(a, d, n, |x| (x as i32).wrapping_neg() as u32),
                    (U::LogicalNot, _) => map1(a, d, n, |x| (x == 0) as u32),
                    (U::BitwiseNot, Kind::Bool) => map1(a, d, n, |x| (x == 0) as u32),
                    (U::BitwiseNot, _) => map1(a, d, n, |x| !x),
                });
                Val::Regs { at: d, shape: s }
            }
            E::Binary { op, left, right } => {
                let l = val(cx, left)?;
                let r = val(cx, right)?;
                let shape = self.res_shape(cx, h)?;
                let d = self.alloc(shape.len());
                ops.push(self.binary(op, l, r, d, &shape, span)?);
                Val::Regs { at: d, shape }
            }
            E::Select {
                condition,
                accept,
                reject,
            } => {
                let (c, cs) = val(cx, condition)?;
                let (a, s) = val(cx, accept)?;
                let (r, _) = val(cx, reject)?;
                let n = s.len();
                let d = self.alloc(n);
                let sc = if matches!(cs, Shape::Scalar(_)) { 0 } else { 1 };
                ops.push(map3((c, sc), (a, 1), (r, 1), d, n, |c, a, r| {
                    if c != 0 {
                        a
                    } else {
                        r
                    }
                }));
                Val::Regs { at: d, shape: s }
            }
            E::Derivative { axis, ctrl, expr } => {
                let (a, s) = val(cx, expr)?;
                let n = s.len();
                let d = self.alloc(n);
                ops.push(derivative(axis, ctrl, a, d, n));
                Val::Regs { at: d, shape: s }
            }
            E::Relational { fun, argument } => {
                use naga::RelationalFunction as Rf;
                let (a, s) = val(cx, argument)?;
                let n = s.len();
                let shape = self.res_shape(cx, h)?;
                let d = self.alloc(shape.len());
                let (au, du, nu) = (a as usize, d as usize, n as usize);
                ops.push(match fun {
                    Rf::All => Box::new(move |m, _| {
                        m.r[du] =
                            std::array::from_fn(|l| (0..nu).all(|k| m.r[au + k][l] != 0) as u32)
                    }),
                    Rf::Any => Box::new(move |m, _| {
                        m.r[du] =
                            std::array::from_fn(|l| (0..nu).any(|k| m.r[au + k][l] != 0) as u32)
                    }),
                    Rf::IsNan => map1(a, d, n, |x| f(x).is_nan() as u32),
                    Rf::IsInf => map1(a, d, n, |x| f(x).is_infinite() as u32),
                });
                Val::Regs { at: d, shape }
            }
            E::Math {
                fun,
                arg,
                arg1,
                arg2,
                arg3,
            } => {
                let a = val(cx, arg)?;
                let a1 = arg1.map(|x| val(cx, x)).transpose()?;
                let a2 = arg2.map(|x| val(cx, x)).transpose()?;
                let a3 = arg3.map(|x| val(cx, x)).transpose()?.map(|v| v.0);
                let shape = self.res_shape(cx, h)?;
                let d = self.alloc(shape.len());
                ops.push(self.math(fun, a, a1, a2, a3, d, &shape, span)?);
                Val::Regs { at: d, shape }
            }
            E::As {
                expr,
                kind,
                convert,
            } => {
                let (a, s) = val(cx, expr)?;
                let shape = self.res_shape(cx, h)?;
                let from = s.scalar_kind().unwrap_or(Kind::F32);
                let to = shape.scalar_kind().unwrap_or(Kind::F32);
                let _ = kind;
                match convert {
                    None => Val::Regs { at: a, shape },
                    Some(_) => {
                        let n = s.len();
                        let d = self.alloc(n);
                        ops.push(match (from, to) {
                            (x, y) if x == y => copies(vec![(a, d, n)]),
                            (Kind::F32, Kind::I32) => map1(a, d, n, |x| f(x) as i32 as u32),
                            (Kind::F32, Kind::U32) => map1(a, d, n, |x| f(x) as u32),
                            (Kind::I32, Kind::F32) => map1(a, d, n, |x| b(x as i32 as f32)),
                            (Kind::U32, Kind::F32) => map1(a, d, n, |x| b(x as f32)),
                            (Kind::I32, Kind::U32) | (Kind::U32, Kind::I32) => {
                                copies(vec![(a, d, n)])
                            }
                            (Kind::Bool, Kind::F32) => {
                                map1(a, d, n, |x| if x != 0 { b(1.0) } else { 0 })
                            }
                            (Kind::Bool, _) => copies(vec![(a, d, n)]),
                            (Kind::F32, Kind::Bool) => map1(a, d, n, |x| (f(x) != 0.0) as u32),
                            (_, Kind::Bool) => map1(a, d, n, |x| (x != 0) as u32),
                            _ => unreachable!(),
                        });
                        Val::Regs { at: d, shape }
                    }
                }
            }
            E::ImageSample {
                image,
                sampler,
                gather: None,
                coordinate,
                array_index: None,
                offset: None,
                level,
                depth_ref: None,
                clamp_to_edge: false,
            } => {
                let (t, sm) = (resource(cx, image)?, resource(cx, sampler)?);
                let (uv, _) = val(cx, coordinate)?;
                let lv = match level {
                    naga::SampleLevel::Auto => Level::Auto,
                    naga::SampleLevel::Zero => Level::Zero,
                    naga::SampleLevel::Exact(e) => Level::Exact(val(cx, e)?.0),
                    naga::SampleLevel::Bias(e) => Level::Bias(val(cx, e)?.0),
                    naga::SampleLevel::Gradient { x, y } => {
                        Level::Grad(val(cx, x)?.0, val(cx, y)?.0)
                    }
                };
                let d = self.alloc(4);
                ops.push(sample_op(t, sm, uv, lv, d));
                Val::Regs {
                    at: d,
                    shape: Shape::Vector(4, Kind::F32),
                }
            }
            E::ImageLoad {
                image,
                coordinate,
                array_index: None,
                sample: None,
                level,
            } => {
                let t = resource(cx, image)?;
                let (c, _) = val(cx, coordinate)?;
                let lv = level.map(|l| val(cx, l)).transpose()?.map(|v| v.0);
                let d = self.alloc(4);
                ops.push(load_op(t, c, lv, d));
                Val::Regs {
                    at: d,
                    shape: Shape::Vector(4, Kind::F32),
                }
            }
            E::ImageQuery { image, query } => {
                let t = resource(cx, image)? as usize;
                let tex = move |e: &Env<'_>| match &e.resources[t] {
                    Some(crate::machine::Resource::Texture(x)) => x.clone(),
                    _ => unreachable!("a bound texture (checked before the run)"),
                };
                match query {
                    naga::ImageQuery::Size { level } => {
                        let lv = level.map(|l| val(cx, l)).transpose()?.map(|v| v.0 as usize);
                        let d = self.alloc(2) as usize;
                        ops.push(Box::new(move |m, e| {
                            let x = tex(e);
                            let top = x.levels() - 1;
                            let level = lv.map_or([0; 4], |l| m.r[l]);
                            for l in 0..4 {
                                let (w, hh) = x.size((level[l] as usize).min(top));
                                m.r[d][l] = w;
                                m.r[d + 1][l] = hh;
                            }
                        }));
                        Val::Regs {
                            at: d as u32,
                            shape: Shape::Vector(2, Kind::U32),
                        }
                    }
                    naga::ImageQuery::NumLevels => {
                        let d = self.alloc(1) as usize;
                        ops.push(Box::new(move |m, e| m.r[d] = [tex(e).levels() as u32; 4]));
                        Val::Regs {
                            at: d as u32,
                            shape: Shape::Scalar(Kind::U32),
                        }
                    }
                    q => {
                        return Err(Skip::Error(
                            self.unsupported(format!("this texture query ({q:?})"), span),
                        ))
                    }
                }
            }
            ref e @ (E::ImageSample { .. } | E::ImageLoad { .. }) => {
                return Err(Skip::Error(self.unsupported(
                    format!(
                        "{} with an offset, array index, depth reference, gather, sample \
                         index or textureSampleBaseClampToEdge",
                        expr_name(e)
                    ),
                    span,
                )))
            }
            ref e => return Err(Skip::Error(self.unsupported(expr_name(e), span))),
        })
    }

    /// The resource slot of a texture or sampler variable: `texture_2d<f32>` and
    /// `sampler`; other kinds are refused by name.
    fn resource(&mut self, g: Handle<naga::GlobalVariable>) -> R<u32> {
        if let Some(&i) = self.resource_index.get(&g) {
            return Ok(i);
        }
        let gv = &self.module.global_variables[g];
        let span = self.module.global_variables.get_span(g);
        let name = gv.name.clone().unwrap_or_default();
        use naga::{ImageClass as C, ImageDimension as D, ScalarKind as K, TypeInner as T};
        let texture = match self.module.types[gv.ty].inner {
            T::Image {
                dim: D::D2,
                arrayed: false,
                class:
                    C::Sampled {
                        kind: K::Float,
                        multi: false,
                    },
            } => true,
            T::Sampler { comparison: false } => false,
            T::Image { .. } => {
                return Err(self.unsupported(
                    format!("textures other than texture_2d<f32> (`{name}`)"),
                    span,
                ))
            }
            T::Sampler { comparison: true } => {
                return Err(self.unsupported(format!("comparison samplers (`{name}`)"), span))
            }
            _ => return Err(self.unsupported(format!("resource handles (`{name}`)"), span)),
        };
        let rb = gv
            .binding
            .as_ref()
            .ok_or_else(|| self.interface("a texture or sampler without binding"))?;
        self.resources.push(ResourceSlot {
            group: rb.group,
            binding: rb.binding,
            name,
            texture,
        });
        let i = self.resources.len() as u32 - 1;
        self.resource_index.insert(g, i);
        Ok(i)
    }

    fn global(&mut self, g: Handle<naga::GlobalVariable>) -> R<Ptr> {
        let gv = &self.module.global_variables[g];
        let span = self.module.global_variables.get_span(g);
        let name = gv.name.clone().unwrap_or_default();
        match gv.space {
            naga::AddressSpace::Uniform => {
                let shape = self.shape(gv.ty, span)?;
                let idx = match self.uniform_index.get(&g) {
                    Some(&i) => i,
                    None => {
                        let rb = gv
                            .binding
                            .as_ref()
                            .ok_or_else(|| self.interface("uniform without binding"))?;
                        self.uniforms.push(UniformSlot {
                            group: rb.group,
                            binding: rb.binding,
                            name,
                            shape: shape.clone(),
                        });
                        let i = self.uniforms.len() as u32 - 1;
                        self.uniform_index.insert(g, i);
                        i
                    }
                };
                Ok(Ptr {
                    space: Space::Uniform(idx),
                    base: 0,
                    dynamic: None,
                    shape,
                })
            }
            naga::AddressSpace::Private => {
                let (at, shape) = match self.privates.get(&g) {
                    Some(p) => p.clone(),
                    None => {
                        let shape = self.shape(gv.ty, span)?;
                        let at = self.alloc(shape.len());
                        let op = match gv.init {
                            Some(init) => consts_op(at, self.global_value(init)?.1),
                            None => zero_op(at, shape.len()),
                        };
                        self.private_init.push(op);
                        self.privates.insert(g, (at, shape.clone()));
                        (at, shape)
                    }
                };
                Ok(Ptr {
                    space: Space::Regs,
                    base: at,
                    dynamic: None,
                    shape,
                })
            }
            naga::AddressSpace::Storage { .. } => {
                Err(self.unsupported(format!("storage buffers (var<storage> `{name}`)"), span))
            }
            naga::AddressSpace::WorkGroup => {
                Err(self.unsupported(format!("workgroup memory (var<workgroup> `{name}`)"), span))
            }
            naga::AddressSpace::Handle => {
                let what = match self.module.types[gv.ty].inner {
                    naga::TypeInner::Sampler { .. } => "samplers",
                    naga::TypeInner::Image { .. } => "textures",
                    _ => "resource handles",
                };
                Err(self.unsupported(format!("{what} (`{name}`)"), span))
            }
            ref s => Err(self.unsupported(format!("the {s:?} address space (`{name}`)"), span)),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn binary(
        &self,
        op: B,
        (a, sa): (u32, Shape),
        (bb, sb): (u32, Shape),
        d: u32,
        res: &Shape,
        _span: naga::Span,
    ) -> R<Op> {
        // Matrix products.
        if op == B::Multiply {
            match (&sa, &sb) {
                (Shape::Matrix { cols, rows }, Shape::Vector(..)) => {
                    return Ok(mat_vec(a, bb, d, *cols, *rows))
                }
                (Shape::Vector(..), Shape::Matrix { cols, rows }) => {
                    return Ok(vec_mat(a, bb, d, *cols, *rows))
                }
                (Shape::Matrix { cols: c1, rows: r1 }, Shape::Matrix { cols: c2, .. }) => {
                    let (c1, r1, c2) = (*c1 as usize, *r1 as usize, *c2 as usize);
                    let (a, bb, d) = (a as usize, bb as usize, d as usize);
                    return Ok(Box::new(move |m, _| {
                        let mut out = [[0u32; 4]; 16];
                        for j in 0..c2 {
                            for r in 0..r1 {
                                out[j * r1 + r] = std::array::from_fn(|l| {
                                    let mut s = f(m.r[a + r][l]) * f(m.r[bb + j * c1][l]);
                                    for c in 1..c1 {
                                        s += f(m.r[a + c * r1 + r][l]) * f(m.r[bb + j * c1 + c][l]);
                                    }
                                    b(s)
                                });
                            }
                        }
                        m.r[d..d + c2 * r1].copy_from_slice(&out[..c2 * r1]);
                    }));
                }
                _ => {}
            }
        }
        let n = res.len();
        let stride = |s: &Shape| {
            if matches!(s, Shape::Scalar(_)) && n > 1 {
                0
            } else {
                1
            }
        };
        let (ta, tb) = (stride(&sa), stride(&sb));
        let k = sa.scalar_kind().unwrap_or(Kind::F32);
        macro_rules! m2 {
            ($g:expr) => {
                map2(a, ta, bb, tb, d, n, $g)
            };
        }
        macro_rules! fl {
            ($g:expr) => {
                m2!(|x, y| b(($g)(f(x), f(y))))
            };
        }
        macro_rules! cmp {
            ($g:expr) => {
                m2!(|x, y| ($g)(f(x), f(y)) as u32)
            };
        }
        macro_rules! icmp {
            ($g:expr) => {
                m2!(|x, y| ($g)(x as i32, y as i32) as u32)
            };
        }
        macro_rules! ucmp {
            ($g:expr) => {
                m2!(|x: u32, y: u32| ($g)(x, y) as u32)
            };
        }
        Ok(match (op, k) {
            (B::Add, Kind::F32) => fl!(|x: f32, y: f32| x + y),
            (B::Subtract, Kind::F32) => fl!(|x: f32, y: f32| x - y),
            (B::Multiply, Kind::F32) => fl!(|x: f32, y: f32| x * y),
            (B::Divide, Kind::F32) => fl!(|x: f32, y: f32| x / y),
            (B::Modulo, Kind::F32) => fl!(frem),
            (B::Add, _) => m2!(|x: u32, y| x.wrapping_add(y)),
            (B::Subtract, _) => m2!(|x: u32, y| x.wrapping_sub(y)),
            (B::Multiply, _) => m2!(|x: u32, y| x.wrapping_mul(y)),
            (B::Divide, Kind::I32) => m2!(idiv),
            (B::Divide, _) => m2!(udiv),
            (B::Modulo, Kind::I32) => m2!(irem),
            (B::Modulo, _) => m2!(urem),
            (B::Equal, Kind::F32) => cmp!(|x: f32, y: f32| x == y),
            (B::NotEqual, Kind::F32) => cmp!(|x: f32, y: f32| x != y),
            (B::Less, Kind::F32) => cmp!(|x: f32, y: f32| x < y),
            (B::LessEqual, Kind::F32) => cmp!(|x: f32, y: f32| x <= y),
            (B::Greater, Kind::F32) => cmp!(|x: f32, y: f32| x > y),
            (B::GreaterEqual, Kind::F32) => cmp!(|x: f32, y: f32| x >= y),
            (B::Equal, _) => ucmp!(|x: u32, y: u32| x == y),
            (B::NotEqual, _) => ucmp!(|x: u32, y: u32| x != y),
            (B::Less, Kind::I32) => icmp!(|x: i32, y: i32| x < y),
            (B::LessEqual, Kind::I32) => icmp!(|x: i32, y: i32| x <= y),
            (B::Greater, Kind::I32) => icmp!(|x: i32, y: i32| x > y),
            (B::GreaterEqual, Kind::I32) => icmp!(|x: i32, y: i32| x >= y),
            (B::Less, _) => ucmp!(|x: u32, y: u32| x < y),
            (B::LessEqual, _) => ucmp!(|x: u32, y: u32| x <= y),
            (B::Greater, _) => ucmp!(|x: u32, y: u32| x > y),
            (B::GreaterEqual, _) => ucmp!(|x: u32, y: u32| x >= y),
            (B::And | B::LogicalAnd, _) => m2!(|x: u32, y| x & y),
            (B::InclusiveOr | B::LogicalOr, _) => m2!(|x: u32, y| x | y),
            (B::ExclusiveOr, _) => m2!(|x: u32, y| x ^ y),
            (B::ShiftLeft, _) => m2!(|x: u32, y: u32| x << (y & 31)),
            (B::ShiftRight, Kind::I32) => m2!(|x: u32, y: u32| ((x as i32) >> (y & 31)) as u32),
            (B::ShiftRight, _) => m2!(|x: u32, y: u32| x >> (y & 31)),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn math(
        &self,
        fun: M,
        (a, sa): (u32, Shape),
        a1: Option<(u32, Shape)>,
        a2: Option<(u32, Shape)>,
        a3: Option<u32>,
        d: u32,
        res: &Shape,
        span: naga::Span,
    ) -> R<Op> {
        let n = sa.len();
        let k = sa.scalar_kind().unwrap_or(Kind::F32);
        let st = |s: &Shape| {
            if matches!(s, Shape::Scalar(_)) && n > 1 {
                0
            } else {
                1
            }
        };
        let one = |x: &Option<(u32, Shape)>| x.as_ref().map(|(r, s)| (*r, st(s))).unwrap_or((0, 0));
        let (b1, s1) = one(&a1);
        let (b2, s2) = one(&a2);
        macro_rules! f1 {
            ($g:expr) => {
                map1(a, d, n, |x| b(($g)(f(x))))
            };
        }
        macro_rules! f2 {
            ($g:expr) => {
                map2(a, 1, b1, s1, d, n, |x, y| b(($g)(f(x), f(y))))
            };
        }
        macro_rules! f3 {
            ($g:expr) => {
                map3((a, 1), (b1, s1), (b2, s2), d, n, |x, y, z| {
                    b(($g)(f(x), f(y), f(z)))
                })
            };
        }
        let (au, du, nu, b1u) = (a as usize, d as usize, n as usize, b1 as usize);
        Ok(match (fun, k) {
            (M::Abs, Kind::F32) => f1!(f32::abs),
            (M::Abs, Kind::I32) => map1(a, d, n, |x| (x as i32).wrapping_abs() as u32),
            (M::Abs, _) => copies(vec![(a, d, n)]),
            (M::Min, Kind::F32) => f2!(f32::min),
            (M::Max, Kind::F32) => f2!(f32::max),
            (M::Min, Kind::I32) => map2(a, 1, b1, s1, d, n, |x, y| (x as i32).min(y as i32) as u32),
            (M::Max, Kind::I32) => map2(a, 1, b1, s1, d, n, |x, y| (x as i32).max(y as i32) as u32),
            (M::Min, _) => map2(a, 1, b1, s1, d, n, |x: u32, y| x.min(y)),
            (M::Max, _) => map2(a, 1, b1, s1, d, n, |x: u32, y| x.max(y)),
            (M::Clamp, Kind::F32) => f3!(|x: f32, lo: f32, hi: f32| x.max(lo).min(hi)),
            (M::Clamp, Kind::I32) => map3((a, 1), (b1, s1), (b2, s2), d, n, |x, lo, hi| {
                (x as i32).max(lo as i32).min(hi as i32) as u32
            }),
            (M::Clamp, _) => map3((a, 1), (b1, s1), (b2, s2), d, n, |x: u32, lo, hi| {
                x.max(lo).min(hi)
            }),
            (M::Saturate, _) => f1!(|x: f32| x.max(0.0).min(1.0)),
            (M::Cos, _) => f1!(f32::cos),
            (M::Cosh, _) => f1!(f32::cosh),
            (M::Sin, _) => f1!(f32::sin),
            (M::Sinh, _) => f1!(f32::sinh),
            (M::Tan, _) => f1!(f32::tan),
            (M::Tanh, _) => f1!(f32::tanh),
            (M::Acos, _) => f1!(f32::acos),
            (M::Asin, _) => f1!(f32::asin),
            (M::Atan, _) => f1!(f32::atan),
            (M::Atan2, _) => f2!(f32::atan2),
            (M::Asinh, _) => f1!(f32::asinh),
            (M::Acosh, _) => f1!(f32::acosh),
            (M::Atanh, _) => f1!(f32::atanh),
            (M::Radians, _) => f1!(|x: f32| x * (std::f32::consts::PI / 180.0)),
            (M::Degrees, _) => f1!(|x: f32| x * (180.0 / std::f32::consts::PI)),
            (M::Ceil, _) => f1!(f32::ceil),
            (M::Floor, _) => f1!(f32::floor),
            (M::Round, _) => f1!(f32::round_ties_even),
            (M::Fract, _) => f1!(|x: f32| x - x.floor()),
            (M::Trunc, _) => f1!(f32::trunc),
            (M::Exp, _) => f1!(f32::exp),
            (M::Exp2, _) => f1!(f32::exp2),
            (M::Log, _) => f1!(f32::ln),
            (M::Log2, _) => f1!(f32::log2),
            (M::Pow, _) => f2!(f32::powf),
            (M::Sqrt, _) => f1!(f32::sqrt),
            (M::InverseSqrt, _) => f1!(|x: f32| 1.0 / x.sqrt()),
            (M::Sign, Kind::F32) => f1!(|x: f32| if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }),
            (M::Sign, _) => map1(a, d, n, |x| (x as i32).signum() as u32),
            (M::Fma, _) => f3!(f32::mul_add),
            (M::Mix, _) => f3!(|x: f32, y: f32, t: f32| x * (1.0 - t) + y * t),
            (M::Step, _) => f2!(|edge: f32, x: f32| if edge <= x { 1.0 } else { 0.0 }),
            (M::SmoothStep, _) => f3!(|lo: f32, hi: f32, x: f32| {
                let t = ((x - lo) / (hi - lo)).max(0.0).min(1.0);
                t * t * (3.0 - 2.0 * t)
            }),
            (M::Ldexp, _) => map2(a, 1, b1, s1, d, n, |x, e| b(f(x) * 2f32.powi(e as i32))),
            (M::CountOneBits, _) => map1(a, d, n, u32::count_ones),
            (M::ReverseBits, _) => map1(a, d, n, u32::reverse_bits),
            (M::CountLeadingZeros, _) => map1(a, d, n, u32::leading_zeros),
            (M::CountTrailingZeros, _) => map1(a, d, n, u32::trailing_zeros),
            (M::FirstLeadingBit, Kind::I32) => map1(a, d, n, first_leading_bit_i),
            (M::FirstLeadingBit, _) => map1(a, d, n, first_leading_bit_u),
            (M::FirstTrailingBit, _) => map1(a, d, n, first_trailing_bit),
            (M::ExtractBits, k) => {
                let signed = k == Kind::I32;
                map3((a, 1), (b1, 0), (b2, 0), d, n, move |e, o, c| {
                    extract_bits(e, o, c, signed)
                })
            }
            (M::InsertBits, _) => {
                let (nb, o, c) = (b1 as usize, b2 as usize, a3.unwrap_or(0) as usize);
                Box::new(move |m, _| {
                    let (o, c) = (m.r[o], m.r[c]);
                    for k in 0..nu {
                        let (e, x) = (m.r[au + k], m.r[nb + k]);
                        m.r[du + k] = std::array::from_fn(|l| insert_bits(e[l], x[l], o[l], c[l]));
                    }
                })
            }
            (M::Dot, Kind::F32) => Box::new(move |m, _| {
                m.r[du] = std::array::from_fn(|l| b(dot_lane(&m.r, au, b1u, nu, l)))
            }),
            (M::Dot, _) => Box::new(move |m, _| {
                m.r[du] = std::array::from_fn(|l| {
                    (0..nu).fold(0u32, |s, k| {
                        s.wrapping_add(m.r[au + k][l].wrapping_mul(m.r[b1u + k][l]))
                    })
                })
            }),
            (M::Length, _) => Box::new(move |m, _| {
                m.r[du] = std::array::from_fn(|l| b(dot_lane(&m.r, au, au, nu, l).sqrt()))
            }),
            (M::Distance, _) => Box::new(move |m, _| {
                m.r[du] = std::array::from_fn(|l| {
                    let mut s = 0.0f32;
                    for k in 0..nu {
                        let t = f(m.r[au + k][l]) - f(m.r[b1u + k][l]);
                        s = if k == 0 { t * t } else { s + t * t };
                    }
                    b(s.sqrt())
                })
            }),
            (M::Normalize, _) => Box::new(move |m, _| {
                // v * (1 / |v|), as glam's and the library's normalize.
                let inv: [f32; 4] =
                    std::array::from_fn(|l| 1.0 / dot_lane(&m.r, au, au, nu, l).sqrt());
                for k in 0..nu {
                    m.r[du + k] = std::array::from_fn(|l| b(f(m.r[au + k][l]) * inv[l]));
                }
            }),
            (M::Cross, _) => Box::new(move |m, _| {
                let (x, y) = (|k: usize| m.r[au + k], |k: usize| m.r[b1u + k]);
                let c = |i: usize, j: usize| -> Reg {
                    std::array::from_fn(|l| b(f(x(i)[l]) * f(y(j)[l]) - f(x(j)[l]) * f(y(i)[l])))
                };
                let out = [c(1, 2), c(2, 0), c(0, 1)];
                m.r[du..du + 3].copy_from_slice(&out);
            }),
            (M::FaceForward, _) => {
                let b2u = b2 as usize;
                Box::new(move |m, _| {
                    let neg: [bool; 4] =
                        std::array::from_fn(|l| dot_lane(&m.r, b1u, b2u, nu, l) < 0.0);
                    for k in 0..nu {
                        m.r[du + k] = std::array::from_fn(|l| {
                            let x = f(m.r[au + k][l]);
                            b(if neg[l] { x } else { -x })
                        });
                    }
                })
            }
            (M::Reflect, _) => Box::new(move |m, _| {
                // e1 - 2 dot(e2, e1) e2
                let dd: [f32; 4] = std::array::from_fn(|l| dot_lane(&m.r, b1u, au, nu, l));
                for k in 0..nu {
                    m.r[du + k] = std::array::from_fn(|l| {
                        b(f(m.r[au + k][l]) - 2.0 * dd[l] * f(m.r[b1u + k][l]))
                    });
                }
            }),
            (M::Refract, _) => {
                let b2u = b2 as usize;
                Box::new(move |m, _| {
                    for l in 0..4 {
                        let eta = f(m.r[b2u][l]);
                        let dni = dot_lane(&m.r, b1u, au, nu, l);
                        let kk = 1.0 - eta * eta * (1.0 - dni * dni);
                        for c in 0..nu {
                            let (i, nn) = (f(m.r[au + c][l]), f(m.r[b1u + c][l]));
                            let v = if kk < 0.0 {
                                0.0
                            } else {
                                eta * i - (eta * dni + kk.sqrt()) * nn
                            };
                            m.r[du + c][l] = b(v);
                        }
                    }
                })
            }
            (M::Transpose, _) => {
                let Shape::Matrix { cols, rows } = sa else {
                    return Err(self.unsupported("transpose of a non-matrix", span));
                };
                let (c, r) = (cols as usize, rows as usize);
                Box::new(move |m, _| {
                    for i in 0..c {
                        for j in 0..r {
                            m.r[du + j * c + i] = m.r[au + i * r + j];
                        }
                    }
                })
            }
            (M::Determinant, _) => {
                let Shape::Matrix { cols, .. } = sa else {
                    return Err(self.unsupported("determinant of a non-matrix", span));
                };
                let c = cols as usize;
                Box::new(move |m, _| {
                    m.r[du] = std::array::from_fn(|l| {
                        let e = |i: usize, j: usize| f(m.r[au + i * c + j][l]);
                        b(det(c, &e))
                    })
                })
            }
            (M::Modf, _) => f_pair(a, d, n, |x| (x - x.trunc(), x.trunc())),
            (M::Frexp, _) => Box::new(move |m, _| {
                for k in 0..nu {
                    let x = m.r[au + k];
                    let (fr, ex): (Vec<u32>, Vec<u32>) = x.iter().map(|&v| frexp(f(v))).unzip();
                    m.r[du + k] = [fr[0], fr[1], fr[2], fr[3]];
                    m.r[du + nu + k] = [ex[0], ex[1], ex[2], ex[3]];
                }
            }),
            (fun, _) => {
                let _ = res;
                return Err(self.unsupported(format!("the built-in {}", math_name(fun)), span));
            }
        })
    }
}

fn f_pair(a: u32, d: u32, n: u32, g: fn(f32) -> (f32, f32)) -> Op {
    let (a, d, n) = (a as usize, d as usize, n as usize);
    Box::new(move |m, _| {
        for k in 0..n {
            let x = m.r[a + k];
            let p = x.map(|v| g(f(v)));
            m.r[d + k] = p.map(|(fr, _)| b(fr));
            m.r[d + n + k] = p.map(|(_, w)| b(w));
        }
    })
}

/// WGSL `frexp`: `x = fract 2^exp`, `|fract|` in [0.5, 1).
fn frexp(x: f32) -> (u32, u32) {
    if x == 0.0 || !x.is_finite() {
        return (b(x), 0);
    }
    let mut e = 0i32;
    let mut v = x;
    // Subnormals: scale into the normal range first.
    if v.abs() < f32::MIN_POSITIVE {
        v *= 2f32.powi(64);
        e -= 64;
    }
    let bits = v.to_bits();
    let exp = ((bits >> 23) & 0xff) as i32 - 126;
    let fr = f32::from_bits((bits & !(0xff << 23)) | (126 << 23));
    (b(fr), (e + exp) as u32)
}

fn det(n: usize, e: &dyn Fn(usize, usize) -> f32) -> f32 {
    match n {
        2 => e(0, 0) * e(1, 1) - e(1, 0) * e(0, 1),
        _ => {
            // Cofactor expansion along the first column.
            let mut s = 0.0;
            for i in 0..n {
                let minor = |c: usize, r: usize| {
                    let c = if c >= i { c + 1 } else { c };
                    e(c, r + 1)
                };
                let m = det(n - 1, &minor) * e(i, 0);
                s = if i == 0 {
                    m
                } else if i % 2 == 1 {
                    s - m
                } else {
                    s + m
                };
            }
            s
        }
    }
}

/// `m * v`: `sum_c m[c] v[c]`, column 0 first (glam's order).
fn mat_vec(a: u32, v: u32, d: u32, cols: u32, rows: u32) -> Op {
    let (a, v, d, cols, rows) = (
        a as usize,
        v as usize,
        d as usize,
        cols as usize,
        rows as usize,
    );
    Box::new(move |m, _| {
        let mut out = [[0u32; 4]; 4];
        for (r, o) in out.iter_mut().enumerate().take(rows) {
            *o = std::array::from_fn(|l| {
                let mut s = f(m.r[a + r][l]) * f(m.r[v][l]);
                for c in 1..cols {
                    s += f(m.r[a + c * rows + r][l]) * f(m.r[v + c][l]);
                }
                b(s)
            });
        }
        m.r[d..d + rows].copy_from_slice(&out[..rows]);
    })
}

/// `v * m`: `dot(v, m[c])` per column.
fn vec_mat(v: u32, a: u32, d: u32, cols: u32, rows: u32) -> Op {
    let (a, v, d, cols, rows) = (
        a as usize,
        v as usize,
        d as usize,
        cols as usize,
        rows as usize,
    );
    Box::new(move |m, _| {
        for c in 0..cols {
            m.r[d + c] = std::array::from_fn(|l| b(dot_lane(&m.r, v, a + c * rows, rows, l)));
        }
    })
}

/// `dpdx`/`dpdy`/`fwidth` across the quad's lanes, as the library's
/// `quadraster::quad::Derivatives` (fine unless `Coarse` is asked for).
fn derivative(
    axis: naga::DerivativeAxis,
    ctrl: naga::DerivativeControl,
    a: u32,
    d: u32,
    n: u32,
) -> Op {
    use naga::{DerivativeAxis as Ax, DerivativeControl as C};
    let coarse = ctrl == C::Coarse;
    let dx = move |p: [f32; 4]| -> [f32; 4] {
        if coarse {
            [p[1] - p[0]; 4]
        } else {
            let (t, bo) = (p[1] - p[0], p[3] - p[2]);
            [t, t, bo, bo]
        }
    };
    let dy = move |p: [f32; 4]| -> [f32; 4] {
        if coarse {
            [p[2] - p[0]; 4]
        } else {
            let (le, ri) = (p[2] - p[0], p[3] - p[1]);
            [le, ri, le, ri]
        }
    };
    let (a, d, n) = (a as usize, d as usize, n as usize);
    Box::new(move |m, _| {
        for k in 0..n {
            let p = m.r[a + k].map(f);
            let out = match axis {
                Ax::X => dx(p),
                Ax::Y => dy(p),
                Ax::Width => {
                    let (x, y) = (dx(p), dy(p));
                    std::array::from_fn(|l| x[l].abs() + y[l].abs())
                }
            };
            m.r[d + k] = out.map(b);
        }
    })
}

/// A load through a pointer into registers `at`.
fn load(p: &Ptr, at: u32) -> Op {
    let n = p.shape.len() as usize;
    let (at, base) = (at as usize, p.base as usize);
    match (p.space, p.dynamic) {
        (Space::Regs, None) => copies(vec![(base as u32, at as u32, n as u32)]),
        (Space::Regs, Some(dy)) => {
            let dy = dy as usize;
            Box::new(move |m, _| {
                let off = m.r[dy];
                for l in 0..4 {
                    let s = base + off[l] as usize;
                    for k in 0..n {
                        m.r[at + k][l] = m.r[s + k][l];
                    }
                }
            })
        }
        (Space::Uniform(u), dynamic) => {
            let mut offs = Vec::new();
            p.shape.byte_offsets(p.base, &mut offs);
            let u = u as usize;
            let rd = |buf: &[u8], o: usize| {
                u32::from_le_bytes([buf[o], buf[o + 1], buf[o + 2], buf[o + 3]])
            };
            match dynamic {
                None => Box::new(move |m, e| {
                    let buf = &e.uniforms[u];
                    for (k, &o) in offs.iter().enumerate() {
                        m.r[at + k] = [rd(buf, o as usize); 4];
                    }
                }),
                Some(dy) => {
                    let dy = dy as usize;
                    Box::new(move |m, e| {
                        let buf = &e.uniforms[u];
                        let off = m.r[dy];
                        for (k, &o) in offs.iter().enumerate() {
                            m.r[at + k] = std::array::from_fn(|l| rd(buf, (o + off[l]) as usize));
                        }
                    })
                }
            }
        }
    }
}

/// Why an expression was not compiled: an error, or (for expressions outside any
/// Emit) an operand not computed yet.
pub(crate) enum Skip {
    Missing,
    Error(WgslError),
}

impl From<WgslError> for Skip {
    fn from(e: WgslError) -> Skip {
        Skip::Error(e)
    }
}

/// The local variable a pointer expression points into, if any.
fn local_root(fun: &Function, mut h: Handle<E>) -> Option<usize> {
    loop {
        match fun.expressions[h] {
            E::Access { base, .. } | E::AccessIndex { base, .. } => h = base,
            E::LocalVariable(l) => return Some(l.index()),
            _ => return None,
        }
    }
}

/// Marks the locals a block stores to or passes by pointer.
fn mark_written(fun: &Function, block: &Block, out: &mut [bool]) {
    for stmt in block.iter() {
        match stmt {
            S::Store { pointer, .. } => {
                if let Some(l) = local_root(fun, *pointer) {
                    out[l] = true;
                }
            }
            S::Call { arguments, .. } => {
                for &a in arguments {
                    if let Some(l) = local_root(fun, a) {
                        out[l] = true;
                    }
                }
            }
            S::Block(b) => mark_written(fun, b, out),
            S::If { accept, reject, .. } => {
                mark_written(fun, accept, out);
                mark_written(fun, reject, out);
            }
            S::Switch { cases, .. } => cases.iter().for_each(|c| mark_written(fun, &c.body, out)),
            S::Loop {
                body, continuing, ..
            } => {
                mark_written(fun, body, out);
                mark_written(fun, continuing, out);
            }
            _ => {}
        }
    }
}

fn mark_emitted(block: &Block, out: &mut [bool]) {
    for stmt in block.iter() {
        match stmt {
            S::Emit(r) => {
                for h in r.clone() {
                    out[h.index()] = true;
                }
            }
            S::Block(b) => mark_emitted(b, out),
            S::If { accept, reject, .. } => {
                mark_emitted(accept, out);
                mark_emitted(reject, out);
            }
            S::Switch { cases, .. } => cases.iter().for_each(|c| mark_emitted(&c.body, out)),
            S::Loop {
                body, continuing, ..
            } => {
                mark_emitted(body, out);
                mark_emitted(continuing, out);
            }
            _ => {}
        }
    }
}

fn expr_name(e: &E) -> String {
    match e {
        E::ImageSample { .. } => "textureSample".into(),
        E::ImageLoad { .. } => "textureLoad".into(),
        E::ImageQuery { .. } => "textureDimensions and the other texture queries".into(),
        E::ArrayLength(_) => "arrayLength (runtime-sized arrays)".into(),
        E::AtomicResult { .. } => "atomics".into(),
        E::WorkGroupUniformLoadResult { .. } => "workgroupUniformLoad".into(),
        E::SubgroupBallotResult | E::SubgroupOperationResult { .. } => "subgroup operations".into(),
        E::RayQueryProceedResult
        | E::RayQueryGetIntersection { .. }
        | E::RayQueryVertexPositions { .. } => "ray queries".into(),
        E::CooperativeLoad { .. } | E::CooperativeMultiplyAdd { .. } => {
            "cooperative matrices".into()
        }
        other => {
            let s = format!("{other:?}");
            s.split([' ', '(', '{']).next().unwrap_or("").to_string()
        }
    }
}

fn math_name(fun: M) -> String {
    let s = format!("{fun:?}");
    let mut c = s.chars();
    match c.next() {
        Some(first) => first.to_lowercase().collect::<String>() + c.as_str(),
        None => s,
    }
}

fn builtin_name(b: &naga::BuiltIn) -> String {
    use naga::BuiltIn as Bi;
    match b {
        Bi::FragDepth => "frag_depth".into(),
        Bi::SampleIndex => "sample_index".into(),
        Bi::SampleMask => "sample_mask".into(),
        Bi::ViewIndex => "view_index".into(),
        other => format!("{other:?}"),
    }
}

/// The machine for a program: registers sized and constants written.
/// Where a sample's level of detail comes from (registers of its operands).
#[derive(Clone, Copy)]
enum Level {
    /// From the coordinate's derivatives across the quad (`textureSample`).
    Auto,
    Zero,
    Exact(u32),
    Bias(u32),
    Grad(u32, u32),
}

fn v2(m: &Machine, at: u32) -> quadraster::quad::V2 {
    let at = at as usize;
    quadraster::quad::V2::new(
        quadraster::quad::F4(m.r[at].map(f)),
        quadraster::quad::F4(m.r[at + 1].map(f)),
    )
}

/// `textureSample*` through the library's sampler ([`quadraster::texture::Texture`]),
/// with the fine derivatives of the coordinate (the library's `Derivatives`) for the
/// implicit level of detail, as the standard shader samples its textures. A bias
/// adds to the isotropic level of the derivatives and samples that level.
fn sample_op(t: u32, s: u32, uv: u32, level: Level, d: u32) -> Op {
    use quadraster::quad::{Derivatives, F4};
    use quadraster::texture::{Sampler, Texture};
    let (t, s, d) = (t as usize, s as usize, d as usize);
    Box::new(move |m, e| {
        let (
            Some(crate::machine::Resource::Texture(tex)),
            Some(crate::machine::Resource::Sampler(smp)),
        ) = (&e.resources[t], &e.resources[s])
        else {
            unreachable!("a bound texture and sampler (checked before the run)")
        };
        let (tex, smp): (&Texture, &Sampler) = (tex, smp);
        let p = v2(m, uv);
        let c = match level {
            Level::Auto => tex.sample_grad(smp, p, p.ddx_fine(), p.ddy_fine()),
            Level::Zero => tex.sample_level(smp, p, F4::ZERO),
            Level::Exact(l) => tex.sample_level(smp, p, F4(m.r[l as usize].map(f))),
            Level::Bias(bias) => {
                let lod = tex.lod(smp, p.ddx_fine(), p.ddy_fine()) + F4(m.r[bias as usize].map(f));
                tex.sample_level(smp, p, lod)
            }
            Level::Grad(x, y) => tex.sample_grad(smp, p, v2(m, x), v2(m, y)),
        };
        m.r[d] = c.x.0.map(b);
        m.r[d + 1] = c.y.0.map(b);
        m.r[d + 2] = c.z.0.map(b);
        m.r[d + 3] = c.w.0.map(b);
    })
}

/// `textureLoad`: the texel at integer coordinates of a level (the base one unless
/// given); outside the texture, zero (one of the results WGSL allows).
fn load_op(t: u32, c: u32, level: Option<u32>, d: u32) -> Op {
    let (t, c, d) = (t as usize, c as usize, d as usize);
    Box::new(move |m, e| {
        let Some(crate::machine::Resource::Texture(tex)) = &e.resources[t] else {
            unreachable!("a bound texture (checked before the run)")
        };
        let lv = level.map_or([0; 4], |l| m.r[l as usize]);
        for l in 0..4 {
            // Signed or unsigned, a negative coordinate is a huge u32: outside.
            let (x, y, k) = (m.r[c][l], m.r[c + 1][l], lv[l] as usize);
            let texel = if k < tex.levels() && {
                let (w, h) = tex.size(k);
                x < w && y < h
            } {
                tex.fetch(k, x, y)
            } else {
                [0.0; 4]
            };
            for (i, v) in texel.iter().enumerate() {
                m.r[d + i][l] = v.to_bits();
            }
        }
    })
}

pub(crate) fn machine(c: &Compiled, budget: u64) -> Machine {
    let mut m = Machine::new(c.nregs);
    m.budget = budget;
    let env = crate::machine::Env {
        uniforms: &[],
        resources: &[],
    };
    for op in &c.init {
        op(&mut m, &env);
    }
    m
}
