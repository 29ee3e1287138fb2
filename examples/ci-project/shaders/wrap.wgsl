// Wrapped diffuse: light that wraps past the terminator, max((n·l + w) / (1 + w), 0).
const WRAP: f32 = 0.3;

fn wrapped_diffuse(n: vec3<f32>, l: vec3<f32>) -> f32 {
    return max((dot(n, l) + WRAP) / (1.0 + WRAP), 0.0);
}
