//! Fuzz target `export` (issue 23): a `.fsa` text that checks, every one of
//! its automata exported to every robot runtime (`fsac export --to
//! smach|bt|scxml|yasmin`), under a spec path taken from the input (its
//! first line) or from a list of hostile names. Properties: nothing panics;
//! each XML output is well-formed (roxmltree) and its ids (SCXML) or names
//! within a machine (YASMIN) are unique; in the SMACH module, outside
//! comments, every string literal is a valid Python literal (JSON-style
//! escapes only, closed on its line) whose value is one fsac meant to
//! write (a name of the spec, the path, or one of the module's own words),
//! `SOURCE` is exactly the path, and the docstring holds no input but the
//! automaton's name. Python is never run: the literals are decoded here.

use fsac::check::Checked;
use fsac::cli::export::{render, Target};
use std::collections::BTreeSet;

/// Texts above this are not exported (the CLI's own bound is 8 MiB; the
/// exporters are linear in the spec except for inline nesting, which they bound).
const MAX_TEXT: usize = 1 << 16;

/// Spec paths that once broke out of a docstring or an XML comment.
const PATHS: &[&str] = &[
    "x\"\"\"; import os; os.system(\"echo INJECTED > pwned.txt\"); \"\"\".fsa",
    "a\\N.fsa",
    "pick--v2.fsa",
    "ctl\u{1b}\u{7}\u{7f}\u{85}.fsa",
    "q'\"<&>]]>-",
    "nl\nline\r.fsa",
    "\u{2028}\u{feff}\u{fffe}\u{10ffff}.fsa",
];

const TARGETS: [Target; 4] = [Target::Smach, Target::Bt, Target::Scxml, Target::Yasmin];

pub fn fuzz_export(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else {
        return Ok(());
    };
    if text.len() > MAX_TEXT {
        return Ok(());
    }
    let checked = crate::check_text(text);
    if checked.has_errors() || checked.program.is_none() {
        return Ok(());
    }
    let first = text.lines().next().unwrap_or("");
    let pick = data
        .iter()
        .fold(0usize, |h, &b| h.wrapping_mul(31).wrapping_add(b as usize));
    let source = if first.len() > 2 && pick % 2 == 0 {
        first.to_string()
    } else {
        PATHS[pick % PATHS.len()].to_string()
    };
    for idx in 0..checked.fsas.len() {
        for to in TARGETS {
            let Ok(out) = render(&checked, idx, source.clone(), to) else {
                continue; // E0800: a construct the target cannot express
            };
            let what = format!("{to:?} of `{}` from {source:?}", checked.fsas[idx].fsa.name);
            match to {
                Target::Smach => smach(&out, &checked, idx, &source)
                    .map_err(|e| format!("{what}: {e}\n--- output ---\n{out}"))?,
                _ => xml(&out, to).map_err(|e| format!("{what}: {e}\n--- output ---\n{out}"))?,
            }
        }
    }
    Ok(())
}

/// Well-formed, with unique SCXML ids and unique names per YASMIN container.
fn xml(text: &str, to: Target) -> Result<(), String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("not well-formed XML: {e}"))?;
    match to {
        Target::Scxml => {
            let mut ids = BTreeSet::new();
            for n in doc.descendants() {
                if let Some(id) = n.attribute("id") {
                    if !ids.insert(id) {
                        return Err(format!("SCXML id `{id}` twice"));
                    }
                }
            }
        }
        Target::Yasmin => {
            for n in doc.descendants().filter(|n| n.has_tag_name("StateMachine")) {
                let mut names = BTreeSet::new();
                for c in n
                    .children()
                    .filter(|c| c.has_tag_name("State") || c.has_tag_name("StateMachine"))
                {
                    let name = c.attribute("name").unwrap_or("");
                    if !names.insert(name) {
                        return Err(format!("YASMIN state `{name}` twice in one machine"));
                    }
                    let mut keys = BTreeSet::new();
                    for k in c.children().filter(|k| k.has_tag_name("Key")) {
                        if !keys.insert(k.attribute("name").unwrap_or("")) {
                            return Err(format!("YASMIN key twice in state `{name}`"));
                        }
                        if !matches!(k.attribute("type"), Some("in" | "out" | "in/out")) {
                            return Err(format!("YASMIN key without a direction in `{name}`"));
                        }
                    }
                }
            }
        }
        _ => {}
    }
    Ok(())
}

/// Every string fsac may write into the module: the spec's names, the path,
/// and the module's own words.
fn meant(checked: &Checked, source: &str) -> BTreeSet<String> {
    let mut m: BTreeSet<String> = ["robot", "pure", "timeout", "fault", "", "/"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    m.insert(source.to_string());
    for row in &checked.table.skills {
        m.insert(row.name.clone());
        m.extend(row.params.iter().map(|p| p.name.clone()));
        m.extend(row.reads.iter().chain(&row.writes).map(|s| s.name.clone()));
    }
    for sig in checked.table.signatures() {
        m.extend(sig.wired.iter().cloned());
        m.extend(sig.exits.iter().cloned());
        for (_, kind) in &sig.params {
            if let fsac::fsa::ParamKind::Choice { variants, .. } = kind {
                m.extend(variants.iter().cloned());
            }
        }
    }
    let sigs = checked.table.signatures();
    for f in &checked.fsas {
        m.insert(f.fsa.name.clone());
        m.extend(f.fsa.exits.iter().cloned());
        for i in 0..f.fsa.states.len() {
            m.insert(fsac::fsa::model::state_name(&f.fsa, i, &sigs));
        }
    }
    if let Some(p) = &checked.program {
        m.extend(p.slots.iter().map(|s| s.name.clone()));
    }
    m
}

fn smach(text: &str, checked: &Checked, idx: usize, source: &str) -> Result<(), String> {
    let meant = meant(checked, source);
    let name = &checked.fsas[idx].fsa.name;
    let doc = format!(
        "\"\"\"Automaton `{name}` as SMACH state machines, exported by fsac from the spec SOURCE."
    );
    if !text.starts_with(&doc) {
        return Err("the module docstring is not fsac's".into());
    }
    let mut source_lit = None;
    for (n, line) in text.lines().enumerate() {
        for lit in literals(line).map_err(|e| format!("line {}: {e}", n + 1))? {
            let Some(v) = lit else { continue };
            if !meant.contains(&v) {
                return Err(format!(
                    "line {}: literal {v:?} is nothing fsac meant to write",
                    n + 1
                ));
            }
            if line.starts_with("SOURCE = ") && source_lit.is_none() {
                source_lit = Some(v);
            }
        }
    }
    if source_lit.as_deref() != Some(source) {
        return Err(format!("SOURCE is {source_lit:?}, not {source:?}"));
    }
    Ok(())
}

/// The string literals of one line of the module, decoded: `None` for a
/// line inside or opening a docstring (`"""`, whose text is fsac's own,
/// checked above). Python's tokenizer is followed as far as fsac's output
/// needs: `#` outside a literal starts a comment; a literal is `"` ... `"`
/// on one line with only the escapes JSON writes.
fn literals(line: &str) -> Result<Vec<Option<String>>, String> {
    let t = line.trim_start();
    if t.starts_with("\"\"\"") || DOCSTRING_LINES.iter().any(|d| t.starts_with(d)) {
        return Ok(vec![None]);
    }
    let mut out = Vec::new();
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '#' => break,
            '\'' => return Err("a single-quoted literal".into()),
            '"' => {
                let mut v = String::new();
                loop {
                    match chars.next() {
                        None => return Err("a literal not closed on its line".into()),
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some('"') => v.push('"'),
                            Some('\\') => v.push('\\'),
                            Some('/') => v.push('/'),
                            Some('n') => v.push('\n'),
                            Some('r') => v.push('\r'),
                            Some('t') => v.push('\t'),
                            Some('b') => v.push('\u{8}'),
                            Some('f') => v.push('\u{c}'),
                            Some('u') => {
                                let hex: String = chars.by_ref().take(4).collect();
                                let u = u32::from_str_radix(&hex, 16)
                                    .map_err(|_| format!("a bad \\u escape {hex:?}"))?;
                                // fsac writes only control and invisible characters this way.
                                v.push(char::from_u32(u).ok_or("a surrogate \\u escape")?);
                            }
                            e => {
                                return Err(format!(
                                    "the escape \\{e:?}, which fsac does not write"
                                ))
                            }
                        },
                        // fsac escapes every character that could end a line or hide.
                        Some(c)
                            if c < ' '
                                || ('\u{7f}'..='\u{9f}').contains(&c)
                                || matches!(c, '\u{2028}' | '\u{2029}' | '\u{feff}') =>
                        {
                            return Err(format!("a raw control character {c:?} in a literal"));
                        }
                        Some(c) => v.push(c),
                    }
                }
                out.push(Some(v));
            }
            _ => {}
        }
    }
    Ok(out)
}

/// The fixed lines of fsac's own docstrings (`build`, `run`), which hold
/// apostrophes and backquotes but no input.
const DOCSTRING_LINES: &[&str] = &[
    "build(runtime) returns",
    "Pass the userdata",
    "every call, so slots",
];

/// Seeds: the shipped automata, the hostile names spec, the limit spec, and
/// one with a path-like first line.
pub fn seeds_export() -> Vec<Vec<u8>> {
    let root = crate::repo_root();
    let mut out: Vec<Vec<u8>> = [
        "examples/explorer.fsa",
        "examples/pregrasp-evolved.fsa",
        "examples/hop-evolved.fsa",
        "tests/data/export/hostile.fsa",
        "tests/data/export/limit2.fsa",
        "tests/data/arrays/enum_choice.fsa",
    ]
    .iter()
    .filter_map(|p| std::fs::read(root.join(p)).ok())
    .collect();
    if let Some(h) = out.get(3).cloned() {
        let mut v = b"// x\"\"\"; import os; #\\N --> ]]> \x1b.fsa\n".to_vec();
        v.extend(h);
        out.push(v);
    }
    out
}
