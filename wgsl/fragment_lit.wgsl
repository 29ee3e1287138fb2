// Phong shading: positions and normals are interpolated, the normal renormalized, and the
// lighting runs for every fragment. Each triangle's first (provoking) vertex carries the
// triangle's three vertices and weight planes (wgshade/gpu.py, records), passed flat; the
// fragment mixes them (interpolate.wgsl). Where every triangle's vertex normals are equal (a plane, face
// normals) interpolating them is the identity: the one normal is passed, exactly.

struct VertexIn {
    @location(0) position: vec3<f32>,  // also the triangle's first vertex
    @location(2) p1: vec3<f32>,
    @location(3) p2: vec3<f32>,
// #if constant_normals
    @location(4) normal: vec3<f32>,
// #else
    @location(4) n0: vec3<f32>,
    @location(5) n1: vec3<f32>,
    @location(6) n2: vec3<f32>,
// #endif
    @location(7) anchor: vec2<f32>,
    @location(8) w0: vec3<f32>,
    @location(9) w1: vec3<f32>,
    @location(10) w2: vec3<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) anchor: vec2<f32>,
    @location(1) @interpolate(flat) w0: vec3<f32>,
    @location(2) @interpolate(flat) w1: vec3<f32>,
    @location(3) @interpolate(flat) w2: vec3<f32>,
    @location(4) @interpolate(flat) p0: vec3<f32>,
    @location(5) @interpolate(flat) p1: vec3<f32>,
    @location(6) @interpolate(flat) p2: vec3<f32>,
// #if constant_normals
    @location(7) @interpolate(flat) normal: vec3<f32>,
// #else
    @location(7) @interpolate(flat) n0: vec3<f32>,
    @location(8) @interpolate(flat) n1: vec3<f32>,
    @location(9) @interpolate(flat) n2: vec3<f32>,
// #endif
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    out.anchor = in.anchor;
    out.w0 = in.w0;
    out.w1 = in.w1;
    out.w2 = in.w2;
    out.p0 = in.position;
    out.p1 = in.p1;
    out.p2 = in.p2;
// #if constant_normals
    out.normal = in.normal;
// #else
    out.n0 = in.n0;
    out.n1 = in.n1;
    out.n2 = in.n2;
// #endif
    return out;
}

@fragment
// #if two_sided
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
// #else
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
// #endif
    let b = plane_weights(in.clip.xy, in.anchor, in.w0, in.w1, in.w2);
    let P = mix3(b, in.p0, in.p1, in.p2);
// #if constant_normals
    var n = safe_normalize(in.normal);
// #else
    var n = safe_normalize(mix3(b, in.n0, in.n1, in.n2));
// #endif
// #if two_sided
    if (!front) {
        n = -n;
    }
// #endif
    return vec4<f32>(shade(P, n), 1.0);
}
