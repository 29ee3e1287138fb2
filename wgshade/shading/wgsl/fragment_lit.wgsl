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

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) anchor: vec2<f32>,
// #if !affine
    @location(1) @interpolate(flat) sum: vec3<f32>,
// #endif
    @location(2) @interpolate(flat) p_value: vec3<f32>,
    @location(3) @interpolate(flat) p_ddx: vec3<f32>,
    @location(4) @interpolate(flat) p_ddy: vec3<f32>,
// #if constant_normals
    @location(5) @interpolate(flat) normal: vec3<f32>,
// #else
    @location(5) @interpolate(flat) n_value: vec3<f32>,
    @location(6) @interpolate(flat) n_ddx: vec3<f32>,
    @location(7) @interpolate(flat) n_ddy: vec3<f32>,
// #endif
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    out.anchor = in.anchor;
// #if !affine
    out.sum = in.sum;
// #endif
    out.p_value = in.p_value;
    out.p_ddx = in.p_ddx;
    out.p_ddy = in.p_ddy;
// #if constant_normals
    out.normal = safe_normalize(in.normal);  // once per vertex, not per pixel: the same arithmetic
// #else
    out.n_value = in.n_value;
    out.n_ddx = in.n_ddx;
    out.n_ddy = in.n_ddy;
// #endif
    return out;
}

@fragment
// #if two_sided
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
// #else
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
// #endif
    let d = in.clip.xy - in.anchor;  // exact: both are multiples of 1/2
// #if affine
    let P = plane3_at(in.p_value, in.p_ddx, in.p_ddy, d);  // the host divided by the constant sum
// #else
    let r = 1.0 / plane_at(in.sum, d);
    let P = plane3_at(in.p_value, in.p_ddx, in.p_ddy, d) * r;
// #endif
// #if constant_normals
    var n = in.normal;
// #else
    // the sum is positive on every visible pixel: the numerator has the normal's direction
    var n = safe_normalize(plane3_at(in.n_value, in.n_ddx, in.n_ddy, d));
// #endif
// #if two_sided
    if (!front) {
        n = -n;
    }
// #endif
    return vec4<f32>(shade(P, n), 1.0);
}
