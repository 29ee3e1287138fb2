// Flat and Gouraud shading: lighting runs in the vertex stage, colours are interpolated.
// Flat lights every vertex of a triangle at its centroid with its geometric normal and
// passes the colour with @interpolate(flat).
// Gouraud: each triangle's first (provoking) vertex carries the whole triangle
// (wgshade/gpu/records.py, records): it lights the triangle's three vertices and passes the colours
// flat with the triangle's weight planes; the fragment mixes them (interpolate.wgsl).

// VertexIn is generated from its one declaration (wgshade/shading/features.py, vertex_layout):
// flat has each corner's position, the face normal and the centroid; Gouraud the triangle's
// three positions and normals, the anchor and the three weight planes.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
// #if flat
    @location(0) @interpolate(flat) colour: vec3<f32>,
// #if two_sided
    @location(1) @interpolate(flat) back_colour: vec3<f32>,
// #endif
// #else
    @location(0) @interpolate(flat) anchor: vec2<f32>,
    @location(1) @interpolate(flat) w0: vec3<f32>,
    @location(2) @interpolate(flat) w1: vec3<f32>,
    @location(3) @interpolate(flat) w2: vec3<f32>,
    @location(4) @interpolate(flat) c0: vec3<f32>,
    @location(5) @interpolate(flat) c1: vec3<f32>,
    @location(6) @interpolate(flat) c2: vec3<f32>,
// #if two_sided
    @location(7) @interpolate(flat) back0: vec3<f32>,
    @location(8) @interpolate(flat) back1: vec3<f32>,
    @location(9) @interpolate(flat) back2: vec3<f32>,
// #endif
// #endif
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
// #if flat
    let n = safe_normalize(in.normal);
    out.colour = shade(in.centroid, n);
// #if two_sided
    out.back_colour = shade(in.centroid, -n);
// #endif
// #else
    out.anchor = in.anchor;
    out.w0 = in.w0;
    out.w1 = in.w1;
    out.w2 = in.w2;
    let n0 = safe_normalize(in.n0);
    let n1 = safe_normalize(in.n1);
    let n2 = safe_normalize(in.n2);
    out.c0 = shade(in.position, n0);
    out.c1 = shade(in.p1, n1);
    out.c2 = shade(in.p2, n2);
// #if two_sided
    out.back0 = shade(in.position, -n0);
    out.back1 = shade(in.p1, -n1);
    out.back2 = shade(in.p2, -n2);
// #endif
// #endif
    return out;
}

@fragment
// #if two_sided
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
// #else
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
// #endif
// #if flat
// #if two_sided
    if (!front) {
        return vec4<f32>(in.back_colour, 1.0);
    }
// #endif
    return vec4<f32>(in.colour, 1.0);
// #else
    let b = plane_weights(in.clip.xy, in.anchor, in.w0, in.w1, in.w2);
// #if two_sided
    if (!front) {
        return vec4<f32>(mix3(b, in.back0, in.back1, in.back2), 1.0);
    }
// #endif
    return vec4<f32>(mix3(b, in.c0, in.c1, in.c2), 1.0);
// #endif
}
