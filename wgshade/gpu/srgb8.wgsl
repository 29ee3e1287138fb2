// 8-bit sRGB output: the float32 frame encoded on the device, so that a PNG or GIF reads back
// a quarter of the bytes and the host does no per-pixel arithmetic.
//
// srgb_encode (wgshade.output, float64) is monotonic in its float32 input, so the 8-bit value
// of c is the number of edges at or below c, where edge k is the smallest float32 whose
// encoding is k + 1 or more (output.srgb8_edges, found on the host by bisection). Comparing
// float32 values is exact: the device's bytes equal the float path's, value for value (NaN
// as 0, clamped to [0, 1], as there).

@group(0) @binding(0) var frame: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> packed: array<u32>;
@group(0) @binding(2) var<storage, read> edges: array<f32, 255>;

// The number of edges at or below c. The sRGB curve in float32 lands within one step of it:
// |255 s_f32 - 255 s| <= 1e-3 by the WGSL accuracy rules for pow (tests/test_srgb8.py derives
// it), so one comparison with the neighbouring edge makes the value exact. (A binary search
// over the edges alone is exact too, but eight dependent loads per channel cost twice as much
// on lavapipe.)
fn srgb8(c: f32) -> u32 {
    let x = clamp(select(0.0, c, c == c), 0.0, 1.0);
    let s = select(1.055 * pow(x, 1.0 / 2.4) - 0.055, 12.92 * x, x <= 0.0031308);
    var q = u32(floor(0.5 + 255.0 * s));
    if (q > 0u && !(c >= edges[q - 1u])) {
        q = q - 1u;
    } else if (q < 255u && c >= edges[q]) {
        q = q + 1u;
    }
    return q;
}

@compute @workgroup_size(8, 8)
fn encode_srgb8(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(frame);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let c = textureLoad(frame, vec2<i32>(id.xy), 0);
    packed[id.y * size.x + id.x] = srgb8(c.r) | (srgb8(c.g) << 8u) | (srgb8(c.b) << 16u) | (255u << 24u);
}
