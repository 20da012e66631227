//! The settings page: docs/settings.md is what `fsac::settings::markdown()` generates.

use std::path::Path;

#[test]
fn docs_page_is_generated_from_the_table() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/settings.md");
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    // Written nowhere: a stale page is fixed by regenerating it, on purpose.
    assert!(
        committed == fsac::settings::markdown(),
        "docs/settings.md differs from the settings table in src/settings.rs; regenerate it with\n\
         cargo run -q -- evolve --list-settings --format markdown > docs/settings.md"
    );
}
