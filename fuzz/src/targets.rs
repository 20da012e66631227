//! The byte-level fuzz targets of the surfaces that read something other
//! than `.fsa` text (the bridge's lines, LSP frames, exports, diffs): one
//! table the loop (`fuzzloop run --target NAME`) and `repro --target` read.
//! Each target's property and seeds live in its own module of this crate;
//! the cargo-fuzz target of the same name calls the same property.

/// One byte-level target: its property and a few realistic seed inputs.
pub struct Target {
    pub name: &'static str,
    /// `Err(why)` on a violated property; a panic is a finding too.
    pub property: fn(&[u8]) -> Result<(), String>,
    pub seeds: fn() -> Vec<Vec<u8>>,
}

/// Every byte-level target, by name.
pub const TARGETS: &[Target] = &[
    Target {
        name: "bridge_line",
        property: crate::bridge_line::fuzz_bridge_line,
        seeds: crate::bridge_line::seeds_bridge_line,
    },
    Target {
        name: "bridge_exchange",
        property: crate::bridge_exchange::fuzz_bridge_exchange,
        seeds: crate::bridge_exchange::seeds_bridge_exchange,
    },
    Target {
        name: "export",
        property: crate::export::fuzz_export,
        seeds: crate::export::seeds_export,
    },
    Target {
        name: "diff",
        property: crate::diff::fuzz_diff,
        seeds: crate::diff::seeds_diff,
    },
    Target {
        name: "lsp_frames",
        property: crate::lsp_frames::fuzz_lsp_frames,
        seeds: crate::lsp_frames::seeds_lsp_frames,
    },
    Target {
        name: "lsp_edits",
        property: crate::lsp_edits::fuzz_lsp_edits,
        seeds: crate::lsp_edits::seeds_lsp_edits,
    },
];

/// The target called `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// The names, for usage lines.
pub fn names() -> Vec<&'static str> {
    TARGETS.iter().map(|t| t.name).collect()
}
