// The leanest shader of the one-light Kaplanyan 2016 scenes (scenes/perf/k16_plane.toml,
// scenes/perf/dress_k16.toml), written by hand for the bench's leanness check (peer.rs):
// Lambert plus GGX whose squared alphas Kaplanyan et al. 2016 widen by the footprint of
// the slope-space half vector (Sec. 4: the fine derivatives' axis-aligned bounding
// rectangle, covariance 2 rect^2, clamped), the height-correlated Smith term and
// Schlick's Fresnel, one directional light. Every material, light and camera value is a
// pipeline constant (peer.rs sets them from the scene), so LLVM folds them; no
// branches, no guards against degenerate input, the tangent frame of n without the quad
// vote. If the specialised peer (fs_peer in shader.wgsl) runs within 1.2x of this, it
// carries no cost of its generality.

// The prefix of shader.wgsl's Draw that the vertex stage reads.
struct Draw {
    mvp: mat4x4<f32>,
    model: mat4x4<f32>,
    normal_matrix: mat4x4<f32>,
}

@group(0) @binding(1) var<uniform> draw: Draw;

override TONEMAP: bool = false;
override EXPOSURE: f32 = 1.0;
override EYE_X: f32;
override EYE_Y: f32;
override EYE_Z: f32;
// Unit vector towards the light, and its radiance (colour times intensity).
override L_X: f32;
override L_Y: f32;
override L_Z: f32;
override E_R: f32;
override E_G: f32;
override E_B: f32;
override BASE_R: f32;
override BASE_G: f32;
override BASE_B: f32;
override AMBIENT_R: f32;
override AMBIENT_G: f32;
override AMBIENT_B: f32;
override METALLIC: f32;
override SPECULAR: f32;
override ALPHA2_T: f32;
override ALPHA2_B: f32;
override K16_CLAMP: f32;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> VsOut {
    var out: VsOut;
    let p = vec4<f32>(position, 1.0);
    out.clip = draw.mvp * p;
    out.world_pos = (draw.model * p).xyz;
    out.normal = (draw.normal_matrix * vec4<f32>(normal, 0.0)).xyz;
    return out;
}

const PI: f32 = 3.14159265358979323846;

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let v = normalize(vec3<f32>(EYE_X, EYE_Y, EYE_Z) - in.world_pos);
    // Duff et al. 2017 frame of n.
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let bb = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * bb, -s * n.x);
    let b = vec3<f32>(bb, s + n.y * n.y * a, -n.y);
    let base = vec3<f32>(BASE_R, BASE_G, BASE_B);
    let f0 = vec3<f32>(SPECULAR * (1.0 - METALLIC)) + base * METALLIC;
    let diffuse = base * ((1.0 - METALLIC) / PI);
    let l = vec3<f32>(L_X, L_Y, L_Z);
    let h = normalize(l + v);
    let ndv = max(dot(n, v), 1e-4);
    let ndl = max(dot(n, l), 0.0);
    let ndh = dot(n, h);
    let hx = dot(h, t);
    let hy = dot(h, b);
    // Kaplanyan et al. 2016: the slope-space half vector's fine derivatives, their
    // bounding rectangle, covariance 2 rect^2 on the squared alphas.
    let hpp = vec2<f32>(hx, hy) / ndh;
    let rect = min((abs(dpdxFine(hpp)) + abs(dpdyFine(hpp))) * 0.5, vec2<f32>(K16_CLAMP));
    let ax = ALPHA2_T + 2.0 * rect.x * rect.x;
    let ay = ALPHA2_B + 2.0 * rect.y * rect.y;
    // Anisotropic GGX with diagonal squared alphas (Heitz 2014).
    let q = hx * hx / ax + hy * hy / ay;
    let tt = ndh * ndh + q;
    let d_ggx = 1.0 / (PI * sqrt(ax * ay) * tt * tt);
    let lx = dot(l, t);
    let ly = dot(l, b);
    let vx = dot(v, t);
    let vy = dot(v, b);
    let vis = 0.5 / (ndv * sqrt(ndl * ndl + ax * lx * lx + ay * ly * ly)
        + ndl * sqrt(ndv * ndv + ax * vx * vx + ay * vy * vy));
    let m = clamp(1.0 - max(dot(v, h), 0.0), 0.0, 1.0);
    let m2 = m * m;
    let f = f0 + (vec3<f32>(1.0) - f0) * (m2 * m2 * m);
    let c = base * vec3<f32>(AMBIENT_R, AMBIENT_G, AMBIENT_B)
        + (diffuse + f * (d_ggx * vis)) * vec3<f32>(E_R, E_G, E_B) * ndl;
    if TONEMAP {
        return vec4<f32>(clamp(c * EXPOSURE, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    }
    return vec4<f32>(c, 1.0);
}
