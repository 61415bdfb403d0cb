mod support;

use engine::render::OutputFormat;
use engine::scene::Msaa;
use glam::UVec2;

#[test]
fn probe() {
    let mut r = support::renderer();
    for f in [OutputFormat::Srgb8, OutputFormat::Linear32] {
        eprintln!("{f:?}: {:?}", r.msaa_counts(f));
    }
    for n in [1, 2, 4, 8] {
        let mut world = engine::scenes::build("default").unwrap();
        world.insert_resource(Msaa::new(n).unwrap());
        let img = r.render(&mut world, UVec2::new(320, 240));
        eprintln!("srgb {n}: {:?}", img.as_ref().err());
        if let Ok(img) = img {
            eprintln!(
                "px {:?} {:?}",
                img.get_pixel(160, 120),
                img.get_pixel(10, 10)
            );
            img.save(format!("/tmp/msaa{n}.png")).unwrap();
        }
        let lin = r.render_linear(&mut world, UVec2::new(320, 240));
        eprintln!("linear {n}: {:?}", lin.as_ref().err());
        if let Ok(l) = lin {
            eprintln!("lin px {:?} {:?}", l[120 * 320 + 160], l[10 * 320 + 10]);
        }
    }
}
