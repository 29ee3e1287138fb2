// Interpolation across a triangle, from the host's float64 triangle set-up (wgshade/gpu/setup.py)
// instead of the rasterizer's plane equations, which are anchored at the framebuffer origin
// and lose up to EPS·|gradient|·(x + y) on slivers far from it. Each weight is a plane
// equation (value at the anchor, d/dx, d/dy) anchored at a pixel centre next to its triangle,
// passed flat. Gouraud mixes its vertex colours with the weights; Phong evaluates the planes
// of its attributes times the weights' sum, and of that sum, and divides. The bounds are
// derived in docs/error-budget.md.

// #if gouraud || !affine
// One weight's plane equation at offset d (pixels) from the anchor.
fn plane_at(plane: vec3<f32>, d: vec2<f32>) -> f32 {
    return plane.x + plane.y * d.x + plane.z * d.y;
}
// #endif

// #if gouraud
// The interpolation weights at pixel centre q: the three planes, normalized to sum to 1.
// q − anchor is exact: both are multiples of 1/2 below 2^22.
fn plane_weights(q: vec2<f32>, anchor: vec2<f32>, w0: vec3<f32>, w1: vec3<f32>, w2: vec3<f32>) -> vec3<f32> {
    let d = q - anchor;
    let l = vec3<f32>(plane_at(w0, d), plane_at(w1, d), plane_at(w2, d));
    return l * (1.0 / (l.x + l.y + l.z));
}

// Σ b_i·a_i: one vec3 attribute interpolated with weights b.
fn mix3(b: vec3<f32>, a0: vec3<f32>, a1: vec3<f32>, a2: vec3<f32>) -> vec3<f32> {
    return b.x * a0 + b.y * a1 + b.z * a2;
}
// #endif

// #if phong
// An attribute's plane equation (Σ a_i·l_i, set up on the host) at offset d from the anchor.
fn plane3_at(value: vec3<f32>, ddx: vec3<f32>, ddy: vec3<f32>, d: vec2<f32>) -> vec3<f32> {
    return value + ddx * d.x + ddy * d.y;
}
// #endif
