//! Procedural meshes for tests and benchmarks: the kinds of mesh xatlas is measured on (cube,
//! icosphere, torus, capped cylinder, room with boxes, noisy terrain, an open noisy scan) and a
//! corpus of defect-named meshes, each the smallest mesh that shows one defect.

use glam::Vec3;

/// A triangle mesh: positions and a counter-clockwise triangle list.
#[derive(Clone, Debug, PartialEq)]
pub struct TestMesh {
    /// Name, used in test and benchmark output.
    pub name: &'static str,
    /// Positions, metres.
    pub positions: Vec<Vec3>,
    /// Triangle list.
    pub indices: Vec<u32>,
}

fn hash(i: u32) -> f32 {
    let mut x = i.wrapping_mul(0x9E37_79B9) ^ 0x85EB_CA6B;
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    (x & 0xFFFF) as f32 / 65535.0
}

fn quad(idx: &mut Vec<u32>, a: u32, b: u32, c: u32, d: u32) {
    idx.extend([a, b, c, a, c, d]);
}

/// A unit cube, 24 vertices (split at the edges, as exporters write them).
pub fn cube() -> TestMesh {
    let (mut p, mut idx) = (Vec::new(), Vec::new());
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::Y, Vec3::X),
    ];
    for (n, u, v) in faces {
        let b = p.len() as u32;
        for (su, sv) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
            p.push(n * 0.5 + u * su + v * sv);
        }
        if u.cross(v).dot(n) > 0.0 {
            quad(&mut idx, b, b + 1, b + 2, b + 3)
        } else {
            quad(&mut idx, b, b + 3, b + 2, b + 1)
        }
    }
    TestMesh { name: "cube", positions: p, indices: idx }
}

/// An icosphere of radius 1 after `subdivisions` 4-way splits (5 gives 20480 triangles).
pub fn icosphere(subdivisions: u32) -> TestMesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::HashMap::new();
        let mut m = |a: u32, b: u32, p: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a as usize] + p[b as usize]) * 0.5).normalize());
                p.len() as u32 - 1
            })
        };
        let mut nf = Vec::with_capacity(f.len() * 4);
        for [a, b, c] in f {
            let (ab, bc, ca) = (m(a, b, &mut p), m(b, c, &mut p), m(c, a, &mut p));
            nf.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    TestMesh { name: "icosphere", positions: p, indices: f.into_iter().flatten().collect() }
}

/// A grid-parameterised surface of `nu x nv` quads; `closed_u`/`closed_v` weld the seam.
fn grid(
    name: &'static str,
    nu: u32,
    nv: u32,
    closed_u: bool,
    closed_v: bool,
    f: impl Fn(f32, f32) -> Vec3,
) -> TestMesh {
    let (cu, cv) = (if closed_u { nu } else { nu + 1 }, if closed_v { nv } else { nv + 1 });
    let mut p = Vec::with_capacity((cu * cv) as usize);
    for j in 0..cv {
        for i in 0..cu {
            p.push(f(i as f32 / nu as f32, j as f32 / nv as f32));
        }
    }
    let id = |i: u32, j: u32| (j % cv) * cu + (i % cu);
    let mut idx = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            quad(&mut idx, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
        }
    }
    TestMesh { name, positions: p, indices: idx }
}

/// A torus (major radius 1, minor 0.35), 64 x 32 quads.
pub fn torus() -> TestMesh {
    grid("torus", 64, 32, true, true, |u, v| {
        let (a, b) = (u * std::f32::consts::TAU, v * std::f32::consts::TAU);
        let r = 1.0 + 0.35 * b.cos();
        Vec3::new(r * a.cos(), 0.35 * b.sin(), -r * a.sin())
    })
}

/// A capped cylinder (radius 0.5, height 2), 48 segments.
pub fn capped_cylinder() -> TestMesh {
    let mut m = grid("capped_cylinder", 48, 8, true, false, |u, v| {
        let a = u * std::f32::consts::TAU;
        Vec3::new(0.5 * a.cos(), 2.0 * v, -0.5 * a.sin())
    });
    for (y, up) in [(0.0f32, false), (2.0, true)] {
        let c = m.positions.len() as u32;
        m.positions.push(Vec3::new(0.0, y, 0.0));
        let b = m.positions.len() as u32;
        for i in 0..48 {
            let a = i as f32 / 48.0 * std::f32::consts::TAU;
            m.positions.push(Vec3::new(0.5 * a.cos(), y, -0.5 * a.sin()));
        }
        for i in 0..48 {
            let (x, z) = (b + i, b + (i + 1) % 48);
            if up {
                m.indices.extend([c, x, z])
            } else {
                m.indices.extend([c, z, x])
            }
        }
    }
    m
}

fn add_box(m: &mut TestMesh, lo: Vec3, hi: Vec3, inward: bool) {
    let c = cube();
    let b = m.positions.len() as u32;
    for q in &c.positions {
        m.positions.push(lo + (*q + Vec3::splat(0.5)) * (hi - lo));
    }
    for t in c.indices.chunks_exact(3) {
        if inward {
            m.indices.extend([b + t[0], b + t[2], b + t[1]])
        } else {
            m.indices.extend([b + t[0], b + t[1], b + t[2]])
        }
    }
}

/// A 6 x 3 x 5 m room (faces inward) with five boxes on the floor.
pub fn room_with_boxes() -> TestMesh {
    let mut m = TestMesh { name: "room_with_boxes", positions: vec![], indices: vec![] };
    add_box(&mut m, Vec3::ZERO, Vec3::new(6.0, 3.0, 5.0), true);
    for k in 0..5 {
        let x = 0.5 + k as f32 * 1.1;
        add_box(
            &mut m,
            Vec3::new(x, 0.0, 1.0 + 0.3 * k as f32),
            Vec3::new(x + 0.8, 0.4 + 0.3 * k as f32, 1.8 + 0.3 * k as f32),
            false,
        );
    }
    m
}

/// A `n x n`-quad height-field terrain with value noise (`n` = 128 in the xatlas comparison).
pub fn noisy_terrain(n: u32) -> TestMesh {
    grid("noisy_terrain", n, n, false, false, |u, v| {
        let (x, z) = (u * 32.0, v * 32.0);
        let (i, j) = ((u * n as f32) as u32, (v * n as f32) as u32);
        let h = 1.5 * (x * 0.3).sin() * (z * 0.25).cos() + 0.4 * hash(i * 7919 + j * 104_729);
        Vec3::new(x, h, z)
    })
}

/// An open, noisy scan-like surface: a hemisphere of `n x n/2` quads with radial noise and a
/// ragged open border (`n` = 224 gives about 100k triangles).
pub fn open_scan(n: u32) -> TestMesh {
    grid("open_scan", n, n / 2, true, false, |u, v| {
        let a = u * std::f32::consts::TAU;
        let e = v * 0.48 * std::f32::consts::PI;
        let (i, j) = ((u * n as f32) as u32, (v * (n / 2) as f32) as u32);
        let r = 1.0 + 0.01 * hash(i * 31 + j * 7919);
        Vec3::new(r * e.cos() * a.cos(), r * e.sin(), -r * e.cos() * a.sin())
    })
}

/// The defect-named corpus: each mesh exists to exercise one defect.
pub fn defect_corpus() -> Vec<TestMesh> {
    let v = Vec3::new;
    vec![
        // A good quad plus a triangle of zero area (all three vertices collinear).
        TestMesh {
            name: "zero_area_face",
            positions: vec![
                v(0.0, 0.0, 0.0),
                v(1.0, 0.0, 0.0),
                v(1.0, 0.0, 1.0),
                v(0.0, 0.0, 1.0),
                v(2.0, 0.0, 0.0),
                v(3.0, 0.0, 0.0),
                v(4.0, 0.0, 0.0),
            ],
            indices: vec![0, 2, 1, 0, 3, 2, 4, 5, 6],
        },
        // Two vertices at the same place (an edge of zero length).
        TestMesh {
            name: "degenerate_edge",
            positions: vec![v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0), v(1.0, 0.0, 1.0), v(1.0, 0.0, 0.0)],
            indices: vec![0, 2, 3, 1, 2, 0],
        },
        // Triangles thinner than 1e-6 of their length.
        TestMesh {
            name: "sliver",
            positions: vec![
                v(0.0, 0.0, 0.0),
                v(10.0, 0.0, 0.0),
                v(5.0, 0.0, 1e-6),
                v(0.0, 0.0, 1.0),
                v(10.0, 0.0, 1.0),
            ],
            indices: vec![0, 2, 1, 0, 3, 2, 2, 3, 4, 2, 4, 1],
        },
        // The same vertices repeated (unwelded soup).
        TestMesh {
            name: "duplicate_vertices",
            positions: vec![
                v(0.0, 0.0, 0.0),
                v(0.0, 0.0, 1.0),
                v(1.0, 0.0, 1.0),
                v(0.0, 0.0, 0.0),
                v(1.0, 0.0, 1.0),
                v(1.0, 0.0, 0.0),
            ],
            indices: vec![0, 1, 2, 3, 4, 5],
        },
        // Three faces sharing one edge (a fin).
        TestMesh {
            name: "non_manifold_edge",
            positions: vec![
                v(0.0, 0.0, 0.0),
                v(0.0, 0.0, 1.0),
                v(1.0, 0.0, 0.5),
                v(-1.0, 0.0, 0.5),
                v(0.0, 1.0, 0.5),
            ],
            indices: vec![0, 1, 2, 1, 0, 3, 0, 1, 4],
        },
        // Coincident faces (the same triangle twice) and a flipped copy.
        TestMesh {
            name: "coincident_faces",
            positions: vec![v(0.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(1.0, 0.0, 0.0)],
            indices: vec![0, 1, 2, 0, 1, 2, 0, 2, 1],
        },
        // A T-junction: a vertex in the middle of a neighbour's edge.
        TestMesh {
            name: "t_junction",
            positions: vec![
                v(0.0, 0.0, 0.0),
                v(2.0, 0.0, 0.0),
                v(1.0, 0.0, 1.0),
                v(0.0, 0.0, -1.0),
                v(1.0, 0.0, 0.0),
                v(2.0, 0.0, -1.0),
            ],
            indices: vec![0, 2, 1, 0, 4, 3, 4, 1, 5, 4, 5, 3],
        },
        // Far from the origin (10 km): precision of projection.
        TestMesh {
            name: "far_from_origin",
            positions: [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(1.0, 0.0, 1.0), v(0.0, 0.0, 1.0)]
                .iter()
                .map(|p| *p + v(1e4, 50.0, -1e4))
                .collect(),
            indices: vec![0, 2, 1, 0, 3, 2],
        },
        open_scan(24),
        boundary_fan_over_2pi(),
    ]
}

/// A fan of 60 thin triangles around a boundary vertex whose angles sum to 450 degrees (a
/// slowly rising helical cone, as the ragged border of a scan can be): every normal is within
/// a few degrees of +Y, so it is one chart, and any flattening that keeps the angles at the
/// centre (planar projection, LSCM) wraps the fan onto itself past 360 degrees, with no
/// triangle flipped and every overlapping pair sharing the centre vertex.
pub fn boundary_fan_over_2pi() -> TestMesh {
    let n = 60u32;
    let sweep = 2.5 * std::f32::consts::PI;
    let mut positions = vec![Vec3::ZERO];
    for k in 0..=n {
        let a = sweep * k as f32 / n as f32;
        positions.push(Vec3::new(a.cos(), 0.04 * a, -a.sin()));
    }
    let mut indices = Vec::new();
    for k in 0..n {
        indices.extend([0, k + 1, k + 2]);
    }
    TestMesh { name: "boundary_fan_over_2pi", positions, indices }
}
