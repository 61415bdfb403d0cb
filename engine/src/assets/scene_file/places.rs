//! Places in a scene file's text, as "line:column", for the errors that name them.

/// Line and column (1-based) of byte `offset` in `source`.
pub(crate) fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Where `"name"` first appears after `key:` in the source (for reference errors), as
/// "line:column"; where it first appears at all, or the start of the file, when it cannot be
/// found there.
pub(crate) fn place_of(source: &str, key: &str, name: &str) -> String {
    find_place(source, key, name).unwrap_or_else(|| {
        let fallback = source.find(&format!("\"{name}\"")).unwrap_or(0);
        let (l, c) = line_column(source, fallback);
        format!("{l}:{c}")
    })
}

/// Where `"name"` is written after `key:`, as "line:column"; `None` when it is not.
pub(crate) fn find_place(source: &str, key: &str, name: &str) -> Option<String> {
    let quoted = format!("\"{name}\"");
    let mut search = 0;
    while let Some(found) = source[search..].find(&quoted) {
        let at = search + found;
        let before = source[..at].trim_end();
        let before = before
            .strip_suffix("Some(")
            .map_or(before, |b| b.trim_end());
        if before.ends_with(&format!("{key}:")) {
            let (l, c) = line_column(source, at);
            return Some(format!("{l}:{c}"));
        }
        search = at + quoted.len();
    }
    None
}
