//! The suite can be split across machines: `cargo nextest run --partition hash:K/N` runs each
//! test in a process of its own, on whichever of the N machines its name hashes to, in any
//! order (docs/BATCH.md). That holds while no test reads what another wrote and no two tests
//! write one path: every test keeps its files in a folder of its own
//! (`tests/support/scratch.rs`, keyed by the test's name). These tests hold every test file to
//! that, and the helper to its word.

#[path = "support/scratch.rs"]
mod scratch;

use std::path::{Path, PathBuf};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// What puts a test's files where another test's are: a folder every test binary of a package
/// shares, or the machine's temporary folder at a fixed name.
const SHARED_PATHS: [(&str, &str); 4] = [
    (
        "CARGO_TARGET_TMPDIR",
        "target/tmp is shared by every test of the package: use scratch::test_dir()",
    ),
    (
        "temp_dir().join",
        "a fixed name in the machine's temporary folder is shared by every process: use scratch::test_dir()",
    ),
    (
        "\"/tmp/",
        "a fixed path in /tmp is shared by every process: use scratch::test_dir()",
    ),
    (
        "\"target/tmp",
        "target/tmp is shared by every test of the package: use scratch::test_dir()",
    ),
];

/// The `path = "../tests/…"` of every `[[test]]` target of the workspace's packages.
fn test_targets() -> Vec<PathBuf> {
    ["engine/Cargo.toml", "game/Cargo.toml"]
        .iter()
        .flat_map(|manifest| {
            let text = std::fs::read_to_string(repo(manifest)).unwrap();
            text.lines()
                .filter_map(|l| l.trim().strip_prefix("path = \"../tests/"))
                .map(|p| repo("tests").join(p.trim_end_matches('"')))
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn no_test_file_writes_to_a_path_another_test_shares() {
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in ["tests", "tests/support"] {
        for entry in std::fs::read_dir(repo(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    let targets = test_targets();
    assert!(targets.len() >= 10, "found only {targets:?}");
    for target in &targets {
        assert!(
            files
                .iter()
                .any(|f| f.canonicalize().ok() == target.canonicalize().ok()),
            "{} is a test target outside tests/: scan it too",
            target.display()
        );
    }
    let mut found = Vec::new();
    for file in &files {
        if file.ends_with("support/scratch.rs") || file.ends_with("partition.rs") {
            continue;
        }
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            for (pattern, why) in SHARED_PATHS {
                if line.contains(pattern) {
                    found.push(format!("{}:{}: {pattern}: {why}", file.display(), n + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
fn each_test_gets_a_folder_of_its_own_that_it_keeps() {
    let in_thread = |name: &str| {
        std::thread::Builder::new()
            .name(name.to_string())
            .spawn(|| {
                let dir = scratch::test_dir();
                std::fs::write(dir.join("mine"), "").unwrap();
                // A second call in the same test keeps what the first wrote.
                assert!(scratch::test_dir().join("mine").exists());
                dir
            })
            .unwrap()
            .join()
            .unwrap()
    };
    let (a, b) = (in_thread("group::one"), in_thread("group::two"));
    assert_ne!(a, b);
    assert!(a.ends_with("partition/group__one"), "{}", a.display());
    assert!(b.ends_with("partition/group__two"), "{}", b.display());
    std::fs::remove_file(a.join("mine")).unwrap();
    assert!(b.join("mine").exists(), "one test's file was another's");
}
