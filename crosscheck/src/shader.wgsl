// Reference shader for the quadraster cross-check. The maths mirrors
// quadraster's CPU shading step by step, so keep the operation order.

struct Light {
    // Point: position. Directional: direction the light travels.
    vector: vec3<f32>,
    // 0 = point, 1 = directional.
    kind: u32,
    color: vec3<f32>,
    intensity: f32,
}

struct Frame {
    eye: vec3<f32>,
    mode: u32,
    ambient: vec3<f32>,
    light_count: u32,
    lights: array<Light, 4>,
}

struct Draw {
    mvp: mat4x4<f32>,
    model: mat4x4<f32>,
    normal_matrix: mat4x4<f32>,
    base_color: vec3<f32>,
    roughness: f32,
    metallic: f32,
    specular: f32,
    // 1 = quadraster's general path (`!StandardMaterial::is_original()`).
    general: u32,
    // 0 = GGX, 1 = Beckmann.
    ndf: u32,
    // SpecularAa: 0 none, 1 Kaplanyan16, 2 Tokuyoshi19, 3 Tokuyoshi21 (full),
    // 4 Tokuyoshi21 axis-aligned, 5 NormalVariance.
    method: u32,
    // StandardMaterial::alpha2(): squared alphas along t and b, at least MIN_ALPHA2.
    alpha2_t: f32,
    alpha2_b: f32,
    // Kaplanyan16: clamp. NormalVariance: sigma2, factor.
    param0: f32,
    param1: f32,
    // 1: the draw carries mesh tangents (location 3), as quadraster's varyings do.
    has_tangent: u32,
    // StandardMaterial::uv_scale: glints read the footprint of the scaled uv.
    uv_scale: vec2<f32>,
    // Glints (gpu.rs GlintUniform): method 0 none, 1 Zirr & Kaplanyan 2016; the rest
    // are per-material constants quadraster's code computed (Biscale::new etc.).
    g_method: u32,
    g_density: f32,
    g_alpha_gx: f32,
    g_alpha_gy: f32,
    g_alpha_m: f32,
    // alpha_m + max(search_cone, 0): the search bin's side.
    g_bin: f32,
    g_size_variation: f32,
    // exp(sigma^2) - 1, sigma = ln(size_variation) / 4.
    g_expm1_sigma2: f32,
    g_dynamic_range: f32,
    g_seed: u32,
    // The draw's index into the scene's materials (the deferred G-buffer's material).
    material_id: u32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> draw: Draw;

// The speed peer (crosscheck/src/peer.rs): every per-draw choice a constant of the
// pipeline, so lavapipe compiles each material's shader with its path, NDF, filter,
// glint method and light count folded in and the rest dead, as a renderer's own
// specialised shaders would be. With PEER false (the default, the cross-check's
// pipelines) every choice is read from the uniforms as before.
override PEER: bool = false;
override PEER_GENERAL: bool = false;
override PEER_NDF: u32 = 0u;
override PEER_METHOD: u32 = 0u;
override PEER_GLINT: u32 = 0u;
override PEER_LIGHTS: u32 = 0u;
override PEER_HAS_TANGENT: bool = false;
// An 8-bit sRGB target: the tone map's exposure and clamp in the shader, the sRGB
// encode in the target's store.
override PEER_TONEMAP: bool = false;
override PEER_EXPOSURE: f32 = 1.0;

fn is_general() -> bool {
    if PEER {
        return PEER_GENERAL;
    }
    return draw.general == 1u;
}
fn ndf_id() -> u32 {
    if PEER {
        return PEER_NDF;
    }
    return draw.ndf;
}
fn method_id() -> u32 {
    if PEER {
        return PEER_METHOD;
    }
    return draw.method;
}
fn glint_method() -> u32 {
    if PEER {
        return PEER_GLINT;
    }
    return draw.g_method;
}
fn light_count() -> u32 {
    if PEER {
        return PEER_LIGHTS;
    }
    return frame.light_count;
}
fn has_tangent() -> bool {
    if PEER {
        return PEER_HAS_TANGENT;
    }
    return draw.has_tangent == 1u;
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
) -> VsOut {
    var out: VsOut;
    let p = vec4<f32>(position, 1.0);
    out.clip = draw.mvp * p;
    out.world_pos = (draw.model * p).xyz;
    // Not normalized here: quadraster normalizes per fragment.
    out.normal = (draw.normal_matrix * vec4<f32>(normal, 0.0)).xyz;
    out.uv = uv;
    // Tangents transform with the model matrix (render.rs ObjectVertexShader).
    out.tangent = vec4<f32>((draw.model * vec4<f32>(tangent.xyz, 0.0)).xyz, tangent.w);
    return out;
}

const PI: f32 = 3.14159265358979323846;

fn safe_normalize_n(v: vec3<f32>) -> vec3<f32> {
    return select(vec3<f32>(0.0, 0.0, 1.0), normalize(v), length(v) > 0.0);
}

fn light_dir(light: Light, world_pos: vec3<f32>) -> vec3<f32> {
    if light.kind == 0u {
        return normalize(light.vector - world_pos);
    }
    return -normalize(light.vector);
}

fn half_vector(l: vec3<f32>, v: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let lv = l + v;
    return select(n, normalize(lv), length(lv) > 0.0);
}

// Kaplanyan et al. 2016 slope space, in the Duff et al. 2017 frame of n.
fn slope_half(h: vec3<f32>, n: vec3<f32>) -> vec2<f32> {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3<f32>(b, s + n.y * n.y * a, -n.y);
    let hn = dot(h, n);
    return select(vec2<f32>(0.0), vec2<f32>(dot(h, t), dot(h, bt)) / hn, hn > 1e-4);
}

fn shade(world_pos: vec3<f32>, n: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let base = draw.base_color;
    let metallic = draw.metallic;
    let f0 = mix(vec3<f32>(draw.specular), base, metallic);
    let alpha = draw.roughness;
    let a2 = alpha * alpha;
    var c = frame.ambient * base;
    for (var i = 0u; i < light_count(); i = i + 1u) {
        let light = frame.lights[i];
        var l: vec3<f32>;
        var e: vec3<f32>;
        if light.kind == 0u {
            let to_light = light.vector - world_pos;
            let d = length(to_light);
            l = normalize(to_light);
            e = light.color * light.intensity / (d * d);
        } else {
            l = -normalize(light.vector);
            e = light.color * light.intensity;
        }
        let h = half_vector(l, v, n);
        let ndl = max(dot(n, l), 0.0);
        let ndv = max(dot(n, v), 1e-4);
        let ndh = max(dot(n, h), 0.0);
        let vdh = max(dot(v, h), 0.0);
        let dd = ndh * ndh * (a2 - 1.0) + 1.0;
        let d_ggx = a2 / (PI * (dd * dd));
        let denom = ndl * sqrt(ndv * ndv * (1.0 - a2) + a2) + ndv * sqrt(ndl * ndl * (1.0 - a2) + a2);
        let vis = select(0.0, 0.5 / denom, denom > 0.0);
        // (1 - vdh)^5 by multiplication, not pow(): pow is exp2/log2 on GPUs.
        let m = 1.0 - vdh;
        let m2 = m * m;
        let f = f0 + (vec3<f32>(1.0) - f0) * (m2 * m2 * m);
        c = c + (base * (1.0 - metallic) / PI + d_ggx * vis * f) * e * ndl;
    }
    return c;
}

// ---------------------------------------------------------------------------
// quadraster's general path (`StandardShader::radiance_general`), operation for
// operation: src/shading/{standard,brdf,specular_aa,frame}.rs; glints below.

// brdf::MIN_ALPHA2 = 1e-3f32 * 1e-3f32, its square, MAX_ALPHA2 = 100 * 100, as the
// f32 products Rust computes (not the nearest f32 to 1e-6, 1e-12).
const MIN_ALPHA2: f32 = 1.000000111e-06f;
const MIN_ALPHA2_SQ: f32 = 1.000000213e-12f;
const MAX_ALPHA2: f32 = 10000.0f;
// specular_aa constants.
const TOKUYOSHI19_SIGMA2: f32 = 0.25f;
const KAPPA: f32 = 0.18f;
const TOKUYOSHI21_SIGMA2: f32 = 0.15915494f;
const MAX_PROJECTABLE_ALPHA2: f32 = 0.9999f;

// frame::normalize_or: v / sqrt(|v|^2), the fallback where |v|^2 is zero or not finite.
fn normalize_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    return select(fallback, v / sqrt(len2), len2 > 0.0 && len2 <= 3.4028235e38f);
}

// ShaderLight::incident: unit direction to the light and the irradiance.
struct Incident {
    l: vec3<f32>,
    e: vec3<f32>,
}

fn incident(light: Light, p: vec3<f32>) -> Incident {
    var out: Incident;
    let col = light.color * light.intensity;
    if light.kind == 0u {
        let d = light.vector - p;
        let d2 = dot(d, d);
        out.l = normalize_or(d, vec3<f32>(0.0, 0.0, 1.0));
        out.e = col * select(0.0, 1.0 / d2, d2 > 0.0);
    } else {
        // glam's normalize_or_zero: v * (1 / |v|).
        let rcp = 1.0 / sqrt(dot(light.vector, light.vector));
        out.l = -(light.vector * rcp);
        out.e = col;
    }
    return out;
}

// A symmetric 2x2 matrix [[xx, xy], [xy, yy]] of squared alphas (brdf::AlphaMatrix).
struct AlphaMatrix {
    xx: f32,
    xy: f32,
    yy: f32,
}

fn diag(xx: f32, yy: f32) -> AlphaMatrix {
    return AlphaMatrix(xx, 0.0, yy);
}

// brdf::clamp_or_low: x clamped to lo..=hi, NaN to lo.
fn clamp_or_low(x: f32, lo: f32, hi: f32) -> f32 {
    return select(lo, min(x, hi), x >= lo);
}

// AlphaMatrix::clamped.
fn clamped(a: AlphaMatrix) -> AlphaMatrix {
    let xx = clamp_or_low(a.xx, MIN_ALPHA2, MAX_ALPHA2);
    let yy = clamp_or_low(a.yy, MIN_ALPHA2, MAX_ALPHA2);
    let p = xx * yy;
    let lim = sqrt(max(min(p - MIN_ALPHA2_SQ, p * 0.9999f), 0.0));
    let finite = abs(a.xy) <= 3.4028235e38f;
    let xy = select(0.0, min(max(a.xy, -lim), lim), finite);
    return AlphaMatrix(xx, xy, yy);
}

fn det2(a: AlphaMatrix) -> f32 {
    return a.xx * a.yy - a.xy * a.xy;
}

fn quadratic_form(a: AlphaMatrix, x: f32, y: f32) -> f32 {
    return a.xx * x * x + 2.0 * a.xy * x * y + a.yy * y * y;
}

fn adjugate_quadratic_form(a: AlphaMatrix, x: f32, y: f32) -> f32 {
    return a.yy * x * x - 2.0 * a.xy * x * y + a.xx * y * y;
}

fn finite_or_zero(d: f32, ok: bool) -> f32 {
    return select(0.0, d, ok && abs(d) <= 3.4028235e38f);
}

// brdf::d_ggx_matrix.
fn d_ggx_matrix(h: vec3<f32>, a0: AlphaMatrix) -> f32 {
    let a = clamped(a0);
    let det = det2(a);
    let q = adjugate_quadratic_form(a, h.x, h.y) / det;
    let t = h.z * h.z + q;
    let d = 1.0 / (PI * sqrt(det) * t * t);
    return finite_or_zero(d, h.z > 0.0);
}

// brdf::beckmann_from_exponent.
fn beckmann_from_exponent(e: f32, sqrt_det: f32, cos2: f32) -> f32 {
    return select(0.0, exp(-e) / (PI * sqrt_det * cos2 * cos2), e <= 80.0);
}

// brdf::d_beckmann_matrix.
fn d_beckmann_matrix(h: vec3<f32>, a0: AlphaMatrix) -> f32 {
    let a = clamped(a0);
    let det = det2(a);
    let q = adjugate_quadratic_form(a, h.x, h.y) / det;
    let sqrt_det = sqrt(det);
    let c = h.z;
    let c2 = min(c * c, 1.0);
    return select(beckmann_from_exponent(q / c2, sqrt_det, c2), 0.0, !(c > 1e-8f));
}

// brdf::projected_alpha2.
fn projected_alpha2(wt: f32, wb: f32, a: AlphaMatrix) -> f32 {
    let r2 = wt * wt + wb * wb;
    let q = quadratic_form(a, wt, wb);
    return select(0.5 * (a.xx + a.yy), q / r2, r2 > 1e-12f);
}

fn sin2(c: f32) -> f32 {
    return clamp(1.0 - c * c, 0.0, 1.0);
}

// brdf::v_smith_ggx_matrix.
fn v_smith_ggx_matrix(l: vec3<f32>, v: vec3<f32>, a0: AlphaMatrix) -> f32 {
    let a = clamped(a0);
    let nl = l.z;
    let nv = v.z;
    let al = projected_alpha2(l.x, l.y, a) * sin2(nl);
    let av = projected_alpha2(v.x, v.y, a) * sin2(nv);
    let den = nv * sqrt(nl * nl + al) + nl * sqrt(nv * nv + av);
    return select(0.0, 0.5 / den, den > 0.0);
}

// brdf::cos_lambda_beckmann.
fn cos_lambda_beckmann(cos: f32, alpha_o2: f32) -> f32 {
    let s = sqrt(max(alpha_o2, 0.0) * sin2(cos));
    let c = max(cos, 0.0);
    let a = c / s;
    let r = s * (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 + 2.181 * a);
    return select(r, 0.0, c >= 1.6 * s);
}

// brdf::v_smith_beckmann_matrix.
fn v_smith_beckmann_matrix(l: vec3<f32>, v: vec3<f32>, a0: AlphaMatrix) -> f32 {
    let a = clamped(a0);
    let nl = max(l.z, 0.0);
    let nv = max(v.z, 0.0);
    let cl = cos_lambda_beckmann(nl, projected_alpha2(l.x, l.y, a));
    let cv = cos_lambda_beckmann(nv, projected_alpha2(v.x, v.y, a));
    let den = (nl * nv + nv * cl + nl * cv) * 4.0;
    return select(0.0, 1.0 / den, den > 0.0);
}

// brdf::f_schlick.
fn f_schlick(f0: f32, vdh: f32) -> f32 {
    let m = clamp(1.0 - vdh, 0.0, 1.0);
    let m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

// frame::slope_space_half_vector.
fn slope_space_half_vector(h: vec3<f32>, n: vec3<f32>, t: vec3<f32>, b: vec3<f32>) -> vec2<f32> {
    let hn = dot(h, n);
    let inv = select(0.0, 1.0 / hn, hn > 1e-4f);
    return vec2<f32>(dot(h, t) * inv, dot(h, b) * inv);
}

// specular_aa::axis_kernel: min(2 sigma^2 d^2, kappa).
fn axis_kernel(d: f32, sigma2: f32) -> f32 {
    return min(d * d * (2.0 * sigma2), KAPPA);
}

// specular_aa::tokuyoshi21_full.
fn tokuyoshi21_full(alpha2_t: f32, alpha2_b: f32, du: vec2<f32>, dv: vec2<f32>) -> AlphaMatrix {
    let s2 = 2.0 * TOKUYOSHI21_SIGMA2;
    // F4::clamp: max(lo) then min(hi).
    let ax = min(max(alpha2_t, MIN_ALPHA2), MAX_PROJECTABLE_ALPHA2);
    let ay = min(max(alpha2_b, MIN_ALPHA2), MAX_PROJECTABLE_ALPHA2);
    let px = ax / (1.0 - ax);
    let py = ay / (1.0 - ay);
    let bxx = px + (du.x * du.x + dv.x * dv.x) * s2;
    let bxy = (du.x * du.y + dv.x * dv.y) * s2;
    let byy = py + (du.y * du.y + dv.y * dv.y) * s2;
    let det_min = px * py;
    let det = max(bxx * byy - bxy * bxy, det_min);
    let mxx = bxx / det + 1.0;
    let mxy = bxy / det;
    let myy = byy / det + 1.0;
    let det_m = max(mxx * myy - mxy * mxy, 1.0);
    return AlphaMatrix(mxx / det_m, mxy / det_m, myy / det_m);
}

// SpecularAa::filter. Called in uniform control flow (draw.method is uniform), so
// every lane of the quad, helpers included, takes the same branch and the fine
// derivatives are taken across the quad as quadraster's are.
fn specular_aa_filter(
    alpha2_t: f32,
    alpha2_b: f32,
    h: vec3<f32>,
    n: vec3<f32>,
    t: vec3<f32>,
    b: vec3<f32>,
) -> AlphaMatrix {
    let hx = dot(h, t);
    let hy = dot(h, b);
    switch method_id() {
        case 1u: {
            let hpp = slope_space_half_vector(h, n, t, b);
            let dx = dpdxFine(hpp);
            let dy = dpdyFine(hpp);
            let rect_x = min((abs(dx.x) + abs(dy.x)) * 0.5, draw.param0);
            let rect_y = min((abs(dx.y) + abs(dy.y)) * 0.5, draw.param0);
            return diag(alpha2_t + rect_x * rect_x * 2.0, alpha2_b + rect_y * rect_y * 2.0);
        }
        case 2u, 4u: {
            let sigma2 = select(TOKUYOSHI19_SIGMA2, TOKUYOSHI21_SIGMA2, method_id() == 4u);
            let kx = axis_kernel(fwidthFine(hx), sigma2);
            let ky = axis_kernel(fwidthFine(hy), sigma2);
            return diag(clamp(alpha2_t + kx, 0.0, 1.0), clamp(alpha2_b + ky, 0.0, 1.0));
        }
        case 3u: {
            let du = vec2<f32>(dpdxFine(hx), dpdxFine(hy));
            let dv = vec2<f32>(dpdyFine(hx), dpdyFine(hy));
            return tokuyoshi21_full(alpha2_t, alpha2_b, du, dv);
        }
        case 5u: {
            let dx = dpdxFine(n);
            let dy = dpdyFine(n);
            let k0 = (dot(dx, dx) + dot(dy, dy)) * draw.param0;
            let k = min(k0 * draw.param1, KAPPA);
            return diag(clamp(alpha2_t + k, 0.0, 1.0), clamp(alpha2_b + k, 0.0, 1.0));
        }
        default: {
            return diag(alpha2_t, alpha2_b);
        }
    }
}

// frame::orthonormal_basis (Duff et al. 2017) with the branch sign s.
fn basis_with_sign(n: vec3<f32>, s: f32) -> array<vec3<f32>, 2> {
    let a = -1.0 / (s + n.z);
    let bb = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * bb, -s * n.x);
    let bt = vec3<f32>(bb, s + n.y * n.y * a, -n.y);
    return array<vec3<f32>, 2>(t, bt);
}

// specular_aa::quad_tangent_frame: the branch from the sign of the quad's sum of n.z
// (`quad_nz`, rebuilt from fine derivatives by the caller), a lane within 1e-3 of
// the singular -s on its own branch.
fn quad_tangent_frame(n: vec3<f32>, quad_nz: f32) -> array<vec3<f32>, 2> {
    let s = select(-1.0, 1.0, quad_nz >= 0.0);
    let near_singular = abs(n.z + s) < 1e-3f;
    let own = select(-1.0, 1.0, n.z >= 0.0);
    return basis_with_sign(n, select(s, own, near_singular));
}

// ---------------------------------------------------------------------------
// Glints: src/shading/glints/{random,footprint,binomial,zirr_kaplanyan16}.rs, operation
// for operation where f32 allows (the kernel as NVIDIA's example code draws it: level
// log2(iso), the sheared footprint, p quantised to powers of 0.9, crossfaded bins).
// What differs in form, not in value:
// * the cell loops' f64 (footprint.rs): the integers (first column and row, counts) are
//   exact there and here (each f32 split into a nearest integer and an exact
//   remainder, `Axis`), so the cells and seeds are identical while |uv| < 2^(31 +
//   level); the band's centre and the overlap weights, inexact f64 there, are f32 in
//   cell units relative to nearest integers here (a few 1e-7 of a cell);
// * f64 that must round to Rust's f32 (|det J| / L, quantised_p's hi, lo and t) is
//   float-float from exact products (`two_prod`, a bit-mask split: lavapipe computes
//   fma as a multiply and an add) and error-free sums (`two_sum`);
// * the Beckmann lobe's exp is `exp_cr` (float-float, correctly rounded but for near
//   ties, as glibc's expf within 0.502 ulp), since p and the interpolation weight of the
//   quantised p are continuous in it;
// * lavapipe's NIR applies inexact algebraic rewrites (it folds (a + b) - a to b,
//   reassociates products with constants, turns g - floor(g) into fract): `opaque`
//   keeps the value of each expression Rust rounds as written;
// * the exact binomial's f64 (binomial.rs) is f32 here, with ln(1 - q) from an atanh
//   series (no log1p in WGSL, and lavapipe's log has an absolute error near 1);
// * every ln whose argument is a rounded 1 + x (erfinv, the size variation) goes
//   through that series too (`ln_near_one`), so the value is Rust's ln of the same f32.
// Integer hashing (pcg4d) is exact u32 arithmetic on both sides.

const G_MIN_LEVEL: i32 = -24;
const G_MAX_LEVEL: f32 = 24.0;
const G_MAX_CELLS: u32 = 192u;
const G_MIN_COS: f32 = 1e-4f;
const G_MAX_EXPECTED: f32 = 1e30f;
const G_EXACT_BELOW: f32 = 16.0;
const G_MAX_EXACT_TERMS: u32 = 96u;
const F32_MAX: f32 = 3.4028235e38f;
// 2^-24 and 1 / 2^24.
const G_MIN_WIDTH: f32 = 5.9604645e-8f;

fn finite(x: f32) -> bool {
    return abs(x) <= F32_MAX;
}

// random::pcg4d (Jarzynski & Olano 2020). u32 arithmetic wraps in WGSL.
fn pcg4d(v0: vec4<u32>) -> vec4<u32> {
    var v = v0 * 1664525u + vec4<u32>(1013904223u);
    v.x = v.x + v.y * v.w;
    v.y = v.y + v.z * v.x;
    v.z = v.z + v.x * v.y;
    v.w = v.w + v.y * v.z;
    v = v ^ (v >> vec4<u32>(16u));
    v.x = v.x + v.y * v.w;
    v.y = v.y + v.z * v.x;
    v.z = v.z + v.x * v.y;
    v.w = v.w + v.y * v.z;
    return v;
}

// random::unit, random::open_unit: exact (24-bit integers times a power of two).
fn unit(h: u32) -> f32 {
    return f32(h >> 8u) * (1.0 / 16777216.0);
}

fn open_unit(h: u32) -> f32 {
    return (f32(h >> 8u) + 0.5) * (1.0 / 16777216.0);
}

// ln(1 + x) for x in [-1/2, 1] from atanh: 2 atanh(x / (2 + x)), |z| <= 1/3, 8 terms
// of z^(2k+1) / (2k+1) (the next is below 2e-9 relative).
fn log1p_series(x: f32) -> f32 {
    let z = x / (2.0 + x);
    let z2 = z * z;
    var p = 1.0 / 15.0;
    p = 1.0 / 13.0 + p * z2;
    p = 1.0 / 11.0 + p * z2;
    p = 1.0 / 9.0 + p * z2;
    p = 1.0 / 7.0 + p * z2;
    p = 1.0 / 5.0 + p * z2;
    p = 1.0 / 3.0 + p * z2;
    p = 1.0 + p * z2;
    return 2.0 * z * p;
}

// ln(u) to a few ulp of the result: near 1 (where u - 1 is exact, Sterbenz) from the
// series, elsewhere the built-in (lavapipe's log is accurate relative to the result
// only away from 1).
fn ln_near_one(u: f32) -> f32 {
    if u >= 0.5 && u <= 2.0 {
        return log1p_series(u - 1.0);
    }
    return log(u);
}

// random::erfinv (Giles 2010, single precision).
fn erfinv(x: f32) -> f32 {
    let w0 = -ln_near_one((1.0 - x) * (1.0 + x));
    var p: f32;
    if w0 < 5.0 {
        let w = w0 - 2.5;
        p = 2.8102264e-8f;
        p = 3.4327394e-7f + p * w;
        p = -3.5233877e-6f + p * w;
        p = -4.3915065e-6f + p * w;
        p = 0.00021858087f + p * w;
        p = -0.001253725f + p * w;
        p = -0.0041776816f + p * w;
        p = 0.24664073f + p * w;
        p = 1.5014094f + p * w;
    } else {
        let w = sqrt(w0) - 3.0;
        p = -0.00020021426f;
        p = 0.00010095056f + p * w;
        p = 0.0013493432f + p * w;
        p = -0.0036734285f + p * w;
        p = 0.0057395077f + p * w;
        p = -0.0076224613f + p * w;
        p = 0.0094388705f + p * w;
        p = 1.001674f + p * w;
        p = 2.8329768f + p * w;
    }
    return p * x;
}

// random::normal_quantile: sqrt(2) erfinv(2u - 1).
fn normal_quantile(u: f32) -> f32 {
    return 1.4142135f * erfinv(2.0 * u - 1.0);
}

// binomial::exact in f32: pmf (1 - q)^n = exp(n ln(1 - q)) with ln(1 - q) from the
// series (q <= 1/2), the pmf recurrence and cdf as in Rust.
fn binomial_exact(n: f32, q: f32, u: f32) -> f32 {
    var pmf = exp(n * log1p_series(-q));
    var cdf = pmf;
    let ratio = q / (1.0 - q);
    var k = 0.0;
    var terms = 0u;
    while u >= cdf && k < n && terms < G_MAX_EXACT_TERMS {
        pmf = pmf * ((n - k) / (k + 1.0) * ratio);
        k = k + 1.0;
        cdf = cdf + pmf;
        terms = terms + 1u;
    }
    return k;
}

// binomial::binomial: Binomial(n, p) by inversion of u.
fn binomial(n0: f32, p: f32, u0: f32) -> f32 {
    let n = select(0.0, floor(max(n0, 0.0)), finite(n0));
    // p NaN or <= 0.
    if n <= 0.0 || !(p > 0.0) {
        return 0.0;
    }
    if p >= 1.0 {
        return n;
    }
    let u = select(0.5, clamp(u0, 0.0, 1.0), finite(u0));
    let flip = !(p <= 0.5);
    let q = select(p, 1.0 - p, flip);
    let mean = n * q;
    var k: f32;
    if mean < G_EXACT_BELOW {
        k = binomial_exact(n, q, select(u, 1.0 - u, flip));
    } else {
        // 1e-7f32 and 1f32 - 1e-7f32 as Rust rounds them.
        let uc = clamp(u, 1e-7f, 0.99999988f);
        let uu = select(uc, 1.0 - uc, flip);
        let sd = sqrt(mean * (1.0 - q));
        k = clamp(floor(mean + sd * normal_quantile(uu) + 0.5), 0.0, n);
    }
    return select(k, n - k, flip);
}

// 2^e for e in -126..=127, exact.
fn pow2(e: i32) -> f32 {
    return bitcast<f32>(u32(e + 127) << 23u);
}

// The upper 12 significant bits of a (a bit mask, so the compiler cannot rewrite it
// as arithmetic); a minus it is exact and has at most 12 bits.
fn split_hi(a: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(a) & 0xfffff000u);
}

// a b as the unevaluated sum x + y: the f32 product and its rounding error (Dekker's
// product from 12-bit halves, whose partial products are exact; lavapipe computes
// fma as a multiply and an add), as Rust's f64 product of two f32 is exact.
fn two_prod(a: f32, b: f32) -> vec2<f32> {
    let p = a * b;
    let ah = split_hi(a);
    let al = a - ah;
    let bh = split_hi(b);
    let bl = b - bh;
    return vec2<f32>(p, (((ah * bh - p) + ah * bl) + al * bh) + al * bl);
}

// footprint::Footprint::new: the sheared rectangle along the marching edge.
struct Footprint {
    center: vec2<f32>,
    long_axis: u32,
    length: f32,
    skew: f32,
    across: f32,
    iso: f32,
    level: f32,
    valid: bool,
}

fn footprint(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>) -> Footprint {
    let dx = select(vec2<f32>(0.0), duv_dx, vec2<bool>(finite(duv_dx.x), finite(duv_dx.y)));
    let dy = select(vec2<f32>(0.0), duv_dy, vec2<bool>(finite(duv_dy.x), finite(duv_dy.y)));
    let aacb = max(abs(dx), abs(dy));
    let la = select(0u, 1u, aacb.y > aacb.x);
    let sa = 1u - la;
    // The marching edge: the derivative longer along the long axis.
    let e = select(dx, dy, abs(dy[la]) > abs(dx[la]));
    let length0 = abs(e[la]);
    var skew = 0.0;
    if length0 > 0.0 {
        skew = e[sa] / e[la];
    }
    // |det J| / L, which Rust takes in f64 (exact products, one rounding of their
    // difference and of the quotient): the products' errors carried (two_prod), the
    // difference exact where it cancels (Sterbenz), and the quotient corrected by its
    // remainder, so the f32 result is Rust's but for a near tie.
    var thick = 0.0;
    if length0 > 0.0 {
        let p1 = two_prod(dx.x, dy.y);
        let p2 = two_prod(dx.y, dy.x);
        let dh = p1.x - p2.x;
        let dl = p1.y - p2.y;
        let q1 = dh / length0;
        let qd = two_prod(q1, length0);
        let r = ((dh - qd.x) - qd.y) + dl;
        thick = abs(q1 + r / length0);
    }
    let length = max(length0, G_MIN_WIDTH);
    skew = select(0.0, skew, finite(skew));
    // Along and across the band itself (its edge's length and perpendicular thickness).
    let slant = sqrt(1.0 + skew * skew);
    let iso = max(max(thick / slant, length * slant / 16.0), G_MIN_WIDTH);
    let raw_level = log2(iso);
    var out: Footprint;
    out.center = uv;
    out.long_axis = la;
    out.length = length;
    out.skew = skew;
    out.across = iso * slant;
    out.iso = iso;
    out.level = clamp(raw_level, f32(G_MIN_LEVEL), G_MAX_LEVEL);
    out.valid = finite(uv.x) && finite(uv.y) && finite(raw_level) && raw_level < G_MAX_LEVEL
        && finite(length) && finite(skew);
    return out;
}

// The long axis at one level, in cell units: centre c = fc + rc and half length
// b = fb + rb, fc and fb the nearest integers, rc and rb in [-1/2, 1/2] exact (a float
// minus its nearest integer is representable). The band is [c - b, c + b] along it;
// Rust's `floor((c -+ b) / size)` in f64 is exact, and so is this integer arithmetic.
struct Axis {
    fc: i32,
    rc: f32,
    fb: i32,
    rb: f32,
    first: i32,
    count: u32,
}

fn axis(center: f32, width: f32, level: i32, max_count: i32) -> Axis {
    let inv = pow2(-level);
    let c = center * inv;
    let b = (0.5 * width) * inv;
    let fcf = round(c);
    let fbf = round(b);
    var a: Axis;
    a.fc = i32(fcf);
    a.rc = c - fcf;
    a.fb = i32(fbf);
    a.rb = b - fbf;
    // floor(rc - rb) and floor(rc + rb), both in {-1, 0, 1}, from exact comparisons.
    let lo = select(select(-1, 0, a.rc >= a.rb), 1, a.rc == 0.5 && a.rb == -0.5);
    let hi = select(select(-1, 0, a.rc >= -a.rb), 1, a.rc == 0.5 && a.rb == 0.5);
    a.first = a.fc - a.fb + lo;
    let last = a.fc + a.fb + hi;
    a.count = u32(clamp(last - a.first + 1, 0, max_count));
    return a;
}

// zirr_kaplanyan16::coherent: (i as u64) << (level - MIN_LEVEL), folded to 32 bits,
// with the i64 as two u32 words (i fits in i32 in the domain above).
fn coherent_id(i: i32, level: i32) -> u32 {
    let shift = u32(clamp(level - G_MIN_LEVEL, 0, 63));
    let lo = bitcast<u32>(i);
    let hi = select(0u, 0xffffffffu, i < 0);
    if shift == 0u {
        return lo ^ hi;
    }
    if shift < 32u {
        return (lo << shift) ^ ((hi << shift) | (lo >> (32u - shift)));
    }
    return lo << (shift - 32u);
}

// The sign bit of |g_bin|: a zero the compiler cannot prove, so that the error-free
// sums below are not folded (NIR rewrites (a + b) - a as b).
fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) | (bitcast<u32>(abs(draw.g_bin)) >> 31u));
}

// a + b as the unevaluated sum x + y (Knuth's two-sum).
fn two_sum(a: f32, b: f32) -> vec2<f32> {
    let s = opaque(a + b);
    let bb = opaque(s - a);
    return vec2<f32>(s, (a - (s - bb)) + (b - bb));
}

// a + b as x + y for |a| >= |b| (Dekker's fast two-sum).
fn fast_two_sum(a: f32, b: f32) -> vec2<f32> {
    let s = opaque(a + b);
    return vec2<f32>(s, b - (s - a));
}

fn ff_add(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let s = two_sum(a.x, b.x);
    return fast_two_sum(s.x, s.y + (a.y + b.y));
}

fn ff_mul_n(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let p = two_prod(a.x, b.x);
    return fast_two_sum(p.x, p.y + (a.x * b.y + a.y * b.x));
}

// exp(x) for x in [-87, 0], correctly rounded but for a near tie (float-float: x - k
// ln 2 exact from a three-part ln 2, the Taylor series of exp(r) to r^10), as Rust's
// f32::exp (glibc's expf, within 0.502 ulp) gives it; lavapipe's exp is a few ulp
// off, and p (so the interpolation weight of the quantised p) is continuous in it.
fn exp_cr(x: f32) -> f32 {
    let kf = round(x * 1.442695f);
    let rh = (x - kf * 6.931152344e-01f) - kf * 3.191828728e-05f;
    let r = fast_two_sum(rh, -(kf * 2.789766818e-08f));
    let rf = r.x;
    var t = 1.0 / 3628800.0;
    t = 1.0 / 362880.0 + rf * t;
    t = 1.0 / 40320.0 + rf * t;
    t = 1.0 / 5040.0 + rf * t;
    t = 1.0 / 720.0 + rf * t;
    t = 1.0 / 120.0 + rf * t;
    var v = ff_add(vec2<f32>(4.166666791e-02f, -1.241763470e-09f), vec2<f32>(rf * t, 0.0));
    v = ff_add(vec2<f32>(1.666666716e-01f, -4.967053879e-09f), ff_mul_n(r, v));
    v = ff_add(vec2<f32>(0.5, 0.0), ff_mul_n(r, v));
    v = ff_add(vec2<f32>(1.0, 0.0), ff_mul_n(r, v));
    v = ff_add(vec2<f32>(1.0, 0.0), ff_mul_n(r, v));
    return (v.x + v.y) * pow2(i32(kf));
}

// zirr_kaplanyan16::beckmann.
fn beckmann_g(h: vec3<f32>, ax: f32, ay: f32) -> f32 {
    if !(finite(h.x) && finite(h.y) && finite(h.z)) || h.z <= G_MIN_COS {
        return 0.0;
    }
    let z2 = min(h.z * h.z, 1.0);
    let x = h.x / ax;
    let y = h.y / ay;
    let e = (x * x + y * y) / z2;
    if e > 80.0 {
        return 0.0;
    }
    return exp_cr(-e) / (PI * ax * ay * z2 * z2);
}

// a b for float-float a and b (x + y, |y| a few ulp of x at most), unnormalised.
fn ff_mul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let p = two_prod(a.x, b.x);
    return vec2<f32>(p.x, p.y + (a.x * b.y + a.y * b.x));
}

// 0.9 and its powers 0.9^(2^i), i = 0..9, as float-float (nearest f32, then the
// nearest f32 of the rest).
const G_P_QUANTUM: vec2<f32> = vec2<f32>(8.999999762e-01f, 2.384185827e-08f);
const G_LN_P_QUANTUM: f32 = -0.105360516f;

// 0.9^j for j in 0..=1023 as float-float, from the powers of j's bits: within about
// 1e-13 relative of Rust's f64 exp(j ln 0.9) (itself about j 1e-17 from 0.9^j).
fn pow_p_quantum(j: i32) -> vec2<f32> {
    var q = array<vec2<f32>, 10>(
        vec2<f32>(8.999999762e-01f, 2.384185827e-08f),
        vec2<f32>(8.100000024e-01f, -2.384185738e-09f),
        vec2<f32>(6.560999751e-01f, 2.489090001e-08f),
        vec2<f32>(4.304672182e-01f, -8.160629505e-09f),
        vec2<f32>(1.853020191e-01f, -2.340785898e-10f),
        vec2<f32>(3.433683887e-02f, -6.683155140e-10f),
        vec2<f32>(1.179018407e-03f, 5.064510616e-11f),
        vec2<f32>(1.390084549e-06f, -2.503095862e-14f),
        vec2<f32>(1.932334934e-12f, 4.880531696e-20f),
        vec2<f32>(3.733918478e-24f, 9.283964017e-33f),
    );
    var r = vec2<f32>(1.0, 0.0);
    for (var i = 0u; i < 10u; i = i + 1u) {
        if ((u32(j) >> i) & 1u) != 0u {
            r = ff_mul(r, q[i]);
        }
    }
    return r;
}

// zirr_kaplanyan16::quantised_p: (hi, lo, t) with hi = 0.9^j >= p > lo = 0.9^(j+1)
// and t = (hi - p) / (hi - lo) the weight of lo. Rust takes j, hi, lo and t in f64 and
// rounds them to f32; t must come out bit for bit (a cell's count is interpolated
// with it), so hi and lo are float-float here, j is checked against them (the f32 log
// is a few ulp off near a power), hi - p and hi - lo are exact (Sterbenz) and the
// quotient is corrected by its remainder: Rust's f32 but for a near tie.
struct Quantised {
    hi: f32,
    lo: f32,
    t: f32,
}

fn quantised_p(p: f32) -> Quantised {
    var out: Quantised;
    out.hi = 0.0;
    out.lo = 0.0;
    out.t = 0.0;
    // p NaN or <= 0.
    if !(p > 0.0) {
        return out;
    }
    if p >= 1.0 {
        out.hi = 1.0;
        out.lo = 1.0;
        return out;
    }
    var j = clamp(i32(floor(log(p) / G_LN_P_QUANTUM)), 0, 1023);
    var hi = pow_p_quantum(j);
    if (hi.x - p) + hi.y < 0.0 && j > 0 {
        j = j - 1;
        hi = pow_p_quantum(j);
    }
    var lo = ff_mul(hi, G_P_QUANTUM);
    if (lo.x - p) + lo.y >= 0.0 && j < 1023 {
        hi = lo;
        lo = ff_mul(hi, G_P_QUANTUM);
    }
    let nh = hi.x - p;
    let dh = hi.x - lo.x;
    let dl = hi.y - lo.y;
    let q1 = nh / dh;
    let qd = two_prod(q1, dh);
    let r = (((nh - qd.x) - qd.y) + hi.y) - q1 * dl;
    out.t = clamp(q1 + r / dh, 0.0, 1.0);
    out.hi = min(hi.x + hi.y, 1.0);
    out.lo = lo.x + lo.y;
    return out;
}

// zirr_kaplanyan16::bin_blend: the weight of the upper of two neighbouring bins,
// crossfaded over BIN_BLEND = 1/2 of a bin.
fn bin_blend(f: f32) -> f32 {
    // opaque: NIR would distribute the product over the difference.
    return clamp(opaque(f - 0.5) * 2.0 + 0.5, 0.0, 1.0);
}

// zirr_kaplanyan16::LaneDraw::new: what every cell draw of a lane shares (search_bin,
// p, its quantisation, the clamp).
struct LaneDraw {
    h2: vec2<f32>,
    norm: f32,
    p: f32,
    q: Quantised,
    clamp: f32,
}

fn lane_draw(h: vec3<f32>, dg: f32) -> LaneDraw {
    // search_bin.
    let a = draw.g_bin;
    // opaque: keeps each division and product as written (NIR would fold the
    // constant 0.75 into the division or share a reciprocal of h.z + 1).
    let zp1 = h.z + 1.0;
    let s = vec2<f32>(opaque(h.x / zp1), opaque(h.y / zp1));
    // opaque: keeps 1 + (x x + y y) from being reassociated.
    let s2 = 1.0 + opaque(s.x * s.x + s.y * s.y);
    // opaque: NIR would reassociate (0.5625 s2) s2 as (s2 s2) 0.5625.
    let omega = 4.0 * a * a / (opaque(0.5625 * s2) * s2);
    var out: LaneDraw;
    out.h2 = vec2<f32>(opaque(0.75 * s.x) / a, opaque(0.75 * s.y) / a);
    out.p = min(dg * h.z * omega, 1.0);
    out.q = quantised_p(out.p);
    out.norm = h.z * omega;
    out.clamp = draw.g_dynamic_range * out.p;
    return out;
}

// zirr_kaplanyan16::LaneDraw::count: the draws at the two quantised p from the same
// uniform, interpolated.
fn quantised_count(n: f32, ld: LaneDraw, u: f32) -> f32 {
    let t = ld.q.t;
    if t <= 0.0 {
        return binomial(n, ld.q.hi, u);
    }
    if t >= 1.0 {
        return binomial(n, ld.q.lo, u);
    }
    // opaque: NIR would fuse (1 - t) a + t b into a lerp, a + t (b - a).
    return opaque((1.0 - t) * binomial(n, ld.q.hi, u)) + t * binomial(n, ld.q.lo, u);
}

struct CellDraw {
    d: f32,
    count: f32,
}

// zirr_kaplanyan16::LaneDraw::draw (LevelDraw's expected count and its stochastic
// rounding inlined): the four bins around h2 + the cell's offset, crossfaded near
// their edges.
fn cell_draw(level: i32, ix: i32, iy: i32, ld: LaneDraw) -> CellDraw {
    let size = pow2(level);
    let expected = min(draw.g_density * size * size, G_MAX_EXPECTED);
    let cx = coherent_id(ix, level);
    let cy = coherent_id(iy, level);
    let c = pcg4d(vec4<u32>(cx, cy, draw.g_seed, 0x68bc21ebu));
    let whole = floor(expected);
    let n = whole + select(0.0, 1.0, unit(c.z) < expected - whole);
    var out: CellDraw;
    out.count = 0.0;
    out.d = 0.0;
    // No microdetail, or none reflects: the bins and their hashes are not needed.
    if !(n >= 1.0 && ld.p > 0.0) {
        return out;
    }
    let g0 = ld.h2 + vec2<f32>(unit(c.x), unit(c.y));
    // opaque: keeps (h2 + offset) - 1/2 and g - floor(g) from being reassociated.
    let g1 = vec2<f32>(opaque(g0.x), opaque(g0.y)) - vec2<f32>(0.5);
    let g = vec2<f32>(opaque(g1.x), opaque(g1.y));
    let fx = floor(g.x);
    let fy = floor(g.y);
    // opaque: NIR would turn g - floor(g) into fract(g), which lavapipe rounds
    // differently for negative g.
    let tx = bin_blend(g.x - opaque(fx));
    let ty = bin_blend(g.y - opaque(fy));
    let bx = i32(fx);
    let by = i32(fy);
    var w = array<f32, 4>((1.0 - tx) * (1.0 - ty), tx * (1.0 - ty), (1.0 - tx) * ty, tx * ty);
    for (var k = 0u; k < 4u; k = k + 1u) {
        if w[k] <= 0.0 {
            continue;
        }
        let x = bx + i32(k & 1u);
        let y = by + i32(k >> 1u);
        let bin = (bitcast<u32>(x) & 0xffffu) | (bitcast<u32>(y) << 16u);
        let r = pcg4d(vec4<u32>(cx, cy, draw.g_seed, bin));
        let kb = quantised_count(n, ld, open_unit(r.x));
        var db = 0.0;
        if expected > 0.0 && kb > 0.0 && ld.norm > 0.0 {
            // LaneDraw::mean_size.
            var m = 1.0;
            if draw.g_size_variation > 1.0 {
                let sv2 = ln_near_one(1.0 + draw.g_expm1_sigma2 / kb);
                m = exp(sqrt(sv2) * normal_quantile(open_unit(r.y)) - 0.5 * sv2);
            }
            db = min(m * kb / expected, ld.clamp) / ld.norm;
        }
        out.count = out.count + w[k] * kb;
        out.d = out.d + w[k] * db;
    }
    return out;
}

struct GlintOut {
    d: f32,
    // Sum of the cells' reflecting counts, cells visited, level (the debug mode).
    counts: f32,
    cells: u32,
    level: f32,
}

// zirr_kaplanyan16::evaluate_lane with footprint::for_each_cell: per level, columns
// along the long axis (Axis) and, per column, the rows the sheared band crosses there.
// Rust's f64 there is not exact for the band's centre and the overlaps; here both are
// in cell units relative to nearest integers, so the f32 values stay below 4 in
// magnitude (errors of a few 1e-7 of a cell) and the integers are exact.
fn zk16(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>, h0: vec3<f32>) -> GlintOut {
    let fp = footprint(uv, duv_dx, duv_dy);
    var out: GlintOut;
    out.d = 0.0;
    out.counts = 0.0;
    out.cells = 0u;
    out.level = fp.level;
    if !(finite(h0.x) && finite(h0.y) && finite(h0.z)) || h0.z <= G_MIN_COS {
        return out;
    }
    // glam's normalize: v * (1 / |v|).
    let h = h0 * (1.0 / sqrt(dot(h0, h0)));
    let dg = beckmann_g(h, draw.g_alpha_gx, draw.g_alpha_gy);
    let ld = lane_draw(h, dg);
    var sum = 0.0;
    var wsum = 0.0;
    var visited = 0u;
    if fp.valid {
        let la = fp.long_axis;
        let sa = 1u - la;
        let l0f = floor(fp.level);
        let f = fp.level - l0f;
        let l0 = i32(l0f);
        var full = false;
        for (var li = 0; li < 2 && !full; li = li + 1) {
            let level = l0 + li;
            let lw = select(1.0 - f, f, li == 1);
            if lw <= 0.0 {
                continue;
            }
            let inv = pow2(-level);
            let al = axis(fp.center[la], fp.length, level, 34);
            // The band's centre across, cs = fs + rs, and its thickness, in cell units.
            let cs = fp.center[sa] * inv;
            let fsf = round(cs);
            let rs = cs - fsf;
            let ht = (0.5 * fp.across) * inv;
            let thick = fp.across * inv;
            for (var i = 0u; i < al.count && !full; i = i + 1u) {
                let il = al.first + i32(i);
                // The column's overlap [a, b] with the band, relative to il.
                let k = al.fc - il;
                let a = max(f32(k - al.fb) + (al.rc - al.rb), 0.0);
                let b = min(f32(k + al.fb) + (al.rc + al.rb), 1.0);
                let wl = max(b - a, 0.0) / (2.0 * (f32(al.fb) + al.rb));
                if wl <= 0.0 {
                    continue;
                }
                // The band's centre across at the middle of the overlap, cs + skew (mid -
                // cl) with mid - cl = (0.5 (a + b) - rc) - k: skew (-k) split into its
                // nearest integer and the rest (two_prod), relative to fs + that integer.
                let m = 0.5 * (a + b) - al.rc;
                let pk = two_prod(fp.skew, f32(-k));
                let pki = round(pk.x);
                let y = ((rs + (pk.x - pki)) + fp.skew * m) + pk.y;
                let lo_s = y - ht;
                let hi_s = y + ht;
                let f0 = floor(lo_s);
                let first_s = i32(fsf) + i32(pki) + i32(f0);
                let ns = u32(clamp(i32(floor(hi_s)) - i32(f0) + 1, 0, 4));
                for (var j = 0u; j < ns; j = j + 1u) {
                    if visited >= G_MAX_CELLS {
                        full = true;
                        break;
                    }
                    let r0 = f0 + f32(j);
                    let ws = max(min(hi_s, r0 + 1.0) - max(lo_s, r0), 0.0) / thick;
                    let weight = lw * wl * ws;
                    if weight <= 0.0 {
                        continue;
                    }
                    let is_ = first_s + i32(j);
                    visited = visited + 1u;
                    var cd: CellDraw;
                    cd.d = 0.0;
                    cd.count = 0.0;
                    // LaneDraw::can_reflect: with p = 0 every D_c is 0.
                    if ld.p > 0.0 {
                        if la == 0u {
                            cd = cell_draw(level, il, is_, ld);
                        } else {
                            cd = cell_draw(level, is_, il, ld);
                        }
                    }
                    sum = sum + weight * cd.d;
                    wsum = wsum + weight;
                    out.counts = out.counts + cd.count;
                }
            }
        }
    }
    var d: f32;
    if wsum > 0.0 {
        d = sum / wsum;
    } else {
        d = dg;
    }
    out.d = select(0.0, d, finite(d));
    out.cells = visited;
    return out;
}

// GpuContext::eval_glints: zk16 on given inputs (3 vec4 a sample: uv, duv_dx; duv_dy,
// h.xy; h.z), to compare the port on quadraster's own inputs.
@group(0) @binding(2) var<storage, read> glint_in: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> glint_out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_glint(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&glint_out) {
        return;
    }
    let a = glint_in[3u * i];
    let b = glint_in[3u * i + 1u];
    let c = glint_in[3u * i + 2u];
    let o = zk16(a.xy, a.zw, b.xy, vec3<f32>(b.zw, c.x));
    glint_out[i] = vec4<f32>(o.d, o.counts, f32(o.cells), o.level);
}

// The glint footprint: the scaled uv and its fine derivatives (taken by the caller in
// uniform control flow).
struct GlintUv {
    uv: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
}

// StandardShader::radiance_general with the frame t, b.
fn shade_general(world_pos: vec3<f32>, n: vec3<f32>, t: vec3<f32>, b: vec3<f32>, g: GlintUv) -> vec3<f32> {
    let v = normalize_or(frame.eye - world_pos, n);
    let base = draw.base_color;
    let metallic = draw.metallic;
    let f0 = vec3<f32>(draw.specular) * (1.0 - metallic) + base * metallic;
    let at2 = draw.alpha2_t;
    let ab2 = draw.alpha2_b;
    let diffuse = base * ((1.0 - metallic) * (1.0 / PI));
    let ndv = max(dot(n, v), 1e-4f);
    let v_local = vec3<f32>(dot(v, t), dot(v, b), ndv);
    var c = base * frame.ambient;
    for (var i = 0u; i < light_count(); i = i + 1u) {
        let inc = incident(frame.lights[i], world_pos);
        let l = inc.l;
        let h = normalize_or(l + v, n);
        let ndl = max(dot(n, l), 0.0);
        let ndh = max(dot(n, h), 0.0);
        let vdh = max(dot(v, h), 0.0);
        let a = specular_aa_filter(at2, ab2, h, n, t, b);
        let h_local = vec3<f32>(dot(h, t), dot(h, b), ndh);
        let l_local = vec3<f32>(dot(l, t), dot(l, b), ndl);
        var d: f32;
        if GLINTS && glint_method() == 1u {
            // GlintInput.h: (h.t, h.b, h.n), n.h not clamped.
            d = zk16(g.uv, g.dx, g.dy, vec3<f32>(h_local.x, h_local.y, dot(h, n))).d;
        } else if ndf_id() == 1u {
            d = d_beckmann_matrix(h_local, a);
        } else {
            d = d_ggx_matrix(h_local, a);
        }
        var spec: f32;
        if ndf_id() == 1u {
            spec = d * v_smith_beckmann_matrix(l_local, v_local, a);
        } else {
            spec = d * v_smith_ggx_matrix(l_local, v_local, a);
        }
        let f = vec3<f32>(f_schlick(f0.x, vdh), f_schlick(f0.y, vdh), f_schlick(f0.z, vdh));
        c = c + (diffuse + f * spec) * inc.e * ndl;
    }
    return c;
}

// The sum of `x` over the pixel's 2x2 quad from fine derivatives (the quad is the
// even-aligned one, lane (qx, qy) = pixel parity): own row 2x +- dx, the other row
// that plus +-(2 dy +- dxy). A few ulp from quadraster's ((x0 + x1) + x2) + x3.
fn quad_sum(x: f32, dx: f32, dy: f32, dxy: f32, frag: vec4<f32>) -> f32 {
    let sx = select(1.0, -1.0, (u32(frag.x) & 1u) == 1u);
    let sy = select(1.0, -1.0, (u32(frag.y) & 1u) == 1u);
    let row = 2.0 * x + sx * dx;
    return 2.0 * row + sy * (2.0 * dy + sx * dxy);
}

// specular_aa::frame_from_tangent: the mesh tangent made orthogonal to n, the
// bitangent n x t with the tangent's sign; the fallback where the tangent is degenerate.
fn frame_from_tangent(n: vec3<f32>, tangent: vec3<f32>, sign: f32, fb: array<vec3<f32>, 2>) -> array<vec3<f32>, 2> {
    let t0 = tangent - n * dot(n, tangent);
    let len2 = dot(t0, t0);
    let ok = len2 > 1e-12f && len2 <= F32_MAX;
    let t = select(fb[0], normalize_or(t0, fb[0]), ok);
    let s = select(1.0, -1.0, sign < 0.0);
    let b = select(fb[1], cross(n, t) * s, ok);
    return array<vec3<f32>, 2>(t, b);
}

// StandardShader::tangent_frame: the mesh's tangents where the draw has them, else
// quad_tangent_frame of the normal (the branch from the quad's sum of n.z).
fn tangent_frame(n: vec3<f32>, quad_nz: f32, tangent: vec4<f32>) -> array<vec3<f32>, 2> {
    let fb = quad_tangent_frame(n, quad_nz);
    if has_tangent() {
        return frame_from_tangent(n, tangent.xyz, tangent.w, fb);
    }
    return fb;
}

// The shaded colour: the original path or the general one, and the quad's sum of
// n.z that chose the general path's tangent-frame branch.
fn radiance(world_pos: vec3<f32>, n: vec3<f32>, v: vec3<f32>, quad_nz: f32, tangent: vec4<f32>, g: GlintUv) -> vec3<f32> {
    if !is_general() {
        return shade(world_pos, n, v);
    }
    let tb = tangent_frame(n, quad_nz, tangent);
    return shade_general(world_pos, n, tb[0], tb[1], g);
}

// StandardShader::glint_probe: the glint method at the first light (its l, else v).
fn glint_probe(world_pos: vec3<f32>, n: vec3<f32>, quad_nz: f32, tangent: vec4<f32>, g: GlintUv) -> vec4<f32> {
    if glint_method() == 0u {
        return vec4<f32>(0.0);
    }
    let tb = tangent_frame(n, quad_nz, tangent);
    let v = normalize_or(frame.eye - world_pos, n);
    var l = v;
    if light_count() > 0u {
        l = incident(frame.lights[0], world_pos).l;
    }
    let h = normalize_or(l + v, n);
    let o = zk16(g.uv, g.dx, g.dy, vec3<f32>(dot(h, tb[0]), dot(h, tb[1]), dot(h, n)));
    return vec4<f32>(o.d, o.counts, f32(o.cells), o.level);
}

// True in the pipelines that draw only the shaded mode (MODE_SHADED, 8).
override SHADED_ONLY: bool = false;
// False in the shaded pipelines of frames without glints: a renderer compiles the
// glint code only into the shaders of materials that use it.
override GLINTS: bool = true;

@fragment
fn fs_main(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let n = safe_normalize_n(in.normal);
    let v = normalize(frame.eye - in.world_pos);
    // The general path's n is quadraster's normalize_or (the original keeps its own).
    let ng = normalize_or(in.normal, vec3<f32>(0.0, 0.0, 1.0));
    let nz_dx = dpdxFine(ng.z);
    let nz_dy = dpdyFine(ng.z);
    let nz_dxy = dpdxFine(nz_dy);
    let quad_nz = quad_sum(ng.z, nz_dx, nz_dy, nz_dxy, in.clip);
    let n_shade = select(n, ng, is_general());
    var l = n;
    if light_count() > 0u {
        l = light_dir(frame.lights[0], in.world_pos);
    }
    let hpp = slope_half(half_vector(l, v, n), n);

    // Derivatives stay at top level so they run in uniform control flow
    // for every lane, helpers included.
    let uv = in.uv;
    let uv_dx = dpdxFine(uv);
    let uv_dy = dpdyFine(uv);
    let uv_dxc = dpdxCoarse(uv);
    let uv_dyc = dpdyCoarse(uv);
    let nrm = in.normal;
    let n_dx = dpdxFine(nrm);
    let n_dy = dpdyFine(nrm);
    let hpp_dx = dpdxFine(hpp);
    let hpp_dy = dpdyFine(hpp);
    let hpp_dxc = dpdxCoarse(hpp);
    let hpp_dyc = dpdyCoarse(hpp);
    // The glint footprint (StandardShader::radiance_general's glint_uv).
    let guv = in.uv * draw.uv_scale;
    let g = GlintUv(guv, dpdxFine(guv), dpdyFine(guv));

    // The pipeline specialised to the shaded mode (what `bench` times, and what the
    // cross-check compares in mode 8): with the override a constant, the other modes'
    // derivatives are dead code, so lavapipe compiles only what mode 8 runs, as a
    // renderer's own shader would be.
    if SHADED_ONLY {
        let branch = select(1.0, quad_nz, is_general());
        return vec4<f32>(radiance(in.world_pos, n_shade, v, quad_nz, in.tangent, g), branch);
    }

    // Mode 9 only: the reference gradients the cross-check's tolerances scale with.
    // frame.mode is uniform, so the derivatives stay in uniform control flow, and the
    // shaded mode pays nothing for them.
    if frame.mode == 9u {
        let col = radiance(in.world_pos, n_shade, v, quad_nz, in.tangent, g);
        return vec4<f32>(fwidthFine(col), fwidthFine(in.clip.z));
    }

    switch frame.mode {
        case 0u: {
            return vec4<f32>(1.0, in.clip.z, select(0.0, 1.0, front), 0.0);
        }
        case 1u: {
            return vec4<f32>(uv, uv_dx);
        }
        case 2u: {
            return vec4<f32>(uv_dy, uv_dxc.x, uv_dyc.y);
        }
        case 3u: {
            return vec4<f32>(nrm, 0.0);
        }
        case 4u: {
            return vec4<f32>(n_dx, 0.0);
        }
        case 5u: {
            return vec4<f32>(n_dy, 0.0);
        }
        case 6u: {
            return vec4<f32>(hpp, hpp_dx);
        }
        case 7u: {
            return vec4<f32>(hpp_dy, hpp_dxc.x, hpp_dyc.y);
        }
        case 8u: {
            // Alpha: 1 on the original path; on the general path the quad's sum of
            // n.z (the tangent frame's branch), compared for sign only.
            let branch = select(1.0, quad_nz, is_general());
            return vec4<f32>(radiance(in.world_pos, n_shade, v, quad_nz, in.tangent, g), branch);
        }
        case 10u: {
            return glint_probe(in.world_pos, ng, quad_nz, in.tangent, g);
        }
        default: {
            return vec4<f32>(0.0);
        }
    }
}

// The speed peer's fragment shader: fs_main's shaded mode, every choice a pipeline
// constant (see PEER above); tone-mapped for an 8-bit sRGB target.
@fragment
fn fs_peer(in: VsOut) -> @location(0) vec4<f32> {
    let n = safe_normalize_n(in.normal);
    let v = normalize(frame.eye - in.world_pos);
    let ng = normalize_or(in.normal, vec3<f32>(0.0, 0.0, 1.0));
    let nz_dx = dpdxFine(ng.z);
    let nz_dy = dpdyFine(ng.z);
    let nz_dxy = dpdxFine(nz_dy);
    let quad_nz = quad_sum(ng.z, nz_dx, nz_dy, nz_dxy, in.clip);
    let n_shade = select(n, ng, is_general());
    let guv = in.uv * draw.uv_scale;
    let g = GlintUv(guv, dpdxFine(guv), dpdyFine(guv));
    let c = radiance(in.world_pos, n_shade, v, quad_nz, in.tangent, g);
    if PEER_TONEMAP {
        return vec4<f32>(clamp(c * PEER_EXPOSURE, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    }
    return vec4<f32>(c, select(1.0, quad_nz, is_general()));
}
