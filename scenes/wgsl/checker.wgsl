// A checkerboard in uv, box-filtered over the pixel footprint that fwidth gives, lit
// with normalised Blinn-Phong by the frame's lights. Written against the binding
// layout of docs/wgsl.md ("Scene materials"): any scene material can name it.

struct Light {
    position: vec3<f32>,   // point lights: world position
    kind: u32,             // 0 = point, 1 = directional
    direction: vec3<f32>,  // directional lights: unit direction the light travels
    intensity: vec3<f32>,  // colour times intensity (point: falls off as 1 / d^2)
}

struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec3<f32>,
    light_count: u32,
    ambient: vec3<f32>,
    footprint_scale: f32,
    viewport: vec2<f32>,
    lights: array<Light, 8>,
}

// The scene file's `uniforms` table sets these, by name.
struct Material {
    color_a: vec3<f32>,
    cells: f32,            // checker cells per uv unit
    color_b: vec3<f32>,
    shininess: f32,        // Blinn-Phong exponent
    specular: f32,         // weight of the specular lobe
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> material: Material;

const PI: f32 = 3.14159265;

// The integral from 0 to x of the square wave that is +1 on the first half of each
// unit and -1 on the second: a triangle wave.
fn square_integral(x: vec2<f32>) -> vec2<f32> {
    return 0.5 - abs(fract(x) - 0.5);
}

// The checker (1 on cells of colour a, 0 on b) averaged over a box of side w around
// p: the box average of each axis's square wave is the difference of its integral
// across the box over the box's width, and the checker is their product.
fn filtered_checker(p: vec2<f32>, w: vec2<f32>) -> f32 {
    let q = (square_integral(p + 0.5 * w) - square_integral(p - 0.5 * w)) / w;
    return 0.5 + 0.5 * q.x * q.y;
}

@fragment
fn main(
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @builtin(front_facing) front: bool,
) -> @location(0) vec4<f32> {
    let p = uv * material.cells;
    // The footprint in cells: the quad's derivatives of p (helper lanes included).
    let w = max(fwidth(p) * frame.footprint_scale, vec2<f32>(1e-4));
    let c = filtered_checker(p, w);
    let albedo = mix(material.color_b, material.color_a, c);

    var n = normalize(normal);
    if !front {
        n = -n;
    }
    let v = normalize(frame.eye - world);
    var color = frame.ambient * albedo;
    let lobe = (material.shininess + 8.0) / (8.0 * PI);
    for (var i = 0u; i < frame.light_count; i++) {
        let light = frame.lights[i];
        var l: vec3<f32>;
        var e: vec3<f32>;
        if light.kind == 0u {
            let d = light.position - world;
            let r2 = dot(d, d);
            l = d * inverseSqrt(r2);
            e = light.intensity / r2;
        } else {
            l = -light.direction;
            e = light.intensity;
        }
        let ndl = max(dot(n, l), 0.0);
        let h = normalize(l + v);
        let s = material.specular * lobe * pow(max(dot(n, h), 0.0), material.shininess);
        color += (albedo / PI + vec3<f32>(s)) * e * ndl;
    }
    return vec4<f32>(color, 1.0);
}
