//! The derivative views: `ddx`/`ddy` (fine and coarse) or `fwidth` of a quantity a
//! shader computes, in false colour.
//!
//! The fragment shader evaluates the [`Quantity`] on the whole quad (helper lanes
//! included, as a GPU does) and writes the chosen [`DerivativeKind`] of it in channel
//! 0 and the value itself in channel 1. The display maps the signed derivative through
//! the blue-white-red diverging map ([`super::false_color_signed`]), scaled to the 98th
//! percentile of the magnitudes; the legend states the scale.

use glam::Vec3;

use super::display_only;
use crate::error::Error;
use crate::frame::{FrameOptions, ObjectShader, PreparedScene, Rendered};
use crate::quad::Quad;
use crate::shading::frame::{normalize_or, orthonormal_basis, slope_space_half_vector};
use crate::shading::standard::{ShaderLight, Surface};
use crate::wide::{Derivatives, F4, V3, V4};

/// Which derivative a derivative view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DerivativeKind {
    /// `ddx_fine`: the difference with the horizontal neighbour in the same row.
    DdxFine,
    /// `ddy_fine`: the difference with the vertical neighbour in the same column.
    DdyFine,
    /// `ddx_coarse`: the top row's difference, for the whole quad.
    DdxCoarse,
    /// `ddy_coarse`: the left column's difference, for the whole quad.
    DdyCoarse,
    /// `|ddx_fine| + |ddy_fine|`.
    Fwidth,
}

impl DerivativeKind {
    /// Applies the derivative.
    #[inline]
    pub fn apply(self, v: F4) -> F4 {
        match self {
            DerivativeKind::DdxFine => v.ddx_fine(),
            DerivativeKind::DdyFine => v.ddy_fine(),
            DerivativeKind::DdxCoarse => v.ddx_coarse(),
            DerivativeKind::DdyCoarse => v.ddy_coarse(),
            DerivativeKind::Fwidth => v.fwidth(),
        }
    }
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            DerivativeKind::DdxFine => "ddx-fine",
            DerivativeKind::DdyFine => "ddy-fine",
            DerivativeKind::DdxCoarse => "ddx-coarse",
            DerivativeKind::DdyCoarse => "ddy-coarse",
            DerivativeKind::Fwidth => "fwidth",
        }
    }
}

/// A scalar a shader computes, whose derivatives the views and the inspector show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Texture coordinate u.
    UvX,
    /// Texture coordinate v.
    UvY,
    /// `z / w`.
    Depth,
    /// World normal, x.
    NormalX,
    /// World normal, y.
    NormalY,
    /// World normal, z.
    NormalZ,
    /// World position, x.
    PositionX,
    /// World position, y.
    PositionY,
    /// World position, z.
    PositionZ,
    /// Slope-space half vector of the first light (Kaplanyan et al. 2016), x and y.
    HppX,
    /// Slope-space half vector, y.
    HppY,
    /// `n . h` for the first light.
    NDotH,
}

impl Quantity {
    /// Every quantity with its name.
    pub const ALL: [(&'static str, Quantity); 12] = [
        ("uv.x", Quantity::UvX),
        ("uv.y", Quantity::UvY),
        ("depth", Quantity::Depth),
        ("normal.x", Quantity::NormalX),
        ("normal.y", Quantity::NormalY),
        ("normal.z", Quantity::NormalZ),
        ("position.x", Quantity::PositionX),
        ("position.y", Quantity::PositionY),
        ("position.z", Quantity::PositionZ),
        ("hpp.x", Quantity::HppX),
        ("hpp.y", Quantity::HppY),
        ("ndoth", Quantity::NDotH),
    ];

    /// The name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, q)| *q == self)
            .map(|(n, _)| *n)
            .unwrap_or("?")
    }
    /// Evaluates the quantity on a quad (all four lanes, helpers included).
    pub fn evaluate(self, q: &Quad, eye: Vec3, light: Option<&ShaderLight>) -> F4 {
        let s = Surface::from_quad(q);
        match self {
            Quantity::UvX => s.uv.x,
            Quantity::UvY => s.uv.y,
            Quantity::Depth => q.depth,
            Quantity::NormalX => s.raw_normal.x,
            Quantity::NormalY => s.raw_normal.y,
            Quantity::NormalZ => s.raw_normal.z,
            Quantity::PositionX => s.position.x,
            Quantity::PositionY => s.position.y,
            Quantity::PositionZ => s.position.z,
            Quantity::HppX | Quantity::HppY | Quantity::NDotH => {
                let (hpp, ndh) = half_vector(&s, eye, light);
                match self {
                    Quantity::HppX => hpp.0,
                    Quantity::HppY => hpp.1,
                    _ => ndh,
                }
            }
        }
    }
}

/// The slope-space half vector `(x, y)` and `n . h` of the first light at a surface.
pub fn half_vector(s: &Surface, eye: Vec3, light: Option<&ShaderLight>) -> ((F4, F4), F4) {
    let n = s.normal;
    let v = normalize_or(V3::splat(eye) - s.position, n);
    let l = match light {
        Some(light) => light.incident(s.position).0,
        None => v,
    };
    let h = normalize_or(l + v, n);
    let (t, b) = orthonormal_basis(n);
    let hpp = slope_space_half_vector(h, n, t, b);
    ((hpp.x, hpp.y), n.dot(h))
}

/// Renders `View::Derivative(kind, quantity)`.
pub(crate) fn render(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    kind: DerivativeKind,
    quantity: Quantity,
    kept: &mut super::Kept<'_>,
) -> Result<Rendered, Error> {
    let eye = ctx.camera.eye;
    let light = ctx.lights.first();
    let shader = move |_: usize| -> ObjectShader<'_> {
        Box::new(move |q: &Quad| {
            let v = quantity.evaluate(q, eye, light);
            V4::new(kind.apply(v), v, F4::ZERO, F4::ONE)
        })
    };
    let (data, stats) = super::draw_data(ctx, &super::pipeline(opts), opts.progress, shader, kept)?;
    let (display, scale) = super::false_color_signed(&data);
    Ok(display_only(
        data,
        display,
        format!(
            "{}({}): blue -{scale:.4e}, grey 0, red +{scale:.4e} (98th percentile; beyond saturates)",
            kind.name(),
            quantity.name()
        ),
        stats,
    ))
}

impl crate::name::Named for Quantity {
    const WHAT: &'static str = "quantity";
    const NAMES: &'static [(&'static str, Quantity)] = &Quantity::ALL;
}
crate::name::from_str_by_name!(Quantity);
