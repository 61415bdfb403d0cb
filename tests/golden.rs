//! Golden images of the built-in scenes in each shading mode (tolerance: `support::LIT`).

mod support;

use engine::lighting::ShadingMode;
use engine::scene::Camera;

fn render_default(mode: ShadingMode) -> image::RgbaImage {
    let mut world = engine::scenes::default_scene();
    for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
        camera.shading = mode.into();
    }
    support::render(&mut world, 320, 180)
}

#[test]
fn golden_default_scene_phong() {
    support::assert_golden(
        "default_phong",
        &render_default(ShadingMode::Phong),
        support::LIT,
    );
}

#[test]
fn golden_default_scene_gouraud() {
    support::assert_golden(
        "default_gouraud",
        &render_default(ShadingMode::Gouraud),
        support::LIT,
    );
}

#[test]
fn golden_default_scene_flat() {
    support::assert_golden(
        "default_flat",
        &render_default(ShadingMode::Flat),
        support::LIT,
    );
}

#[test]
fn rendering_twice_gives_identical_bytes() {
    let a = render_default(ShadingMode::Phong);
    let b = render_default(ShadingMode::Phong);
    assert!(
        a.as_raw() == b.as_raw(),
        "two renders of the same scene differ"
    );
}

#[test]
fn the_three_modes_give_different_pictures() {
    let phong = render_default(ShadingMode::Phong);
    let gouraud = render_default(ShadingMode::Gouraud);
    let flat = render_default(ShadingMode::Flat);
    let differing = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels()
            .zip(b.pixels())
            .filter(|(p, q)| p.0 != q.0)
            .count()
    };
    // Flat facets change most of the lit surface; Gouraud differs at least in highlights.
    assert!(differing(&phong, &flat) > 5_000, "flat looks like phong");
    assert!(
        differing(&phong, &gouraud) > 500,
        "gouraud looks like phong"
    );
}

/// MSAA goldens, 4× (which WebGPU guarantees): the default scene and the alpha-to-coverage
/// fence and the blended pane of the edge scenes. The goldens above stay 1×.
#[test]
fn golden_msaa_4x() {
    for (name, golden) in [
        ("default", "default_phong_msaa4"),
        ("edge-fence", "edge_fence_msaa4"),
        ("edge-pane", "edge_pane_msaa4"),
    ] {
        let mut world = engine::scenes::build(name).expect("a built-in scene");
        world.insert_resource(engine::scene::Msaa::new(4).expect("a known count"));
        support::assert_golden(golden, &support::render(&mut world, 320, 180), support::LIT);
    }
}
