//! The standard library: `.fsa` modules embedded in the binary, imported as `use std.NAME`.

/// Every embedded module: (module name, source text). The source name of
/// module `geometry` is `std/geometry.fsa`.
const MODULES: &[(&str, &str)] = &[("geometry", include_str!("../stdlib/geometry.fsa"))];

/// The text of `std.NAME`, if there is such a module.
pub fn module(name: &str) -> Option<&'static str> {
    MODULES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// The names of all embedded modules, for suggestions.
pub fn names() -> impl Iterator<Item = &'static str> {
    MODULES.iter().map(|(n, _)| *n)
}

/// The source name under which `std.NAME` appears in diagnostics.
pub fn source_name(name: &str) -> String {
    format!("std/{name}.fsa")
}
