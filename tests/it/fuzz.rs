//! Regression tests for the fuzzing findings (docs/fuzzing.md): the minimised
//! reproducers in `tests/data/fuzz/`, each found open and now fixed.

use fsac::source::Loader;
use std::path::Path;

/// No file but the entry exists.
struct NoFiles;

impl Loader for NoFiles {
    fn load(&self, _: &str, path: &str) -> Result<(String, String), String> {
        Err(format!("{path}: no such file"))
    }
}

fn input(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

fn rendered(name: &str) -> String {
    crate::support::rendered(&fsac::check(name, &input(name), &NoFiles))
}

/// Every reproducer checks, renders and formats without panicking.
#[test]
fn reproducers_do_not_panic() {
    for name in [
        "record_width_wraps.fsa",
        "render_escape.fsa",
        "render_lone_cr.fsa",
    ] {
        let _ = rendered(name);
        let _ = fsac::syntax::format_source(fsac::source::SourceId(0), &input(name));
    }
}

/// Fixed by the value-width bound (E0217, `check/limits.rs`).
#[test]
fn record_wider_than_u32_is_rejected() {
    let name = "record_width_wraps.fsa";
    let checked = fsac::check(name, &input(name), &NoFiles);
    assert!(checked.has_errors(), "a slot of 2^32 reals checked clean");
}

/// Fixed by `diag/escape.rs`.
#[test]
fn rendering_escapes_control_characters() {
    let out = rendered("render_escape.fsa");
    assert!(!out.contains('\u{1b}'), "{out:?}");
}

/// Fixed by `source::lone_cr_as_lf`.
#[test]
fn rendering_handles_lone_cr() {
    let out = rendered("render_lone_cr.fsa");
    assert!(!out.contains('\r'), "{out:?}");
}
