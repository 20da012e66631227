//! Embeds `docs/errors/*.md` (the pages `fsac explain CODE` prints) and the
//! stdlib sources, so the binary needs no files at run time.

// A build script reads docs/ and talks to cargo on stdout: IO is its job.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

use std::fmt::Write;
use std::path::Path;

fn main() {
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    let mut pages = String::from("/// (code, page) for every page in docs/errors.\npub const ERROR_PAGES: &[(&str, &str)] = &[\n");
    println!("cargo:rerun-if-changed=docs/errors");
    let mut names: Vec<String> = std::fs::read_dir("docs/errors")
        .map(|dir| {
            dir.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".md"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    for name in &names {
        let code = name.trim_end_matches(".md");
        // Read when the script runs, not when it was compiled: a build
        // directory copied from another checkout must still embed this
        // checkout's pages.
        let root = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
        let path = Path::new(&root).join("docs/errors").join(name);
        println!("cargo:rerun-if-changed={}", path.display());
        writeln!(
            pages,
            "    ({code:?}, include_str!({:?})),",
            path.display().to_string()
        )
        .expect("write to String");
    }
    pages.push_str("];\n");
    std::fs::write(Path::new(&out_dir).join("error_pages.rs"), pages)
        .expect("write error_pages.rs");
}
