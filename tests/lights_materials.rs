//! Every light and material of the model through the GPU and the reference: fall-off
//! profiles against closed-form values, Warn flaps and cones, transparency, textures,
//! one- and two-sided faces, Blinn–Phong, and light culling.

mod support;

use bevy_ecs::prelude::*;
use engine::colour::srgb_to_linear;
use engine::lighting::ShadingMode;
use engine::limits::MAX_LIGHTS_PER_OBJECT;
use engine::metrics::{Masks, compare, compare_linear};
use engine::reference::render_reference;
use engine::render::shaders::LightKinds;
use engine::scene::{
    AddressMode, AmbientLight, Attenuation, Camera, ClearColour, DirectionalLight, Flaps, Material,
    Mesh, MeshHandle, MeshStore, PointLight, Projection, SpecularModel, SpotLight, Texture,
    TextureStore, Transform, WarnLight, new_world,
};
use engine::scene::{LightCulling, ObjectLights};
use glam::{DQuat, DVec3, UVec2, Vec3, Vec4};

fn world(ambient: f32) -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(ambient)));
    world.insert_resource(ClearColour(Vec3::ZERO));
    world
}

fn add_mesh(world: &mut World, mesh: Mesh) -> MeshHandle {
    world.resource_mut::<MeshStore>().add(mesh)
}

/// An orthographic camera 10 units above the origin looking straight down, `extent` world
/// units tall, so pixel (x, y) sees world point ((x + ½)/w·W − W/2, 0, (y + ½)/h·H − H/2).
fn top_down(world: &mut World, extent: f64, mode: ShadingMode) {
    world.spawn((
        Camera {
            projection: Projection::Orthographic {
                height: extent,
                near: 1.0,
                far: 20.0,
            },
            shading: mode.into(),
            ..Default::default()
        },
        Transform::from_xyz(0.0, 10.0, 0.0).looking_at(DVec3::ZERO, DVec3::NEG_Z),
    ));
}

fn diffuse_only(kd: f32) -> Material {
    Material {
        ka: Vec3::ZERO,
        kd: Vec3::splat(kd),
        ks: Vec3::ZERO,
        shininess: 1.0,
        ..Material::BASE
    }
}

const SIZE: UVec2 = UVec2::new(128, 128);
const EXTENT: f64 = 8.0;

/// World x of a pixel column under [`top_down`] (square image, so z likewise).
fn world_x(px: u32) -> f64 {
    (px as f64 + 0.5) / SIZE.x as f64 * EXTENT - EXTENT / 2.0
}

/// The GPU (linear target) and the reference along the centre row, against `expected(x, z)`.
fn assert_profile(name: &str, mut world: World, expected: impl Fn(f64, f64) -> f64) {
    let gpu = support::renderer()
        .render_linear(&mut world, SIZE)
        .expect("render");
    let reference = render_reference(&mut world, SIZE).expect("reference");
    let row = SIZE.y / 2;
    let z = world_x(row);
    let (mut worst_gpu, mut worst_ref, mut lit) = (0.0f64, 0.0f64, 0);
    for px in 0..SIZE.x {
        let i = (row * SIZE.x + px) as usize;
        let want = expected(world_x(px), z);
        lit += (want > 1e-3) as usize;
        worst_gpu = worst_gpu.max((gpu[i].x as f64 - want).abs());
        worst_ref = worst_ref.max((reference.colour[i].x - want).abs());
    }
    eprintln!(
        "{name}: largest error along the row: GPU {worst_gpu:.2e}, reference {worst_ref:.2e} ({lit} lit px)"
    );
    assert!(lit > 10, "{name}: the profile is dark");
    // The reference differs by the f32 rounding of the scene's coefficients (0.3 is not an f32),
    // a few 1e-9; the GPU's f32 lighting by a few 1e-8 here.
    assert!(worst_ref < 1e-7, "{name}: reference off by {worst_ref}");
    assert!(worst_gpu < 2e-6, "{name}: GPU off by {worst_gpu}");
}

/// A 20 × 20 plane, Phong-shaded from above, lit by whatever `light` spawns.
fn lit_plane(light: impl Bundle) -> World {
    let mut w = world(0.0);
    let plane = add_mesh(&mut w, Mesh::plane(20.0, 4));
    w.spawn((plane, diffuse_only(0.5), Transform::IDENTITY));
    w.spawn(light);
    top_down(&mut w, EXTENT, ShadingMode::Phong);
    w
}

#[test]
fn each_light_kind_falls_off_as_the_closed_form_says() {
    let (h, a) = (2.0, [0.5f64, 0.3, 0.2]);
    let att = Attenuation {
        a0: a[0] as f32,
        a1: a[1] as f32,
        a2: a[2] as f32,
    };
    let f_att = |d: f64| 1.0 / (a[0] + a[1] * d + a[2] * d * d);
    let above = Transform::from_xyz(0.0, h, 0.0).looking_at(DVec3::ZERO, DVec3::NEG_Z);
    // Point: kd · f_att(d) · N·L, with N·L = h / d.
    assert_profile(
        "point",
        lit_plane((
            PointLight {
                attenuation: att,
                ..Default::default()
            },
            above,
        )),
        |x, z| {
            let d = (x * x + z * z + h * h).sqrt();
            0.5 * f_att(d) * h / d
        },
    );
    // Directional, 60° from the vertical: kd · cos 60° everywhere.
    let slanted = Transform::IDENTITY.looking_at(DVec3::new(3f64.sqrt(), -1.0, 0.0), DVec3::Y);
    assert_profile(
        "directional",
        lit_plane((DirectionalLight::default(), slanted)),
        |_, _| 0.5 * 0.5,
    );
    // Spot, 30° cone, αc = 5: (−L·D)^5 = cos^5 inside, 0 outside.
    let spot = SpotLight {
        attenuation: att,
        cone_half_angle: 30f32.to_radians(),
        exponent: 5.0,
        ..Default::default()
    };
    assert_profile("spot", lit_plane((spot, above)), |x, z| {
        let d = (x * x + z * z + h * h).sqrt();
        let cos = h / d;
        if cos >= (30f32.to_radians().cos()) as f64 {
            0.5 * f_att(d) * cos.powi(5) * cos
        } else {
            0.0
        }
    });
    // Warn, p = 3, no flaps: (−L·D)^3 everywhere in front.
    let warn = WarnLight {
        attenuation: att,
        concentration: 3.0,
        ..Default::default()
    };
    assert_profile("warn", lit_plane((warn, above)), |x, z| {
        let d = (x * x + z * z + h * h).sqrt();
        0.5 * f_att(d) * (h / d).powi(3) * (h / d)
    });
}

#[test]
fn warn_flaps_cut_where_set_and_a_cone_limits_the_lit_area() {
    let above = Transform::from_xyz(0.0, 2.0, 0.0).looking_at(DVec3::ZERO, DVec3::NEG_Z);
    // Light-space x is the entity's +X, which `looking_at` keeps along world +X.
    let flapped = WarnLight {
        concentration: 1.0,
        flaps: Flaps {
            min: [Some(-1.0), None, None],
            max: [Some(0.5), None, None],
        },
        ..Default::default()
    };
    let mut w = lit_plane((flapped, above));
    let gpu = support::renderer().render_linear(&mut w, SIZE).unwrap();
    let row = SIZE.y / 2;
    for px in 0..SIZE.x {
        let (x, lit) = (world_x(px), gpu[(row * SIZE.x + px) as usize].x > 0.0);
        let half_pixel = EXTENT / SIZE.x as f64 / 2.0;
        if x < -1.0 - half_pixel || x > 0.5 + half_pixel {
            assert!(!lit, "x = {x}: lit beyond a flap");
        } else if x > -1.0 + half_pixel && x < 0.5 - half_pixel {
            assert!(lit, "x = {x}: dark between the flaps");
        }
    }
    // A 20° cone: the lit disc has radius 2·tan 20° = 0.728.
    let coned = WarnLight {
        concentration: 1.0,
        cone_half_angle: Some(20f32.to_radians()),
        ..Default::default()
    };
    let mut w = lit_plane((coned, above));
    let gpu = support::renderer().render_linear(&mut w, SIZE).unwrap();
    let radius = 2.0 * 20f64.to_radians().tan();
    let mut lit_count = 0;
    for (i, p) in gpu.iter().enumerate() {
        let (x, z) = (world_x(i as u32 % SIZE.x), world_x(i as u32 / SIZE.x));
        let r = (x * x + z * z).sqrt();
        if r > radius + 0.05 {
            assert_eq!(p.x, 0.0, "({x}, {z}) is lit outside the cone");
        }
        lit_count += (p.x > 0.0) as usize;
    }
    let expected = std::f64::consts::PI * radius * radius / (EXTENT / SIZE.x as f64).powi(2);
    assert!(
        (lit_count as f64 / expected - 1.0).abs() < 0.05,
        "lit {lit_count} px, expected about {expected:.0}"
    );
}

/// Two half-transparent quads over a white wall, spawned in either order.
fn transparency_scene(red_first: bool) -> World {
    let mut w = world(1.0);
    let quad = add_mesh(&mut w, Mesh::plane(2.0, 1));
    let facing = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let unlit = |colour: Vec3, opacity: f32| Material {
        ka: colour,
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        opacity,
        ..Material::BASE
    };
    let wall = add_mesh(&mut w, Mesh::plane(20.0, 1));
    w.spawn((
        wall,
        unlit(Vec3::ONE, 1.0),
        Transform::from_xyz(0.0, 0.0, -5.0).with_rotation(facing),
    ));
    let red = (
        quad,
        unlit(Vec3::X, 0.5),
        Transform::from_xyz(-0.5, 0.0, -1.0).with_rotation(facing),
    );
    let blue = (
        quad,
        unlit(Vec3::Z, 0.5),
        Transform::from_xyz(0.5, 0.0, -2.0).with_rotation(facing),
    );
    if red_first {
        w.spawn(red);
        w.spawn(blue);
    } else {
        w.spawn(blue);
        w.spawn(red);
    }
    w.spawn((
        Camera {
            projection: Projection::Orthographic {
                height: 4.0,
                near: 0.1,
                far: 10.0,
            },
            ..Default::default()
        },
        Transform::IDENTITY,
    ));
    w
}

#[test]
fn transparent_quads_blend_back_to_front_whatever_the_spawn_order() {
    let a = support::render(&mut transparency_scene(true), 64, 64);
    let b = support::render(&mut transparency_scene(false), 64, 64);
    assert!(
        a.as_raw() == b.as_raw(),
        "the spawn order changed the picture"
    );
    let linear = |x: u32, y: u32| {
        let p = a.get_pixel(x, y);
        Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0
    };
    let level = |v: f32| (engine::colour::linear_to_srgb(v as f64) * 255.0).round() as f32 / 255.0;
    // Pixel columns: x = −1.5..0.5 red, −0.5..1.5 blue; 16 px per unit, the centre at 32.
    let blue_over_white = Vec3::new(0.5, 0.5, 1.0);
    let red_over_that = Vec3::X * 0.5 + blue_over_white * 0.5; // (0.75, 0.25, 0.5)
    let red_over_white = Vec3::new(1.0, 0.5, 0.5);
    for (x, want) in [
        (40, blue_over_white),
        (32, red_over_that),
        (16, red_over_white),
        (60, Vec3::ONE),
    ] {
        let got = linear(x, 32);
        let want = Vec3::new(level(want.x), level(want.y), level(want.z));
        // 8-bit sRGB between the blends: each blend reads the stored (rounded) colour.
        assert!(
            (got - want).abs().max_element() <= 2.5 / 255.0,
            "pixel {x}: {got} != {want}"
        );
    }
    // And the reference agrees.
    let mut scene = transparency_scene(true);
    let reference = render_reference(&mut scene, UVec2::new(64, 64)).unwrap();
    let c = compare(&a, &reference);
    assert!(
        c.interior.max_srgb_levels <= 2.0,
        "against the reference: {c}"
    );
}

#[test]
fn a_texture_of_known_texels_samples_to_their_decoded_linear_values() {
    // 4 × 4 texels of known sRGB levels, magnified to 17 px each: pixel centres 17·t + 8.5
    // fall exactly on texel centres, where the sample is the texel itself, decoded from sRGB.
    let levels: Vec<u8> = (0..16).map(|i| (i * 17) as u8).collect();
    let texels: Vec<[u8; 4]> = levels.iter().map(|&l| [l, 255 - l, l / 2, 255]).collect();
    for address in [AddressMode::Repeat, AddressMode::Clamp] {
        let mut w = world(1.0);
        let texture = w
            .resource_mut::<TextureStore>()
            .add(Texture::from_rgba8("known", 4, 4, texels.clone(), address).unwrap());
        let plane = add_mesh(&mut w, Mesh::plane(EXTENT as f32, 1));
        w.spawn((
            plane,
            Material {
                ka: Vec3::ONE,
                texture: Some(texture),
                ..diffuse_only(0.0)
            },
            Transform::IDENTITY,
        ));
        top_down(&mut w, EXTENT, ShadingMode::Phong);
        let gpu = support::renderer()
            .render_linear(&mut w, UVec2::new(68, 68))
            .unwrap();
        let reference = render_reference(&mut w, UVec2::new(68, 68)).unwrap();
        for (t, texel) in texels.iter().enumerate() {
            let (tx, ty) = (t % 4, t / 4);
            let i = (ty * 17 + 8) * 68 + tx * 17 + 8;
            let want = Vec3::new(
                srgb_to_linear(texel[0] as f64 / 255.0) as f32,
                srgb_to_linear(texel[1] as f64 / 255.0) as f32,
                srgb_to_linear(texel[2] as f64 / 255.0) as f32,
            );
            // llvmpipe decodes and filters sRGB texels at reduced precision: measured ≤ 8.8e-4
            // from exact arithmetic (a quarter of an 8-bit level) off texel centres; 2e-3
            // allowed.
            let got = gpu[i].truncate();
            let refd = reference.colour[i].as_vec3();
            assert!(
                (got - refd).abs().max_element() < 2e-3,
                "{address:?} texel {t}: GPU {got} vs reference {refd}"
            );
            assert!(
                (refd - want).abs().max_element() < 1e-6,
                "{address:?} texel {t}: reference {refd} vs decoded {want}"
            );
            assert!(
                (got - want).abs().max_element() < 2e-3,
                "{address:?} texel {t}: {got} vs decoded {want}"
            );
        }
    }
}

#[test]
fn texture_addressing_repeats_or_clamps_beyond_the_unit_square() {
    let texels = vec![[255, 0, 0, 255], [0, 0, 255, 255]]; // red | blue
    let render = |address| {
        let mut w = world(1.0);
        let texture = w
            .resource_mut::<TextureStore>()
            .add(Texture::from_rgba8("two", 2, 1, texels.clone(), address).unwrap());
        // A plane whose uvs run 0..2 across.
        let mut mesh = Mesh::plane(EXTENT as f32, 1);
        for uv in &mut mesh.uvs {
            uv[0] *= 2.0;
        }
        let plane = add_mesh(&mut w, mesh);
        w.spawn((
            plane,
            Material {
                ka: Vec3::ONE,
                texture: Some(texture),
                ..diffuse_only(0.0)
            },
            Transform::IDENTITY,
        ));
        top_down(&mut w, EXTENT, ShadingMode::Phong);
        support::renderer()
            .render_linear(&mut w, UVec2::new(64, 64))
            .unwrap()
    };
    // u = 1.27 (pixel column 40 of 64, a quarter into the second repeat) is red when
    // repeating and blue when clamped.
    let repeat = render(AddressMode::Repeat)[32 * 64 + 40];
    let clamp = render(AddressMode::Clamp)[32 * 64 + 40];
    assert!(repeat.x > 0.9 && repeat.z < 0.1, "repeat: {repeat}");
    assert!(clamp.z > 0.9 && clamp.x < 0.1, "clamp: {clamp}");
}

/// A plane seen from below, lit from below or from above.
fn plane_from_below(two_sided: bool, light_below: bool) -> Vec<Vec4> {
    let mut w = world(0.1);
    let plane = add_mesh(&mut w, Mesh::plane(4.0, 2));
    w.spawn((
        plane,
        Material {
            two_sided,
            ..Material::matte(Vec3::splat(0.8))
        },
        Transform::IDENTITY,
    ));
    let y = if light_below { -2.0 } else { 2.0 };
    w.spawn((PointLight::default(), Transform::from_xyz(0.0, y, 0.0)));
    w.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, -3.0, 0.01).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    support::renderer()
        .render_linear(&mut w, UVec2::new(32, 32))
        .unwrap()
}

#[test]
fn a_plane_seen_from_behind_is_culled_one_sided_and_lit_on_its_back_two_sided() {
    let centre = 16 * 32 + 16;
    let one_sided = plane_from_below(false, true)[centre];
    assert_eq!(
        one_sided.truncate(),
        Vec3::ZERO,
        "a one-sided back face was drawn"
    );
    let lit_back = plane_from_below(true, true)[centre];
    assert!(
        lit_back.x > 0.5,
        "a two-sided back face facing the light is not lit: {lit_back}"
    );
    let unlit_back = plane_from_below(true, false)[centre];
    // The flipped normal faces away from a light above: ambient only, 0.1 · 0.8.
    assert!(
        (unlit_back.x - 0.08).abs() < 1e-6,
        "back face lit by a light behind it: {unlit_back}"
    );
}

#[test]
fn blinn_phong_and_phong_differ_and_each_matches_the_reference() {
    let scene = |specular| {
        let mut w = world(0.05);
        let sphere = add_mesh(&mut w, Mesh::uv_sphere(1.0, 64, 32));
        w.spawn((
            sphere,
            Material {
                specular,
                ..Material::glossy(Vec3::new(0.3, 0.4, 0.8))
            },
            Transform::IDENTITY,
        ));
        w.spawn((PointLight::default(), Transform::from_xyz(-3.0, 2.0, 3.0)));
        w.spawn((
            Camera::default(),
            Transform::from_xyz(1.0, 0.5, 4.0).looking_at(DVec3::ZERO, DVec3::Y),
        ));
        w
    };
    let size = UVec2::new(160, 120);
    let mut images = Vec::new();
    for specular in [SpecularModel::Phong, SpecularModel::BlinnPhong] {
        let mut w = scene(specular);
        let gpu = support::renderer().render_linear(&mut w, size).unwrap();
        let reference = render_reference(&mut w, size).unwrap();
        let c = compare_linear(&gpu, &reference, &Masks::from_reference(&reference));
        assert!(c.interior.max_linear < 1e-4, "{specular:?}: {c}");
        images.push(gpu);
    }
    // With the same n, Blinn's highlight is wider: N·H falls about half as fast as R·V.
    let bright = |img: &[Vec4]| {
        img.iter()
            .filter(|p| p.truncate().max_element() > 0.6)
            .count()
    };
    let (phong, blinn) = (bright(&images[0]), bright(&images[1]));
    eprintln!("pixels over 0.6: Phong {phong}, Blinn-Phong {blinn}");
    // Measured: 211 against 167 pixels.
    assert!(
        blinn as f64 > 1.15 * phong as f64 && phong > 10,
        "the Blinn highlight is not wider: {blinn} vs {phong}"
    );
}

fn many_lights(culling: bool) -> World {
    let mut w = engine::scenes::many_lights_scene(16);
    w.insert_resource(LightCulling(culling));
    w
}

#[test]
fn light_culling_keeps_the_picture_and_cuts_the_lights_evaluated() {
    let size = UVec2::new(240, 160);
    let mut renderer = support::renderer();
    let culled = renderer.render(&mut many_lights(true), size).unwrap();
    let with_lists = renderer.stats;
    let all = renderer.render(&mut many_lights(false), size).unwrap();
    let without = renderer.stats;
    drop(renderer);
    assert_eq!(with_lists.lights, 256);
    eprintln!(
        "lights evaluated: {} with per-object lists, {} without",
        with_lists.lights_evaluated, without.lights_evaluated
    );
    assert!(
        with_lists.lights_evaluated * 20 < without.lights_evaluated,
        "{with_lists:?} vs {without:?}"
    );
    let worst = culled
        .pixels()
        .zip(all.pixels())
        .map(|(a, b)| (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap())
        .max()
        .unwrap();
    assert!(
        worst <= 1,
        "light culling changed a pixel by {worst} levels"
    );
}

#[test]
fn beyond_the_per_object_maximum_the_strongest_lights_are_kept() {
    let mut w = world(0.0);
    let sphere = add_mesh(&mut w, Mesh::uv_sphere(1.0, 8, 4));
    let object = w
        .spawn((sphere, Material::default(), Transform::IDENTITY))
        .id();
    // 40 lights in a line, farther and farther: the nearest 32 must be kept.
    for k in 0..40 {
        w.spawn((
            PointLight {
                attenuation: Attenuation {
                    a0: 1.0,
                    a1: 0.0,
                    a2: 1.0,
                },
                ..Default::default()
            },
            Transform::from_xyz(1.5 + k as f64, 0.0, 0.0),
        ));
    }
    w.spawn((Camera::default(), Transform::from_xyz(0.0, 0.0, 5.0)));
    support::renderer()
        .render(&mut w, UVec2::new(16, 16))
        .unwrap();
    let list = w
        .get::<ObjectLights>(object)
        .unwrap()
        .0
        .clone()
        .expect("culling is on");
    assert_eq!(list.len(), MAX_LIGHTS_PER_OBJECT);
    let gathered = w.resource::<engine::scene::GatheredLights>();
    let farthest_kept = list
        .iter()
        .map(|&i| gathered.lights[i as usize].position.x)
        .fold(0.0, f64::max);
    assert!(
        farthest_kept < 1.5 + 32.0,
        "a far light displaced a nearer one ({farthest_kept})"
    );
}

#[test]
fn changing_a_light_at_run_time_shows_in_the_next_frame() {
    let build = |intensity: f32, x: f64| {
        let mut w = world(0.05);
        let sphere = add_mesh(&mut w, Mesh::uv_sphere(1.0, 32, 16));
        w.spawn((
            sphere,
            Material::glossy(Vec3::splat(0.6)),
            Transform::IDENTITY,
        ));
        let light = w
            .spawn((
                PointLight {
                    intensity,
                    ..Default::default()
                },
                Transform::from_xyz(x, 2.0, 3.0),
            ))
            .id();
        w.spawn((Camera::default(), Transform::from_xyz(0.0, 0.0, 5.0)));
        (w, light)
    };
    let size = UVec2::new(48, 48);
    let (mut w, light) = build(1.0, -2.0);
    let before = support::render(&mut w, size.x, size.y);
    w.get_mut::<PointLight>(light).unwrap().intensity = 0.4;
    w.get_mut::<Transform>(light).unwrap().translation.x = 2.0;
    let after = support::render(&mut w, size.x, size.y);
    let fresh = support::render(&mut build(0.4, 2.0).0, size.x, size.y);
    assert!(before.as_raw() != after.as_raw(), "the change did not show");
    assert!(
        after.as_raw() == fresh.as_raw(),
        "the changed frame differs from a scene built that way"
    );
}

#[test]
fn shader_variants_leave_out_light_kinds_the_scene_lacks() {
    let mut renderer = support::renderer();
    // The clustered variant is another axis (tests/clusters.rs): off here.
    renderer.settings.clusters = engine::render::ClusterMode::Off;
    let mut point_only = lit_plane((PointLight::default(), Transform::from_xyz(0.0, 2.0, 0.0)));
    renderer.render(&mut point_only, UVec2::new(8, 8)).unwrap();
    assert_eq!(
        renderer.stats.light_kinds,
        LightKinds {
            spot: false,
            warn: false,
            shadows: false,
            clusters: false,
        }
    );
    let mut with_spot = lit_plane((
        SpotLight::default(),
        Transform::from_xyz(0.0, 2.0, 0.0).looking_at(DVec3::ZERO, DVec3::Z),
    ));
    renderer.render(&mut with_spot, UVec2::new(8, 8)).unwrap();
    assert_eq!(
        renderer.stats.light_kinds,
        LightKinds {
            spot: true,
            warn: false,
            shadows: false,
            clusters: false,
        }
    );
}

#[test]
fn material_presets_are_valid_and_ordered_by_sharpness() {
    let c = Vec3::new(0.5, 0.4, 0.3);
    let presets = [
        Material::matte(c),
        Material::glossy(c),
        Material::mirror_like(c),
        Material::transparent(c, 0.4),
    ];
    for p in &presets {
        p.validate().unwrap();
    }
    assert!(
        presets[0].shininess < presets[1].shininess && presets[1].shininess < presets[2].shininess
    );
    assert!(presets[3].is_transparent() && !presets[1].is_transparent());
}
