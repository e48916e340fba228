// ---------------------------------------------------------------------------
// quadraster's deferred path (src/deferred.rs), appended to shader.wgsl (it reads
// that file's Frame and Draw uniforms, vs_main and the general path's functions).
//
// Geometry pass (fs_gbuffer): what quadraster's GeometryShader writes per live lane,
// in seven Rgba32Float targets:
//   g0 = (position, material + 1)  (0 where nothing was drawn: the cleared target)
//   g1 = (normal, 0)   g2 = (tangent, footprint[8])   g3 = (bitangent, footprint[9])
//   g4 = (base colour, 0)   g5 = footprint[0..4]   g6 = footprint[4..8]
// The footprint is the source's (DEFERRED_SOURCE): 0 lighting (none), 1 gbuffer
// (NormalSlopes: ddx n.t, ddx n.b, ddx t.b, ddy n.t, ddy n.b, ddy t.b, ddx p.t, ddx p.b,
// ddy p.t, ddy p.b), 2 roughness (the filtered squared alphas xx, xy, yy).
//
// Lighting pass (fs_lighting): a full-screen triangle per material, each fragment
// reading its texel (lanes past the screen's edge the nearest one), shading all four
// lanes of its quad with the pass's material (draw.material_id) and keeping the lanes
// whose texel has it (the others are discarded after every derivative is taken).

// 0 lighting, 1 gbuffer, 2 roughness (DeferredFootprint).
override DEFERRED_SOURCE: u32 = 0u;

struct GOut {
    @location(0) g0: vec4<f32>,
    @location(1) g1: vec4<f32>,
    @location(2) g2: vec4<f32>,
    @location(3) g3: vec4<f32>,
    @location(4) g4: vec4<f32>,
    @location(5) g5: vec4<f32>,
    @location(6) g6: vec4<f32>,
}

// NormalSlopes (specular_aa.rs).
struct Slopes {
    dx: vec3<f32>,
    dy: vec3<f32>,
    position_dx: vec2<f32>,
    position_dy: vec2<f32>,
}

// FilterFootprint: ddx and ddy of the filter's quantity (unused components 0).
struct FilterFp {
    dx: vec3<f32>,
    dy: vec3<f32>,
}

// FilterFootprint::from_normal_slopes: the half vector's footprint from the frame's
// turn (d(h.t) = h.b dt.b - h.n dn.t, d(h.b) = -h.t dt.b - h.n dn.b,
// d(h.n) = h.t dn.t + h.b dn.b) plus its own motion `m`, per method.
fn half_turn(h: vec3<f32>, d: vec3<f32>, m: vec3<f32>) -> vec3<f32> {
    let dhn = h.x * d.x + h.y * d.y + m.z;
    return vec3<f32>(h.y * d.z - h.z * d.x + m.x, -(h.x * d.z) - h.z * d.y + m.y, dhn);
}

fn slope_turn(h: vec3<f32>, inv: f32, d: vec3<f32>, m: vec3<f32>) -> vec3<f32> {
    let q = half_turn(h, d, m);
    // d(h.t / h.n) = (d h.t - (h.t / h.n) d h.n) / h.n
    return vec3<f32>((q.x - h.x * inv * q.z) * inv, (q.y - h.y * inv * q.z) * inv, 0.0);
}

fn from_normal_slopes(h: vec3<f32>, dn: Slopes, mdx: vec3<f32>, mdy: vec3<f32>) -> FilterFp {
    switch method_id() {
        case 1u: {
            let inv = select(0.0, 1.0 / h.z, h.z > 1e-4f);
            return FilterFp(slope_turn(h, inv, dn.dx, mdx), slope_turn(h, inv, dn.dy, mdy));
        }
        case 2u, 3u, 4u: {
            let x = half_turn(h, dn.dx, mdx);
            let y = half_turn(h, dn.dy, mdy);
            return FilterFp(vec3<f32>(x.x, x.y, 0.0), vec3<f32>(y.x, y.y, 0.0));
        }
        case 5u: {
            return FilterFp(vec3<f32>(dn.dx.x, dn.dx.y, 0.0), vec3<f32>(dn.dy.x, dn.dy.y, 0.0));
        }
        default: {
            return FilterFp(vec3<f32>(0.0), vec3<f32>(0.0));
        }
    }
}

// SpecularAa::filter_footprint (scale 1): specular_aa_filter on given derivatives.
fn filter_footprint(alpha2_t: f32, alpha2_b: f32, fp: FilterFp) -> AlphaMatrix {
    let dx = fp.dx;
    let dy = fp.dy;
    switch method_id() {
        case 1u: {
            let rect_x = min((abs(dx.x) + abs(dy.x)) * 0.5, draw.param0);
            let rect_y = min((abs(dx.y) + abs(dy.y)) * 0.5, draw.param0);
            return diag(alpha2_t + rect_x * rect_x * 2.0, alpha2_b + rect_y * rect_y * 2.0);
        }
        case 2u, 4u: {
            let sigma2 = select(TOKUYOSHI19_SIGMA2, TOKUYOSHI21_SIGMA2, method_id() == 4u);
            let kx = axis_kernel(abs(dx.x) + abs(dy.x), sigma2);
            let ky = axis_kernel(abs(dx.y) + abs(dy.y), sigma2);
            return diag(clamp(alpha2_t + kx, 0.0, 1.0), clamp(alpha2_b + ky, 0.0, 1.0));
        }
        case 3u: {
            return tokuyoshi21_full(alpha2_t, alpha2_b, dx.xy, dy.xy);
        }
        case 5u: {
            let k0 = (dot(dx, dx) + dot(dy, dy)) * draw.param0;
            let k = min(k0 * draw.param1, KAPPA);
            return diag(clamp(alpha2_t + k, 0.0, 1.0), clamp(alpha2_b + k, 0.0, 1.0));
        }
        default: {
            return diag(alpha2_t, alpha2_b);
        }
    }
}

@fragment
fn fs_gbuffer(in: VsOut) -> GOut {
    let p = in.world_pos;
    // Surface::from_quad's normal.
    let n = normalize_or(in.normal, vec3<f32>(0.0, 0.0, 1.0));
    let nz_dx = dpdxFine(n.z);
    let nz_dy = dpdyFine(n.z);
    let nz_dxy = dpdxFine(nz_dy);
    let quad_nz = quad_sum(n.z, nz_dx, nz_dy, nz_dxy, in.clip);
    // The original path's frame is quad_tangent_frame; the general path's
    // StandardShader::tangent_frame (mesh tangents where the draw has them).
    var tb = quad_tangent_frame(n, quad_nz);
    if is_general() {
        tb = tangent_frame(n, quad_nz, in.tangent);
    }
    let t = tb[0];
    let b = tb[1];
    // NormalSlopes::of_quad, in uniform control flow.
    let ndx = dpdxFine(n);
    let ndy = dpdyFine(n);
    let tdx = dpdxFine(t);
    let tdy = dpdyFine(t);
    let pdx = dpdxFine(p);
    let pdy = dpdyFine(p);
    let dn = Slopes(
        vec3<f32>(dot(ndx, t), dot(ndx, b), dot(tdx, b)),
        vec3<f32>(dot(ndy, t), dot(ndy, b), dot(tdy, b)),
        vec2<f32>(dot(pdx, t), dot(pdx, b)),
        vec2<f32>(dot(pdy, t), dot(pdy, b)),
    );
    var foot = array<f32, 10>(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    if DEFERRED_SOURCE == 1u {
        foot = array<f32, 10>(
            dn.dx.x, dn.dx.y, dn.dx.z, dn.dy.x, dn.dy.y, dn.dy.z,
            dn.position_dx.x, dn.position_dx.y, dn.position_dy.x, dn.position_dy.y,
        );
    } else if DEFERRED_SOURCE == 2u {
        // deferred::stored_roughness: normal variance reads the normal's own
        // derivatives (forward's footprint); the half-vector filters the footprint
        // rebuilt at h = n with no motion of the half vector.
        var fp = from_normal_slopes(vec3<f32>(0.0, 0.0, 1.0), dn, vec3<f32>(0.0), vec3<f32>(0.0));
        if method_id() == 5u {
            fp = FilterFp(ndx, ndy);
        }
        let a = filter_footprint(draw.alpha2_t, draw.alpha2_b, fp);
        foot[0] = a.xx;
        foot[1] = a.xy;
        foot[2] = a.yy;
    }
    var out: GOut;
    out.g0 = vec4<f32>(p, f32(draw.material_id + 1u));
    out.g1 = vec4<f32>(n, 0.0);
    out.g2 = vec4<f32>(t, foot[8]);
    out.g3 = vec4<f32>(b, foot[9]);
    out.g4 = vec4<f32>(draw.base_color, 0.0);
    out.g5 = vec4<f32>(foot[0], foot[1], foot[2], foot[3]);
    out.g6 = vec4<f32>(foot[4], foot[5], foot[6], foot[7]);
    return out;
}

@group(1) @binding(0) var gb0: texture_2d<f32>;
@group(1) @binding(1) var gb1: texture_2d<f32>;
@group(1) @binding(2) var gb2: texture_2d<f32>;
@group(1) @binding(3) var gb3: texture_2d<f32>;
@group(1) @binding(4) var gb4: texture_2d<f32>;
@group(1) @binding(5) var gb5: texture_2d<f32>;
@group(1) @binding(6) var gb6: texture_2d<f32>;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle over the viewport: (-1, -1), (3, -1), (-1, 3).
    let x = f32(i32(i & 1u) * 4 - 1);
    let y = f32(i32(i >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

// StandardShader::radiance_original_with on a G-buffer texel (isotropic GGX).
fn shade_original_base(p: vec3<f32>, n: vec3<f32>, base: vec3<f32>) -> vec3<f32> {
    let v = normalize_or(frame.eye - p, n);
    let metallic = draw.metallic;
    let f0 = vec3<f32>(draw.specular) * (1.0 - metallic) + base * metallic;
    let alpha = draw.roughness;
    let diffuse = base * ((1.0 - metallic) * (1.0 / PI));
    var c = base * frame.ambient;
    for (var i = 0u; i < light_count(); i = i + 1u) {
        let inc = incident(frame.lights[i], p);
        let l = inc.l;
        let h = normalize_or(l + v, n);
        let ndl = max(dot(n, l), 0.0);
        let ndv = max(dot(n, v), 1e-4f);
        let ndh = max(dot(n, h), 0.0);
        let vdh = max(dot(v, h), 0.0);
        // brdf::d_ggx, brdf::v_smith_ggx_correlated.
        let a2 = alpha * alpha;
        let tt = ndh * ndh * (a2 - 1.0) + 1.0;
        let d = a2 / (tt * tt * PI);
        let one_minus = 1.0 - a2;
        let gv = ndl * sqrt(ndv * ndv * one_minus + a2);
        let gl = ndv * sqrt(ndl * ndl * one_minus + a2);
        let den = gv + gl;
        let vis = select(0.0, 0.5 / den, den > 0.0);
        let spec = d * vis;
        let f = vec3<f32>(f_schlick(f0.x, vdh), f_schlick(f0.y, vdh), f_schlick(f0.z, vdh));
        c = c + (diffuse + f * spec) * inc.e * ndl;
    }
    return c;
}

// StandardShader::half_vector_moved: ddx, ddy of the half vector in the frame as the
// point moves by the stored position derivatives, to first order.
fn moved_by(d: vec2<f32>, l: vec3<f32>, v: vec3<f32>, h: vec3<f32>, t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, inv_l: f32, inv_v: f32, inv_w: f32) -> vec3<f32> {
    let dp = t * d.x + b * d.y;
    let dl = (dp - l * dot(l, dp)) * -inv_l;
    let dv = (dp - v * dot(v, dp)) * -inv_v;
    let s = dl + dv;
    let dh = (s - h * dot(h, s)) * inv_w;
    return vec3<f32>(dot(dh, t), dot(dh, b), dot(dh, n));
}

fn inv_positive(x: f32) -> f32 {
    return select(0.0, 1.0 / x, x > 0.0);
}

// StandardShader::radiance_general_fixed as the lighting pass runs it (no glints, no
// normal map: radiance_deferred with sigma None), the lobe filtered as the source says.
fn shade_deferred(p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, b: vec3<f32>, base: vec3<f32>, foot: array<f32, 10>) -> vec3<f32> {
    let v = normalize_or(frame.eye - p, n);
    let metallic = draw.metallic;
    let f0 = vec3<f32>(draw.specular) * (1.0 - metallic) + base * metallic;
    let at2 = draw.alpha2_t;
    let ab2 = draw.alpha2_b;
    let diffuse = base * ((1.0 - metallic) * (1.0 / PI));
    let ndv = max(dot(n, v), 1e-4f);
    let v_local = vec3<f32>(dot(v, t), dot(v, b), ndv);
    let dn = Slopes(
        vec3<f32>(foot[0], foot[1], foot[2]),
        vec3<f32>(foot[3], foot[4], foot[5]),
        vec2<f32>(foot[6], foot[7]),
        vec2<f32>(foot[8], foot[9]),
    );
    var c = base * frame.ambient;
    for (var i = 0u; i < light_count(); i = i + 1u) {
        let light = frame.lights[i];
        let inc = incident(light, p);
        let l = inc.l;
        let h = normalize_or(l + v, n);
        let ndl = max(dot(n, l), 0.0);
        let ndh = max(dot(n, h), 0.0);
        let vdh = max(dot(v, h), 0.0);
        var a: AlphaMatrix;
        if DEFERRED_SOURCE == 0u {
            // The half vector's fine derivatives across the G-buffer quad.
            a = specular_aa_filter(at2, ab2, h, n, t, b);
        } else if DEFERRED_SOURCE == 1u {
            let hl = vec3<f32>(dot(h, t), dot(h, b), dot(h, n));
            var inv_l = 0.0;
            if light.kind == 0u {
                inv_l = inv_positive(length(light.vector - p));
            }
            let inv_v = inv_positive(length(frame.eye - p));
            let inv_w = inv_positive(length(l + v));
            let mdx = moved_by(dn.position_dx, l, v, h, t, b, n, inv_l, inv_v, inv_w);
            let mdy = moved_by(dn.position_dy, l, v, h, t, b, n, inv_l, inv_v, inv_w);
            a = filter_footprint(at2, ab2, from_normal_slopes(hl, dn, mdx, mdy));
        } else {
            a = AlphaMatrix(foot[0], foot[1], foot[2]);
        }
        let h_local = vec3<f32>(dot(h, t), dot(h, b), ndh);
        let l_local = vec3<f32>(dot(l, t), dot(l, b), ndl);
        var spec: f32;
        if ndf_id() == 1u {
            spec = d_beckmann_matrix(h_local, a) * v_smith_beckmann_matrix(l_local, v_local, a);
        } else {
            spec = d_ggx_matrix(h_local, a) * v_smith_ggx_matrix(l_local, v_local, a);
        }
        let f = vec3<f32>(f_schlick(f0.x, vdh), f_schlick(f0.y, vdh), f_schlick(f0.z, vdh));
        c = c + (diffuse + f * spec) * inc.e * ndl;
    }
    return c;
}

@fragment
fn fs_lighting(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    // GBuffer::quad: a lane past the screen's edge reads the nearest texel.
    let dims = textureDimensions(gb0);
    let px = min(vec2<u32>(frag.xy), dims - vec2<u32>(1u));
    let t0 = textureLoad(gb0, px, 0);
    let t1 = textureLoad(gb1, px, 0);
    let t2 = textureLoad(gb2, px, 0);
    let t3 = textureLoad(gb3, px, 0);
    let t4 = textureLoad(gb4, px, 0);
    let t5 = textureLoad(gb5, px, 0);
    let t6 = textureLoad(gb6, px, 0);
    let foot = array<f32, 10>(t5.x, t5.y, t5.z, t5.w, t6.x, t6.y, t6.z, t6.w, t2.w, t3.w);
    var c: vec3<f32>;
    if is_general() {
        c = shade_deferred(t0.xyz, t1.xyz, t2.xyz, t3.xyz, t4.xyz, foot);
    } else {
        c = shade_original_base(t0.xyz, t1.xyz, t4.xyz);
    }
    if t0.w != f32(draw.material_id + 1u) {
        discard;
    }
    return vec4<f32>(c, 1.0);
}
