//! Stochastic transparency against closed forms: stacked blended layers between a sun and a
//! floor pass the product of their transmittances. `BLEND` alpha is coverage (glTF's over
//! operator: the uncovered part passes untinted, whatever the colour); only
//! `KHR_materials_transmission` tints by the base colour.

mod common;
use common::*;
use glam::{Vec3, Vec4};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, DenoiseMode};

/// A black 1 x 1 m floor under `layers` 3 x 3 m sheets at heights 1, 2, 3 (material `m`
/// each), under a sun straight down of irradiance 2: the floor's mean E / pi, RGB.
fn floor_under(layers: usize, m: Material) -> Vec3 {
    let mut b = Builder::new();
    let floor = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-0.5, 0.5, -0.5, 0.5, 0.0, floor, true);
    let sheet = b.material(m);
    for k in 0..layers {
        b.floor(-1.5, 1.5, -1.5, 1.5, 1.0 + k as f32, sheet, true);
    }
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 2.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::NEG_Y,
        node: 0,
    });
    // Direct light only (the sheets' own reflection would add to the floor), the raw
    // estimator (no denoiser).
    let opts = BakeOptions {
        samples: Some(256),
        density: Density::TexelsPerUnit(32.0),
        bounces: Some(0),
        denoise: DenoiseMode::Off,
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    let p = &r.pages[r.layout.instances[0].page];
    let (mut s, mut n) = (Vec3::ZERO, 0);
    // The floor is instance 0: its texels are the ones its triangles cover (the sheets have
    // their own charts; pick the floor's by its light-map UV footprint).
    let iu = &r.layout.instances[0];
    let (lo, hi) = iu
        .uv_texels
        .iter()
        .fold((glam::Vec2::splat(f32::INFINITY), glam::Vec2::ZERO), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    for y in lo.y as u32..hi.y as u32 {
        for x in lo.x as u32..hi.x as u32 {
            let i = (y * p.width + x) as usize;
            if p.valid(i) {
                s += p.value[i];
                n += 1;
            }
        }
    }
    assert!(n > 500, "{n} floor texels");
    s / n as f32
}

#[test]
fn stacked_half_transparent_layers_pass_half_a_quarter_an_eighth_black_or_white() {
    // Each sheet: BLEND, alpha 0.5. One draw per hit: k sheets pass (1/2)^k of the sun,
    // E / pi = 2 / pi (1/2)^k, and the sheet's colour does not matter: black and white sheets
    // cast the same shadow (a tinted rule passed nothing through black sheets). The estimator
    // is a Bernoulli mean over ~1000 texels x 256 samples: at (1/2)^3 its relative standard
    // error is sqrt(7 / 2.6e5) = 0.5%, so 2% is four standard errors. (One draw per ray
    // passed 1/2 whatever k.)
    let open = 2.0 / std::f32::consts::PI;
    for colour in [Vec3::ONE, Vec3::ZERO] {
        let sheet = Material {
            base_color_factor: colour.extend(0.5),
            alpha_mode: AlphaMode::Blend,
            double_sided: true,
            ..Default::default()
        };
        for k in 1..=3 {
            let got = floor_under(k, sheet.clone());
            let want = open * 0.5f32.powi(k as i32);
            eprintln!("{k} layers of colour {colour}: {got:.5} vs {want:.5}");
            assert!(
                ((got - want).abs() / want).max_element() < 0.02,
                "{k} layers of alpha 0.5, colour {colour}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn transmitted_light_takes_the_colour_of_the_sheets_and_blended_light_does_not() {
    let open = 2.0 / std::f32::consts::PI;
    // BLEND: the uncovered 1 - alpha passes untinted; two sheets square it.
    let c = Vec3::new(1.0, 0.5, 0.25);
    let blend = Material {
        base_color_factor: c.extend(0.5),
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        ..Default::default()
    };
    // KHR_materials_transmission on an opaque sheet: transmission x baseColor.
    let glass = Material {
        base_color_factor: Vec4::new(0.5, 1.0, 1.0, 1.0),
        transmission: 0.8,
        double_sided: true,
        ..Default::default()
    };
    // Both: a blended transmissive sheet passes (1 - alpha) + alpha x transmission x baseColor.
    let blended_glass = Material {
        base_color_factor: Vec4::new(0.5, 1.0, 1.0, 0.5),
        alpha_mode: AlphaMode::Blend,
        transmission: 0.8,
        double_sided: true,
        ..Default::default()
    };
    for (name, m, layers, want) in [
        ("blend x1", blend.clone(), 1, Vec3::splat(0.5) * open),
        ("blend x2", blend, 2, Vec3::splat(0.25) * open),
        ("transmission x1", glass, 1, Vec3::new(0.5, 1.0, 1.0) * 0.8 * open),
        (
            "blend + transmission x1",
            blended_glass,
            1,
            (Vec3::splat(0.5) + 0.5 * 0.8 * Vec3::new(0.5, 1.0, 1.0)) * open,
        ),
    ] {
        let got = floor_under(layers, m);
        eprintln!("{name}: {got:.5} vs {want:.5}");
        // As above: at most a 1/4 pass rate here, relative standard error under 0.4%: 3% is
        // several of them.
        assert!(((got - want).abs() / want).max_element() < 0.03, "{name}: {got} vs {want}");
    }
}
