//! Answers to requests on one document: hover, go to definition, document
//! symbols, completion, formatting. Each reads the document's text, its last
//! check (the skill table, the sources it loaded), its syntax tree and line
//! index (one each per version: `Doc::tree`, `Doc::lines`).

use super::text::word_at;
use super::{errors, Doc, Failure, Server};
use crate::check::table::SkillRow;
use crate::source::SourceId;
use crate::syntax::ast::{File, Ident, Item};
use lsp_types::{
    CompletionItem, CompletionItemKind, DocumentSymbol, DocumentSymbolResponse,
    GotoDefinitionResponse, Hover, HoverContents, Location, MarkupContent, MarkupKind, SymbolKind,
    TextEdit,
};

pub(super) fn parse(text: &str) -> Option<File> {
    let parsed = crate::syntax::parse(SourceId(0), text);
    (!parsed.has_errors()).then_some(parsed.file)
}

/// The name an item declares.
fn item_name(item: &Item) -> Option<&Ident> {
    Some(match item {
        Item::Project(_) | Item::Use(_) => return None,
        Item::Const(i) => &i.name,
        Item::Type(i) => &i.name,
        Item::Enum(i) => &i.name,
        Item::Fn(i) => &i.name,
        Item::World(i) => &i.name,
        Item::Slot(i) => &i.name,
        Item::Skill(i) => &i.name,
        Item::Model(i) => &i.name,
        Item::Reward(i) => &i.name,
        Item::Evolve(i) => &i.name,
        Item::Fsa(i) => &i.name,
        Item::Property(i) => &i.name,
    })
}

fn contains(span: crate::source::Span, offset: usize) -> bool {
    span.start as usize <= offset && offset <= span.end as usize
}

/// A skill's signature in Markdown: outcomes, parameters with their types
/// (ranges), genes, slots, where it comes from.
fn skill_markdown(row: &SkillRow) -> String {
    let mut outcomes: Vec<String> = row.wired.clone();
    outcomes.extend(row.exits.iter().map(|e| format!("exit {e}")));
    let mut s = format!(
        "```fsa\nskill {} -> {}\n```\n",
        row.name,
        outcomes.join(" | ")
    );
    if let Some(doc) = &row.doc {
        s.push_str(&format!("{}\n\n", doc.trim()));
    }
    if row.params.is_empty() {
        s.push_str("no parameters (0 genes)\n");
    } else {
        s.push_str(&format!("parameters ({} genes):\n", row.genes));
        for p in &row.params {
            s.push_str(&format!("- `{}: {}` ({} genes)\n", p.name, p.ty, p.genes));
        }
    }
    let slots = |v: &[crate::check::table::SlotRow]| {
        v.iter()
            .map(|s| format!("`{}: {}`", s.name, s.ty))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if !row.reads.is_empty() {
        s.push_str(&format!("\nreads {}\n", slots(&row.reads)));
    }
    if !row.writes.is_empty() {
        s.push_str(&format!("\nwrites {}\n", slots(&row.writes)));
    }
    s.push_str(&format!(
        "\n{} skill from `{}`",
        row.origin.as_str(),
        row.file
    ));
    s
}

fn code_markdown(server: &Server, code: crate::diag::Code) -> String {
    match server.pages.iter().find(|(c, _)| *c == code.as_str()) {
        Some((_, page)) => page.trim().to_string(),
        None => format!("**{}**: {}", code.as_str(), code.title()),
    }
}

pub fn hover(server: &Server, doc: &Doc, offset: usize) -> Option<Hover> {
    let word = word_at(&doc.text, offset);
    let mut parts: Vec<String> = Vec::new();
    let table = doc.table.as_ref();
    let file = doc.tree();
    if let Some((_, _, w)) = word {
        if let Some(code) = crate::diag::Code::parse(w).filter(|_| w.len() == 5) {
            parts.push(code_markdown(server, code));
        }
        // An evolve setting's key: its meaning and default.
        let in_evolve = file.as_ref().is_some_and(|f| {
            f.items
                .iter()
                .any(|i| matches!(i, Item::Evolve(e) if contains(e.span, offset)))
        });
        if in_evolve {
            if let Some(s) = crate::settings::SETTINGS.iter().find(|s| s.key == w) {
                parts.push(format!(
                    "`{}` (evolve setting): {}\n\ndefault `{}` ({})",
                    s.key, s.doc, s.default, s.source
                ));
            }
        }
        if let Some((_, row)) = table.and_then(|t| t.find(w)) {
            parts.push(skill_markdown(row));
        }
        // A state: its skill.
        if let Some(f) = file {
            for item in &f.items {
                let Item::Fsa(fsa) = item else { continue };
                if let Some(st) = fsa.states.iter().find(|s| s.name.name == w) {
                    let mut s = format!("state `{}` = `{}`", st.name.name, st.skill.name);
                    if let Some((_, row)) = table.and_then(|t| t.find(&st.skill.name)) {
                        if !parts
                            .iter()
                            .any(|p| p.contains(&format!("skill {} ->", row.name)))
                        {
                            s.push_str("\n\n");
                            s.push_str(&skill_markdown(row));
                        }
                    }
                    if let Some(c) = &doc.checked {
                        s.push_str(&state_markdown(c, &fsa.name.name, w));
                    }
                    parts.push(s);
                }
            }
        }
        // A property (its name, where declared or claimed): its reading in words.
        if let Some(f) = file {
            for item in &f.items {
                let Item::Property(p) = item else { continue };
                if p.name.name == w {
                    parts.push(format!(
                        "```fsa\n{}property {} = {}\n```\n{}",
                        if p.warn { "warn " } else { "" },
                        p.name.name,
                        p.formula.text(),
                        crate::check::reading(&p.formula)
                    ));
                }
            }
        }
        // A slot: its type.
        if let Some(t) = table {
            if let Some(slot) = t
                .skills
                .iter()
                .flat_map(|r| r.reads.iter().chain(&r.writes))
                .find(|s| s.name == w)
            {
                parts.push(format!("slot `{}: {}`", slot.name, slot.ty));
            }
        }
    }
    // The diagnostics under the cursor: what their codes mean.
    if let Some(checked) = &doc.checked {
        let entry = checked.sources.iter().next().map(|(id, _)| id);
        for d in &checked.diagnostics {
            let Some(span) = d.primary_span() else {
                continue;
            };
            if Some(span.source) == entry
                && contains(span, offset)
                && !parts.iter().any(|p| p.contains(d.code.as_str()))
            {
                parts.push(code_markdown(server, d.code));
            }
        }
    }
    if parts.is_empty() {
        return None;
    }
    Some(Hover {
        contents: HoverContents::Markup(MarkupContent {
            kind: MarkupKind::Markdown,
            value: parts.join("\n\n---\n\n"),
        }),
        range: word.map(|(s, e, _)| doc.lines().range(&doc.text, s, e)),
    })
}

/// State `state` of the checked automaton `automaton` as the view reads it:
/// its parameters in units and where each outcome leads; empty when the
/// check has no such automaton.
fn state_markdown(checked: &crate::check::Checked, automaton: &str, state: &str) -> String {
    let Some(item) = checked.fsas.iter().find(|f| f.fsa.name == automaton) else {
        return String::new();
    };
    let view = crate::fsa::View::new(&item.fsa, &checked.table.signatures());
    let Some(st) = view.states.iter().find(|s| s.name == state) else {
        return String::new();
    };
    let mut lines: Vec<String> = st
        .params
        .iter()
        .map(|p| match &p.value {
            crate::fsa::Value::Reals(v) if v.len() > 4 => {
                format!("- `{}` = {} values in units", p.name, v.len())
            }
            v => format!("- `{} = {v}`", p.name),
        })
        .collect();
    for (outcome, to) in &st.edges {
        let to = match to {
            crate::fsa::view::To::State(_) => format!("`{}`", view.to_name(to)),
            crate::fsa::view::To::Exit(e) => format!("exit `{e}`"),
        };
        lines.push(format!("- `{outcome}` → {to}"));
    }
    lines.extend(st.ends.iter().map(|e| format!("- `{e}` → exit `{e}`")));
    if lines.is_empty() {
        return String::new();
    }
    format!("\n\nas checked:\n\n{}", lines.join("\n"))
}

/// Where `word` is declared in `file` (a top-level item, or a state of an
/// automaton, the one around `offset` first).
fn declared(file: &File, word: &str, offset: Option<usize>) -> Option<(usize, usize)> {
    let mut states = Vec::new();
    for item in &file.items {
        if let Item::Fsa(f) = item {
            let here = offset.is_some_and(|o| contains(f.span, o));
            for s in &f.states {
                if s.name.name == word {
                    states.push((here, s.name.span));
                }
            }
        }
    }
    states.sort_by_key(|(here, _)| !here);
    if let Some((_, span)) = states.first() {
        return Some((span.start as usize, span.end as usize));
    }
    file.items
        .iter()
        .filter_map(item_name)
        .find(|n| n.name == word)
        .map(|n| (n.span.start as usize, n.span.end as usize))
}

pub fn definition(server: &Server, doc: &Doc, offset: usize) -> Option<GotoDefinitionResponse> {
    let (_, _, word) = word_at(&doc.text, offset)?;
    if let Some((s, e)) = doc
        .current_tree()
        .and_then(|f| declared(f, word, Some(offset)))
    {
        return Some(GotoDefinitionResponse::Scalar(Location::new(
            doc.uri.clone(),
            doc.lines().range(&doc.text, s, e),
        )));
    }
    // The modules the document loaded, in load order (`std` ones too).
    let checked = doc.checked.as_ref()?;
    for (_, source) in checked.sources.iter().skip(1) {
        let Some((s, e)) = parse(&source.text).and_then(|f| declared(&f, word, None)) else {
            continue;
        };
        let uri = server.uri_of(&source.name)?;
        let idx = super::text::LineIndex::new(&source.text);
        return Some(GotoDefinitionResponse::Scalar(Location::new(
            uri,
            idx.range(&source.text, s, e),
        )));
    }
    None
}

pub fn symbols(doc: &Doc) -> DocumentSymbolResponse {
    let index = doc.lines();
    let range = |s: crate::source::Span| index.range(&doc.text, s.start as usize, s.end as usize);
    let file = doc.tree();
    let mut out = Vec::new();
    for item in file.iter().flat_map(|f| &f.items) {
        let Some(name) = item_name(item) else {
            continue;
        };
        let (kind, detail) = match item {
            Item::Const(_) => (SymbolKind::CONSTANT, "const"),
            Item::Type(_) => (SymbolKind::STRUCT, "type"),
            Item::Enum(_) => (SymbolKind::ENUM, "enum"),
            Item::Fn(_) => (SymbolKind::FUNCTION, "fn"),
            Item::World(_) => (SymbolKind::STRUCT, "world"),
            Item::Slot(_) => (SymbolKind::VARIABLE, "slot"),
            Item::Skill(_) => (SymbolKind::METHOD, "skill"),
            Item::Model(_) => (SymbolKind::OBJECT, "model"),
            Item::Reward(r) => (SymbolKind::FUNCTION, r.kind.keyword()),
            Item::Evolve(_) => (SymbolKind::EVENT, "evolve"),
            Item::Fsa(_) => (SymbolKind::CLASS, "fsa"),
            Item::Property(_) => (SymbolKind::PROPERTY, "property"),
            Item::Project(_) | Item::Use(_) => continue,
        };
        let children = match item {
            Item::Fsa(f) => Some(
                f.states
                    .iter()
                    .map(|s| {
                        symbol(
                            s.name.name.clone(),
                            &s.skill.name,
                            SymbolKind::ENUM_MEMBER,
                            range(s.span),
                            range(s.name.span),
                            None,
                        )
                    })
                    .collect(),
            ),
            _ => None,
        };
        let span = crate::syntax::item_span(item);
        out.push(symbol(
            name.name.clone(),
            detail,
            kind,
            range(span),
            range(name.span),
            children,
        ));
    }
    DocumentSymbolResponse::Nested(out)
}

#[allow(deprecated)] // `deprecated` is a field lsp-types still requires.
fn symbol(
    name: String,
    detail: &str,
    kind: SymbolKind,
    range: lsp_types::Range,
    selection: lsp_types::Range,
    children: Option<Vec<DocumentSymbol>>,
) -> DocumentSymbol {
    // The selection must lie inside the range (clients reject it otherwise).
    let selection = if selection.start >= range.start && selection.end <= range.end {
        selection
    } else {
        range
    };
    DocumentSymbol {
        name,
        detail: Some(detail.to_string()),
        kind,
        tags: None,
        deprecated: None,
        range,
        selection_range: selection,
        children,
    }
}

fn item(label: &str, kind: CompletionItemKind, detail: String) -> CompletionItem {
    CompletionItem {
        label: label.to_string(),
        kind: Some(kind),
        detail: Some(detail),
        ..Default::default()
    }
}

/// Completion at `offset`: skill names after `state X =`, outcome names at
/// the start of a transition (and states or `exit` after `->`), setting
/// keys in an `evolve` item.
pub fn completion(doc: &Doc, offset: usize) -> Vec<CompletionItem> {
    let text = &doc.text;
    let mut at = offset.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[line_start..at];
    let trimmed = before.trim_start();
    let file = doc.tree();
    let table = doc.table.as_ref();
    let mut out = Vec::new();
    let is_word = |s: &str| s.chars().all(|c| c.is_alphanumeric() || c == '_');

    // `state NAME = Sk|`: any skill but the automaton being written (a
    // state cannot run its own automaton).
    if let Some(rest) = trimmed.strip_prefix("state ") {
        if let Some((name, skill)) = rest.split_once('=') {
            if is_word(name.trim()) && is_word(skill.trim()) {
                let enclosing = enclosing_fsa(text, at);
                for row in table
                    .iter()
                    .flat_map(|t| &t.skills)
                    .filter(|r| Some(r.name.as_str()) != enclosing)
                {
                    out.push(item(
                        &row.name,
                        CompletionItemKind::FUNCTION,
                        skill_detail(row),
                    ));
                }
                return out;
            }
        }
    }
    let Some(file) = file else {
        return out;
    };
    for it in &file.items {
        match it {
            Item::Evolve(e) if contains(e.span, offset) && is_word(trimmed) => {
                for (key, doc) in EVOLVE_ITEM_KEYS {
                    out.push(item(key, CompletionItemKind::PROPERTY, doc.to_string()));
                }
                for s in crate::settings::SETTINGS {
                    out.push(item(
                        s.key,
                        CompletionItemKind::PROPERTY,
                        format!("{} (default {})", s.doc, s.default),
                    ));
                }
            }
            Item::Fsa(f) if contains(f.span, offset) => {
                let Some(st) = f.states.iter().find(|s| contains(s.span, offset)) else {
                    continue;
                };
                if let Some(after) = trimmed.split_once("->").map(|(_, a)| a.trim()) {
                    if is_word(after) {
                        for s in &f.states {
                            out.push(item(
                                &s.name.name,
                                CompletionItemKind::ENUM_MEMBER,
                                format!("state = {}", s.skill.name),
                            ));
                        }
                        out.push(item(
                            "exit",
                            CompletionItemKind::KEYWORD,
                            "end the automaton with an exit".into(),
                        ));
                    }
                } else if is_word(trimmed) {
                    let row = table.and_then(|t| t.find(&st.skill.name)).map(|(_, r)| r);
                    for o in row.iter().flat_map(|r| &r.wired) {
                        out.push(item(
                            o,
                            CompletionItemKind::EVENT,
                            format!("an outcome of {}", st.skill.name),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    out
}

/// The keys of an `evolve` item that name items rather than settings
/// (the checker's `ITEM_KEYS`), with what they take.
const EVOLVE_ITEM_KEYS: [(&str, &str); 4] = [
    ("world", "the `world` item the automata act in (required)"),
    (
        "skills",
        "the skills the automata's states may use, by name (required)",
    ),
    (
        "reward",
        "the `reward` (or `cost`) item that scores a trial (required)",
    ),
    (
        "success",
        "the exits that count as success (default: the exit named `success`)",
    ),
];

/// The name of the `fsa` item whose text holds `at`, read from the text (a
/// half-typed file may not parse): the header of the item the cursor is in
/// is the nearest line above that starts in column 0 (`fsac fmt`'s layout;
/// states are indented), skipping comments.
fn enclosing_fsa(text: &str, at: usize) -> Option<&str> {
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let header = text[..line_start]
        .lines()
        .rev()
        .find(|l| l.starts_with(|c: char| !c.is_whitespace()) && !l.starts_with("//"))?;
    let rest = header.strip_prefix("fsa ")?.trim_start();
    let end = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    (end > 0).then(|| &rest[..end])
}

fn skill_detail(row: &SkillRow) -> String {
    let mut outcomes: Vec<String> = row.wired.clone();
    outcomes.extend(row.exits.iter().map(|e| format!("exit {e}")));
    format!("{} genes -> {}", row.genes, outcomes.join(" | "))
}

pub fn formatting(doc: &Doc) -> Result<Vec<TextEdit>, Failure> {
    match crate::syntax::format_source(SourceId(0), &doc.text) {
        Ok(formatted) if formatted == doc.text => Ok(Vec::new()),
        Ok(formatted) => Ok(vec![TextEdit::new(
            doc.lines().range(&doc.text, 0, doc.text.len()),
            formatted,
        )]),
        Err(diags) => Err((
            errors::REQUEST_FAILED,
            format!(
                "cannot format a file that does not parse: {}",
                diags
                    .first()
                    .map_or("a syntax error", |d| d.message.as_str())
            ),
        )),
    }
}
