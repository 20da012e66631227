//! Issue 24 item 5: one view of a checked automaton (`fsa::view`: states by
//! name, edges by outcome name, parameters by name in units), read by the
//! emitter, drawings, exports, `eval --states`, `run --trace`, the diff and
//! hover; nothing else reads `State::values`.

use crate::support::{examples_loader, rendered, DirLoader};
use fsac::fsa::view::{To, View};
use fsac::fsa::Value;
use fsac::lsp::{Disk, Server};
use fsac::source::Loader;
use serde_json::json;
use std::path::Path;

/// Where a state's values may be read for users: only in the view. (The
/// checker builds them, the search decodes genes into them, `sim` runs
/// them; `src/bridge/` is still to move onto the view.)
const READERS: &[&str] = &[
    "src/cli",
    "src/diff",
    "src/export",
    "src/lsp",
    "src/fsa/emit.rs",
];

fn rust_files(path: &Path, out: &mut Vec<std::path::PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .collect();
        entries.sort();
        for e in entries {
            rust_files(&e, out);
        }
    } else if path.extension().is_some_and(|e| e == "rs") {
        out.push(path.to_path_buf());
    }
}

#[test]
fn only_the_view_reads_a_states_values() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for r in READERS {
        rust_files(&root.join(r), &mut files);
    }
    assert!(files.len() > 20, "{files:?}");
    let mut found = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("read");
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            // A field read `.values` (not the method `.values()`), or the old accessor.
            let field = code.match_indices(".values").any(|(at, m)| {
                !code[at + m.len()..]
                    .chars()
                    .next()
                    .is_some_and(|c| c == '(' || c == '_' || c.is_alphanumeric())
            });
            if field || code.contains("param_values") {
                found.push(format!(
                    "{}:{}: {}",
                    f.strip_prefix(root).unwrap_or(f).display(),
                    n + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(
        found.is_empty(),
        "read through fsa::view instead:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_view_reads_an_automaton_by_names_and_units() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arrays");
    let text = std::fs::read_to_string(root.join("enum_choice.fsa")).expect("read");
    let checked = fsac::check::check("enum_choice.fsa", &text, &DirLoader { root });
    assert!(!checked.has_errors(), "{}", rendered(&checked));
    let item = &checked.fsas[0];
    let view = View::new(&item.fsa, &checked.table.signatures());
    assert_eq!(view.name, "Driver");
    assert_eq!(view.exits, vec!["done".to_string()]);
    let names: Vec<&str> = view.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["A", "B"]);
    assert_eq!(view.states[view.start].name, "A");
    let a = &view.states[0];
    assert_eq!(a.skill, "Steer");
    assert_eq!(a.edges, vec![("moved".to_string(), To::State(1))]);
    assert_eq!(a.ends, vec!["done".to_string()]);
    assert_eq!(view.to_name(&a.edges[0].1), "B");
    assert_eq!(view.to_name(&To::Exit("done".into())), "exit done");
    let p = &view.states[1].params;
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].name, "side");
    assert_eq!(p[0].value, Value::Choice("right".into()));
    assert_eq!(p[0].units, vec![1.0]);
}

/// The examples on disk, for the language server.
struct Examples;

impl Disk for Examples {
    fn loader(&self, _entry: &str) -> Box<dyn Loader + '_> {
        Box::new(examples_loader())
    }
}

/// Hover on a state name: besides its skill, the state as the view reads
/// it: its parameters in units and where each outcome leads.
#[test]
fn hover_on_a_state_shows_its_parameters_and_edges() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/runs/typed_slots.fsa"),
    )
    .expect("read");
    let uri = "file:///typed.fsa";
    let mut server = Server::new(Box::new(Examples), None, &[]);
    server.notification(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "fsa", "version": 1, "text": text}}),
    );
    server.flush();
    let hover = |server: &mut Server, needle: &str| {
        let (line, col) = text
            .lines()
            .enumerate()
            .find_map(|(i, l)| l.find(needle).map(|c| (i, c)))
            .expect("in the text");
        let r = server
            .request(
                "textDocument/hover",
                json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": col + 7}}),
            )
            .expect("a hover");
        let r: serde_json::Value = serde_json::from_str(&r).expect("the hover's JSON");
        r["contents"]["value"].as_str().unwrap_or("").to_string()
    };
    let act = hover(&mut server, "state Act_2");
    assert!(act.contains("state `Act_2` = `Act`"), "{act}");
    assert!(act.contains("`to = right`"), "{act}");
    assert!(act.contains("`done` → exit `done`"), "{act}");
    let look = hover(&mut server, "state Look_1");
    assert!(look.contains("`looked` → `Act_2`"), "{look}");
}
