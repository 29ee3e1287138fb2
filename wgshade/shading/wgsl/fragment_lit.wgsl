// Phong shading: positions and normals are interpolated, the normal renormalized, and the
// lighting runs for every fragment. Each triangle's first (provoking) vertex carries the
// plane equations of the triangle's positions and normals times its weights' sum, and of
// that sum, set up on the host (wgshade/gpu/setup.py, attribute_planes), passed flat; the
// fragment evaluates them at its offset from the anchor and divides (interpolate.wgsl); where
// interpolation is affine (screen-linear, or an orthographic camera) the sum is constant and
// the host has divided already.
// Where every triangle's vertex normals are equal (a plane, face normals) interpolating them
// is the identity: the one normal is passed, exactly.

// VertexIn is generated from its one declaration (wgshade/shading/features.py, vertex_layout):
// the position, the constant normal where there is one, the anchor, the plane of the weights'
// sum unless interpolation is affine, and the planes of the position and of the normal.
// Flat and VertexOut are generated too (features.py, flat_values): the same planes, and the
// constant normal, packed into as few flat vec4 outputs as hold them; pack_flat and
// unpack_flat move them in and out.

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var v: Flat;
    v.anchor = in.anchor;
// #if !affine
    v.sum = in.sum;
// #endif
    v.p_value = in.p_value;
    v.p_ddx = in.p_ddx;
    v.p_ddy = in.p_ddy;
// #if constant_normals
    v.normal = safe_normalize(in.normal);  // once per vertex, not per pixel: the same arithmetic
// #else
    v.n_value = in.n_value;
    v.n_ddx = in.n_ddx;
    v.n_ddy = in.n_ddy;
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
    let d = in.clip.xy - v.anchor;  // exact: both are multiples of 1/2
// #if affine
    let P = plane3_at(v.p_value, v.p_ddx, v.p_ddy, d);  // the host divided by the constant sum
// #else
    let r = 1.0 / plane_at(v.sum, d);
    let P = plane3_at(v.p_value, v.p_ddx, v.p_ddy, d) * r;
// #endif
// #if constant_normals
    var n = v.normal;
// #else
    // the sum is positive on every visible pixel: the numerator has the normal's direction
    var n = safe_normalize(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d));
// #endif
// #if two_sided
    if (!front) {
        n = -n;
    }
// #endif
    return vec4<f32>(shade(P, n), 1.0);
}
