//! Value shapes: a naga type flattened into lane-wide scalar registers, with the byte
//! offset of every scalar in a uniform buffer (WGSL's host-shareable layout, the
//! offsets and strides naga's front end computed).

use naga::{ArraySize, Module, ScalarKind, TypeInner, VectorSize};

/// The scalar kinds the executor runs. Booleans are stored as 0 or 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    F32,
    I32,
    U32,
    Bool,
}

/// A member of a struct shape.
#[derive(Clone, Debug)]
pub(crate) struct Member {
    pub name: Option<String>,
    pub shape: Shape,
    /// Byte offset in a uniform buffer.
    pub offset: u32,
}

/// A value's shape. Matrices are column-major: column `c`, row `r` is register
/// `c * rows + r`.
#[derive(Clone, Debug)]
pub(crate) enum Shape {
    Scalar(Kind),
    Vector(u32, Kind),
    Matrix {
        cols: u32,
        rows: u32,
    },
    Array {
        elem: Box<Shape>,
        len: u32,
        stride: u32,
    },
    Struct {
        members: Vec<Member>,
        span: u32,
    },
}

pub(crate) fn vsize(s: VectorSize) -> u32 {
    s as u32
}

impl Shape {
    /// Registers the value occupies.
    pub fn len(&self) -> u32 {
        match self {
            Shape::Scalar(_) => 1,
            Shape::Vector(n, _) => *n,
            Shape::Matrix { cols, rows } => cols * rows,
            Shape::Array { elem, len, .. } => elem.len() * len,
            Shape::Struct { members, .. } => members.iter().map(|m| m.shape.len()).sum(),
        }
    }

    /// The kind of every register, in order.
    pub fn kinds(&self, out: &mut Vec<Kind>) {
        match self {
            Shape::Scalar(k) => out.push(*k),
            Shape::Vector(n, k) => out.extend((0..*n).map(|_| *k)),
            Shape::Matrix { cols, rows } => out.extend((0..cols * rows).map(|_| Kind::F32)),
            Shape::Array { elem, len, .. } => {
                for _ in 0..*len {
                    elem.kinds(out);
                }
            }
            Shape::Struct { members, .. } => members.iter().for_each(|m| m.shape.kinds(out)),
        }
    }

    /// The kind of a scalar or vector (of its components), `None` for the rest.
    pub fn scalar_kind(&self) -> Option<Kind> {
        match self {
            Shape::Scalar(k) | Shape::Vector(_, k) => Some(*k),
            Shape::Matrix { .. } => Some(Kind::F32),
            _ => None,
        }
    }

    /// The byte offset in a uniform buffer of every register, from `base`.
    pub fn byte_offsets(&self, base: u32, out: &mut Vec<u32>) {
        match self {
            Shape::Scalar(_) => out.push(base),
            Shape::Vector(n, _) => out.extend((0..*n).map(|i| base + 4 * i)),
            Shape::Matrix { cols, rows } => {
                let stride = column_stride(*rows);
                for c in 0..*cols {
                    out.extend((0..*rows).map(|r| base + c * stride + 4 * r));
                }
            }
            Shape::Array { elem, len, stride } => {
                for i in 0..*len {
                    elem.byte_offsets(base + i * stride, out);
                }
            }
            Shape::Struct { members, .. } => {
                for m in members {
                    m.shape.byte_offsets(base + m.offset, out);
                }
            }
        }
    }

    /// Bytes the value spans in a uniform buffer (WGSL `SizeOf`).
    pub fn byte_size(&self) -> u32 {
        match self {
            Shape::Scalar(_) => 4,
            Shape::Vector(n, _) => 4 * n,
            Shape::Matrix { cols, rows } => cols * column_stride(*rows),
            Shape::Array { len, stride, .. } => len * stride,
            Shape::Struct { span, .. } => *span,
        }
    }

    /// Element `i` of a vector, matrix (a column), array or struct (a member): its
    /// shape, register offset and uniform byte offset.
    pub fn element(&self, i: u32) -> Option<(Shape, u32, u32)> {
        match self {
            Shape::Vector(n, k) if i < *n => Some((Shape::Scalar(*k), i, 4 * i)),
            Shape::Matrix { cols, rows } if i < *cols => Some((
                Shape::Vector(*rows, Kind::F32),
                i * rows,
                i * column_stride(*rows),
            )),
            Shape::Array { elem, len, stride } if i < *len => {
                Some(((**elem).clone(), i * elem.len(), i * stride))
            }
            Shape::Struct { members, .. } => {
                let m = members.get(i as usize)?;
                let regs = members[..i as usize].iter().map(|m| m.shape.len()).sum();
                Some((m.shape.clone(), regs, m.offset))
            }
            _ => None,
        }
    }

    /// For a dynamic index: the element shape, its register stride, its byte stride
    /// and the number of elements.
    pub fn indexed(&self) -> Option<(Shape, u32, u32, u32)> {
        match self {
            Shape::Vector(n, k) => Some((Shape::Scalar(*k), 1, 4, *n)),
            Shape::Matrix { cols, rows } => Some((
                Shape::Vector(*rows, Kind::F32),
                *rows,
                column_stride(*rows),
                *cols,
            )),
            Shape::Array { elem, len, stride } => {
                Some(((**elem).clone(), elem.len(), *stride, *len))
            }
            _ => None,
        }
    }
}

/// WGSL `AlignOf(vecR<f32>)`: a matrix column's stride.
fn column_stride(rows: u32) -> u32 {
    if rows == 2 {
        8
    } else {
        16
    }
}

/// The shape of a naga type, or the name of the feature it needs that the executor
/// does not run.
pub(crate) fn shape_of(module: &Module, ty: &TypeInner) -> Result<Shape, String> {
    Ok(match *ty {
        TypeInner::Scalar(s) => Shape::Scalar(kind(s)?),
        TypeInner::Vector { size, scalar } => Shape::Vector(vsize(size), kind(scalar)?),
        TypeInner::Matrix {
            columns,
            rows,
            scalar,
        } => {
            if kind(scalar)? != Kind::F32 {
                return Err("matrices of f16".into());
            }
            Shape::Matrix {
                cols: vsize(columns),
                rows: vsize(rows),
            }
        }
        TypeInner::Array { base, size, stride } => {
            let len = match size {
                ArraySize::Constant(n) => n.get(),
                ArraySize::Pending(_) => return Err("override-sized arrays".into()),
                ArraySize::Dynamic => return Err("runtime-sized arrays".into()),
            };
            Shape::Array {
                elem: Box::new(shape_of(module, &module.types[base].inner)?),
                len,
                stride,
            }
        }
        TypeInner::Struct { ref members, span } => Shape::Struct {
            members: members
                .iter()
                .map(|m| {
                    Ok(Member {
                        name: m.name.clone(),
                        shape: shape_of(module, &module.types[m.ty].inner)?,
                        offset: m.offset,
                    })
                })
                .collect::<Result<_, String>>()?,
            span,
        },
        TypeInner::Atomic(_) => return Err("atomics".into()),
        TypeInner::Image { .. } => return Err("textures".into()),
        TypeInner::Sampler { .. } => return Err("samplers".into()),
        TypeInner::Pointer { .. } | TypeInner::ValuePointer { .. } => {
            return Err("pointers stored in values".into())
        }
        TypeInner::AccelerationStructure { .. } | TypeInner::RayQuery { .. } => {
            return Err("ray tracing".into())
        }
        TypeInner::BindingArray { .. } => return Err("binding arrays".into()),
        TypeInner::CooperativeMatrix { .. } => return Err("cooperative matrices".into()),
    })
}

fn kind(s: naga::Scalar) -> Result<Kind, String> {
    Ok(match (s.kind, s.width) {
        (ScalarKind::Float, 4) | (ScalarKind::AbstractFloat, _) => Kind::F32,
        (ScalarKind::Sint, 4) | (ScalarKind::AbstractInt, _) => Kind::I32,
        (ScalarKind::Uint, 4) => Kind::U32,
        (ScalarKind::Bool, _) => Kind::Bool,
        (ScalarKind::Float, 2) => return Err("f16".into()),
        (ScalarKind::Float, 8) => return Err("f64".into()),
        (ScalarKind::Sint, 8) => return Err("i64".into()),
        (ScalarKind::Uint, 8) => return Err("u64".into()),
        (k, w) => return Err(format!("{w}-byte {k:?} scalars")),
    })
}
