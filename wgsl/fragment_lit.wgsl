// Phong shading: positions and normals are interpolated, the normal renormalized, and the
// lighting runs for every fragment. Where every triangle's vertex normals are equal (a plane,
// face normals) interpolating them is the identity: they are passed flat, exactly.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate({{interpolation}}) world: vec3<f32>,
    @location(1) @interpolate({{normal_interpolation}}) normal: vec3<f32>,
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    out.world = in.position;
    out.normal = in.normal;
    return out;
}

@fragment
// #if two_sided
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
// #else
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
// #endif
    var n = safe_normalize(in.normal);
// #if two_sided
    if (!front) {
        n = -n;
    }
// #endif
    return vec4<f32>(shade(in.world, n), 1.0);
}
