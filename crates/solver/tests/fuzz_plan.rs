//! Property-based fuzzing (proptest, a bounded number of cases so CI time is fixed) of the
//! effect plan and a whole bake over random small scenes: random triangles (slivers and
//! degenerate ones included), albedos from 0 to 1.5, emitters, and lights of every kind placed
//! anywhere, on surfaces included, with intensities from 0 to 1e20. Every case must bake
//! without panicking to finite, non-negative light maps.

mod common;
use common::*;
use glam::{Mat4, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::BakeOptions;
use proptest::prelude::*;

fn v3() -> impl Strategy<Value = Vec3> {
    (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn light() -> impl Strategy<Value = Light> {
    (
        0u8..3,
        v3(),
        v3(),
        prop_oneof![Just(0.0f32), 0.0f32..100.0, Just(1e20f32)],
        0.0f32..1.5,
        0.0f32..0.2,
    )
        .prop_map(|(k, p, d, i, a, sun)| Light {
            name: "l".into(),
            kind: match k {
                0 => LightKind::Point,
                1 => LightKind::Spot { inner_cone_angle: a * 0.5, outer_cone_angle: a.max(0.01) },
                _ => LightKind::Directional { angular_diameter: sun },
            },
            color: Vec3::ONE,
            intensity: i,
            range: None,
            position: p,
            direction: d.normalize_or(Vec3::NEG_Y),
            node: 0,
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_scenes_bake_to_finite_light_maps(
        quads in prop::collection::vec((v3(), v3(), v3(), 0.0f32..1.5, prop_oneof![Just(0.0f32), 0.0f32..10.0], any::<bool>()), 1..6),
        lights in prop::collection::vec(light(), 0..3),
        sky in prop_oneof![Just(None), (0.0f32..2.0).prop_map(|s| Some(Vec3::splat(s)))],
        bounces in 0u32..3,
        radiosity in any::<bool>(),
    ) {
        let mut b = Builder::new();
        for (a, u, v, albedo, emission, double_sided) in &quads {
            let m = b.material(Material { double_sided: *double_sided, ..mat(*albedo, Vec3::splat(*emission)) });
            b.add(quad_mesh("q", [*a, *a + *u, *a + *u + *v, *a + *v], m), Mat4::IDENTITY);
        }
        b.scene.lights = lights;
        let opts = BakeOptions {
            samples: Some(2),
            density: Density::TexelBudget(512),
            bounces: Some(bounces),
            sky,
            solver: if radiosity { lightbake_solver::integrator::Solver::Radiosity } else { lightbake_solver::integrator::Solver::Path },
            ..Default::default()
        };
        let hooks = lightbake_solver::integrator::Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: lightbake_solver::bake::no_cancel() };
        match lightbake_solver::bake::bake(&b.scene, &opts, &hooks) {
            Ok(r) => {
                for p in &r.pages {
                    prop_assert!(p.value.iter().all(|v| v.is_finite() && v.min_element() >= 0.0));
                    prop_assert!(p.variance.iter().all(|v| v.is_finite() && *v >= 0.0));
                }
                // A non-finite sample is left out of its texel: the count is what shows it.
                prop_assert_eq!(r.rays.non_finite.total(), 0, "non-finite samples {:?}", r.rays.non_finite);
                prop_assert!(r.plan.bounces <= 256);
            }
            // Degenerate scenes may be refused, but only with an error, never a panic.
            Err(e) => { eprintln!("refused: {e}"); prop_assert!(!e.to_string().is_empty()) }
        }
    }
}
