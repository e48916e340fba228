// The leanest shader of the full-screen scenes' model (scenes/perf/fullscreen*.toml),
// written by hand for the bench's leanness check (peer.rs): Lambert plus anisotropic
// GGX after the Tokuyoshi & Kaplanyan 2021 filter (the full covariance), with the
// height-correlated Smith term and Schlick's Fresnel, one directional and one point
// light. No uniform branches, no guards against degenerate input (the plane has none),
// the tangent frame of n without the quad vote. If the specialised peer (fs_peer in
// shader.wgsl) runs within 1.2x of this, it carries no cost of its generality.

struct Light {
    vector: vec3<f32>,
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

// The prefix of shader.wgsl's Draw that this shader reads.
struct Draw {
    mvp: mat4x4<f32>,
    model: mat4x4<f32>,
    normal_matrix: mat4x4<f32>,
    base_color: vec3<f32>,
    roughness: f32,
    metallic: f32,
    specular: f32,
    general: u32,
    ndf: u32,
    method: u32,
    alpha2_t: f32,
    alpha2_b: f32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> draw: Draw;

override TONEMAP: bool = false;
override EXPOSURE: f32 = 1.0;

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

fn lambda_term(w: vec3<f32>, ax: f32, axy: f32, ay: f32) -> f32 {
    // Height-correlated Smith: sqrt(cos^2 + alpha_w^2 sin^2), alpha_w^2 the matrix's
    // quadratic form in the direction of w's projection.
    let r2 = w.x * w.x + w.y * w.y;
    let q = (ax * w.x * w.x + 2.0 * axy * w.x * w.y + ay * w.y * w.y) / max(r2, 1e-12);
    return sqrt(w.z * w.z + q * (1.0 - w.z * w.z));
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let v = normalize(frame.eye - in.world_pos);
    // Duff et al. 2017 frame of n.
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let bb = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * bb, -s * n.x);
    let b = vec3<f32>(bb, s + n.y * n.y * a, -n.y);
    let base = draw.base_color;
    let f0 = vec3<f32>(draw.specular) * (1.0 - draw.metallic) + base * draw.metallic;
    let diffuse = base * ((1.0 - draw.metallic) / PI);
    let ndv = max(dot(n, v), 1e-4);
    let vl = vec3<f32>(dot(v, t), dot(v, b), ndv);
    var c = base * frame.ambient;
    for (var i = 0u; i < 2u; i = i + 1u) {
        let light = frame.lights[i];
        var l: vec3<f32>;
        var e = light.color * light.intensity;
        if i == 0u {
            l = -normalize(light.vector);
        } else {
            let d = light.vector - in.world_pos;
            l = normalize(d);
            e = e / dot(d, d);
        }
        let h = normalize(l + v);
        let ndl = max(dot(n, l), 0.0);
        let ndh = dot(n, h);
        let hx = dot(h, t);
        let hy = dot(h, b);
        // Tokuyoshi & Kaplanyan 2021: the slope-space half-vector's fine derivatives
        // widen the projected roughness as a covariance.
        let du = vec2<f32>(dpdxFine(hx), dpdxFine(hy));
        let dv = vec2<f32>(dpdyFine(hx), dpdyFine(hy));
        let s2 = 2.0 * 0.15915494;
        let px = draw.alpha2_t / (1.0 - draw.alpha2_t);
        let py = draw.alpha2_b / (1.0 - draw.alpha2_b);
        let bxx = px + (du.x * du.x + dv.x * dv.x) * s2;
        let bxy = (du.x * du.y + dv.x * dv.y) * s2;
        let byy = py + (du.y * du.y + dv.y * dv.y) * s2;
        let det = max(bxx * byy - bxy * bxy, px * py);
        let mxx = bxx / det + 1.0;
        let mxy = bxy / det;
        let myy = byy / det + 1.0;
        let dm = max(mxx * myy - mxy * mxy, 1.0);
        let ax = mxx / dm;
        let axy = mxy / dm;
        let ay = myy / dm;
        // Anisotropic GGX with the alpha matrix.
        let det_a = ax * ay - axy * axy;
        let q = (ay * hx * hx - 2.0 * axy * hx * hy + ax * hy * hy) / det_a;
        let tt = ndh * ndh + q;
        let d_ggx = 1.0 / (PI * sqrt(det_a) * tt * tt);
        let ll = vec3<f32>(dot(l, t), dot(l, b), ndl);
        let vis = 0.5 / (ndv * lambda_term(ll, ax, axy, ay) + ndl * lambda_term(vl, ax, axy, ay));
        let m = clamp(1.0 - max(dot(v, h), 0.0), 0.0, 1.0);
        let m2 = m * m;
        let f = f0 + (vec3<f32>(1.0) - f0) * (m2 * m2 * m);
        c = c + (diffuse + f * (d_ggx * vis)) * e * ndl;
    }
    if TONEMAP {
        return vec4<f32>(clamp(c * EXPOSURE, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    }
    return vec4<f32>(c, 1.0);
}
