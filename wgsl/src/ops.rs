//! Builders of the lane-wide operations: each takes register indices and a per-lane
//! function and returns a closure over the whole quad, so the IR is looked at once,
//! at compile time. Float arithmetic is Rust's own `f32` (no fused multiply-add unless
//! the source calls `fma`), the same functions the library's Rust shaders call.

use crate::machine::{Op, Reg};

#[inline(always)]
pub(crate) fn f(x: u32) -> f32 {
    f32::from_bits(x)
}
#[inline(always)]
pub(crate) fn b(x: f32) -> u32 {
    x.to_bits()
}

#[inline(always)]
fn lane4(x: Reg, g: impl Fn(u32) -> u32) -> Reg {
    [g(x[0]), g(x[1]), g(x[2]), g(x[3])]
}
#[inline(always)]
fn lane4x2(x: Reg, y: Reg, g: impl Fn(u32, u32) -> u32) -> Reg {
    [g(x[0], y[0]), g(x[1], y[1]), g(x[2], y[2]), g(x[3], y[3])]
}
#[inline(always)]
fn lane4x3(x: Reg, y: Reg, z: Reg, g: impl Fn(u32, u32, u32) -> u32) -> Reg {
    [
        g(x[0], y[0], z[0]),
        g(x[1], y[1], z[1]),
        g(x[2], y[2], z[2]),
        g(x[3], y[3], z[3]),
    ]
}

/// `d[k] = g(a[k])` for `k < n`.
pub(crate) fn map1<G>(a: u32, d: u32, n: u32, g: G) -> Op
where
    G: Fn(u32) -> u32 + Copy + Send + Sync + 'static,
{
    let (a, d, n) = (a as usize, d as usize, n as usize);
    if n == 1 {
        Box::new(move |m, _| m.r[d] = lane4(m.r[a], g))
    } else {
        Box::new(move |m, _| {
            for k in 0..n {
                m.r[d + k] = lane4(m.r[a + k], g);
            }
        })
    }
}

/// `d[k] = g(a[k sa], b[k sb])`: a stride of 0 broadcasts a scalar.
pub(crate) fn map2<G>(a: u32, sa: u32, b: u32, sb: u32, d: u32, n: u32, g: G) -> Op
where
    G: Fn(u32, u32) -> u32 + Copy + Send + Sync + 'static,
{
    let (a, sa, b, sb, d, n) = (
        a as usize,
        sa as usize,
        b as usize,
        sb as usize,
        d as usize,
        n as usize,
    );
    if n == 1 {
        Box::new(move |m, _| m.r[d] = lane4x2(m.r[a], m.r[b], g))
    } else {
        Box::new(move |m, _| {
            for k in 0..n {
                m.r[d + k] = lane4x2(m.r[a + k * sa], m.r[b + k * sb], g);
            }
        })
    }
}

/// `d[k] = g(a[k sa], b[k sb], c[k sc])`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn map3<G>(a: (u32, u32), b: (u32, u32), c: (u32, u32), d: u32, n: u32, g: G) -> Op
where
    G: Fn(u32, u32, u32) -> u32 + Copy + Send + Sync + 'static,
{
    let ((a, sa), (b, sb), (c, sc)) = (a, b, c);
    let (a, sa, b, sb, c, sc, d, n) = (
        a as usize,
        sa as usize,
        b as usize,
        sb as usize,
        c as usize,
        sc as usize,
        d as usize,
        n as usize,
    );
    Box::new(move |m, _| {
        for k in 0..n {
            m.r[d + k] = lane4x3(m.r[a + k * sa], m.r[b + k * sb], m.r[c + k * sc], g);
        }
    })
}

/// Register copies `(src, dst, count)`, in order.
pub(crate) fn copies(list: Vec<(u32, u32, u32)>) -> Op {
    // Merge adjacent runs: a Compose of scalars becomes one copy where it can.
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for (s, d, n) in list {
        let (s, d, n) = (s as usize, d as usize, n as usize);
        match runs.last_mut() {
            Some(last) if last.0 + last.2 == s && last.1 + last.2 == d => last.2 += n,
            _ => runs.push((s, d, n)),
        }
    }
    // Register by register: the runs are short, and memmove's call costs more.
    match runs[..] {
        [(s, d, 1)] => Box::new(move |m, _| m.r[d] = m.r[s]),
        [(s, d, n)] => Box::new(move |m, _| {
            for k in 0..n {
                m.r[d + k] = m.r[s + k];
            }
        }),
        _ => Box::new(move |m, _| {
            for &(s, d, n) in &runs {
                for k in 0..n {
                    m.r[d + k] = m.r[s + k];
                }
            }
        }),
    }
}

/// The sum `a[0] b[0] + a[1] b[1] + ...` left to right, per lane (no fused
/// multiply-add), as the library's `V3::dot`.
#[inline(always)]
pub(crate) fn dot_lane(r: &[Reg], a: usize, bb: usize, n: usize, l: usize) -> f32 {
    let mut s = f(r[a][l]) * f(r[bb][l]);
    for k in 1..n {
        s += f(r[a + k][l]) * f(r[bb + k][l]);
    }
    s
}

/// WGSL `i32` division: `x / 0 = x` and `MIN / -1 = MIN` (no trap).
#[inline(always)]
pub(crate) fn idiv(x: u32, y: u32) -> u32 {
    let (x, y) = (x as i32, y as i32);
    (if y == 0 || (x == i32::MIN && y == -1) {
        x
    } else {
        x / y
    }) as u32
}
/// WGSL `i32` remainder: `x % 0 = 0`, `MIN % -1 = 0`.
#[inline(always)]
pub(crate) fn irem(x: u32, y: u32) -> u32 {
    let (x, y) = (x as i32, y as i32);
    (if y == 0 || (x == i32::MIN && y == -1) {
        0
    } else {
        x % y
    }) as u32
}
#[inline(always)]
pub(crate) fn udiv(x: u32, y: u32) -> u32 {
    x.checked_div(y).unwrap_or(x)
}
#[inline(always)]
pub(crate) fn urem(x: u32, y: u32) -> u32 {
    x.checked_rem(y).unwrap_or(0)
}
/// WGSL's float `%`: `x - y trunc(x / y)`.
#[inline(always)]
pub(crate) fn frem(x: f32, y: f32) -> f32 {
    x - y * (x / y).trunc()
}

/// WGSL `firstLeadingBit` on `i32`: the highest bit that differs from the sign bit.
pub(crate) fn first_leading_bit_i(x: u32) -> u32 {
    let v = x as i32;
    let v = if v < 0 { !v } else { v } as u32;
    if v == 0 {
        u32::MAX
    } else {
        31 - v.leading_zeros()
    }
}
pub(crate) fn first_leading_bit_u(x: u32) -> u32 {
    if x == 0 {
        u32::MAX
    } else {
        31 - x.leading_zeros()
    }
}
pub(crate) fn first_trailing_bit(x: u32) -> u32 {
    if x == 0 {
        u32::MAX
    } else {
        x.trailing_zeros()
    }
}

/// WGSL `extractBits(e, offset, count)` (unsigned: zero fill; signed: sign fill).
pub(crate) fn extract_bits(e: u32, offset: u32, count: u32, signed: bool) -> u32 {
    let o = offset.min(32);
    let c = count.min(32 - o);
    if c == 0 {
        return 0;
    }
    let v = (e >> o) & if c == 32 { u32::MAX } else { (1 << c) - 1 };
    if signed && c < 32 && v >> (c - 1) & 1 == 1 {
        v | (u32::MAX << c)
    } else {
        v
    }
}

/// WGSL `insertBits(e, newbits, offset, count)`.
pub(crate) fn insert_bits(e: u32, nb: u32, offset: u32, count: u32) -> u32 {
    let o = offset.min(32);
    let c = count.min(32 - o);
    if c == 0 {
        return e;
    }
    let mask = (if c == 32 { u32::MAX } else { (1u32 << c) - 1 }) << o;
    (e & !mask) | ((nb << o) & mask)
}
