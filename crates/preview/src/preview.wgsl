// The preview's surface pass. Outgoing radiance (linear, HDR) is
//   base_colour_factor x base_colour_texture x light_map + emission,
// by the same rules as lightbake's CPU renderer (crates/solver/src/render.rs): the light map is
// bilinear with clamp to edge and texel centres at +0.5, single-sided back faces get no light
// map (black), and emission is seen on front faces only. With a directional light map the
// stored irradiance (for the vertex normal) is re-lit for the normal-mapped normal, as
// crates/solver/src/directional.rs's `reconstruct` does.

struct Frame {
    clip_from_world: mat4x4<f32>,
    // 0 composite, 1 light map only, 2 base colour only, 3 texel grid and chart borders,
    // 4 invalid texels highlighted, 5 dominant direction as colour.
    mode: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
};
@group(0) @binding(0) var<uniform> frame: Frame;

struct Draw {
    base_color: vec4<f32>,
    emission: vec4<f32>,
    // 0 opaque, 1 mask, 2 blend.
    alpha_mode: u32,
    double_sided: u32,
    // 0 none, 1 texture light map, 2 vertex light map.
    lightmap: u32,
    has_mask: u32,
    alpha_cutoff: f32,
    transmission: f32,
    // 0 none, 1 L1 SH (planes a, b_x, b_y, b_z), 2 dominant direction (plane s d).
    directional: u32,
    has_normal_map: u32,
    normal_scale: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
};
@group(1) @binding(0) var<uniform> draw: Draw;
@group(1) @binding(1) var base_tex: texture_2d<f32>;
@group(1) @binding(2) var base_smp: sampler;
@group(1) @binding(3) var emissive_tex: texture_2d<f32>;
@group(1) @binding(4) var emissive_smp: sampler;
@group(1) @binding(5) var lightmap_tex: texture_2d<f32>;
@group(1) @binding(6) var mask_tex: texture_2d<f32>;
@group(1) @binding(7) var plane0_tex: texture_2d<f32>;
@group(1) @binding(8) var plane1_tex: texture_2d<f32>;
@group(1) @binding(9) var plane2_tex: texture_2d<f32>;
@group(1) @binding(10) var plane3_tex: texture_2d<f32>;
@group(1) @binding(11) var normal_tex: texture_2d<f32>;
@group(1) @binding(12) var normal_smp: sampler;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) uv0: vec2<f32>,
    @location(2) uv1: vec2<f32>,
    @location(3) color: vec4<f32>,
    @location(4) normal: vec3<f32>,
    @location(5) tangent: vec4<f32>,
};

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv0: vec2<f32>,
    @location(1) uv1: vec2<f32>,
    @location(2) color: vec4<f32>,
    @location(3) normal: vec3<f32>,
    @location(4) tangent: vec4<f32>,
};

@vertex
fn vs_main(v: VsIn) -> VsOut {
    var o: VsOut;
    o.clip = frame.clip_from_world * vec4<f32>(v.position, 1.0);
    o.uv0 = v.uv0;
    o.uv1 = v.uv1;
    o.color = v.color;
    o.normal = v.normal;
    o.tangent = v.tangent;
    return o;
}

fn lightmap_texel(p: vec2<i32>) -> vec3<f32> {
    let d = vec2<i32>(textureDimensions(lightmap_tex));
    return textureLoad(lightmap_tex, clamp(p, vec2<i32>(0), d - 1), 0).rgb;
}

// The CPU renderer's bilinear filter, done by hand: 32-bit float textures are not filterable
// on every adapter, and doing it here makes the two renderers agree exactly.
fn lightmap_bilinear(uv: vec2<f32>) -> vec3<f32> {
    let d = vec2<f32>(textureDimensions(lightmap_tex));
    let x = clamp(uv * d - 0.5, vec2<f32>(0.0), d - 1.0);
    let x0 = floor(x);
    let f = x - x0;
    let i = vec2<i32>(x0);
    let a = mix(lightmap_texel(i), lightmap_texel(i + vec2<i32>(1, 0)), f.x);
    let b = mix(lightmap_texel(i + vec2<i32>(0, 1)), lightmap_texel(i + vec2<i32>(1, 1)), f.x);
    return mix(a, b, f.y);
}

// Any page-sized float texture read like the light map (the directional planes).
fn plane_bilinear(t: texture_2d<f32>, uv: vec2<f32>) -> vec3<f32> {
    let d = vec2<f32>(textureDimensions(lightmap_tex));
    let x = clamp(uv * d - 0.5, vec2<f32>(0.0), d - 1.0);
    let x0 = floor(x);
    let f = x - x0;
    let i = vec2<i32>(x0);
    let dt = vec2<i32>(textureDimensions(t)) - 1;
    let a = mix(textureLoad(t, clamp(i, vec2<i32>(0), dt), 0).rgb, textureLoad(t, clamp(i + vec2<i32>(1, 0), vec2<i32>(0), dt), 0).rgb, f.x);
    let b = mix(textureLoad(t, clamp(i + vec2<i32>(0, 1), vec2<i32>(0), dt), 0).rgb, textureLoad(t, clamp(i + vec2<i32>(1, 1), vec2<i32>(0), dt), 0).rgb, f.x);
    return mix(a, b, f.y);
}

// The L1 data (a, b) of one channel read as one delta light plus a constant sky over the
// vertex normal n's hemisphere, lighting the normal m (solver::directional::sh_radiance_response).
fn sh_response(a: f32, b_in: vec3<f32>, n: vec3<f32>, m: vec3<f32>) -> f32 {
    if (!(a > 0.0)) {
        return 0.0;
    }
    var b = b_in;
    let lb = length(b);
    if (lb > 2.0 * a) {
        b = b * (2.0 * a / lb);
    }
    let q = 8.0 * a - 2.0 * dot(b, n);
    let disc = max(q * q - 12.0 * (4.0 * a * a - dot(b, b)), 0.0);
    let h = clamp((q - sqrt(disc)) / 6.0, 0.0, a);
    let u = a - h;
    let dir = b - h * n;
    var sun = 0.0;
    if (u > 1e-7 * a && dot(dir, dir) > 0.0) {
        sun = 4.0 * u * max(dot(m, normalize(dir)), 0.0);
    }
    return h * (1.0 + dot(m, n)) + sun;
}

// The stored irradiance over pi `base`, for the vertex normal n, re-lit for m.
fn relight(base: vec3<f32>, uv1: vec2<f32>, n: vec3<f32>, m: vec3<f32>) -> vec3<f32> {
    if (draw.directional == 1u) {
        let a = plane_bilinear(plane0_tex, uv1);
        let bx = plane_bilinear(plane1_tex, uv1);
        let by = plane_bilinear(plane2_tex, uv1);
        let bz = plane_bilinear(plane3_tex, uv1);
        var out = base;
        for (var c = 0; c < 3; c = c + 1) {
            let b = vec3<f32>(bx[c], by[c], bz[c]);
            let num = sh_response(a[c], b, n, m);
            let den = sh_response(a[c], b, n, n);
            if (den > 1e-6 * max(abs(a[c]), 1e-30)) {
                out[c] = base[c] * num / den;
            }
        }
        return out;
    }
    if (draw.directional == 2u) {
        let v = plane_bilinear(plane0_tex, uv1);
        let s = min(length(v), 1.0);
        let ambient = 0.5 * (1.0 + dot(m, n));
        if (s <= 0.0) {
            return base * ambient;
        }
        let d = v / length(v);
        let den = max(dot(n, d), 1e-3);
        return base * ((1.0 - s) * ambient + s * max(dot(m, d), 0.0) / den);
    }
    return base;
}

// 255 valid, 128 covered but invalid (value from dilation), 0 not covered.
fn mask_at(p: vec2<i32>) -> f32 {
    let d = vec2<i32>(textureDimensions(mask_tex));
    if (any(p < vec2<i32>(0)) || any(p >= d)) {
        return 0.0;
    }
    return textureLoad(mask_tex, p, 0).r;
}

@fragment
fn fs_main(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Implicit-derivative operations first, in uniform control flow.
    let base = draw.base_color * textureSample(base_tex, base_smp, in.uv0);
    let emissive = textureSample(emissive_tex, emissive_smp, in.uv0).rgb;
    let texel = in.uv1 * vec2<f32>(textureDimensions(lightmap_tex));
    let texel_width = fwidth(texel);
    let normal_sample = textureSample(normal_tex, normal_smp, in.uv0);

    if (draw.alpha_mode == 1u && base.a < draw.alpha_cutoff) {
        discard;
    }
    var alpha = 1.0;
    if (draw.alpha_mode == 2u) {
        alpha = clamp(base.a, 0.0, 1.0);
    }
    alpha = alpha * (1.0 - clamp(draw.transmission, 0.0, 1.0));

    let lit = front || draw.double_sided != 0u;
    var lm = vec3<f32>(0.0);
    var direction_colour = vec3<f32>(0.5);
    if (draw.lightmap == 1u) {
        lm = lightmap_bilinear(in.uv1);
        if (draw.directional != 0u) {
            // The normals on the front side, as the CPU renderer's `BakeScene::point`, then
            // both flipped for a back face.
            let nv = normalize(in.normal);
            var m = nv;
            if (draw.has_normal_map != 0u) {
                let tg = in.tangent.xyz;
                var tan = tg - nv * dot(nv, tg);
                if (dot(tan, tan) > 1e-20) {
                    tan = normalize(tan);
                } else {
                    // geometry::tangent::orthonormal_basis (Duff et al. 2017), as the CPU.
                    let sg = select(-1.0, 1.0, nv.z >= 0.0);
                    let a = -1.0 / (sg + nv.z);
                    tan = vec3<f32>(1.0 + sg * nv.x * nv.x * a, sg * nv.x * nv.y * a, -sg * nv.x);
                }
                var w = 1.0;
                if (in.tangent.w < 0.0) {
                    w = -1.0;
                }
                let bit = cross(nv, tan) * w;
                let tn = vec3<f32>((2.0 * normal_sample.x - 1.0) * draw.normal_scale, (2.0 * normal_sample.y - 1.0) * draw.normal_scale, 2.0 * normal_sample.z - 1.0);
                let p = tan * tn.x + bit * tn.y + nv * tn.z;
                if (dot(p, p) > 0.0) {
                    m = normalize(p);
                }
            }
            var n = nv;
            if (!front) {
                n = -nv;
                m = -m;
            }
            lm = relight(lm, in.uv1, n, m);
            var dir = plane_bilinear(plane0_tex, in.uv1);
            if (draw.directional == 1u) {
                dir = vec3<f32>(dot(plane_bilinear(plane1_tex, in.uv1), vec3<f32>(0.2126, 0.7152, 0.0722)), dot(plane_bilinear(plane2_tex, in.uv1), vec3<f32>(0.2126, 0.7152, 0.0722)), dot(plane_bilinear(plane3_tex, in.uv1), vec3<f32>(0.2126, 0.7152, 0.0722)));
            }
            if (dot(dir, dir) > 0.0) {
                direction_colour = 0.5 + 0.5 * normalize(dir);
            }
        }
    } else if (draw.lightmap == 2u) {
        lm = in.color.rgb;
    }
    var emission = vec3<f32>(0.0);
    if (front) {
        emission = draw.emission.rgb * emissive;
    }

    var c = vec3<f32>(0.0);
    if (frame.mode == 1u) {
        if (lit) {
            c = lm;
        }
    } else if (frame.mode == 2u) {
        c = base.rgb;
    } else if (frame.mode == 5u) {
        c = direction_colour;
    } else {
        if (lit) {
            c = base.rgb * lm;
        }
        c = c + emission;
    }

    if (draw.lightmap == 1u && (frame.mode == 3u || frame.mode == 4u)) {
        let p = vec2<i32>(floor(texel));
        let m = mask_at(p);
        if (frame.mode == 3u) {
            // Texel grid: a line where the texel coordinate crosses an integer, faded out where
            // texels are under about 4 pixels wide so that a dense grid does not wash out.
            let f = fract(texel);
            let fade = clamp(1.0 - 4.0 * max(texel_width.x, texel_width.y), 0.0, 1.0);
            if (any(f < texel_width)) {
                c = mix(c, vec3<f32>(1.0), 0.5 * fade);
            }
            // Chart borders: a covered texel with an uncovered 4-neighbour.
            if (draw.has_mask != 0u && m > 0.25) {
                let n = min(min(mask_at(p + vec2<i32>(1, 0)), mask_at(p - vec2<i32>(1, 0))), min(mask_at(p + vec2<i32>(0, 1)), mask_at(p - vec2<i32>(0, 1))));
                if (n < 0.25) {
                    c = vec3<f32>(1.0, 0.45, 0.0);
                }
            }
        } else if (draw.has_mask != 0u) {
            if (m > 0.25 && m < 0.75) {
                // Covered, but every sample was invalid: the value is dilated from neighbours.
                c = vec3<f32>(1.0, 0.0, 1.0);
            } else if (m < 0.25) {
                // Not covered: bilinear filtering reads padding here.
                c = mix(c, vec3<f32>(0.0, 1.0, 1.0), 0.6);
            }
        }
    }
    return vec4<f32>(c, alpha);
}

// ---- Tone map pass: HDR target to the output view. ----

struct Tone {
    // Linear multiplier (2^EV).
    exposure: f32,
    // 1: Reinhard x / (1 + x) before the clip.
    reinhard: u32,
    // 1: apply the sRGB transfer here (the target is a UNORM, not an sRGB, format).
    encode_srgb: u32,
    // 1: copy linear values unchanged (for reading the radiance back).
    passthrough: u32,
};
@group(0) @binding(0) var<uniform> tone: Tone;
@group(0) @binding(1) var hdr_tex: texture_2d<f32>;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32(i32(i & 1u) * 4 - 1);
    let y = f32(i32(i >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

fn srgb_encode(c: f32) -> f32 {
    if (c <= 0.0031308) {
        return 12.92 * c;
    }
    return 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}

@fragment
fn fs_tone(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let h = textureLoad(hdr_tex, vec2<i32>(pos.xy), 0);
    if (tone.passthrough != 0u) {
        return vec4<f32>(h.rgb, 1.0);
    }
    var x = max(h.rgb * tone.exposure, vec3<f32>(0.0));
    if (tone.reinhard != 0u) {
        x = x / (vec3<f32>(1.0) + x);
    }
    x = clamp(x, vec3<f32>(0.0), vec3<f32>(1.0));
    if (tone.encode_srgb != 0u) {
        x = vec3<f32>(srgb_encode(x.r), srgb_encode(x.g), srgb_encode(x.b));
    }
    return vec4<f32>(x, 1.0);
}
