//! A folder of its own for each test's files, so that the suite can be split across machines
//! (`cargo nextest run --partition hash:K/N`, one process per test) and run in any order or
//! subset: no test reads what another wrote, and no two tests write the same path at once.
//!
//! The folder is named after the test, which libtest and nextest both run on a thread named
//! after it; `tests/partition.rs` holds every test file to this helper (no fixed shared
//! paths of their own). Included with `#[path = "support/scratch.rs"] mod scratch;` so that
//! the test binaries without the GPU support module can have it too.

#![allow(
    dead_code,
    reason = "each test binary uses a different part of this module"
)]

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Mutex;

/// The calling test's own folder, `target/tmp/<test binary>/<test name>/`: emptied the first
/// time the test asks for it in this process, kept for its later calls.
pub fn test_dir() -> PathBuf {
    static CLEARED: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
    let thread = std::thread::current();
    let name = thread
        .name()
        .filter(|n| *n != "main")
        .expect("test_dir() is called from the test's own thread, which is named after it")
        .replace("::", "__");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(env!("CARGO_CRATE_NAME"))
        .join(&name);
    let mut cleared = CLEARED.lock().unwrap_or_else(|p| p.into_inner());
    if cleared.insert(name) {
        let _ = std::fs::remove_dir_all(&dir);
    }
    std::fs::create_dir_all(&dir).expect("create the test's folder");
    dir
}

/// A fresh folder `name` inside the calling test's own folder.
pub fn fresh(name: &str) -> PathBuf {
    let dir = test_dir().join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create a scratch folder");
    dir
}
