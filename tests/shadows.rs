//! Shadows against the exact answer: the GPU's shadow-map visibility against the reference's
//! shadow rays on the built-in shadow scenes, the shading paths' colour with shadows, a scene
//! far from the origin, the shadow maps' cache, and shimmer under a moving camera.
//!
//! Tolerances (figures from `engine::metrics::shadow_comparison`, over interior pixels where
//! the light's term is not negligible; measured on lavapipe and GL, see docs/ACCURACY.md):
//! - mismatched pixels (|S_map − S_exact| > 0.5) at most [`MAX_MISMATCH`] of those compared
//!   (measured at the default quality: 0.00–0.14%): a 2048² map's texel is smaller than a
//!   pixel here, so only pixels on the exact edge may round either way, a band one pixel wide
//!   along a few hundred pixels of edge, under 0.5% of the tens of thousands compared;
//! - no mismatched pixel farther than [`MAX_EDGE_DISTANCE`] pixels from the exact shadow edge
//!   (measured: at most 1.4): acne or a leak away from an edge is a wrong picture, not a
//!   blurred edge.

mod support;

use bevy_ecs::prelude::*;
use engine::lighting::ShadingMode;
use engine::metrics::{ShadowFigures, compare, shadow_comparison};
use engine::reference::render_reference;
use engine::render::{FrameContent, FrameEnd, FrameRequest, OutputFormat};
use engine::scene::{Camera, Shading, ShadowSettings, Transform};
use glam::{DVec3, UVec2};

const SIZE: UVec2 = UVec2::new(320, 240);
const MAX_MISMATCH: f64 = 0.005;
const MAX_EDGE_DISTANCE: f64 = 2.0;

fn scene(name: &str) -> World {
    let mut world = engine::scenes::build(name).expect("built-in scene");
    if name == "default" {
        world.resource_mut::<ShadowSettings>().force = Some(true);
    }
    world
}

fn shadow_figures(world: &mut World) -> Vec<ShadowFigures> {
    let shown = support::renderer()
        .render_visibility(world, SIZE)
        .expect("visibility renders");
    let reference = render_reference(world, SIZE).expect("reference renders");
    shadow_comparison(&shown, &reference).expect("figures compute")
}

/// The share of compared pixels the reference finds in shadow, for the first light.
fn exact_shadowed_share(world: &mut World) -> f64 {
    let reference = render_reference(world, SIZE).expect("reference renders");
    let compared: Vec<f64> = reference
        .visibility
        .iter()
        .zip(&reference.visibility_compared)
        .filter(|(_, c)| *c & 1 != 0)
        .map(|(v, _)| v[0])
        .collect();
    compared.iter().filter(|&&v| v < 0.5).count() as f64 / compared.len().max(1) as f64
}

#[test]
fn shadow_maps_match_the_exact_shadows_on_every_shadow_scene() {
    let names = engine::scenes::shadow::SHADOW_SCENES
        .iter()
        .map(|(n, _)| *n)
        .chain(["default"]);
    for name in names {
        let mut world = scene(name);
        let figures = shadow_figures(&mut world);
        assert!(!figures.is_empty(), "{name}: no shadow-casting light");
        let shadowed = exact_shadowed_share(&mut world);
        eprintln!("{name:20} exact shadowed {:.1}%", shadowed * 100.0);
        assert!(
            (0.01..0.98).contains(&shadowed),
            "{name}: the exact shadow covers {:.1}% of the lit pixels: not a shadow test",
            shadowed * 100.0
        );
        for (k, f) in figures.iter().enumerate() {
            eprintln!("{name:20} light {k}: {f}");
            assert!(
                f.pixels > 1000,
                "{name} light {k}: {} pixels compared",
                f.pixels
            );
            assert!(
                f.mismatched <= MAX_MISMATCH,
                "{name} light {k}: {:.2}% mismatched",
                f.mismatched * 100.0
            );
            assert!(
                f.max_edge_distance <= MAX_EDGE_DISTANCE,
                "{name} light {k}: a wrong pixel {:.1} px from the exact edge",
                f.max_edge_distance
            );
        }
    }
}

/// The biases are what keep acne and peter-panning away, and the figures see both: without
/// any bias the grazing sun's floor shadows itself (acne); with a bias far too large the
/// cube's shadow comes loose from its base (leaks beside the contact).
#[test]
fn the_figures_see_acne_without_bias_and_peter_panning_with_too_much() {
    let with_quality = |name: &str, change: &dyn Fn(&mut engine::scene::ShadowQuality)| {
        let mut world = scene(name);
        change(&mut world.resource_mut::<ShadowSettings>().quality);
        shadow_figures(&mut world)[0]
    };
    let unbiased = with_quality("shadow-grazing", &|q| {
        q.depth_bias = 0.0;
        q.slope_bias = 0.0;
        q.normal_bias = 0.0;
    });
    eprintln!("grazing, no bias: {unbiased}");
    assert!(unbiased.acne > 0.05, "no acne without bias: {unbiased}");
    let overbiased = with_quality("shadow-contact", &|q| {
        q.depth_bias = 0.0;
        q.slope_bias = 0.0;
        q.normal_bias = 60.0;
    });
    eprintln!("contact, normal offset 60 texels: {overbiased}");
    assert!(overbiased.leaks > 0.005, "no peter-panning: {overbiased}");
}

/// Gouraud and flat shading apply the shadow slots' visibility per fragment, so a shadow
/// edge that crosses a triangle stays where the exact one is: the GPU's picture in each
/// path matches the reference's in the same path (whose visibility is exact per fragment)
/// within a few levels at the 99th percentile. Lighting the shadow at the vertices instead
/// would move whole triangles' worth of floor in or out of shadow.
#[test]
fn every_shading_path_keeps_the_shadow_edge_where_it_is() {
    for name in ["shadow-spot", "shadow-point", "default"] {
        for mode in ShadingMode::ALL {
            let mut world = scene(name);
            for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
                camera.shading = Shading::Fixed(mode);
            }
            let gpu = support::render(&mut world, SIZE.x, SIZE.y);
            let reference = render_reference(&mut world, SIZE).expect("reference renders");
            let c = compare(&gpu, &reference);
            eprintln!("{name:14} {mode:8} {c}");
            assert!(
                c.interior.p99_srgb_levels <= 3.0,
                "{name} {mode}: p99 {:.1} levels",
                c.interior.p99_srgb_levels
            );
            assert!(
                c.interior.mean_srgb_levels <= 0.6,
                "{name} {mode}: mean {:.2} levels",
                c.interior.mean_srgb_levels
            );
        }
    }
}

/// Everything 10⁶ units from the origin: camera-relative maps shadow as at the origin.
#[test]
fn a_scene_far_from_the_origin_shadows_as_at_the_origin() {
    for name in ["shadow-directional", "shadow-point", "shadow-spot"] {
        let mut near = scene(name);
        let at_origin = support::renderer()
            .render_visibility(&mut near, SIZE)
            .unwrap();
        let mut far = scene(name);
        let offset = DVec3::new(1e6, -3e5, 7e5);
        for mut t in far.query::<&mut Transform>().iter_mut(&mut far) {
            t.translation += offset;
        }
        let moved = support::renderer()
            .render_visibility(&mut far, SIZE)
            .unwrap();
        let differ = at_origin
            .iter()
            .zip(&moved)
            .filter(|(a, b)| (**a - **b).abs().max_element() > 0.5)
            .count();
        let share = differ as f64 / at_origin.len() as f64;
        eprintln!("{name}: {differ} pixels differ ({:.3}%)", share * 100.0);
        assert!(
            share < 0.002,
            "{name}: {:.3}% of pixels changed",
            share * 100.0
        );
    }
}

/// The default scene (its sun and spot light casting) moved as a whole 10⁶ and 10⁹ units from
/// the origin draws the same picture byte for byte, shadows and all: every map is fitted,
/// snapped and drawn relative to an origin that moves with the scene (a light's position; a
/// cascade's grid anchored at its light's), from exact f64 boxes. At 10¹², where f64's own
/// spacing (1.2e-4) starts to move the geometry, the pictures with shadows differ on no more
/// pixels than that spacing explains: the pixels that differ without shadows, plus the shadow
/// edges those same positions move (measured: see docs/ACCURACY.md), bounded here at twice
/// the count without shadows.
#[test]
fn the_default_scene_far_from_the_origin_draws_the_same_picture_shadows_and_all() {
    let size = UVec2::new(640, 360);
    let render = |offset: DVec3, shadows: bool| {
        let mut world = support::moved_as_a_whole(engine::scenes::default_scene(), offset);
        if !shadows {
            world.resource_mut::<ShadowSettings>().force = Some(false);
        }
        support::renderer()
            .render(&mut world, size)
            .expect("renders")
    };
    let at_origin = render(DVec3::ZERO, true);
    for d in [1e6, 1e9] {
        let (n, max) = support::differing_pixels(&at_origin, &render(DVec3::splat(d), true));
        assert_eq!(
            n, 0,
            "{d:e} from the origin: {n} pixels differ (by up to {max} levels)"
        );
    }
    let (with, max_with) = support::differing_pixels(&at_origin, &render(DVec3::splat(1e12), true));
    let plain = render(DVec3::ZERO, false);
    let (without, max_without) =
        support::differing_pixels(&plain, &render(DVec3::splat(1e12), false));
    eprintln!(
        "10^12: {with} pixels differ with shadows (max {max_with} levels), \
         {without} without (max {max_without})"
    );
    assert!(
        with <= 2 * without.max(100),
        "10^12: {with} pixels differ with shadows, {without} without"
    );
}

/// A shadow map is drawn again only when its light, a caster in it, or (cascades) the camera
/// moved: an unchanged frame draws none.
#[test]
fn an_unchanged_frame_draws_no_shadow_map() {
    let mut world = scene("shadow-point-walls");
    let mut renderer = support::renderer();
    renderer.render(&mut world, SIZE).unwrap();
    let first = renderer.stats;
    assert!(first.shadow_maps > 0 && first.shadow_maps_drawn == first.shadow_maps);
    renderer.render(&mut world, SIZE).unwrap();
    assert_eq!(
        renderer.stats.shadow_maps_drawn, 0,
        "a still frame drew shadow maps"
    );
    // The camera moves: a cube map around a point light does not follow it.
    let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
    cameras.single_mut(&mut world).unwrap().translation.x += 0.3;
    renderer.render(&mut world, SIZE).unwrap();
    assert_eq!(
        renderer.stats.shadow_maps_drawn, 0,
        "the camera's move redrew a cube map"
    );
    // A caster moves: the faces that see it are drawn again, not all six.
    let mut objects = world.query_filtered::<&mut Transform, With<engine::scene::MeshHandle>>();
    let mut moved = false;
    for mut t in objects.iter_mut(&mut world) {
        if !moved && t.scale == DVec3::ONE && t.translation.y > 0.0 {
            t.translation.z += 0.2;
            moved = true;
        }
    }
    renderer.render(&mut world, SIZE).unwrap();
    let drawn = renderer.stats.shadow_maps_drawn;
    assert!(
        drawn > 0 && drawn < renderer.stats.shadow_maps,
        "{drawn} maps drawn"
    );

    // Cascades follow the camera.
    let mut world = scene("shadow-directional");
    renderer.render(&mut world, SIZE).unwrap();
    renderer.render(&mut world, SIZE).unwrap();
    assert_eq!(renderer.stats.shadow_maps_drawn, 0);
    let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
    cameras.single_mut(&mut world).unwrap().translation.z -= 1.0;
    renderer.render(&mut world, SIZE).unwrap();
    assert!(
        renderer.stats.shadow_maps_drawn > 0,
        "the cascades did not follow the camera"
    );
}

/// Shimmer: between two frames of a small sideways camera move over a still scene, the
/// pixels whose shown visibility flips while the exact one does not. Snapping the cascades to
/// their texel grid keeps a still shadow edge on the same texels.
#[test]
fn cascades_do_not_shimmer_under_a_small_camera_move() {
    let mut world = scene("shadow-cascades");
    // The exact visibility where the figures compare it (NaN elsewhere).
    let frame = |world: &mut World| {
        let shown = support::renderer().render_visibility(world, SIZE).unwrap();
        let reference = render_reference(world, SIZE).unwrap();
        let exact: Vec<[f64; 4]> = reference
            .visibility
            .iter()
            .zip(&reference.visibility_compared)
            .map(|(v, c)| if c & 1 != 0 { *v } else { [f64::NAN; 4] })
            .collect();
        (shown, exact)
    };
    let (shown_a, exact_a) = frame(&mut world);
    let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
    cameras.single_mut(&mut world).unwrap().translation.x += 0.013;
    let (shown_b, exact_b) = frame(&mut world);
    let mut compared = 0;
    let mut flipped = 0;
    for i in 0..shown_a.len() {
        let (ea, eb) = (exact_a[i][0], exact_b[i][0]);
        if ea.is_nan() || eb.is_nan() || (ea < 0.5) != (eb < 0.5) {
            continue;
        }
        compared += 1;
        if (shown_a[i].x < 0.5) != (shown_b[i].x < 0.5) {
            flipped += 1;
        }
    }
    let share = flipped as f64 / compared as f64;
    eprintln!(
        "shimmer: {flipped} of {compared} pixels flipped ({:.3}%)",
        share * 100.0
    );
    assert!(share < 0.002, "{:.3}% of pixels flipped", share * 100.0);
}

/// Crawl: an orthographic camera looking straight down slides over a still scene under the
/// sun, first by a fraction of the nearest cascade's texel, then by a few texels. The moves
/// are whole pixels, so each pixel sees one world point in both frames, and the shown
/// visibility S at that point must stay as it was: the cascades follow the camera by whole
/// texels of a grid anchored at the light, so the same texels hold the same depths at the
/// same places, and only the lookup's own rounding (the sampler's sub-texel weights) may move
/// S. A map that slid with the camera would move its edges by the fraction itself, changing S
/// there by about that share of the filter's slope (a third of a texel: S by ~0.1).
/// Measured in docs/ACCURACY.md ("No crawling edges").
#[test]
fn shadow_edges_do_not_crawl_under_a_sliding_camera() {
    use engine::scene::{Projection, ShadowList};
    const SIDE: u32 = 256;
    // 4 units over 256 pixels: a pixel is 1/64, so every move below is exact in f32 and f64.
    let pixel = 4.0 / SIDE as f64;
    let mut world = scene("shadow-directional");
    // Texels of about 3 pixels, so that a one-pixel move is a third of one.
    world.resource_mut::<ShadowSettings>().quality.map_size = 256;
    let camera_at = |world: &mut World, x: f64| {
        let mut cameras = world.query::<(&mut Transform, &mut Camera)>();
        let (mut transform, mut camera) = cameras.single_mut(world).unwrap();
        *transform =
            Transform::from_xyz(x, 12.0, 0.0).looking_at(DVec3::new(x, 0.0, 0.0), DVec3::NEG_Z);
        camera.projection = Projection::Orthographic {
            height: 4.0,
            near: 0.5,
            far: 40.0,
        };
    };
    let size = UVec2::splat(SIDE);
    let visibility = |world: &mut World| {
        support::renderer()
            .render_visibility(world, size)
            .expect("visibility renders")
            .iter()
            .map(|v| v.x)
            .collect::<Vec<f32>>()
    };
    camera_at(&mut world, 0.0);
    let first = visibility(&mut world);
    let texel = world.resource::<ShadowList>().views_of(0)[0].texel_size;
    let shadowed = first.iter().filter(|s| **s < 0.5).count();
    assert!(
        shadowed > 1000,
        "the view holds a shadow ({shadowed} pixels)"
    );
    let mut report = Vec::new();
    for pixels in [1, 2, 9] {
        camera_at(&mut world, pixels as f64 * pixel);
        let moved = visibility(&mut world);
        // Pixel (x, y) now sees what pixel (x + pixels, y) saw.
        let (mut worst, mut sum, mut n) = (0f32, 0f64, 0usize);
        for y in 0..SIDE as usize {
            for x in 0..SIDE as usize - pixels {
                let row = y * SIDE as usize;
                let change = (moved[row + x] - first[row + x + pixels]).abs();
                worst = worst.max(change);
                sum += change as f64;
                n += 1;
            }
        }
        let texels = pixels as f64 * pixel / texel;
        report.push(format!(
            "{texels:.2} texels: S changed by at most {worst:.4}, mean {:.2e}",
            sum / n as f64
        ));
        assert!(
            worst <= 0.02,
            "a move of {texels:.2} texels changed S by up to {worst} at a fixed point"
        );
    }
    eprintln!("crawl (texel {texel:.4}): {}", report.join("; "));
}

/// Opting out: an object that receives no shadow is lit as without shadows, one that casts
/// none leaves no shadow, and transparent objects cast none.
#[test]
fn casters_and_receivers_opt_out() {
    use engine::scene::{Material, MeshHandle, NotShadowCaster, NotShadowReceiver};
    let lit_share = |world: &mut World| {
        let shown = support::renderer().render_visibility(world, SIZE).unwrap();
        shown.iter().filter(|v| v.x > 0.5).count() as f64 / shown.len() as f64
    };
    let mut world = scene("shadow-spot");
    let with_shadow = lit_share(&mut world);
    let ball = world
        .query_filtered::<(Entity, &Transform), With<MeshHandle>>()
        .iter(&world)
        .find(|(_, t)| t.translation.y > 0.5)
        .map(|(e, _)| e)
        .unwrap();
    world.entity_mut(ball).insert(NotShadowCaster);
    let no_caster = lit_share(&mut world);
    assert!(
        no_caster > with_shadow + 0.01,
        "{with_shadow} → {no_caster}"
    );
    world.entity_mut(ball).remove::<NotShadowCaster>();
    world.get_mut::<Material>(ball).unwrap().opacity = 0.5;
    let transparent = lit_share(&mut world);
    assert!(
        (transparent - no_caster).abs() < 1e-3,
        "a transparent caster: {transparent}, none: {no_caster}"
    );
    world.get_mut::<Material>(ball).unwrap().opacity = 1.0;
    let floors: Vec<Entity> = world
        .query_filtered::<(Entity, &Transform), With<MeshHandle>>()
        .iter(&world)
        .filter(|(_, t)| t.translation.y == 0.0)
        .map(|(e, _)| e)
        .collect();
    for floor in floors {
        world.entity_mut(floor).insert(NotShadowReceiver);
    }
    let no_receiver = lit_share(&mut world);
    assert!(
        no_receiver > with_shadow + 0.01,
        "a floor that receives none: {no_receiver}, with its shadow: {with_shadow}"
    );
}

/// A light whose maps would take the atlas past its memory budget casts no shadow (light
/// gathering drops it, with a warning), and nothing that large is allocated; the frame
/// renders, and the reference follows the same lights.
#[test]
fn maps_past_the_atlas_budget_cast_no_shadow_and_allocate_nothing() {
    use engine::scene::{LightShadowQuality, PointLight, ShadowQuality};
    let mut world = scene("shadow-point-walls");
    let lamp = world
        .query_filtered::<Entity, With<PointLight>>()
        .single(&world)
        .unwrap();
    let huge = ShadowQuality {
        map_size: 8192,
        ..ShadowQuality::default()
    };
    world.entity_mut(lamp).insert(LightShadowQuality(huge));
    let mut renderer = support::renderer();
    renderer.render(&mut world, SIZE).unwrap();
    assert_eq!(
        renderer.stats.shadow_maps, 0,
        "a cube of 8192² maps was drawn"
    );
    let reference = render_reference(&mut world, SIZE).unwrap();
    assert!(
        reference.visibility.is_empty(),
        "the reference traced the dropped light"
    );
    // Back within the budget, it casts again.
    world.entity_mut(lamp).remove::<LightShadowQuality>();
    renderer.render(&mut world, SIZE).unwrap();
    assert!(renderer.stats.shadow_maps > 0);
}

/// The debug view shows where each cascade reaches: on the road that runs into the distance,
/// every one of the three cascades' tints appears, nearest at the bottom of the picture.
#[test]
fn the_debug_view_shows_each_cascade() {
    let mut world = scene("shadow-cascades");
    let mut renderer = support::renderer();
    let request = FrameRequest::new(SIZE, OutputFormat::Srgb8, FrameEnd::ReadBack)
        .showing(FrameContent::ShadowDebug);
    let pixels = renderer
        .render_request(&mut world, &request)
        .unwrap()
        .pixels;
    let image = image::RgbaImage::from_raw(SIZE.x, SIZE.y, pixels.unwrap()).unwrap();
    // The tints: red, green, blue strongest channel (lit or in shadow alike).
    let mut seen = [0usize; 3];
    let mut lowest_row = [0u32; 3];
    for (x, y, p) in image.enumerate_pixels() {
        let _ = x;
        let c = [p[0], p[1], p[2]];
        let max = *c.iter().max().unwrap();
        let min = *c.iter().min().unwrap();
        if max > min + 20 {
            let k = c.iter().position(|&v| v == max).unwrap();
            seen[k] += 1;
            lowest_row[k] = lowest_row[k].max(y);
        }
    }
    eprintln!("cascade tints seen: {seen:?}, lowest rows {lowest_row:?}");
    // The far cascade covers the road's last metres: a few dozen pixels at 320×240.
    assert!(seen.iter().all(|&n| n > 30), "tints seen: {seen:?}");
    assert!(
        lowest_row[0] > lowest_row[1] && lowest_row[1] > lowest_row[2],
        "the nearest cascade is not the lowest on screen: {lowest_row:?}"
    );
}
