//! The engine's snapshot API as a user calls it: goldens written only when asked, a held
//! picture passes, a changed one fails with its pictures written, and bad input is an error
//! naming the file.

#[path = "support/scratch.rs"]
mod scratch;
mod support;

use std::path::Path;

use engine::scene::Material;
use engine::snapshot::{Limits, Snapshot, SnapshotError, Tolerance, Verdict};

fn world() -> bevy_ecs::world::World {
    engine::scenes::build("sphere-point").expect("a built-in scene")
}

fn snapshot(golden: &Path) -> Snapshot {
    Snapshot::new(golden)
        .size(64, 48)
        .failures(golden.parent().unwrap().join("failures"))
        .update(false)
}

#[test]
fn update_writes_the_golden_then_it_holds_and_a_change_fails_with_its_pictures() {
    let dir = scratch::test_dir();
    let golden = dir.join("goldens/sphere.png");
    let outcome = snapshot(&golden)
        .update(true)
        .check_world(&mut support::renderer(), &mut world())
        .unwrap()
        .0;
    assert_eq!(outcome.verdict, Verdict::Updated);
    assert!(golden.is_file());

    let held = snapshot(&golden)
        .assert_world(&mut support::renderer(), &mut world())
        .unwrap();
    assert_eq!(held.figures.unwrap().pixels.max_levels, 0);

    let mut changed = world();
    for mut material in changed.query::<&mut Material>().iter_mut(&mut changed) {
        material.kd = glam::Vec3::new(0.9, 0.1, 0.1);
    }
    let error = snapshot(&golden)
        .assert_world(&mut support::renderer(), &mut changed)
        .unwrap_err();
    let SnapshotError::Mismatch(outcome) = &error else {
        panic!("expected a mismatch, got {error}");
    };
    let Verdict::Failed { files, breaches } = &outcome.verdict else {
        panic!("expected a failure");
    };
    assert!(!breaches.is_empty());
    let message = error.to_string();
    for file in [&files.actual, &files.golden, &files.diff] {
        assert!(file.is_file(), "{} not written", file.display());
        assert!(message.contains(&file.display().to_string()), "{message}");
    }
    assert_eq!(
        files.actual.parent(),
        Some(dir.join("goldens/failures").as_path())
    );
}

#[test]
fn edge_limits_measure_the_silhouette_apart() {
    let dir = scratch::test_dir();
    let golden = dir.join("sphere.png");
    snapshot(&golden)
        .update(true)
        .check_world(&mut support::renderer(), &mut world())
        .unwrap();
    let split = Tolerance {
        edges: Some(Limits {
            max_levels: 255,
            past_level: 8,
            max_share_past: 1.0,
            max_mean_flip: None,
        }),
        ..Tolerance::LIT
    };
    let outcome = snapshot(&golden)
        .tolerance(split)
        .assert_world(&mut support::renderer(), &mut world())
        .unwrap();
    let figures = outcome.figures.unwrap();
    let edges = figures.edges.expect("the edges measured apart");
    assert!(edges.pixels > 0 && figures.pixels.pixels > 0);
    assert_eq!(edges.pixels + figures.pixels.pixels, 64 * 48);
}

#[test]
fn bad_goldens_and_scenes_are_errors_naming_the_file() {
    let dir = scratch::test_dir();
    let image = image::RgbaImage::new(64, 48);
    let check = |golden: &Path| snapshot(golden).check_image(&image, None).unwrap_err();

    let missing = dir.join("missing.png");
    let error = check(&missing);
    assert!(
        matches!(error, SnapshotError::MissingGolden { .. }),
        "{error}"
    );
    assert!(
        error.to_string().contains("missing.png") && error.to_string().contains("UPDATE_GOLDENS")
    );

    let text = dir.join("text.png");
    std::fs::write(&text, "not a picture").unwrap();
    let error = check(&text);
    assert!(matches!(error, SnapshotError::BadGolden { .. }), "{error}");
    assert!(error.to_string().contains("text.png"), "{error}");

    let jpeg = dir.join("photo.png");
    image::DynamicImage::ImageRgba8(image.clone())
        .to_rgb8()
        .save_with_format(&jpeg, image::ImageFormat::Jpeg)
        .unwrap();
    let error = check(&jpeg);
    assert!(
        error.to_string().contains("photo.png") && error.to_string().contains("Jpeg"),
        "{error}"
    );

    let small = dir.join("small.png");
    image::RgbaImage::new(32, 48).save(&small).unwrap();
    let error = check(&small);
    assert!(
        matches!(error, SnapshotError::SizeMismatch { .. }),
        "{error}"
    );
    assert!(
        error.to_string().contains("small.png") && error.to_string().contains("32x48"),
        "{error}"
    );

    // A few dozen bytes that declare a 100 000 × 100 000 image: refused from the header, not
    // decoded (40 GB).
    let bomb = dir.join("bomb.png");
    std::fs::write(&bomb, png_header(100_000, 100_000)).unwrap();
    let error = check(&bomb);
    assert!(
        matches!(error, SnapshotError::SizeMismatch { .. }),
        "{error}"
    );
    assert!(error.to_string().contains("bomb.png"), "{error}");

    let fifo = dir.join("fifo.png");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let error = check(&fifo);
    assert!(
        error.to_string().contains("fifo.png") && error.to_string().contains("FIFO"),
        "{error}"
    );

    // Edge limits need an edge mask of the picture's size.
    let blank = dir.join("blank.png");
    image.save(&blank).unwrap();
    let split = snapshot(&blank).tolerance(Tolerance::ACROSS_BACKENDS);
    let error = split.check_image(&image, None).unwrap_err();
    assert!(matches!(error, SnapshotError::Masks { .. }), "{error}");
    assert!(error.to_string().contains("blank.png"), "{error}");
    let small_masks = engine::metrics::Masks {
        interior: vec![false; 10],
        edge: vec![false; 10],
    };
    let error = split.check_image(&image, Some(&small_masks)).unwrap_err();
    assert!(error.to_string().contains("holds 10 pixels"), "{error}");

    let scene = dir.join("no_such_scene.ron");
    let error = snapshot(&dir.join("x.png"))
        .check_scene_file(&mut support::renderer(), &scene)
        .unwrap_err();
    assert!(error.to_string().contains("no_such_scene.ron"), "{error}");
    let error = snapshot(&dir.join("x.png"))
        .check_scene_file(&mut support::renderer(), &dir.join("scene.txt"))
        .unwrap_err();
    assert!(error.to_string().contains("scene.txt"), "{error}");
}

/// A golden made on lavapipe, of the built-in scene whose silhouettes differ most between
/// the two backends (docs/SNAPSHOTS.md): on GL this is the cross-backend check the default
/// tolerance of `tolerances.ron` was chosen for (`Tolerance::LIT` alone fails it there).
#[test]
fn a_lavapipe_golden_holds_on_either_backend_across_backends() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/goldens/across_backends_shadow_point_walls.png");
    let mut world = engine::scenes::build("shadow-point-walls").expect("a built-in scene");
    let outcome = Snapshot::new(golden)
        .tolerance(Tolerance::ACROSS_BACKENDS)
        .failures(Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/golden-failures"))
        .assert_world(&mut support::renderer(), &mut world)
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{outcome}");
}

/// A PNG's signature, IHDR chunk (8-bit RGBA) declaring `width` × `height`, an empty IDAT
/// and IEND: a header a decoder reads, with no pixels behind it.
fn png_header(width: u32, height: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(width.to_be_bytes());
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]);
    let mut png = vec![0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    for chunk in [ihdr, b"IDAT".to_vec(), b"IEND".to_vec()] {
        png.extend((chunk.len() as u32 - 4).to_be_bytes());
        png.extend(&chunk);
        png.extend(crc32(&chunk).to_be_bytes());
    }
    png
}
