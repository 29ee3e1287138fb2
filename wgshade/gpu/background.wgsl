// The background over part of the target: what a render pass's clear would leave there, drawn
// only inside the scissor rectangle of the pixels the frames before may have written.

@group(0) @binding(0) var<uniform> background: vec4<f32>;

// one triangle over the whole view: (-1, -1), (3, -1), (-1, 3)
@vertex
fn vs_background(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(f32(i32(i & 1u) * 4 - 1), f32(i32(i >> 1u) * 4 - 1), 0.0, 1.0);
}

@fragment
fn fs_background() -> @location(0) vec4<f32> {
    return background;
}
