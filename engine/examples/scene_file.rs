//! A scene file rendered headless: `cargo run -p engine --example scene_file [SCENE.ron]
//! [OUT.png]` (the studio scene to `scene_file.png` without arguments). Scene files are
//! described in docs/SCENE_FORMAT.md.

use std::path::PathBuf;

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let scene = args.next().unwrap_or_else(|| {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/scenes/studio.ron"
        ))
    });
    let out = args
        .next()
        .unwrap_or_else(|| PathBuf::from("scene_file.png"));
    // Errors name the file and the line and column of a mistake in it.
    let mut world = engine::assets::scene_file::load(&scene)?;
    engine::scene::validate_scene(&mut world)?;
    let mut renderer = engine::render::Renderer::new_headless()?;
    let image = renderer.render(&mut world, glam::UVec2::new(640, 360))?;
    image.save(&out)?;
    println!("{} rendered to {}", scene.display(), out.display());
    Ok(())
}

/// Errors as their messages (a `main` returning `Result` would print their Debug form).
fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            std::process::ExitCode::FAILURE
        }
    }
}
