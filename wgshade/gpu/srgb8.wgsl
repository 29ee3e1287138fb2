// 8-bit sRGB output: the float32 frame encoded on the device, so that a PNG or GIF reads back
// 3 bytes a pixel instead of 16 and the host does no per-pixel arithmetic.
//
// srgb_encode (wgshade.output, float64) is monotonic in its float32 input, so the 8-bit value
// of c is the number of edges at or below c, where edge k is the smallest float32 whose
// encoding is k + 1 or more (output.srgb8_edges, found on the host by bisection). The float32
// values of a bucket (those whose bit patterns agree but for the last BUCKET_SHIFT bits) hold at most one edge between them
// (output.srgb8_buckets checks it), so the value is the bucket's count of edges below it plus
// one comparison. Comparing float32 values is exact: the device's bytes equal the float
// path's, value for value (NaN as 0, clamped to [0, 1], as there).
//
// The lookups are per-lane gathers, which llvmpipe does one lane at a time, so most values
// are decided without them: y = 255·encode(x) + 1/2 in float32, whose integer part is the
// 8-bit value wherever y is more than 1/64 from an integer. Its error is far below that. By
// WGSL's accuracy rules pow is exp2(e·log2 x): log2 x, for x in [0.0031308, 1], errs by at
// most 3 ULP of 8.4 (2^-21 absolute in [0.5, 1]), about 3e-6; times 1/2.4 and the exp2 of
// at most 3.5 (3 + 2·3.5 ULP), the power errs by at most about 2.2e-6 of itself, and with
// the four correctly rounded operations y errs by less than 1e-3. Only the values within
// 1/64 of a step (about 3 %) take the two lookups.

override BUCKET_SHIFT: u32;  // output.SRGB8_BUCKET_SHIFT, set when the pipeline is made

@group(0) @binding(0) var frame: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> packed: array<u32>;
@group(0) @binding(2) var<storage, read> edges: array<f32, 256>;  // the 255 edges, then +Inf
@group(0) @binding(3) var<storage, read> buckets: array<u32>;  // four buckets' counts a word

fn srgb8(c: f32) -> u32 {
    let x = select(min(c, 1.0), 0.0, !(c > 0.0));  // NaN, -0 and below to +0; above 1 to 1
    let y = 255.0 * select(1.055 * pow(max(x, 0.0031308), 1.0 / 2.4) - 0.055, 12.92 * x, x <= 0.0031308) + 0.5;
    if (abs(y - round(y)) > 1.0 / 64.0) {
        return u32(y);
    }
    let b = bitcast<u32>(x) >> BUCKET_SHIFT;
    var q = (buckets[b >> 2u] >> ((b & 3u) * 8u)) & 0xffu;
    if (x >= edges[q]) {
        q = q + 1u;
    }
    return q;
}

fn rgb8(at: vec2<u32>, size: vec2<u32>) -> vec3<u32> {
    if (at.y >= size.y) {
        return vec3<u32>(0u);  // past the last pixel
    }
    let c = textureLoad(frame, vec2<i32>(at), 0);
    return vec3<u32>(srgb8(c.r), srgb8(c.g), srgb8(c.b));
}

fn next(at: vec2<u32>, size: vec2<u32>) -> vec2<u32> {
    return select(vec2<u32>(at.x + 1u, at.y), vec2<u32>(0u, at.y + 1u), at.x + 1u == size.x);
}

// Four pixels an invocation (in row-major order, across rows), their 12 bytes in three words:
// the frame comes back as packed RGB rows, which the host takes as they are (a strided copy
// of RGB out of RGBA bytes took 12 ms of a 1024² frame in NumPy).
@compute @workgroup_size(64)
fn encode_srgb8(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let size = textureDimensions(frame);
    let k = id.x + id.y * groups.x * 64u;
    if (4u * k >= size.x * size.y) {
        return;
    }
    let p0 = vec2<u32>((4u * k) % size.x, (4u * k) / size.x);  // one division; the others step
    let p1 = next(p0, size);
    let p2 = next(p1, size);
    let c0 = rgb8(p0, size);
    let c1 = rgb8(p1, size);
    let c2 = rgb8(p2, size);
    let c3 = rgb8(next(p2, size), size);
    packed[3u * k] = c0.x | (c0.y << 8u) | (c0.z << 16u) | (c1.x << 24u);
    packed[3u * k + 1u] = c1.y | (c1.z << 8u) | (c2.x << 16u) | (c2.y << 24u);
    packed[3u * k + 2u] = c2.z | (c3.x << 8u) | (c3.y << 16u) | (c3.z << 24u);
}
