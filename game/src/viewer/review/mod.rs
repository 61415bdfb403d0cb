//! The snapshot review's window (`game snapshot --review DIR`): the failed cases one at a
//! time, each as its golden, its actual picture, the run's heat map or a flicker between
//! golden and actual, zoomed around a picked pixel with its values in both and their
//! difference, and a key that accepts (the golden written) or rejects it.
//!
//! This is the window alone: what a case is on disk, and what accepting writes, belong to
//! `game snapshot` (`crate::snapshot::review`), which hands the cases in and is called back
//! on each decision ([`app::Decide`]). The window reuses the viewer's parts: its surface,
//! present pass and overlay font, its screenshots, and its input scripts, with the review's
//! key table ([`keys::BINDINGS`]) for the key names. Its picture is composed on the CPU
//! (`view`, pure and tested without a GPU).

mod app;
pub mod keys;
mod view;

use std::path::Path;

use anyhow::{Context, Result};

pub use app::Decide;
pub use view::{Case, Decision};

/// Opens the window on `cases` (at least one, each of one size) and runs until it is closed
/// or the script ends; each case's decision (None: left undecided). `decide` is called for
/// each decision as it is made, and may refuse it.
pub fn run(
    cases: &[Case],
    script: Option<&Path>,
    decide: Decide<'_>,
) -> Result<Vec<Option<Decision>>> {
    let largest = cases
        .iter()
        .map(Case::size)
        .reduce(|a, b| a.max(b))
        .context("no case to review")?;
    let script = script.map(app::load_script).transpose()?;
    let event_loop = super::event_loop("read the report's index.html instead")?;
    let mut app = app::ReviewApp::new(cases, script, view::window_for(largest), decide);
    let ran = event_loop
        .run_app(&mut app)
        .context("the event loop failed");
    match app.error.take().or(ran.err()) {
        Some(e) => Err(e),
        None => Ok(app.review.decisions),
    }
}
