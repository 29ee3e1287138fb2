// The lecture's lighting model, one function per formula.
// Mirrored one to one, same names and order of operations, by wgshade/reference/lighting.py.
// Lines between `// #if FEATURE` and `// #endif` are kept only for scenes that use FEATURE
// (see wgshade/shading/features.py), so a scene's shader carries only the terms it needs.

// Smallest a0 + a1·d + a2·d² divides by: 2^-60. With colours bounded by 1e8 the largest
// term stays below 1e35, inside float32.
const ATT_MIN: f32 = 8.6736174e-19;
// Smallest squared length normalized: shorter vectors come out (nearly) zero, never NaN.
const LEN2_MIN: f32 = 1e-30;

// normalize(x) without WGSL's undefined result at x = 0.
fn safe_normalize(x: vec3<f32>) -> vec3<f32> {
    return x * inverseSqrt(max(dot(x, x), LEN2_MIN));
}

// #if specular || spot
// x^f with the contract's x^0 = 1 (0^0 included); 0 for x <= 0, where WGSL's pow is undefined.
fn pow_guarded(x: f32, f: f32) -> f32 {
    if (f == 0.0) {
        return 1.0;
    }
    if (x <= 0.0) {
        return 0.0;
    }
    return pow(x, f);
}
// #endif

// #if specular
// x^e for a whole e in [1, 256), by repeated squaring. Its correctly rounded products err by
// less than (e − 1)·EPS/2 relative, to first order (docs/error-budget.md); lavapipe's
// exp2(f·log2 x) errs by about twice that.
fn pow_whole(x: f32, e: u32) -> f32 {
    var y = 1.0;
    var b = x;  // x^(2^k)
    for (var k = 0u; k < 8u; k++) {
        if ((e & (1u << k)) != 0u) {
            y = y * b;
        }
        b = b * b;
    }
    return y;
}

// x^f of the specular factor: pow_whole for a whole f in [1, 256), else pow_guarded. The
// shininess is a pipeline constant, so the branches and the bits' tests fold away; with the
// spot's exponent, read from a uniform, they do not (measured slower), so it keeps pow_guarded.
fn specular_power(x: f32, f: f32) -> f32 {
    if (f >= 1.0 && f < 256.0 && f == floor(f)) {
        // a select, not a branch on x: lanes on both sides would run pow_guarded's pow too
        return select(pow_whole(x, u32(f)), 0.0, x <= 0.0);
    }
    return pow_guarded(x, f);
}
// #endif

// Lambert: max(n·l, 0).
fn lambert(n: vec3<f32>, l: vec3<f32>) -> f32 {
    return max(dot(n, l), 0.0);
}

// ρd·Id·max(n·l, 0); the product ρd·Id (c.diffuse) is formed on the host, per object.
fn diffuse_term(n: vec3<f32>, l: vec3<f32>, c: LightColours) -> vec3<f32> {
    return c.diffuse * lambert(n, l);
}

// #if ambient
// ρa·Ia of one light.
fn ambient_term(c: LightColours) -> vec3<f32> {
    return c.ambient;
}
// #endif

// #if specular && model_phong
// r = 2(n·l)n − l, the mirror direction of l.
fn reflect_dir(n: vec3<f32>, l: vec3<f32>) -> vec3<f32> {
    return 2.0 * dot(n, l) * n - l;
}

// The lecture's specular factor: max(r·v, 0)^f.
fn specular_factor(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, f: f32) -> f32 {
    return specular_power(max(dot(reflect_dir(n, l), v), 0.0), f);
}
// #endif

// #if specular && model_blinn
// OpenGL's specular factor: max(n·h, 0)^f, h = normalize(l + v) (h = 0 when l = −v).
fn specular_factor(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, f: f32) -> f32 {
    let h = safe_normalize(l + v);
    return specular_power(max(dot(n, h), 0.0), f);
}
// #endif

// #if specular
// The shininess f of the object drawn, set per pipeline: lavapipe runs a constant exponent
// much faster than one read from a uniform buffer.
override SHININESS: f32;

// ρs·Is·S, with S = 0 where n·l <= 0 (the light is behind the surface).
fn specular_term(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, c: LightColours) -> vec3<f32> {
    if (dot(n, l) <= 0.0) {
        return vec3<f32>(0.0);
    }
    return c.specular * specular_factor(n, l, v, SHININESS);
}
// #endif

// #if attenuation
// 1 / (a0 + a1·d + a2·d²)
fn attenuation(a: vec3<f32>, d: f32) -> f32 {
    return 1.0 / max(a.x + a.y * d + a.z * d * d, ATT_MIN);
}
// #endif

// #if spot
// (cos ψ)^p inside the cone (ψ < ψ0), 0 outside; cos ψ = (−l)·ŝ.
fn spot_factor(l: vec3<f32>, axis: vec3<f32>, cos_cutoff: f32, exponent: f32) -> f32 {
    let cos_psi = dot(-l, axis);
    if (cos_psi <= cos_cutoff) {
        return 0.0;
    }
    return pow_guarded(cos_psi, exponent);
}
// #endif

// The bracket of the lighting equation for one light: ρa·Ia + ρd·Id·(n·l) + ρs·Is·S.
fn light_terms(s: Surface, l: vec3<f32>, c: LightColours) -> vec3<f32> {
// #if ambient && specular
    return ambient_term(c) + diffuse_term(s.normal, l, c) + specular_term(s.normal, l, s.to_viewer, c);
// #endif
// #if ambient && !specular
    return ambient_term(c) + diffuse_term(s.normal, l, c);
// #endif
// #if !ambient && specular
    return diffuse_term(s.normal, l, c) + specular_term(s.normal, l, s.to_viewer, c);
// #endif
// #if !ambient && !specular
    return diffuse_term(s.normal, l, c);
// #endif
}
