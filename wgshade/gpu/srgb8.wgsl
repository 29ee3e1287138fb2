// 8-bit sRGB output: the float32 frame encoded on the device, so that a PNG or GIF reads back
// a quarter of the bytes and the host does no per-pixel arithmetic. It mirrors
// wgshade.output.srgb_encode (IEC 61966-2-1, clamped to [0, 1], NaN as 0); pack4x8unorm
// rounds as floor(0.5 + 255 * s), which docs/performance.md bounds against the float64 path.

@group(0) @binding(0) var frame: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> packed: array<u32>;

fn srgb_encode(linear: vec3<f32>) -> vec3<f32> {
    let c = clamp(select(vec3<f32>(0.0), linear, linear == linear), vec3<f32>(0.0), vec3<f32>(1.0));
    return select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, 12.92 * c, c <= vec3<f32>(0.0031308));
}

@compute @workgroup_size(8, 8)
fn encode_srgb8(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(frame);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let c = textureLoad(frame, vec2<i32>(id.xy), 0);
    packed[id.y * size.x + id.x] = pack4x8unorm(vec4<f32>(srgb_encode(c.rgb), c.a));
}
