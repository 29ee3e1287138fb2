// Flat and Gouraud shading: lighting runs in the vertex stage, colours are interpolated.
// Flat lights every vertex of a triangle at its centroid with its geometric normal and
// passes the colour with @interpolate(flat).
// Gouraud: each triangle's first (provoking) vertex carries the whole triangle
// (wgshade/gpu/records.py, records): it lights the triangle's three vertices and passes the colours
// flat with the triangle's weight planes; the fragment mixes them (interpolate.wgsl).

// VertexIn is generated from its one declaration (wgshade/shading/features.py, vertex_layout):
// flat has each corner's position, the face normal and the centroid; Gouraud the triangle's
// three positions and normals, the anchor and the three weight planes. Flat and VertexOut are
// generated too (features.py, flat_values): what passes flat to the fragment, packed into as
// few vec4 outputs as hold it; pack_flat and unpack_flat move it in and out.

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var v: Flat;
// #if flat
    let n = safe_normalize(in.normal);
    v.colour = shade(in.centroid, n);
// #if two_sided
    v.back_colour = shade(in.centroid, -n);
// #endif
// #else
    v.anchor = in.anchor;
    v.w0 = in.w0;
    v.w1 = in.w1;
    v.w2 = in.w2;
    let n0 = safe_normalize(in.n0);
    let n1 = safe_normalize(in.n1);
    let n2 = safe_normalize(in.n2);
    v.c0 = shade(in.position, n0);
    v.c1 = shade(in.p1, n1);
    v.c2 = shade(in.p2, n2);
// #if two_sided
    v.back0 = shade(in.position, -n0);
    v.back1 = shade(in.p1, -n1);
    v.back2 = shade(in.p2, -n2);
// #endif
// #endif
    return pack_flat(frame.view_proj * vec4<f32>(in.position, 1.0), v);
}

@fragment
// #if two_sided
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
// #else
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
// #endif
    let v = unpack_flat(in);
// #if flat
// #if two_sided
    if (!front) {
        return vec4<f32>(v.back_colour, 1.0);
    }
// #endif
    return vec4<f32>(v.colour, 1.0);
// #else
    let b = plane_weights(in.clip.xy, v.anchor, v.w0, v.w1, v.w2);
// #if two_sided
    if (!front) {
        return vec4<f32>(mix3(b, v.back0, v.back1, v.back2), 1.0);
    }
// #endif
    return vec4<f32>(mix3(b, v.c0, v.c1, v.c2), 1.0);
// #endif
}
