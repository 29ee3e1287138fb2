// Flat and Gouraud shading: lighting runs in the vertex stage, colours are interpolated.
// Flat lights every vertex of a triangle at its centroid with its geometric normal and
// passes the colour with @interpolate(flat).

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
// #if flat
    @location(2) centroid: vec3<f32>,
// #endif
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate({{interpolation}}) colour: vec3<f32>,
// #if two_sided
    @location(1) @interpolate({{interpolation}}) back_colour: vec3<f32>,
// #endif
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    let n = safe_normalize(in.normal);
// #if flat
    let P = in.centroid;
// #else
    let P = in.position;
// #endif
    out.colour = shade(P, n);
// #if two_sided
    out.back_colour = shade(P, -n);
// #endif
    return out;
}

@fragment
// #if two_sided
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
// #else
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
// #endif
// #if two_sided
    if (!front) {
        return vec4<f32>(in.back_colour, 1.0);
    }
// #endif
    return vec4<f32>(in.colour, 1.0);
}
