//! Loading the files of one compilation: the entry, everything it `use`s, and `std` modules.
//!
//! Files are loaded depth first, each once (by the canonical name the
//! [`Loader`] returns), so a cycle shows up as a file that is still on the
//! stack when it is used again.

use super::suggest;
use crate::diag::{Code, Diagnostic};
use crate::source::{Loader, ProjectError, SourceId, SourceMap};
use crate::stdlib;
use crate::syntax::ast;
use std::collections::HashMap;

/// One parsed file and where its `use` items lead.
pub(crate) struct LoadedFile {
    pub id: SourceId,
    pub name: String,
    pub ast: ast::File,
    pub trivia: ast::Trivia,
    /// The text, for reading comments between items.
    pub text: String,
    /// The parser reported an error, so items may be missing from `ast`.
    pub broken: bool,
    /// For the index of each `use` item in `ast.items` that could be loaded: the file it names.
    pub use_targets: HashMap<usize, usize>,
}

pub(crate) struct Loaded {
    pub sources: SourceMap,
    /// The entry first, then the others in the order they were first used.
    pub files: Vec<LoadedFile>,
    pub diagnostics: Vec<Diagnostic>,
}

fn parse(id: SourceId, text: &str) -> (ast::File, ast::Trivia, Vec<Diagnostic>) {
    let parsed = crate::syntax::parse(id, text);
    (parsed.file, parsed.trivia, parsed.diagnostics)
}

struct ModuleLoader<'l> {
    loader: &'l dyn Loader,
    out: Loaded,
    by_name: HashMap<String, usize>,
    stack: Vec<usize>,
}

pub(crate) fn load_all(entry_name: &str, entry_text: &str, loader: &dyn Loader) -> Loaded {
    let mut ml = ModuleLoader {
        loader,
        out: Loaded {
            sources: SourceMap::new(),
            files: Vec::new(),
            diagnostics: Vec::new(),
        },
        by_name: HashMap::new(),
        stack: Vec::new(),
    };
    ml.load(entry_name.to_string(), entry_text.to_string());
    ml.out
}

impl ModuleLoader<'_> {
    fn load(&mut self, name: String, text: String) -> usize {
        let id = self.out.sources.add(name.clone(), text);
        let (file, trivia, diags) = parse(id, &self.out.sources.get(id).text);
        let broken = crate::diag::has_errors(&diags);
        self.out.diagnostics.extend(diags);
        let index = self.out.files.len();
        self.by_name.insert(name.clone(), index);
        let uses: Vec<(usize, ast::UseItem)> = file
            .items
            .iter()
            .enumerate()
            .filter_map(|(i, item)| match item {
                ast::Item::Use(u) => Some((i, u.clone())),
                _ => None,
            })
            .collect();
        self.out.files.push(LoadedFile {
            id,
            name: name.clone(),
            ast: file,
            trivia,
            text: self.out.sources.get(id).text.clone(),
            broken,
            use_targets: HashMap::new(),
        });
        self.project_lines(&name, index);
        self.stack.push(index);
        for (item_index, u) in uses {
            if let Some(target) = self.load_use(&name, &u) {
                self.out.files[index].use_targets.insert(item_index, target);
            }
        }
        self.stack.pop();
        index
    }

    /// Hands the file's `project` line (at most one) to the loader, which
    /// resolves its later `use` items from there.
    fn project_lines(&mut self, name: &str, index: usize) {
        let mut first: Option<crate::source::Span> = None;
        let mut diags = Vec::new();
        for item in &self.out.files[index].ast.items {
            let ast::Item::Project(p) = item else {
                continue;
            };
            if let Some(before) = first {
                diags.push(
                    Diagnostic::new(Code::DuplicateProject, "a second `project` line")
                        .at(p.span, "the module root is already set")
                        .with_label(before, "set by this line")
                        .with_help("keep one `project` line per file"),
                );
                continue;
            }
            first = Some(p.span);
            if let Err(e) = self.loader.set_project(name, &p.path) {
                let generic = "a `project` path is a folder, relative to this file's folder, holding the modules its `use` lines name";
                let (code, why, label, help) = match e {
                    ProjectError::Unusable(why) => (Code::ProjectNotFound, why, "here", generic),
                    ProjectError::Mismatch(why) => (Code::ProjectMismatch, why, "here", generic),
                    ProjectError::Outside(why) => (
                        Code::ProjectNotFound,
                        why,
                        "outside what a `project` line may name",
                        "name a folder inside the repository or the `fsa.toml` project this file is in, or choose the project on the command line with `--project DIR`",
                    ),
                };
                diags.push(
                    Diagnostic::new(
                        code,
                        format!("cannot use `{}` as the project folder", p.path),
                    )
                    .at(p.path_span, label)
                    .with_note(why)
                    .with_help(help),
                );
            }
        }
        self.out.diagnostics.extend(diags);
    }

    /// Loads the module a `use` names (if not yet loaded) and returns its index.
    fn load_use(&mut self, importer: &str, u: &ast::UseItem) -> Option<usize> {
        let (Some(first), Some(last)) = (u.path.first(), u.path.last()) else {
            let d = Diagnostic::new(Code::ModuleNotFound, "`use` without a module path")
                .at(u.span, "no module named here")
                .with_help("write the module before the name, as in `use pr2.world.Room`");
            self.out.diagnostics.push(d);
            return None;
        };
        let path_span = first.span.to(last.span);
        let dotted: Vec<&str> = u.path.iter().map(|i| i.name.as_str()).collect();
        let (name, text) = if first.name == "std" && u.path.len() == 2 {
            let module = &u.path[1].name;
            match stdlib::module(module) {
                Some(text) => (stdlib::source_name(module), text.to_string()),
                None => {
                    let mut d =
                        Diagnostic::new(Code::ModuleNotFound, format!("no module `std.{module}`"))
                            .at(path_span, "not in the standard library");
                    if let Some(help) = suggest::did_you_mean(module, stdlib::names()) {
                        d = d.with_help(help);
                    }
                    self.out.diagnostics.push(d);
                    return None;
                }
            }
        } else {
            let rel = format!("{}.fsa", dotted.join("/"));
            // Beside the importer first, then from the project's root.
            match self.loader.load(importer, &rel) {
                Ok(found) => found,
                Err(message) => match self.loader.load_from_root(&rel) {
                    Some(Ok(found)) => found,
                    root => {
                        let mut d = Diagnostic::new(
                            Code::ModuleNotFound,
                            format!("cannot read module `{}`", dotted.join(".")),
                        )
                        .at(path_span, format!("looked for `{rel}` beside this file"))
                        .with_note(message);
                        if let Some(Err(from_root)) = root {
                            d = d.with_note(from_root);
                        }
                        self.out.diagnostics.push(d);
                        return None;
                    }
                },
            }
        };
        if let Some(&known) = self.by_name.get(&name) {
            if let Some(pos) = self.stack.iter().position(|&f| f == known) {
                let mut cycle: Vec<&str> = self.stack[pos..]
                    .iter()
                    .map(|&f| self.out.files[f].name.as_str())
                    .collect();
                cycle.push(&self.out.files[known].name);
                let d = Diagnostic::new(
                    Code::CyclicUse,
                    format!("modules use each other in a cycle: {}", cycle.join(" -> ")),
                )
                .at(path_span, "this `use` closes the cycle")
                .with_help("move the items both files need into a third file that both can use");
                self.out.diagnostics.push(d);
            }
            return Some(known);
        }
        Some(self.load(name, text))
    }
}
