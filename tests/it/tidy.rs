//! Tidy: the crate's one-way module layers and its IO rule, checked on the
//! source text.
//!
//! Every `.rs` file under `src/` belongs to a top-level module (`src/rng.rs`
//! → `rng`, `src/check/lower/expr.rs` → `check`). Each reference it makes to
//! another top-level module (`use crate::x`, grouped `use crate::{x, y::z}`,
//! `pub use`, inline `crate::x::f()`, `$crate::x`, and `super::` chains that
//! climb to the crate root) must be allowed by [`LAYERS`], and that table must
//! be acyclic. Only `src/cli/` and `src/main.rs` may name `std::fs`,
//! `std::env`, `std::process::exit` or the print macros. Comments, string
//! literals and `#[cfg(test)]` items are skipped: test code may use more.
//! No function in `src/cli/` is longer than [`MAX_CLI_FN_LINES`]: the cli
//! renders and writes, and the logic it would grow belongs to the library.
//!
//! The checker is a pure function over `(path, text)` pairs; the tests at the
//! bottom feed it small sources, `layers_of_src` and `io_only_in_cli` feed it
//! the files on disk. Run with `cargo test --release tidy`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// In a table row, "may use every other module".
const EVERY: &str = "*";

/// Top-level module → the top-level modules it may use besides itself.
/// `src/lib.rs` and `src/main.rs` are crate roots and may use everything.
/// Keep in step with docs/ARCHITECTURE.md.
const LAYERS: &[(&str, &[&str])] = &[
    ("source", &[]),
    ("rng", &[]),
    ("settings", &[]),
    ("rbf", &["detmath"]),
    ("datagen", &[]),
    ("stdlib", &[]),
    ("detmath", &[]),
    ("diag", &["source"]),
    ("syntax", &["source", "diag"]),
    ("fsa", &["syntax", "source"]),
    ("props", &["fsa"]),
    (
        "check",
        &[
            "syntax", "fsa", "props", "settings", "rbf", "stdlib", "source", "diag", "detmath",
        ],
    ),
    ("evolve", &["fsa", "rng", "settings"]),
    (
        "sim",
        &[
            "check", "fsa", "props", "evolve", "rng", "rbf", "settings", "source", "diag",
            "detmath",
        ],
    ),
    (
        "evolved",
        &[
            "sim", "evolve", "check", "fsa", "props", "syntax", "settings", "source", "diag",
        ],
    ),
    (
        "bridge",
        &["sim", "evolve", "check", "fsa", "rng", "diag", "source"],
    ),
    ("export", &["fsa"]),
    (
        "lsp",
        &[
            "check", "fsa", "props", "syntax", "settings", "source", "diag",
        ],
    ),
    (
        "diff",
        &["check", "fsa", "sim", "evolve", "syntax", "source", "diag"],
    ),
    ("cli", &[EVERY]),
];

/// Files that may do IO: the cli layer and the binary's `main`.
const IO_LAYER: &[&str] = &["src/cli/", "src/main.rs"];

/// Macros that write to the terminal.
const PRINT_MACROS: &[&str] = &["println", "eprintln", "print", "eprint"];

/// The longest a function in `src/cli/` may be, in lines from `fn` to its
/// closing brace.
const MAX_CLI_FN_LINES: usize = 120;

#[test]
fn layer_table_is_acyclic() {
    if let Err(e) = layer_order(LAYERS) {
        panic!("the layer table in tests/it/tidy.rs: {e}");
    }
}

#[test]
fn layers_of_src() {
    let files = src_files();
    let found = layer_violations(&as_refs(&files), LAYERS);
    assert!(
        found.is_empty(),
        "{} forbidden module edge(s) in src/ (table in tests/it/tidy.rs):\n{}",
        found.len(),
        found.join("\n")
    );
}

#[test]
fn io_only_in_cli() {
    let files = src_files();
    let found = io_violations(&as_refs(&files));
    assert!(
        found.is_empty(),
        "{} IO use(s) outside src/cli/:\n{}",
        found.len(),
        found.join("\n")
    );
}

#[test]
fn cli_functions_are_short() {
    let files = src_files();
    let cli: Vec<(&str, &str)> = as_refs(&files)
        .into_iter()
        .filter(|(path, _)| path.starts_with("src/cli/"))
        .collect();
    let found = long_functions(&cli, MAX_CLI_FN_LINES);
    assert!(
        found.is_empty(),
        "{} function(s) in src/cli/ over {MAX_CLI_FN_LINES} lines (move the logic into the \
         library, or split the rendering):\n{}",
        found.len(),
        found.join("\n")
    );
}

/// The one module allowed `unsafe` (issue 28: the JIT's calls into finished code).
const UNSAFE_MODULE: &str = "src/sim/jit/native.rs";

/// `unsafe` (the keyword, and `allow(unsafe_code)`) appears in no source
/// file but [`UNSAFE_MODULE`], where each `unsafe` block, function and
/// call carries a `// SAFETY:` comment just above it; the crate still
/// denies `unsafe_code` everywhere else.
#[test]
fn unsafe_only_in_the_jit_module() {
    let files = src_files();
    let found = unsafe_violations(&as_refs(&files));
    assert!(
        found.is_empty(),
        "{} `unsafe` use(s) outside {UNSAFE_MODULE} or without a SAFETY comment:\n{}",
        found.len(),
        found.join("\n")
    );
    let manifest =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
            .expect("Cargo.toml");
    assert!(
        manifest.contains("unsafe_code = \"deny\""),
        "Cargo.toml no longer denies unsafe_code"
    );
}

#[test]
fn unsafe_checker_reports_what_it_should() {
    let files = [
        ("src/sim/engine.rs", "fn f() { unsafe { g() } }\n"),
        (
            "src/sim/x.rs",
            "#![allow(unsafe_code)]\n// unsafe in a comment\nconst S: &str = \"unsafe\";\n",
        ),
        (
            UNSAFE_MODULE,
            "fn f() {\n    // SAFETY: argued.\n    unsafe { g() }\n    unsafe { h() }\n}\n",
        ),
    ];
    assert_eq!(
        unsafe_violations(&files),
        [
            "src/sim/engine.rs:1: `unsafe` outside the JIT's native module",
            "src/sim/x.rs:1: `unsafe` outside the JIT's native module",
            "src/sim/jit/native.rs:4: `unsafe` without a `// SAFETY:` comment right above it",
        ]
    );
}

fn unsafe_violations(files: &[(&str, &str)]) -> Vec<String> {
    let mut out = Vec::new();
    for (path, text) in files {
        let lines: Vec<&str> = text.lines().collect();
        for t in lex(text) {
            let hit = t.is_ident() && (t.is("unsafe") || t.is("unsafe_code"));
            if !hit {
                continue;
            }
            if *path != UNSAFE_MODULE {
                out.push(format!(
                    "{path}:{}: `unsafe` outside the JIT's native module",
                    t.line
                ));
                continue;
            }
            if !t.is("unsafe") {
                continue;
            }
            // The comment lines right above (attributes skipped) must argue it.
            let mut k = t.line.saturating_sub(1);
            while k > 0 && lines[k - 1].trim_start().starts_with("#[") {
                k -= 1;
            }
            let mut argued = false;
            while k > 0 && lines[k - 1].trim_start().starts_with("//") {
                argued |= lines[k - 1].contains("SAFETY:") || lines[k - 1].contains("# Safety");
                k -= 1;
            }
            if !argued {
                out.push(format!(
                    "{path}:{}: `unsafe` without a `// SAFETY:` comment right above it",
                    t.line
                ));
            }
        }
    }
    out
}

/// Every `.rs` file below `src/` as (path relative to the crate with `/`, text),
/// sorted so that the report is stable.
fn src_files() -> Vec<(String, String)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
        let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        for entry in entries {
            let path = entry.expect("a directory entry").path();
            if path.is_dir() {
                walk(root, &path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let rel = path.strip_prefix(root).expect("below the crate root");
                let rel: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                let text = std::fs::read_to_string(&path)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                out.push((rel.join("/"), text));
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    walk(root, &root.join("src"), &mut out);
    out.sort();
    out
}

fn as_refs(files: &[(String, String)]) -> Vec<(&str, &str)> {
    files
        .iter()
        .map(|(p, t)| (p.as_str(), t.as_str()))
        .collect()
}

// ---------------------------------------------------------------- the table

/// The modules in an order where each comes after everything it may use, or
/// why there is none (a cycle, a module listed twice, an unknown name).
fn layer_order<'a>(table: &[(&'a str, &[&'a str])]) -> Result<Vec<&'a str>, String> {
    let mut deps: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for &(module, _) in table {
        if deps.insert(module, BTreeSet::new()).is_some() {
            return Err(format!("module `{module}` is listed twice"));
        }
    }
    let names: Vec<&str> = deps.keys().copied().collect();
    for &(module, may_use) in table {
        for &used in may_use {
            let set = deps.get_mut(module).expect("inserted above");
            if used == EVERY {
                set.extend(names.iter().copied().filter(|&m| m != module));
            } else if names.contains(&used) {
                set.insert(used);
            } else {
                return Err(format!(
                    "module `{module}` may use `{used}`, which is not in the table"
                ));
            }
        }
        deps.get_mut(module).expect("inserted above").remove(module);
    }
    // Kahn: repeatedly take the modules whose uses are all placed already.
    let mut order = Vec::new();
    while !deps.is_empty() {
        let ready: Vec<&str> = deps
            .iter()
            .filter(|(_, uses)| uses.iter().all(|u| order.contains(u)))
            .map(|(&m, _)| m)
            .collect();
        if ready.is_empty() {
            let stuck: Vec<&str> = deps.keys().copied().collect();
            return Err(format!(
                "the table has a cycle among {}",
                stuck
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        for m in ready {
            deps.remove(m);
            order.push(m);
        }
    }
    Ok(order)
}

// ---------------------------------------------------------------- the checks

/// Every reference from one top-level module to another that `table` does
/// not allow, as `src/path.rs:LINE: module `a` uses `b`, ...`.
fn layer_violations(files: &[(&str, &str)], table: &[(&str, &[&str])]) -> Vec<String> {
    let allowed = |from: &str, to: &str| {
        table.iter().any(|&(m, uses)| {
            m == from && (uses.contains(&to) || (uses.contains(&EVERY) && to != EVERY))
        })
    };
    let listed = |m: &str| table.iter().any(|&(t, _)| t == m);
    let skipped = test_only_files(files);
    let mut out = BTreeSet::new();
    let mut unlisted = BTreeMap::new();
    for &(path, text) in files {
        let Some((module, depth)) = module_of(path) else {
            continue; // a crate root: may use everything
        };
        if skipped.iter().any(|s| path.starts_with(s.as_str())) {
            continue;
        }
        if !listed(module) {
            unlisted.entry(module).or_insert(path);
            continue;
        }
        for p in scan(text, depth).paths {
            let Some((used, line)) = root_item(&p.segments, p.depth) else {
                continue;
            };
            let why = if used == EVERY {
                "a glob of the crate root, which hides its edges".to_string()
            } else if used == module || allowed(module, &used) {
                continue;
            } else if !listed(&used) {
                format!(
                    "`{used}`, which is not in the layer table (add it to the table in \
                     tests/it/tidy.rs and docs/ARCHITECTURE.md)"
                )
            } else {
                format!("`{used}`, which the layer table forbids")
            };
            out.insert((path, line, format!("module `{module}` uses {why}")));
        }
    }
    let mut report: Vec<String> = unlisted
        .into_iter()
        .map(|(module, path)| {
            format!(
                "{path}: module `{module}` is not in the layer table; add it to the table in \
                 tests/it/tidy.rs and docs/ARCHITECTURE.md"
            )
        })
        .collect();
    report.extend(
        out.into_iter()
            .map(|(path, line, msg)| format!("{path}:{line}: {msg}")),
    );
    report
}

/// Every use of `std::fs`, `std::env`, `std::process::exit` or a print macro
/// outside [`IO_LAYER`], as `src/path.rs:LINE: ...`.
fn io_violations(files: &[(&str, &str)]) -> Vec<String> {
    let skipped = test_only_files(files);
    let mut out = BTreeSet::new();
    for &(path, text) in files {
        let exempt = IO_LAYER.iter().any(|p| path.starts_with(p));
        if exempt || skipped.iter().any(|s| path.starts_with(s.as_str())) {
            continue;
        }
        let depth = module_of(path).map_or(0, |(_, d)| d);
        let found = scan(text, depth);
        for p in &found.paths {
            let names: Vec<&str> = p.segments.iter().map(|(s, _)| s.as_str()).collect();
            let what = match names.as_slice() {
                ["std", "fs", ..] => "std::fs",
                ["std", "env", ..] => "std::env",
                ["std", "process", "exit", ..] | ["process", "exit", ..] => "std::process::exit",
                _ => continue,
            };
            out.insert((path, p.segments[0].1, format!("`{what}`")));
        }
        for (name, line) in found.macros {
            out.insert((path, line, format!("`{name}!`")));
        }
    }
    out.into_iter()
        .map(|(path, line, what)| {
            format!("{path}:{line}: {what} outside src/cli/; IO belongs to the cli layer")
        })
        .collect()
}

/// Every function with a body longer than `max` lines (from its `fn` to its
/// closing brace, comments included), as `src/path.rs:LINE: ...`.
fn long_functions(files: &[(&str, &str)], max: usize) -> Vec<String> {
    let mut out = Vec::new();
    for &(path, text) in files {
        for (name, line, lines) in function_lengths(text) {
            if lines > max {
                out.push(format!(
                    "{path}:{line}: fn `{name}` is {lines} lines long (at most {max})"
                ));
            }
        }
    }
    out
}

/// Each function with a body (name, line of its `fn`, lines to its closing
/// brace), nested ones too; `fn` pointer types and bodiless trait methods
/// are not functions here.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let toks = lex(text);
    let mut out = Vec::new();
    for (i, t) in toks.iter().enumerate() {
        let Some(name) = toks.get(i + 1).filter(|n| t.is("fn") && n.is_ident()) else {
            continue;
        };
        // The body is the first `{` outside the signature's brackets; a `;`
        // there first means there is none.
        let mut j = i + 2;
        while j < toks.len() && !toks[j].is("{") && !toks[j].is(";") {
            j = if toks[j].is("(") || toks[j].is("[") {
                matching(&toks, j) + 1
            } else {
                j + 1
            };
        }
        if !tok_is(&toks, j, "{") {
            continue;
        }
        let close = matching(&toks, j);
        let end = toks.get(close).map_or(t.line, |c| c.line);
        out.push((name.text.clone(), t.line, end - t.line + 1));
    }
    out
}

/// The top-level module of a file below `src/` and how deep the file's own
/// module sits below the crate root; `None` for the crate roots.
fn module_of(path: &str) -> Option<(&str, usize)> {
    let rel = path.strip_prefix("src/")?;
    if rel == "lib.rs" || rel == "main.rs" {
        return None;
    }
    let parts: Vec<&str> = rel.split('/').collect();
    let top = parts[0].strip_suffix(".rs").unwrap_or(parts[0]);
    let depth = parts.len() - usize::from(parts.last() == Some(&"mod.rs"));
    Some((top, depth))
}

/// Prefixes of the files that `#[cfg(test)] mod name;` declarations make
/// test-only (`src/x/name.rs` and everything below `src/x/name/`).
fn test_only_files(files: &[(&str, &str)]) -> Vec<String> {
    let mut out = Vec::new();
    for &(path, text) in files {
        let depth = module_of(path).map_or(0, |(_, d)| d);
        let dir = match path.rsplit_once('/') {
            Some((dir, "mod.rs" | "lib.rs" | "main.rs")) => dir.to_string(),
            _ => path.trim_end_matches(".rs").to_string(),
        };
        for name in scan(text, depth).test_modules {
            out.push(format!("{dir}/{name}.rs"));
            out.push(format!("{dir}/{name}/"));
        }
    }
    out
}

/// The first segment below the crate root that `segments` names, with its
/// line, for a path written `depth` modules below the root; `None` if the
/// path does not start at the crate root or never climbs to it.
fn root_item(segments: &[(String, usize)], depth: usize) -> Option<(String, usize)> {
    let (first, rest) = segments.split_first()?;
    let mut level = match first.0.as_str() {
        "crate" | "$crate" => 0,
        "super" => depth.checked_sub(1)?,
        "self" => depth,
        _ => return None,
    };
    for (name, line) in rest {
        match name.as_str() {
            "super" => level = level.checked_sub(1)?,
            "self" => {}
            _ if level == 0 => return Some((name.clone(), *line)),
            _ => return None,
        }
    }
    None
}

// ---------------------------------------------------------------- the scanner

/// One path as written, use trees expanded (`a::{b, c::d}` → `a::b`, `a::c::d`).
#[derive(Debug)]
struct PathRef {
    /// Each segment with its line.
    segments: Vec<(String, usize)>,
    /// How deep below the crate root the path is written (inline `mod`s count).
    depth: usize,
}

#[derive(Debug, Default)]
struct Scan {
    paths: Vec<PathRef>,
    /// Print macros called, with their lines.
    macros: Vec<(String, usize)>,
    /// Names in `#[cfg(test)] mod name;`.
    test_modules: Vec<String>,
}

/// The paths, print macros and test-only file modules of one file whose
/// module is `depth` below the crate root, outside `#[cfg(test)]` items.
fn scan(text: &str, depth: usize) -> Scan {
    let toks = lex(text);
    let mut out = Scan::default();
    // One entry per open `{`: does it open an inline `mod`?
    let mut braces: Vec<bool> = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        let here = depth + braces.iter().filter(|&&m| m).count();
        let t = &toks[i];
        if t.is("#") && is_cfg_test(&toks, i + 1) {
            let (end, module) = skip_item(&toks, i + 7);
            out.test_modules.extend(module);
            i = end;
            continue;
        }
        if t.is("mod") && toks.get(i + 1).is_some_and(Tok::is_ident) && tok_is(&toks, i + 2, "{") {
            braces.push(true);
            i += 3;
            continue;
        }
        let prev = i.checked_sub(1).map(|p| &toks[p]);
        let leading_colons = t.is("::")
            && toks.get(i + 1).is_some_and(Tok::is_ident)
            && !prev.is_some_and(|p| p.is_ident() || p.is(">"));
        let path_start =
            t.is_ident() && tok_is(&toks, i + 1, "::") && !prev.is_some_and(|p| p.is("::"));
        if leading_colons || path_start {
            let start = if leading_colons { i + 1 } else { i };
            let mut expanded = Vec::new();
            let end = use_tree(&toks, start, Vec::new(), &mut expanded);
            if is_macro_call(&toks, end) {
                if let Some(last) = expanded.last().and_then(|p| p.last()) {
                    if PRINT_MACROS.contains(&last.0.as_str()) {
                        out.macros.push(last.clone());
                    }
                }
            }
            out.paths
                .extend(expanded.into_iter().map(|segments| PathRef {
                    segments,
                    depth: here,
                }));
            i = end.max(i + 1);
            continue;
        }
        if t.is_ident() && PRINT_MACROS.contains(&t.text.as_str()) && is_macro_call(&toks, i + 1) {
            out.macros.push((t.text.clone(), t.line));
        }
        if t.is("{") {
            braces.push(false);
        } else if t.is("}") {
            braces.pop();
        }
        i += 1;
    }
    out
}

/// Is the `!` at `i` a macro call's (`name!(`, `name![`, `name!{`), not `!=`?
fn is_macro_call(toks: &[Tok], i: usize) -> bool {
    tok_is(toks, i, "!") && ["(", "[", "{"].iter().any(|b| tok_is(toks, i + 1, b))
}

/// Does `#` at `i - 1` start `#[cfg(test)]` (tokens `[ cfg ( test ) ]` at `i`)?
fn is_cfg_test(toks: &[Tok], i: usize) -> bool {
    ["[", "cfg", "(", "test", ")", "]"]
        .iter()
        .enumerate()
        .all(|(k, s)| tok_is(toks, i + k, s))
}

/// Skips the item that starts at `i` (after its `#[cfg(test)]`): further
/// attributes, then up to a `;` or through a `{...}` block at the item's own
/// nesting. Returns the index after it, and the name if it is `mod name;`.
fn skip_item(toks: &[Tok], mut i: usize) -> (usize, Option<String>) {
    while tok_is(toks, i, "#") && tok_is(toks, i + 1, "[") {
        i = matching(toks, i + 1) + 1;
    }
    let mut j = i;
    if tok_is(toks, j, "pub") {
        j += 1;
        if tok_is(toks, j, "(") {
            j = matching(toks, j) + 1;
        }
    }
    if tok_is(toks, j, "mod") && tok_is(toks, j + 2, ";") {
        if let Some(name) = toks.get(j + 1).filter(|t| t.is_ident()) {
            return (j + 3, Some(name.text.clone()));
        }
    }
    while i < toks.len() {
        let t = &toks[i];
        if t.is(";") {
            return (i + 1, None);
        } else if t.is("{") {
            return (matching(toks, i) + 1, None);
        } else if t.is("(") || t.is("[") {
            i = matching(toks, i) + 1;
        } else if t.is(")") || t.is("]") || t.is("}") {
            return (i, None); // the enclosing block ends: leave it to the caller
        } else {
            i += 1;
        }
    }
    (i, None)
}

/// The index of the bracket closing the one at `open` (or the end).
fn matching(toks: &[Tok], open: usize) -> usize {
    let mut depth = 0usize;
    for (k, t) in toks.iter().enumerate().skip(open) {
        if t.is("(") || t.is("[") || t.is("{") {
            depth += 1;
        } else if t.is(")") || t.is("]") || t.is("}") {
            depth -= 1;
            if depth == 0 {
                return k;
            }
        }
    }
    toks.len()
}

/// Reads a path or use tree at `i` below `prefix`, pushing every full path
/// to `out`; returns the index after it.
fn use_tree(
    toks: &[Tok],
    mut i: usize,
    mut path: Vec<(String, usize)>,
    out: &mut Vec<Vec<(String, usize)>>,
) -> usize {
    loop {
        let Some(t) = toks.get(i) else {
            out.push(path);
            return i;
        };
        if t.is_ident() || t.is("*") {
            path.push((t.text.clone(), t.line));
            i += 1;
        } else if t.is("{") {
            i += 1;
            while i < toks.len() && !toks[i].is("}") {
                let before = i;
                i = use_tree(toks, i, path.clone(), out);
                if tok_is(toks, i, ",") {
                    i += 1;
                } else if i == before || !tok_is(toks, i, "}") {
                    // Not a use tree after all; let the caller scan on.
                    return i.max(before + 1);
                }
            }
            return i + 1;
        } else {
            out.push(path);
            return i;
        }
        if tok_is(toks, i, "::") {
            i += 1;
            continue;
        }
        if tok_is(toks, i, "as") && toks.get(i + 1).is_some_and(Tok::is_ident) {
            i += 2;
        }
        out.push(path);
        return i;
    }
}

fn tok_is(toks: &[Tok], i: usize, s: &str) -> bool {
    toks.get(i).is_some_and(|t| t.is(s))
}

// ---------------------------------------------------------------- the lexer

/// A token: an identifier or keyword (`$crate` is one), a punctuation mark
/// (`::` is one), or `"lit"` standing for any literal.
#[derive(Debug)]
struct Tok {
    text: String,
    ident: bool,
    line: usize,
}

impl Tok {
    fn is(&self, s: &str) -> bool {
        self.text == s
    }

    fn is_ident(&self) -> bool {
        self.ident
    }
}

/// Rust tokens without comments, with every literal (strings, raw strings,
/// chars, numbers) reduced to one opaque token and lifetimes dropped.
fn lex(text: &str) -> Vec<Tok> {
    let c: Vec<char> = text.chars().collect();
    let at = |k: usize| c.get(k).copied().unwrap_or('\0');
    let ident_start = |ch: char| ch == '_' || ch.is_alphabetic();
    let ident_char = |ch: char| ch == '_' || ch.is_alphanumeric();
    let mut out = Vec::new();
    let mut line = 1;
    let mut i = 0;
    // Advances over c[from..to], counting lines.
    let lines_in = |from: usize, to: usize, line: &mut usize| {
        *line += c[from..to.min(c.len())]
            .iter()
            .filter(|&&ch| ch == '\n')
            .count();
    };
    let lit = |line: usize| Tok {
        text: "\"lit\"".into(),
        ident: false,
        line,
    };
    while i < c.len() {
        let ch = c[i];
        let start_line = line;
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && at(i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && at(i + 1) == '*' {
            // Block comments nest.
            let (from, mut depth) = (i, 0usize);
            while i < c.len() {
                if c[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            lines_in(from, i, &mut line);
        } else if ch == '"' {
            let from = i;
            i = quoted_end(&c, i + 1, '"');
            lines_in(from, i, &mut line);
            out.push(lit(start_line));
        } else if ch == '\'' {
            if at(i + 1) == '\\' {
                i = quoted_end(&c, i + 1, '\'');
                out.push(lit(start_line));
            } else if at(i + 2) == '\'' {
                i += 3;
                out.push(lit(start_line));
            } else {
                // A lifetime or a loop label: nothing a path check needs.
                i += 1;
                while i < c.len() && ident_char(c[i]) {
                    i += 1;
                }
            }
        } else if ch == '$' && c[i + 1..].starts_with(&['c', 'r', 'a', 't', 'e']) {
            out.push(Tok {
                text: "$crate".into(),
                ident: true,
                line,
            });
            i += 6;
        } else if ident_start(ch) {
            let from = i;
            while i < c.len() && ident_char(c[i]) {
                i += 1;
            }
            let word: String = c[from..i].iter().collect();
            let hashes = c[i..].iter().take_while(|&&h| h == '#').count();
            let raw_prefix = matches!(word.as_str(), "r" | "br" | "cr");
            if raw_prefix && at(i + hashes) == '"' {
                // r"..." / r#"..."#: ends at a quote followed by as many hashes.
                let from = i;
                i += hashes + 1;
                while i < c.len() {
                    if c[i] == '"'
                        && c[i + 1..]
                            .iter()
                            .take(hashes)
                            .filter(|&&h| h == '#')
                            .count()
                            == hashes
                    {
                        i += hashes + 1;
                        break;
                    }
                    i += 1;
                }
                lines_in(from, i, &mut line);
                out.push(lit(start_line));
            } else if word == "r" && hashes == 1 && ident_start(at(i + 1)) {
                // A raw identifier, r#type.
                let from = i + 1;
                i += 1;
                while i < c.len() && ident_char(c[i]) {
                    i += 1;
                }
                out.push(Tok {
                    text: c[from..i].iter().collect(),
                    ident: true,
                    line,
                });
            } else if matches!(word.as_str(), "b" | "c") && at(i) == '"' {
                let from = i;
                i = quoted_end(&c, i + 1, '"');
                lines_in(from, i, &mut line);
                out.push(lit(start_line));
            } else if word == "b" && at(i) == '\'' {
                i = quoted_end(&c, i + 1, '\'');
                out.push(lit(start_line));
            } else {
                out.push(Tok {
                    text: word,
                    ident: true,
                    line,
                });
            }
        } else if ch.is_ascii_digit() {
            while i < c.len() && (ident_char(c[i]) || c[i] == '.' && at(i + 1).is_ascii_digit()) {
                i += 1;
            }
            out.push(lit(line));
        } else if ch == ':' && at(i + 1) == ':' {
            out.push(Tok {
                text: "::".into(),
                ident: false,
                line,
            });
            i += 2;
        } else {
            out.push(Tok {
                text: ch.to_string(),
                ident: false,
                line,
            });
            i += 1;
        }
    }
    out
}

/// The index after the closing `quote` of a literal whose body starts at `i`
/// (backslash escapes skipped), or the end.
fn quoted_end(c: &[char], mut i: usize, quote: char) -> usize {
    while i < c.len() {
        match c[i] {
            '\\' => i += 2,
            ch if ch == quote => return i + 1,
            _ => i += 1,
        }
    }
    c.len()
}

// ---------------------------------------------------------------- the checker's own tests

/// The layer violations of the given in-memory files under [`LAYERS`].
fn layers(files: &[(&str, &str)]) -> Vec<String> {
    layer_violations(files, LAYERS)
}

#[test]
fn checker_reports_a_plain_use() {
    assert_eq!(
        layers(&[("src/syntax/x.rs", "use crate::check::Checked;\n")]),
        ["src/syntax/x.rs:1: module `syntax` uses `check`, which the layer table forbids"]
    );
}

#[test]
fn checker_reports_a_grouped_use_once_on_its_line() {
    let text = "use crate::{\n    source::Span,\n    sim::Fault,\n};\n";
    assert_eq!(
        layers(&[("src/fsa/model.rs", text)]),
        ["src/fsa/model.rs:3: module `fsa` uses `sim`, which the layer table forbids"]
    );
    let nested = "use crate::{syntax::{ast::{A, B}, print},\n  check::{self, Checked}};\n";
    assert_eq!(
        layers(&[("src/fsa/model.rs", nested)]),
        ["src/fsa/model.rs:2: module `fsa` uses `check`, which the layer table forbids"]
    );
}

#[test]
fn checker_reports_pub_use_inline_paths_and_dollar_crate() {
    let text = "pub use crate::sim as api;\n\
                fn f() -> u8 {\n    let x = crate::rbf::train(1, crate::rbf::Config {});\n    x\n}\n\
                macro_rules! m { () => { $crate::evolve::run() }; }\n";
    assert_eq!(
        layers(&[("src/fsa/exec.rs", text)]),
        [
            "src/fsa/exec.rs:1: module `fsa` uses `sim`, which the layer table forbids",
            "src/fsa/exec.rs:3: module `fsa` uses `rbf`, which the layer table forbids",
            "src/fsa/exec.rs:6: module `fsa` uses `evolve`, which the layer table forbids",
        ]
    );
}

#[test]
fn checker_allows_the_table_itself_and_the_roots() {
    let files = [
        (
            "src/sim/mod.rs",
            "pub use crate::evolve as api;\nuse crate::sim::x;\n",
        ),
        (
            "src/check/mod.rs",
            "use crate::{fsa::Fsa, rbf, stdlib::STD};\n",
        ),
        ("src/cli/mod.rs", "use crate::{check, sim, export::dot};\n"),
        ("src/lib.rs", "pub use crate::cli::main;\n"),
        ("src/main.rs", "fn main() { fsac::cli::main() }\n"),
        (
            "src/fsa/x.rs",
            "pub(crate) fn f() {}\npub(in crate::fsa) fn g() {}\n",
        ),
    ];
    assert_eq!(layers(&files), Vec::<String>::new());
}

#[test]
fn checker_skips_comments_and_literals() {
    let text = "// crate::sim\n/// crate::sim\n//! crate::sim\n\
                /* crate::sim /* nested */ crate::sim */\n\
                const S: &str = \"crate::sim::x \\\" crate::sim\";\n\
                const R: &str = r#\"crate::sim \" crate::sim\"#;\n\
                const B: &[u8] = b\"crate::sim\";\n\
                const C: char = '{';\nconst Q: char = '\\'';\n\
                fn f<'a>(x: &'a str) -> &'a str { x }\n\
                use crate::sim::Late;\n";
    assert_eq!(
        layers(&[("src/fsa/a.rs", text)]),
        ["src/fsa/a.rs:11: module `fsa` uses `sim`, which the layer table forbids"]
    );
}

#[test]
fn checker_skips_cfg_test_items() {
    let text = "#[cfg(test)]\nmod tests {\n    use crate::cli::x;\n    \
                fn f() { let _ = crate::cli::y('}'); }\n}\n\
                #[cfg(test)]\nuse crate::cli::z;\n\
                #[cfg(test)]\n#[allow(dead_code)]\nfn g() -> [u8; 1] { crate::cli::w() }\n\
                use crate::cli::after;\n";
    assert_eq!(
        layers(&[("src/syntax/x.rs", text)]),
        ["src/syntax/x.rs:11: module `syntax` uses `cli`, which the layer table forbids"]
    );
}

#[test]
fn checker_skips_files_of_cfg_test_modules() {
    let files = [
        ("src/check/lower.rs", "#[cfg(test)]\nmod tests;\n"),
        ("src/check/lower/tests.rs", "use crate::cli::x;\n"),
        ("src/check/lower/tests/more.rs", "use crate::cli::x;\n"),
        ("src/check/lower/expr.rs", "use crate::cli::x;\n"),
    ];
    assert_eq!(
        layers(&files),
        ["src/check/lower/expr.rs:1: module `check` uses `cli`, which the layer table forbids"]
    );
}

#[test]
fn checker_follows_super_to_the_crate_root() {
    let files = [
        // depth 1: `super` is the crate root.
        ("src/rng.rs", "use super::fsa::Fsa;\n"),
        // depth 2: `super` is `check`, `super::super` the root.
        (
            "src/check/lower.rs",
            "use super::table::Row;\nuse super::super::sim::Code;\n",
        ),
        // An inline module counts as one level more.
        (
            "src/evolve/search.rs",
            "pub mod tag {\n    use super::super::fsa::X;\n    use super::super::super::sim::Y;\n}\n\
             use super::super::{sim::Z, rng};\n",
        ),
        // The root's own glob hides every edge.
        ("src/diag/mod.rs", "use super::*;\n"),
    ];
    assert_eq!(
        layers(&files),
        [
            "src/check/lower.rs:2: module `check` uses `sim`, which the layer table forbids",
            "src/diag/mod.rs:1: module `diag` uses a glob of the crate root, which hides its edges",
            "src/evolve/search.rs:3: module `evolve` uses `sim`, which the layer table forbids",
            "src/evolve/search.rs:5: module `evolve` uses `sim`, which the layer table forbids",
            "src/rng.rs:1: module `rng` uses `fsa`, which the layer table forbids",
        ]
    );
}

#[test]
fn checker_rejects_modules_missing_from_the_table() {
    let files = [
        ("src/widgets/mod.rs", "pub mod a;\n"),
        ("src/widgets/a.rs", ""),
        ("src/fsa/x.rs", "use crate::gadgets::G;\n"),
    ];
    assert_eq!(
        layers(&files),
        [
            "src/widgets/mod.rs: module `widgets` is not in the layer table; add it to the \
             table in tests/it/tidy.rs and docs/ARCHITECTURE.md",
            "src/fsa/x.rs:1: module `fsa` uses `gadgets`, which is not in the layer table \
             (add it to the table in tests/it/tidy.rs and docs/ARCHITECTURE.md)",
        ]
    );
}

#[test]
fn checker_rejects_bad_tables() {
    let cyclic: &[(&str, &[&str])] = &[("a", &["b"]), ("b", &["c"]), ("c", &["a"]), ("d", &[])];
    let err = layer_order(cyclic).unwrap_err();
    assert!(
        err.contains("cycle") && err.contains("`a`") && !err.contains("`d`"),
        "{err}"
    );
    let everything: &[(&str, &[&str])] = &[("a", &[EVERY]), ("b", &["a"])];
    assert!(layer_order(everything).is_err());
    let unknown: &[(&str, &[&str])] = &[("a", &["nope"])];
    assert!(layer_order(unknown).unwrap_err().contains("`nope`"));
    let twice: &[(&str, &[&str])] = &[("a", &[]), ("a", &[])];
    assert!(layer_order(twice).is_err());
    let ok: &[(&str, &[&str])] = &[("top", &[EVERY]), ("mid", &["low"]), ("low", &[])];
    assert_eq!(layer_order(ok).unwrap(), ["low", "mid", "top"]);
}

#[test]
fn checker_reports_io_outside_cli() {
    let text = "use std::{io, fs};\nuse std::env::var;\n\
                fn f() {\n    std::fs::write(\"a\", \"b\").ok();\n    println!(\"{}\", 1);\n    \
                eprint!(\"x\");\n    std::process::exit(1);\n    process::exit(2);\n    \
                let _ = env!(\"CARGO_MANIFEST_DIR\");\n    let _ = \"println!(std::fs)\";\n}\n\
                #[cfg(test)]\nmod tests {\n    fn t() { std::fs::read(\"x\").ok(); println!(); }\n}\n";
    let io = "src/cli/load.rs";
    assert_eq!(
        io_violations(&[
            ("src/check/modules.rs", text),
            (io, text),
            ("src/main.rs", text)
        ]),
        [
            "src/check/modules.rs:1: `std::fs` outside src/cli/; IO belongs to the cli layer",
            "src/check/modules.rs:2: `std::env` outside src/cli/; IO belongs to the cli layer",
            "src/check/modules.rs:4: `std::fs` outside src/cli/; IO belongs to the cli layer",
            "src/check/modules.rs:5: `println!` outside src/cli/; IO belongs to the cli layer",
            "src/check/modules.rs:6: `eprint!` outside src/cli/; IO belongs to the cli layer",
            "src/check/modules.rs:7: `std::process::exit` outside src/cli/; IO belongs to the cli layer",
            "src/check/modules.rs:8: `std::process::exit` outside src/cli/; IO belongs to the cli layer",
        ]
    );
}

#[test]
fn checker_maps_files_to_modules() {
    assert_eq!(module_of("src/check/lower/expr.rs"), Some(("check", 3)));
    assert_eq!(module_of("src/check/mod.rs"), Some(("check", 1)));
    assert_eq!(module_of("src/check/lower/mod.rs"), Some(("check", 2)));
    assert_eq!(module_of("src/rng.rs"), Some(("rng", 1)));
    assert_eq!(module_of("src/lib.rs"), None);
    assert_eq!(module_of("src/main.rs"), None);
}

// ------------------------------------------------- the trial machine's rules

/// Words of stepping an automaton: the nesting bound, the trial's limit and
/// the reward's entry point. In the modules that run automata they may
/// appear only in the trial machine and the engine (issue 24).
const STEPPING_WORDS: &[&[&str]] = &[
    &["MAX_NESTING"],
    &["top_limit"],
    &[".", "limit"],
    &[".", "reward", "("],
];

/// The modules that run automata, and the two files of them that step.
const STEPPING_SCOPE: &[&str] = &["src/sim/", "src/bridge/"];
const STEPPING_FILES: &[&str] = &["src/sim/trial.rs", "src/sim/engine.rs"];

#[test]
fn stepping_only_in_the_trial_machine() {
    let files = src_files();
    let found = stepping_violations(&as_refs(&files));
    assert!(
        found.is_empty(),
        "stepping outside src/sim/trial.rs and src/sim/engine.rs (docs/ARCHITECTURE.md, \"One stepper\"):\n{}",
        found.join("\n")
    );
}

#[test]
fn no_file_level_import_cycles() {
    let files = src_files();
    let found = file_cycles(&as_refs(&files));
    assert!(
        found.is_empty(),
        "files that import each other (move what both need into the lower one):\n{}",
        found.join("\n")
    );
}

/// Each use of a stepping word outside [`STEPPING_FILES`] within
/// [`STEPPING_SCOPE`], as `path:line: ...`; `use` items (re-exports) aside.
fn stepping_violations(files: &[(&str, &str)]) -> Vec<String> {
    let mut out = Vec::new();
    for &(path, text) in files {
        let in_scope = STEPPING_SCOPE.iter().any(|p| path.starts_with(p));
        if !in_scope || STEPPING_FILES.contains(&path) {
            continue;
        }
        let toks = lex(text);
        let mut in_use = false;
        for i in 0..toks.len() {
            if toks[i].is("use") {
                in_use = true;
            } else if toks[i].is(";") {
                in_use = false;
            }
            if in_use {
                continue;
            }
            for word in STEPPING_WORDS {
                if word
                    .iter()
                    .enumerate()
                    .all(|(k, w)| tok_is(&toks, i + k, w))
                {
                    out.push(format!(
                        "{path}:{}: `{}` belongs to the trial machine",
                        toks[i].line,
                        word.concat()
                    ));
                }
            }
        }
    }
    out
}

/// The module path of a file below `src/` (`src/sim/trial.rs` → `sim::trial`,
/// `src/check/lower/mod.rs` → `check::lower`), and whether it is a module
/// root (`mod.rs`, or a top-level `x.rs`), whose edges to its children are
/// how Rust declares modules and do not count.
fn file_module(path: &str) -> Option<(Vec<String>, bool)> {
    let rel = path.strip_prefix("src/")?.strip_suffix(".rs")?;
    let mut parts: Vec<String> = rel.split('/').map(str::to_string).collect();
    let root = parts.last().is_some_and(|p| p == "mod") || parts.len() == 1;
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    Some((parts, root))
}

/// Pairs of files inside one top-level module that import each other, as
/// `a.rs <-> b.rs` (each pair once).
fn file_cycles(files: &[(&str, &str)]) -> Vec<String> {
    let modules: Vec<(Vec<String>, bool, &str)> = files
        .iter()
        .filter_map(|&(path, _)| file_module(path).map(|(m, root)| (m, root, path)))
        .collect();
    let file_of = |abs: &[String]| -> Option<usize> {
        (1..=abs.len()).rev().find_map(|n| {
            modules
                .iter()
                .position(|(m, _, _)| m.as_slice() == &abs[..n])
        })
    };
    let mut edges = BTreeSet::new();
    for (from, &(path, text)) in files.iter().enumerate() {
        let Some((here, root)) = file_module(path) else {
            continue;
        };
        if root {
            continue;
        }
        let Some(from) = modules.iter().position(|(_, _, p)| *p == files[from].0) else {
            continue;
        };
        for p in scan(text, here.len()).paths {
            let names: Vec<String> = p.segments.iter().map(|(s, _)| s.clone()).collect();
            let Some((first, rest)) = names.split_first() else {
                continue;
            };
            let mut abs: Vec<String> = match first.as_str() {
                "crate" => Vec::new(),
                "self" => here.clone(),
                "super" => here[..here.len().saturating_sub(1)].to_vec(),
                _ => continue,
            };
            let mut rest = rest.iter().peekable();
            while rest.peek().is_some_and(|s| *s == "super") {
                abs.pop();
                rest.next();
            }
            abs.extend(rest.cloned());
            let Some(to) = file_of(&abs) else { continue };
            let (tm, troot, _) = &modules[to];
            if to != from && !troot && tm.first() == here.first() {
                edges.insert((from, to));
            }
        }
    }
    edges
        .iter()
        .filter(|(a, b)| a < b && edges.contains(&(*b, *a)))
        .map(|&(a, b)| format!("{} <-> {}", modules[a].2, modules[b].2))
        .collect()
}

#[test]
fn checker_finds_stepping_outside_the_machine() {
    let files = [
        (
            "src/sim/lockstep.rs",
            "fn f() { if n >= top_limit {} let r = it.reward(0, e, 1); }",
        ),
        ("src/sim/trial.rs", "fn f() { if n >= top_limit {} }"),
        ("src/sim/mod.rs", "pub use bind::MAX_NESTING;"),
        ("src/cli/draw.rs", "fn f() { x.limit }"),
        (
            "src/bridge/mod.rs",
            "// MAX_NESTING in a comment\nfn g() { p.options().limit; }",
        ),
    ];
    let found = stepping_violations(&files);
    assert_eq!(found.len(), 3, "{found:#?}");
    assert!(
        found[0].starts_with("src/sim/lockstep.rs:1: `top_limit`"),
        "{found:#?}"
    );
    assert!(found[1].contains("`.reward(`"), "{found:#?}");
    assert!(
        found[2].starts_with("src/bridge/mod.rs:2: `.limit`"),
        "{found:#?}"
    );
}

#[test]
fn checker_finds_file_level_cycles() {
    let files = [
        (
            "src/sim/mod.rs",
            "mod a; mod b; pub use a::X; pub use b::Y;",
        ),
        ("src/sim/a.rs", "use super::b::Y; pub struct X;"),
        (
            "src/sim/b.rs",
            "use crate::sim::a::X; use super::Z; pub struct Y;",
        ),
        ("src/sim/c.rs", "use super::a::X;"),
        ("src/evolve/d.rs", "use crate::sim::a::X;"),
    ];
    assert_eq!(file_cycles(&files), vec!["src/sim/a.rs <-> src/sim/b.rs"]);
}

#[test]
fn counter_measures_functions_from_fn_to_closing_brace() {
    let text = "/// doc\n\
                pub fn short() -> u32 { 1 }\n\
                fn three(\n    f: fn(u32) -> u32,\n) {\n\
                    // \"}\" in a comment, and in a string: \"}\"\n\
                    let _ = \"}\";\n\
                    fn inner() {}\n\
                }\n\
                trait T {\n    fn bodiless(&self);\n    fn with_default(&self) where Self: Sized {\n    }\n}\n";
    assert_eq!(
        function_lengths(text),
        [
            ("short".to_string(), 2, 1),
            ("three".to_string(), 3, 7),
            ("inner".to_string(), 8, 1),
            ("with_default".to_string(), 12, 2),
        ]
    );
    let long = format!("fn long() {{\n{}}}\n", "    let _x = 1;\n".repeat(119));
    assert!(long_functions(&[("src/cli/a.rs", &long)], 121).is_empty());
    assert_eq!(
        long_functions(&[("src/cli/a.rs", &long)], 120),
        ["src/cli/a.rs:1: fn `long` is 121 lines long (at most 120)"]
    );
}
