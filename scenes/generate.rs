//! Generates the bundled scenes in `scenes/`, so their geometry is reviewable as code.
//!
//! Run: `cargo run --release --example generate_scenes` (writes `scenes/*.gltf` + `.bin`).

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use lightbake_geometry::normalmap::{encode_normal, height_to_normal, NormalMapOptions};
use lightbake_scene::*;
use std::path::Path;

struct B {
    s: Scene,
}

impl B {
    fn new() -> Self {
        B { s: Scene::default() }
    }
    fn material(&mut self, name: &str, albedo: Vec3, emission: Vec3) -> usize {
        // glTF factors are limited to [0, 1]: the strength carries the rest.
        let peak = emission.max_element().max(1.0);
        self.s.materials.push(Material {
            name: name.into(),
            base_color_factor: albedo.extend(1.0),
            emissive_factor: emission / peak,
            emissive_strength: peak,
            ..Default::default()
        });
        self.s.materials.len() - 1
    }
    fn mesh(&mut self, name: &str, quads: &[[Vec3; 4]], material: usize) -> MeshId {
        let (mut p, mut n, mut uv, mut idx) = (vec![], vec![], vec![], vec![]);
        for q in quads {
            let base = p.len() as u32;
            let nrm = (q[1] - q[0]).cross(q[2] - q[0]).normalize();
            let (u_len, v_len) = ((q[1] - q[0]).length(), (q[3] - q[0]).length());
            for (k, c) in q.iter().enumerate() {
                p.push(*c);
                n.push(nrm);
                let (su, sv) = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)][k];
                uv.push(Vec2::new(su * u_len, sv * v_len));
            }
            idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        }
        self.s.meshes.push(Mesh {
            name: name.into(),
            gltf_mesh: self.s.meshes.len(),
            gltf_primitive: 0,
            positions: p,
            normals: n,
            tangents: None,
            uv0: Some(uv),
            uv1: None,
            colors: None,
            indices: idx,
            material: MaterialId(material),
            lightmap: None,
            lightmap_directional: None,
        });
        MeshId(self.s.meshes.len() - 1)
    }
    fn place(&mut self, mesh: MeshId, name: &str, world: Mat4) {
        let node = self.s.instances.len();
        let i = Instance::new(&self.s.meshes[mesh.0], mesh, node, name.into(), world).unwrap();
        self.s.instances.push(i);
    }
    fn camera(&mut self, eye: Vec3, target: Vec3, yfov_deg: f32) {
        // glTF cameras look down -Z with +Y up.
        let fwd = (target - eye).normalize();
        let right = fwd.cross(Vec3::Y).normalize();
        let up = right.cross(fwd);
        let world_from_camera =
            Mat4::from_cols(right.extend(0.0), up.extend(0.0), (-fwd).extend(0.0), eye.extend(1.0));
        self.s.cameras.push(Camera {
            name: "camera".into(),
            yfov: yfov_deg.to_radians(),
            aspect_ratio: Some(1.0),
            znear: 0.01,
            zfar: None,
            world_from_camera,
            node: 0,
        });
    }
    fn write(&self, path: &Path) {
        write_gltf(&self.s, None, path).unwrap();
        println!("wrote {}", path.display());
    }
}

/// Orients a quad so its normal points towards `towards` (a point).
fn facing(q: [Vec3; 4], towards: Vec3) -> [Vec3; 4] {
    let n = (q[1] - q[0]).cross(q[2] - q[0]);
    let c = (q[0] + q[2]) * 0.5;
    if n.dot(towards - c) >= 0.0 {
        q
    } else {
        [q[0], q[3], q[2], q[1]]
    }
}

/// The faces of a box (8 corners given as in the Cornell data: 4 bottom, 4 top), outward.
fn block(bottom: [Vec3; 4], top: [Vec3; 4]) -> Vec<[Vec3; 4]> {
    let c = (bottom.iter().chain(top.iter()).copied().sum::<Vec3>()) / 8.0;
    let away = |q: [Vec3; 4]| {
        let f = (q[0] + q[2]) * 0.5;
        facing(q, f + (f - c))
    };
    let mut faces = vec![away(top), away(bottom)];
    for i in 0..4 {
        let j = (i + 1) % 4;
        faces.push(away([bottom[i], bottom[j], top[j], top[i]]));
    }
    faces
}

fn axis_box(lo: Vec3, hi: Vec3) -> Vec<[Vec3; 4]> {
    let b = [
        Vec3::new(lo.x, lo.y, lo.z),
        Vec3::new(hi.x, lo.y, lo.z),
        Vec3::new(hi.x, lo.y, hi.z),
        Vec3::new(lo.x, lo.y, hi.z),
    ];
    let t = b.map(|p| Vec3::new(p.x, hi.y, p.z));
    block(b, t)
}

/// The Cornell box from its published measured data (Cornell Program of Computer Graphics),
/// millimetres to metres; Mitsuba's RGB albedos and lamp radiance (17, 12, 4).
fn cornell(path: &Path) {
    let mut b = B::new();
    let mm = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * 0.001;
    let white = b.material("white", Vec3::new(0.725, 0.71, 0.68), Vec3::ZERO);
    let red = b.material("red", Vec3::new(0.63, 0.065, 0.05), Vec3::ZERO);
    let green = b.material("green", Vec3::new(0.14, 0.45, 0.091), Vec3::ZERO);
    let light = b.material("light", Vec3::splat(0.78), Vec3::new(17.0, 12.0, 4.0));
    let inside = mm(278.0, 274.4, 279.6);
    let q = |a: Vec3, b2: Vec3, c: Vec3, d: Vec3| facing([a, b2, c, d], inside);
    let floor =
        q(mm(552.8, 0.0, 0.0), mm(0.0, 0.0, 0.0), mm(0.0, 0.0, 559.2), mm(549.6, 0.0, 559.2));
    let ceiling = q(
        mm(556.0, 548.8, 0.0),
        mm(556.0, 548.8, 559.2),
        mm(0.0, 548.8, 559.2),
        mm(0.0, 548.8, 0.0),
    );
    let back = q(
        mm(549.6, 0.0, 559.2),
        mm(0.0, 0.0, 559.2),
        mm(0.0, 548.8, 559.2),
        mm(556.0, 548.8, 559.2),
    );
    let green_wall =
        q(mm(0.0, 0.0, 559.2), mm(0.0, 0.0, 0.0), mm(0.0, 548.8, 0.0), mm(0.0, 548.8, 559.2));
    let red_wall = q(
        mm(552.8, 0.0, 0.0),
        mm(549.6, 0.0, 559.2),
        mm(556.0, 548.8, 559.2),
        mm(556.0, 548.8, 0.0),
    );
    // The lamp sits 0.1 mm under the ceiling, facing down.
    let lamp = facing(
        [
            mm(343.0, 548.7, 227.0),
            mm(343.0, 548.7, 332.0),
            mm(213.0, 548.7, 332.0),
            mm(213.0, 548.7, 227.0),
        ],
        mm(278.0, 0.0, 279.6),
    );
    let m = b.mesh("white_walls", &[floor, ceiling, back], white);
    b.place(m, "white_walls", Mat4::IDENTITY);
    let m = b.mesh("red_wall", &[red_wall], red);
    b.place(m, "red_wall", Mat4::IDENTITY);
    let m = b.mesh("green_wall", &[green_wall], green);
    b.place(m, "green_wall", Mat4::IDENTITY);
    let m = b.mesh("light", &[lamp], light);
    b.place(m, "light", Mat4::IDENTITY);
    // The published blocks have no bottom faces (they would lie on the floor, unseen).
    let without_bottom = |mut faces: Vec<[Vec3; 4]>| {
        faces.remove(1);
        faces
    };
    let blocks = [
        ("short_block", [(130.0, 65.0), (82.0, 225.0), (240.0, 272.0), (290.0, 114.0)], 165.0),
        ("tall_block", [(423.0, 247.0), (265.0, 296.0), (314.0, 456.0), (472.0, 406.0)], 330.0),
    ];
    for (name, xz, height) in blocks {
        let faces = without_bottom(block(
            xz.map(|(x, z)| mm(x, 0.0, z)),
            xz.map(|(x, z)| mm(x, height, z)),
        ));
        let m = b.mesh(name, &faces, white);
        b.place(m, name, Mat4::IDENTITY);
    }
    b.camera(mm(278.0, 273.0, -800.0), mm(278.0, 273.0, -799.0), 39.3077);
    b.write(path);
}

/// A 4 x 3 x 5 m room with a window in the +X wall, lit by a low sun and a blue sky.
fn sunroom(path: &Path) {
    let mut b = B::new();
    let wall = b.material("plaster", Vec3::splat(0.7), Vec3::ZERO);
    let floor_m = b.material("wood", Vec3::new(0.45, 0.3, 0.18), Vec3::ZERO);
    let sofa = b.material("sofa", Vec3::new(0.2, 0.3, 0.5), Vec3::ZERO);
    let (w, h, d) = (4.0f32, 3.0f32, 5.0f32);
    let inside = Vec3::new(w / 2.0, h / 2.0, d / 2.0);
    let q = |a: Vec3, b2: Vec3, c: Vec3, e: Vec3| facing([a, b2, c, e], inside);
    let v = Vec3::new;
    let floor = q(v(0.0, 0.0, 0.0), v(w, 0.0, 0.0), v(w, 0.0, d), v(0.0, 0.0, d));
    let mut walls = vec![
        q(v(0.0, h, 0.0), v(w, h, 0.0), v(w, h, d), v(0.0, h, d)),
        q(v(0.0, 0.0, 0.0), v(0.0, h, 0.0), v(0.0, h, d), v(0.0, 0.0, d)),
        q(v(0.0, 0.0, 0.0), v(w, 0.0, 0.0), v(w, h, 0.0), v(0.0, h, 0.0)),
        q(v(0.0, 0.0, d), v(w, 0.0, d), v(w, h, d), v(0.0, h, d)),
    ];
    // +X wall with a window from z 1.5..3.5, y 0.8..2.3: four quads around the hole.
    let (z0, z1, y0, y1) = (1.5, 3.5, 0.8, 2.3);
    walls.push(q(v(w, 0.0, 0.0), v(w, 0.0, d), v(w, y0, d), v(w, y0, 0.0)));
    walls.push(q(v(w, y1, 0.0), v(w, y1, d), v(w, h, d), v(w, h, 0.0)));
    walls.push(q(v(w, y0, 0.0), v(w, y0, z0), v(w, y1, z0), v(w, y1, 0.0)));
    walls.push(q(v(w, y0, z1), v(w, y0, d), v(w, y1, d), v(w, y1, z1)));
    let m = b.mesh("walls", &walls, wall);
    b.place(m, "walls", Mat4::IDENTITY);
    let m = b.mesh("floor", &[floor], floor_m);
    b.place(m, "floor", Mat4::IDENTITY);
    let m = b.mesh("sofa", &axis_box(v(0.4, 0.0, 1.5), v(1.3, 0.8, 3.5)), sofa);
    b.place(m, "sofa", Mat4::IDENTITY);
    let m = b.mesh("table", &axis_box(v(2.0, 0.0, 2.2), v(2.6, 0.5, 2.8)), wall);
    b.place(m, "table", Mat4::IDENTITY);
    b.s.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.00935 },
        color: Vec3::new(1.0, 0.95, 0.85),
        intensity: 4.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(-1.0, -0.6, 0.25).normalize(),
        node: 0,
    });
    b.s.sky = Some(Vec3::new(0.2, 0.3, 0.5));
    b.camera(v(0.3, 1.6, 4.7), v(3.0, 0.9, 1.8), 60.0);
    b.write(path);
}

/// Crates and pillars instanced on a ground plane, with non-uniform scales and a mirrored copy.
fn instances(path: &Path) {
    let mut b = B::new();
    let ground = b.material("ground", Vec3::splat(0.5), Vec3::ZERO);
    let crate_m = b.material("crate", Vec3::new(0.6, 0.45, 0.25), Vec3::ZERO);
    let stone = b.material("stone", Vec3::splat(0.65), Vec3::ZERO);
    let g = b.mesh(
        "ground",
        &[facing(
            [
                Vec3::new(-10.0, 0.0, -10.0),
                Vec3::new(10.0, 0.0, -10.0),
                Vec3::new(10.0, 0.0, 10.0),
                Vec3::new(-10.0, 0.0, 10.0),
            ],
            Vec3::Y * 10.0,
        )],
        ground,
    );
    b.place(g, "ground", Mat4::IDENTITY);
    let crate_mesh =
        b.mesh("crate", &axis_box(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5)), crate_m);
    let pillar = b.mesh(
        "pillar",
        &axis_box(Vec3::new(-0.25, 0.0, -0.25), Vec3::new(0.25, 3.0, 0.25)),
        stone,
    );
    for i in 0..4 {
        for j in 0..3 {
            let pos = Vec3::new(-6.0 + 4.0 * i as f32, 0.0, -4.0 + 4.0 * j as f32);
            let scale = Vec3::new(1.0 + 0.3 * i as f32, 0.6 + 0.2 * j as f32, 1.0);
            let rot = Quat::from_rotation_y(0.4 * (i * 3 + j) as f32);
            b.place(
                crate_mesh,
                &format!("crate_{i}_{j}"),
                Mat4::from_scale_rotation_translation(scale, rot, pos),
            );
            b.place(
                pillar,
                &format!("pillar_{i}_{j}"),
                Mat4::from_translation(pos + Vec3::new(1.5, 0.0, 1.5)),
            );
        }
    }
    // A mirrored instance (negative determinant).
    b.place(
        crate_mesh,
        "crate_mirrored",
        Mat4::from_scale_rotation_translation(
            Vec3::new(-1.2, 1.0, 1.0),
            Quat::IDENTITY,
            Vec3::new(7.0, 0.0, 6.0),
        ),
    );
    b.s.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 5.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.4, -1.0, 0.3).normalize(),
        node: 0,
    });
    b.s.sky = Some(Vec3::new(0.3, 0.45, 0.7));
    b.camera(Vec3::new(0.0, 9.0, 16.0), Vec3::new(0.0, 0.0, 0.0), 50.0);
    b.write(path);
}

/// A storage yard: 48 identical crates in a grid, far enough apart that most see the same
/// sky, sun and ground: the scene where a palette of light maps pays.
fn palette(path: &Path) {
    let mut b = B::new();
    let ground = b.material("ground", Vec3::splat(0.4), Vec3::ZERO);
    let crate_m = b.material("crate", Vec3::new(0.6, 0.45, 0.25), Vec3::ZERO);
    let g = b.mesh(
        "ground",
        &[facing(
            [
                Vec3::new(-25.0, 0.0, -19.0),
                Vec3::new(25.0, 0.0, -19.0),
                Vec3::new(25.0, 0.0, 19.0),
                Vec3::new(-25.0, 0.0, 19.0),
            ],
            Vec3::Y * 10.0,
        )],
        ground,
    );
    b.place(g, "ground", Mat4::IDENTITY);
    let crate_mesh =
        b.mesh("crate", &axis_box(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0)), crate_m);
    for i in 0..8 {
        for j in 0..6 {
            let pos = Vec3::new(-21.0 + 6.0 * i as f32, 0.0, -15.0 + 6.0 * j as f32);
            b.place(crate_mesh, &format!("crate_{i}_{j}"), Mat4::from_translation(pos));
        }
    }
    b.s.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 3.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
        node: 0,
    });
    b.s.sky = Some(Vec3::new(0.3, 0.4, 0.6));
    b.camera(Vec3::new(0.0, 14.0, 30.0), Vec3::new(0.0, 0.0, 0.0), 55.0);
    b.write(path);
}

fn png(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
    let mut img = image::RgbaImage::new(w, h);
    for (x, y, p) in img.enumerate_pixels_mut() {
        p.0 = f(x, y);
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png).unwrap();
    buf.into_inner()
}

fn texture(b: &mut B, name: &str, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> TextureId {
    let encoded = png(w, h, &f);
    let rgba8 = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
    b.s.textures.push(Texture {
        name: name.into(),
        width: w,
        height: h,
        rgba8,
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Repeat,
        encoded,
        mime_type: "image/png".into(),
    });
    TextureId(b.s.textures.len() - 1)
}

/// A checker-textured floor and a normal-mapped (bumpy) wall under a grazing spot light.
fn textured(path: &Path) {
    let mut b = B::new();
    let checker = texture(&mut b, "checker", 64, 64, |x, y| {
        if ((x / 8) + (y / 8)) % 2 == 0 {
            [220, 220, 220, 255]
        } else {
            [60, 90, 140, 255]
        }
    });
    // Height map: smooth egg-crate bumps (slopes tilt normals by at most about 20 degrees, so
    // the camera never looks at a bump from below its perturbed normal, where Mitsuba's
    // normal-mapped BSDF turns black but a view-independent light map cannot); converted with
    // the lecture's differences.
    let (hw, hh) = (128u32, 128u32);
    let heights: Vec<f32> = (0..hw * hh)
        .map(|i| {
            let (x, y) = ((i % hw) as f32 / 16.0, (i / hw) as f32 / 16.0);
            0.5 + 0.5 * (x * std::f32::consts::TAU).cos() * (y * std::f32::consts::TAU).cos()
        })
        .collect();
    let normals = height_to_normal(
        &heights,
        hw as usize,
        hh as usize,
        &NormalMapOptions { strength: 2.0, ..Default::default() },
    );
    let nmap = texture(&mut b, "bumps_normal", hw, hh, |x, y| {
        let e = encode_normal(normals[(y * hw + x) as usize]);
        [e[0], e[1], e[2], 255]
    });
    b.s.materials.push(Material {
        name: "checker".into(),
        base_color_texture: Some(TextureRef { texture: checker, tex_coord: 0 }),
        ..Default::default()
    });
    let floor_m = b.s.materials.len() - 1;
    b.s.materials.push(Material {
        name: "bumpy_wall".into(),
        base_color_factor: Vec4::new(0.8, 0.78, 0.75, 1.0),
        normal_texture: Some(TextureRef { texture: nmap, tex_coord: 0 }),
        normal_scale: 1.0,
        ..Default::default()
    });
    let wall_m = b.s.materials.len() - 1;
    let f = b.mesh(
        "floor",
        &[facing(
            [
                Vec3::new(-2.0, 0.0, -2.0),
                Vec3::new(2.0, 0.0, -2.0),
                Vec3::new(2.0, 0.0, 2.0),
                Vec3::new(-2.0, 0.0, 2.0),
            ],
            Vec3::Y * 5.0,
        )],
        floor_m,
    );
    b.place(f, "floor", Mat4::IDENTITY);
    // The wall faces +Z with its texture unmirrored: u to the right (+X), v down (-Y), so
    // glTF's bitangent (decreasing v) is +Y, which is also Mitsuba's n x s.
    let w = b.mesh(
        "wall",
        &[[
            Vec3::new(-2.0, 0.0, -2.0),
            Vec3::new(2.0, 0.0, -2.0),
            Vec3::new(2.0, 2.5, -2.0),
            Vec3::new(-2.0, 2.5, -2.0),
        ]],
        wall_m,
    );
    {
        let m = b.s.meshes.last_mut().unwrap();
        m.uv0 = Some(vec![
            Vec2::new(0.0, 2.5),
            Vec2::new(4.0, 2.5),
            Vec2::new(4.0, 0.0),
            Vec2::new(0.0, 0.0),
        ]);
        assert!(m.normals[0].z > 0.99);
        // Ship the tangent frame (glTF's convention: bitangent towards decreasing v, as
        // MikkTSpace gives on (u, 1 - v)) so viewers need not generate one.
        let flipped: Vec<Vec2> =
            m.uv0.as_ref().unwrap().iter().map(|t| Vec2::new(t.x, 1.0 - t.y)).collect();
        let f = lightbake_geometry::tangent::compute_tangents(
            &m.positions,
            &m.normals,
            Some(&flipped),
            &m.indices,
            lightbake_geometry::tangent::TangentMethod::Lengyel,
        );
        m.tangents = Some(f.tangents);
    }
    b.place(w, "wall", Mat4::IDENTITY);
    b.s.lights.push(Light {
        name: "grazing_spot".into(),
        // A narrow penumbra: glTF (squared, linear in cos) and Mitsuba (linear in angle) differ there.
        kind: LightKind::Spot { inner_cone_angle: 0.76, outer_cone_angle: 0.8 },
        color: Vec3::new(1.0, 0.9, 0.8),
        intensity: 20.0,
        range: None,
        position: Vec3::new(-1.8, 2.4, -1.7),
        direction: Vec3::new(1.0, -0.6, -0.05).normalize(),
        node: 0,
    });
    b.s.sky = Some(Vec3::splat(0.1));
    b.camera(Vec3::new(0.0, 1.5, 3.5), Vec3::new(0.0, 0.8, -1.0), 55.0);
    b.write(path);
}

/// A sunlit yard with a cut-out fence (`MASK`, its bars an alpha texture) and a dark
/// half-transparent awning (`BLEND`, alpha 0.5): the fence casts bars of shadow, the awning a
/// half shadow, whatever its colour (glTF's over operator).
fn cutouts(path: &Path) {
    let mut b = B::new();
    let v = Vec3::new;
    let ground = b.material("ground", Vec3::splat(0.6), Vec3::ZERO);
    let wall = b.material("wall", Vec3::new(0.7, 0.68, 0.62), Vec3::ZERO);
    // Vertical bars, 8 texels of 16 opaque; the texture repeats every metre of the fence.
    let bars = texture(&mut b, "fence bars", 64, 64, |x, _| {
        if x % 16 < 8 {
            [150, 100, 60, 255]
        } else {
            [150, 100, 60, 0]
        }
    });
    b.s.materials.push(Material {
        name: "fence".into(),
        base_color_factor: Vec4::ONE,
        base_color_texture: Some(TextureRef { texture: bars, tex_coord: 0 }),
        alpha_mode: AlphaMode::Mask,
        alpha_cutoff: 0.5,
        double_sided: true,
        ..Default::default()
    });
    let fence = b.s.materials.len() - 1;
    b.s.materials.push(Material {
        name: "awning".into(),
        base_color_factor: Vec4::new(0.05, 0.1, 0.3, 0.5),
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        ..Default::default()
    });
    let awning = b.s.materials.len() - 1;
    let m = b.mesh(
        "ground",
        &[facing(
            [v(-3.0, 0.0, -3.0), v(3.0, 0.0, -3.0), v(3.0, 0.0, 3.0), v(-3.0, 0.0, 3.0)],
            v(0.0, 1.0, 0.0),
        )],
        ground,
    );
    b.place(m, "ground", Mat4::IDENTITY);
    let m = b.mesh(
        "wall",
        &[facing(
            [v(-3.0, 0.0, -3.0), v(3.0, 0.0, -3.0), v(3.0, 2.5, -3.0), v(-3.0, 2.5, -3.0)],
            v(0.0, 1.0, 0.0),
        )],
        wall,
    );
    b.place(m, "wall", Mat4::IDENTITY);
    let m = b.mesh(
        "fence",
        &[[v(-2.5, 0.0, -1.0), v(-0.5, 0.0, -1.0), v(-0.5, 1.2, -1.0), v(-2.5, 1.2, -1.0)]],
        fence,
    );
    b.place(m, "fence", Mat4::IDENTITY);
    let m = b.mesh(
        "awning",
        &[facing(
            [v(0.5, 1.4, -1.5), v(2.5, 1.4, -1.5), v(2.5, 1.4, 0.0), v(0.5, 1.4, 0.0)],
            // Facing up: the light map of a two-sided sheet holds its front side's light, and
            // the camera looks at its top.
            v(1.5, 10.0, -0.75),
        )],
        awning,
    );
    b.place(m, "awning", Mat4::IDENTITY);
    b.s.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::new(1.0, 0.95, 0.85),
        intensity: 3.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.3, -1.0, 0.5).normalize(),
        node: 0,
    });
    b.s.sky = Some(Vec3::new(0.2, 0.3, 0.5));
    b.camera(v(0.0, 3.2, 4.2), v(0.0, 0.3, -0.8), 55.0);
    b.write(path);
}

/// `generate_scenes [NAME...]`: the named scenes (default: all of them).
fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scenes: [(&str, fn(&Path)); 6] = [
        ("cornell_box", cornell),
        ("sunroom", sunroom),
        ("instances", instances),
        ("textured", textured),
        ("palette", palette),
        ("cutouts", cutouts),
    ];
    let asked: Vec<String> = std::env::args().skip(1).collect();
    for (name, make) in scenes {
        if asked.is_empty() || asked.iter().any(|a| a == name) {
            make(&dir.join(format!("{name}.gltf")));
        }
    }
}
