// Lit mesh with per-vertex colours, and the wireframe overlay.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: eye position
    eye: vec4<f32>,
    // xyz: direction towards the light
    light_dir: vec4<f32>,
    wire_color: vec4<f32>,
    // x: 1 when the target is an sRGB format (output must be linear), y: wireframe depth pull,
    // z: 1 for flat shading
    params: vec4<f32>,
    // The view's background, already encoded for the target format.
    background: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_mesh(@location(0) pos: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) color: vec4<f32>) -> VsOut {
    var o: VsOut;
    o.clip = u.view_proj * vec4<f32>(pos, 1.0);
    o.world = pos;
    o.normal = normal;
    o.color = color;
    return o;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + vec3<f32>(0.055)) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn finish(c: vec3<f32>) -> vec4<f32> {
    let k = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    if (u.params.x > 0.5) {
        return vec4<f32>(srgb_to_linear(k), 1.0);
    }
    return vec4<f32>(k, 1.0);
}

@fragment
fn fs_mesh(in: VsOut) -> @location(0) vec4<f32> {
    let v = normalize(u.eye.xyz - in.world);
    var n = in.normal;
    if (u.params.z > 0.5) {
        // Flat: the triangle's own normal, from how the position changes across the screen.
        n = cross(dpdx(in.world), dpdy(in.world));
    }
    let len = length(n);
    if (len > 1e-8) {
        n = n / len;
    } else {
        n = v;
    }
    // Two-sided: light the side that faces the camera.
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    let l = normalize(u.light_dir.xyz);
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), 64.0) * 0.08;
    // Colours are sRGB-encoded; shading scales them directly (what the eye judges on screen).
    let c = in.color.rgb * (0.3 + 0.7 * diffuse) + vec3<f32>(spec);
    return finish(c);
}

@vertex
fn vs_wire(@location(0) pos: vec3<f32>) -> @builtin(position) vec4<f32> {
    var c = u.view_proj * vec4<f32>(pos, 1.0);
    // Pull the lines slightly towards the camera so they win the depth test against their faces.
    c.z = c.z - u.params.y * c.w;
    return c;
}

@fragment
fn fs_wire() -> @location(0) vec4<f32> {
    let c = u.wire_color;
    if (u.params.x > 0.5) {
        return vec4<f32>(srgb_to_linear(c.rgb) * c.a, c.a);
    }
    return vec4<f32>(c.rgb * c.a, c.a);
}

// The 3D view's background: one triangle over the viewport, a constant colour. It replaces an
// egui-filled rectangle, which a software rasterizer shades through egui's textured shader.
@vertex
fn vs_background(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 1.0, 1.0);
}

@fragment
fn fs_background() -> @location(0) vec4<f32> {
    return u.background;
}
