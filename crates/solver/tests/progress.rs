//! The progress a bake reports: every stage states its total before it starts, and the units
//! it reports add up to exactly that total (so a bar reaches 100% when, and only when, the
//! stage is done), for the path solver with and without a target error, for radiosity, and
//! for vertex light maps.

use glam::Vec3;
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{bake, no_cancel, BakeOptions, DenoiseMode, Mode};
use lightbake_solver::integrator::{Hooks, Solver};
use lightbake_solver::progress::Recorder;

mod common;
use common::*;

fn scene() -> Scene {
    floor_box_point_light()
}

fn stages(opts: &BakeOptions) -> Vec<(String, u64, &'static str, u64)> {
    let rec = Recorder::default();
    let hooks = Hooks { progress: &rec, cancel: no_cancel() };
    bake(&scene(), opts, &hooks).expect("bake");
    rec.0.into_inner().unwrap()
}

fn base() -> BakeOptions {
    BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(10.0),
        sky: Some(Vec3::splat(0.4)),
        bounces: Some(2),
        adapt_density: false,
        ..Default::default()
    }
}

/// Every stage ends at its total; the names are what the README's captured run shows.
fn check(s: &[(String, u64, &'static str, u64)], must: &[&str]) {
    for (name, total, unit, done) in s {
        assert_eq!(done, total, "stage {name}: {done} of {total} {unit}");
    }
    for m in must {
        assert!(
            s.iter().any(|(n, ..)| n == m),
            "no stage {m:?} in {:?}",
            s.iter().map(|x| &x.0).collect::<Vec<_>>()
        );
    }
}

#[test]
fn path_stages_reach_their_totals() {
    let s = stages(&base());
    check(&s, &["unwrap", "bvh", "texels", "plan", "solve", "probe", "denoise", "dilate", "seams"]);
    // The solve's total is the samples asked for: 16 per covered texel.
    let (_, total, unit, _) = s.iter().find(|x| x.0 == "solve").unwrap();
    assert_eq!(*unit, "samples");
    assert_eq!(total % 16, 0, "{total}");
}

#[test]
fn adaptive_rounds_state_their_samples_before_they_start() {
    let s = stages(&BakeOptions {
        samples: Some(512),
        target_error: Some(0.02),
        denoise: DenoiseMode::Off,
        ..base()
    });
    check(&s, &["pilot", "round 1"]);
}

#[test]
fn radiosity_reports_each_bounce_and_vertex_maps_their_vertices() {
    let s = stages(&BakeOptions { solver: Solver::Radiosity, ..base() });
    check(&s, &["solve", "bounce 1", "bounce 2"]);
    let s = stages(&BakeOptions { mode: Mode::Vertex, ..base() });
    check(&s, &["bvh", "vertices"]);
}
