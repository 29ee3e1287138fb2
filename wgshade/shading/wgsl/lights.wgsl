// One function per kind of light: where l comes from, and which factors scale the bracket.
// Each kind's code is present only when the scene has a light of that kind.

// #if point
fn point_light(L: PointLight, c: LightColours, s: Surface) -> vec3<f32> {
    let to_light = L.position - s.position;
    let l = safe_normalize(to_light);
    let t = light_terms(s, l, c);
// #if attenuation
    return t * attenuation(L.attenuation, length(to_light));
// #else
    return t;
// #endif
}
// #endif

// #if directional
// A light at infinity (w = 0): l is constant and there is no attenuation.
fn directional_light(L: DirectionalLight, c: LightColours, s: Surface) -> vec3<f32> {
    return light_terms(s, L.to_light, c);
}
// #endif

// #if spot
fn spot_light(L: SpotLight, c: LightColours, s: Surface) -> vec3<f32> {
    let to_light = L.position - s.position;
    let l = safe_normalize(to_light);
    let t = light_terms(s, l, c);
// #if attenuation
    return t * (attenuation(L.attenuation, length(to_light)) * spot_factor(l, L.axis, L.cos_cutoff, L.exponent));
// #else
    return t * spot_factor(l, L.axis, L.cos_cutoff, L.exponent);
// #endif
}
// #endif

// #if specular
// v: towards the eye (local viewer) or the fixed direction eye − target (infinite viewer).
fn view_vector(P: vec3<f32>) -> vec3<f32> {
// #if viewer_local
    return safe_normalize(frame.eye - P);
// #else
    return frame.view_dir;
// #endif
}
// #endif

// I = Ie + ρa·Ia_global + Σ lights, summed point, directional, spot, each in scene order.
// The light counts are compile-time constants: lavapipe runs constant-bound loops far faster.
// light_colours holds this object's products with every light, in that same order.
fn shade(P: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var s: Surface;
    s.position = P;
    s.normal = n;
// #if specular
    s.to_viewer = view_vector(P);
// #endif
    var c = material.base;
// #if point
    for (var i = 0u; i < {{point_count}}u; i++) {
        c += point_light(point_lights[i], light_colours[i], s);
    }
// #endif
// #if directional
    for (var i = 0u; i < {{directional_count}}u; i++) {
        c += directional_light(directional_lights[i], light_colours[{{point_count}}u + i], s);
    }
// #endif
// #if spot
    for (var i = 0u; i < {{spot_count}}u; i++) {
        c += spot_light(spot_lights[i], light_colours[{{point_count}}u + {{directional_count}}u + i], s);
    }
// #endif
    return c;
}
