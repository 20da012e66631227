//! Parser tests: `tests/data/parse/ok` (no diagnostics, tree dump) and
//! `tests/data/parse/err` (at least one diagnostic, rendered), hostile input,
//! and the `fsa` examples of `docs/language.md`.

use fsac::diag::render::{render_all, RenderOptions};
use fsac::source::{SourceId, SourceMap};
use fsac::syntax::{self, ast, Parsed};
use std::path::Path;

/// Parses `text` as source 0 of a fresh map, so diagnostics can be rendered.
pub fn parse_in_map(name: &str, text: &str) -> (SourceMap, Parsed) {
    let mut map = SourceMap::new();
    let id = map.add(name, text);
    let parsed = syntax::parse(id, text);
    (map, parsed)
}

fn rendered(map: &SourceMap, parsed: &Parsed) -> String {
    render_all(
        &parsed.diagnostics,
        map,
        RenderOptions {
            color: false,
            width: 100,
        },
    )
}

fn settings(dir: &str) -> insta::Settings {
    let mut s = insta::Settings::clone_current();
    s.set_snapshot_path(format!("../data/{dir}/snapshots"));
    s.set_prepend_module_to_snapshot(false);
    s.set_omit_expression(true);
    s
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

#[test]
fn parse_ok() {
    settings("parse/ok").bind(|| {
        insta::glob!("../data", "parse/ok/*.fsa", |path| {
            let text = std::fs::read_to_string(path).unwrap();
            let (map, parsed) = parse_in_map(&file_name(path), &text);
            assert!(
                parsed.diagnostics.is_empty(),
                "{}:\n{}",
                path.display(),
                rendered(&map, &parsed)
            );
            insta::assert_snapshot!(syntax::dump(&parsed.file));
        });
    });
}

#[test]
fn parse_err() {
    settings("parse/err").bind(|| {
        insta::glob!("../data", "parse/err/*.fsa", |path| {
            let text = std::fs::read_to_string(path).unwrap();
            let (map, parsed) = parse_in_map(&file_name(path), &text);
            assert!(
                !parsed.diagnostics.is_empty(),
                "{} parsed without diagnostics",
                path.display()
            );
            let snap = format!(
                "## Source\n{}\n## Diagnostics\n{}\n",
                text.trim_end(),
                rendered(&map, &parsed)
            );
            insta::assert_snapshot!(snap);
        });
    });
}

#[test]
fn expr_ids_are_preorder_and_unique() {
    let text = "fn f(a: real) -> real { let x = g(a + 1, n: [a, 2]).m()[0]\n x * -(a) }";
    let parsed = syntax::parse(SourceId(0), text);
    assert!(parsed.diagnostics.is_empty());
    assert_eq!(walk(&parsed.file).len(), 15);
    check_ids_and_spans(text, &parsed);
}

/// Every expression of a file in pre-order (the order ExprIds follow).
fn walk(file: &ast::File) -> Vec<&ast::Expr> {
    fn block<'a>(b: &'a ast::Block, out: &mut Vec<&'a ast::Expr>) {
        for s in &b.stmts {
            match s {
                ast::Stmt::Let {
                    value, else_block, ..
                } => {
                    expr(value, out);
                    if let Some(b) = else_block {
                        block(b, out);
                    }
                }
                ast::Stmt::Assign { target, value, .. } => {
                    expr(target, out);
                    expr(value, out);
                }
                ast::Stmt::Return { value, .. } | ast::Stmt::Expr { expr: value, .. } => {
                    expr(value, out)
                }
                ast::Stmt::For { iter, hi, body, .. } => {
                    expr(iter, out);
                    if let Some(h) = hi {
                        expr(h, out);
                    }
                    block(body, out);
                }
                ast::Stmt::Break(_) | ast::Stmt::Continue(_) => {}
            }
        }
        if let Some(t) = &b.tail {
            expr(t, out);
        }
    }
    fn expr<'a>(e: &'a ast::Expr, out: &mut Vec<&'a ast::Expr>) {
        use ast::ExprKind::*;
        out.push(e);
        match &e.kind {
            Num(_) | Bool(_) | Str(_) | Name(_) => {}
            Vector(v) => v.iter().for_each(|e| expr(e, out)),
            Fill { value, count } => {
                expr(value, out);
                expr(count, out);
            }
            Paren(e) | Unary { expr: e, .. } | Field { expr: e, .. } => expr(e, out),
            Binary { lhs, rhs, .. } => {
                expr(lhs, out);
                expr(rhs, out);
            }
            Call { args, .. } => args.iter().for_each(|a| expr(&a.value, out)),
            Method { receiver, args, .. } => {
                expr(receiver, out);
                args.iter().for_each(|a| expr(&a.value, out));
            }
            Index { expr: e, index } => {
                expr(e, out);
                expr(index, out);
            }
            If {
                cond,
                then_block,
                else_branch,
            } => {
                expr(cond, out);
                block(then_block, out);
                match else_branch.as_deref() {
                    Some(ast::ElseBranch::Block(b)) => block(b, out),
                    Some(ast::ElseBranch::If(e)) => expr(e, out),
                    None => {}
                }
            }
        }
    }
    let mut out = Vec::new();
    for item in &file.items {
        match item {
            ast::Item::Project(_)
            | ast::Item::Use(_)
            | ast::Item::Type(_)
            | ast::Item::Enum(_)
            | ast::Item::Slot(_)
            | ast::Item::Property(_) => {}
            ast::Item::Const(c) => expr(&c.value, &mut out),
            ast::Item::Fn(f) => block(&f.body, &mut out),
            ast::Item::World(w) => {
                for m in &w.members {
                    match m {
                        ast::WorldMember::Field { init, .. } => expr(init, &mut out),
                        ast::WorldMember::Reject { cond, .. } => expr(cond, &mut out),
                    }
                }
            }
            ast::Item::Skill(s) => {
                if let Some(b) = &s.body {
                    block(b, &mut out);
                }
            }
            ast::Item::Model(m) => expr(&m.value, &mut out),
            ast::Item::Reward(r) => expr(&r.value, &mut out),
            ast::Item::Evolve(e) => e
                .settings
                .iter()
                .flat_map(|s| &s.values)
                .for_each(|v| expr(v, &mut out)),
            ast::Item::Fsa(f) => f
                .states
                .iter()
                .flat_map(|s| &s.args)
                .for_each(|a| expr(&a.value, &mut out)),
        }
    }
    out
}

/// ExprIds run 0, 1, 2, ... in pre-order, and every span covers exactly its text.
fn check_ids_and_spans(text: &str, parsed: &Parsed) {
    use ast::ExprKind::*;
    for (i, e) in walk(&parsed.file).iter().enumerate() {
        assert_eq!(e.id.0 as usize, i, "ExprIds are not pre-order");
        let s = &text[e.span.range()];
        assert!(
            !s.is_empty() && s.trim() == s,
            "span {:?} of {:?} has edges {s:?}",
            e.span,
            e.kind
        );
        match &e.kind {
            Name(n) => assert_eq!(s, n.name),
            Num(n) => assert_eq!(s, n.text),
            Str(_) => assert!(s.starts_with('"') && s.ends_with('"'), "{s}"),
            Paren(_) => assert!(s.starts_with('(') && s.ends_with(')'), "{s}"),
            Vector(_) => assert!(s.starts_with('[') && s.ends_with(']'), "{s}"),
            Call { callee, .. } => assert!(s.starts_with(&callee.name) && s.ends_with(')'), "{s}"),
            Method { .. } => assert!(s.ends_with(')'), "{s}"),
            Index { .. } => assert!(s.ends_with(']'), "{s}"),
            If { .. } => assert!(s.starts_with("if") && s.ends_with('}'), "{s}"),
            _ => {}
        }
    }
    for item in &parsed.file.items {
        let span = match item {
            ast::Item::Project(i) => i.span,
            ast::Item::Use(i) => i.span,
            ast::Item::Const(i) => i.span,
            ast::Item::Type(i) => i.span,
            ast::Item::Enum(i) => i.span,
            ast::Item::Fn(i) => i.span,
            ast::Item::World(i) => i.span,
            ast::Item::Slot(i) => i.span,
            ast::Item::Skill(i) => i.span,
            ast::Item::Model(i) => i.span,
            ast::Item::Reward(i) => i.span,
            ast::Item::Evolve(i) => i.span,
            ast::Item::Fsa(i) => i.span,
            ast::Item::Property(i) => i.span,
        };
        let s = &text[span.range()];
        assert!(s.trim() == s && !s.is_empty(), "item span has edges: {s:?}");
        assert!(
            !s.trim_end_matches('}').trim_end().ends_with("//"),
            "item span ends in a comment: {s:?}"
        );
    }
}

#[test]
fn ids_and_spans_of_every_input() {
    for (path, text) in all_inputs() {
        let parsed = syntax::parse(SourceId(0), &text);
        if parsed.diagnostics.is_empty() {
            println!("{}", path.display());
            check_ids_and_spans(&text, &parsed);
        }
    }
}

#[test]
fn deep_nesting_is_a_diagnostic() {
    for (open, close) in [("(", ")"), ("[", "]"), ("{", "}")] {
        let text = format!("const X = {}1{}", open.repeat(10_000), close.repeat(10_000));
        let parsed = syntax::parse(SourceId(0), &text);
        assert_eq!(parsed.diagnostics.len(), 1);
        assert_eq!(parsed.diagnostics[0].code.as_str(), "E0002");
    }
}

#[test]
fn nesting_at_the_limit_parses() {
    let n = syntax::MAX_NESTING - 1;
    let text = format!("const X = {}1{}", "(".repeat(n), ")".repeat(n));
    let parsed = syntax::parse(SourceId(0), &text);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
}

#[test]
fn long_chains_are_refused_not_crashed() {
    let cases = [
        format!("const X = {}1", "-".repeat(10_000)),
        format!("const X = 1{}", " + 1".repeat(10_000)),
        format!("const X = a{}", ".b".repeat(10_000)),
        format!(
            "fn f() -> real {{ if a {{ 1 }}{} else {{ 2 }} }}",
            " else if a { 1 }".repeat(10_000)
        ),
    ];
    for text in cases {
        let parsed = syntax::parse(SourceId(0), &text);
        assert_eq!(parsed.diagnostics.len(), 1, "{:?}", parsed.diagnostics);
        assert_eq!(parsed.diagnostics[0].code.as_str(), "E0002");
    }
}

/// Every `.fsa` input the tests know: parse and fmt fixtures, examples, stdlib.
fn all_inputs() -> Vec<(std::path::PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for dir in ["tests/data/parse", "tests/data/fmt", "examples", "stdlib"] {
        for path in crate::fmt::fsa_files(&root.join(dir)) {
            if let Ok(text) = std::fs::read_to_string(&path) {
                out.push((path, text));
            }
        }
    }
    out
}

/// Parses and, if that worked, formats: neither may panic, and a text that
/// parses keeps its tree and comments through formatting.
fn parse_and_format(text: &str) {
    let parsed = syntax::parse(SourceId(0), text);
    if parsed.diagnostics.is_empty() {
        crate::fmt::check_guarantees(Path::new("<generated>"), text);
    }
}

#[test]
fn truncated_inputs_never_panic() {
    for (_, text) in all_inputs() {
        let cuts: Vec<usize> = (0..=text.len())
            .filter(|&i| text.is_char_boundary(i))
            .collect();
        // About 64 evenly spread cuts per file: every prefix and suffix would take minutes in debug builds.
        let step = (cuts.len() / 64).max(1);
        for &cut in cuts.iter().step_by(step) {
            parse_and_format(&text[..cut]);
            parse_and_format(&text[cut..]);
        }
    }
}

mod hostile {
    use proptest::prelude::*;

    /// Tokens of the language, so random sequences get deep into the grammar.
    const TOKENS: &[&str] = &[
        "use", "const", "type", "fn", "world", "slot", "skill", "model", "reward", "evolve", "fsa",
        "let", "else", "if", "return", "reject", "reads", "writes", "exit", "start", "state",
        "limit", "in", "true", "false", "real", "int", "bool", "x", "Pose", "1", "2.5", "1e-3",
        "1e999", "-", "+", "*", "/", "%", "??", "||", "&&", "==", "!=", "<", "<=", ">", ">=", "!",
        "=", ":", ",", ";", ".", "..", "->", "|", "(", ")", "[", "]", "{", "}", "\"s\"", "\"",
        "//c\n", "\n", " ",
    ];

    proptest! {
        #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

        #[test]
        fn random_text_never_panics(text in "\\PC{0,200}") {
            super::parse_and_format(&text);
        }

        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            super::parse_and_format(&String::from_utf8_lossy(&bytes));
        }

        #[test]
        fn random_token_soup_never_panics(tokens in proptest::collection::vec(proptest::sample::select(TOKENS), 0..80)) {
            super::parse_and_format(&tokens.join(" "));
        }
    }
}

/// The bodies of the fenced ```fsa blocks of a Markdown text.
fn fsa_blocks(markdown: &str) -> Vec<String> {
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in markdown.lines() {
        match &mut current {
            None if line.trim_start().starts_with("```fsa") => current = Some(String::new()),
            Some(_) if line.trim_start().starts_with("```") => blocks.extend(current.take()),
            Some(block) => {
                block.push_str(line);
                block.push('\n');
            }
            None => {}
        }
    }
    blocks
}

#[test]
fn language_reference_examples_parse() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/language.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let blocks = fsa_blocks(&doc);
    assert!(
        blocks.len() >= 14,
        "docs/language.md has only {} fsa blocks",
        blocks.len()
    );
    for block in blocks {
        let (map, parsed) = parse_in_map("docs/language.md", &block);
        assert!(
            parsed.diagnostics.is_empty(),
            "{block}\n{}",
            rendered(&map, &parsed)
        );
        crate::fmt::check_guarantees(&path, &block);
    }
}

/// Each syntax error page: its first example produces its code, its last (the fix) parses.
#[test]
fn syntax_error_pages_show_their_codes() {
    for code in ["E0001", "E0002", "E0003"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("docs/errors/{code}.md"));
        let page = std::fs::read_to_string(&path).unwrap();
        let blocks = fsa_blocks(&page);
        assert!(
            blocks.len() >= 2,
            "{code}.md needs an erroneous example and a fix"
        );
        let parsed = syntax::parse(SourceId(0), &blocks[0]);
        assert!(
            parsed.diagnostics.iter().any(|d| d.code.as_str() == code),
            "{code}: {:?}",
            parsed.diagnostics
        );
        let fixed = syntax::parse(SourceId(0), &blocks[blocks.len() - 1]);
        assert!(
            fixed.diagnostics.is_empty(),
            "{code} fix: {:?}",
            fixed.diagnostics
        );
    }
}

/// `FSA_ERR='text' cargo test --test it syntax::scratch -- --ignored --nocapture` shows a diagnostic.
#[test]
#[ignore]
fn scratch() {
    let Ok(text) = std::env::var("FSA_ERR") else {
        return;
    };
    let text = text.replace("\\n", "\n");
    let (map, parsed) = parse_in_map("scratch.fsa", &text);
    eprintln!("{}", rendered(&map, &parsed));
}

/// Statements nested in indexes used to be read twice per level (assignment
/// first, then expression): exponential. They are read once now.
#[test]
fn nested_statements_parse_in_linear_time() {
    let n = 120;
    let text = format!(
        "fn f() -> real {{\n{}1{}\n}}\n",
        "a[if x { ".repeat(n),
        " }]".repeat(n)
    );
    let start = std::time::Instant::now();
    let parsed = syntax::parse(SourceId(0), &text);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
    assert!(start.elapsed().as_secs() < 10, "took {:?}", start.elapsed());
}

#[test]
fn doc_comments_of_an_item() {
    let text = "/// not this one\n\n// plain\n/// first\n/// second\nconst X = 1\n";
    let parsed = syntax::parse(SourceId(0), text);
    let start = match &parsed.file.items[0] {
        ast::Item::Const(c) => c.span.start,
        _ => unreachable!(),
    };
    let docs: Vec<&str> = parsed
        .trivia
        .doc_comments(text, start)
        .iter()
        .map(|c| c.text.as_str())
        .collect();
    assert_eq!(docs, ["/// first", "/// second"]);
}

/// A lone CR breaks the line for terminals and editors, so it does for fsac:
/// a `//` comment must not hide the code after it.
#[test]
fn lone_cr_ends_a_comment() {
    let text = "const A = 1 // c\rconst B = A\r";
    let parsed = syntax::parse(SourceId(0), text);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
    let names: Vec<&str> = parsed
        .file
        .items
        .iter()
        .map(|i| match i {
            ast::Item::Const(c) => c.name.name.as_str(),
            _ => "?",
        })
        .collect();
    assert_eq!(names, ["A", "B"]);
    assert_eq!(parsed.trivia.comments[0].text, "// c");
    let formatted = syntax::format_source(SourceId(0), text).expect("formats");
    let lf = syntax::format_source(SourceId(0), &text.replace('\r', "\n")).expect("formats");
    assert_eq!(formatted, lf);
    assert!(
        !formatted.contains('\r') && formatted.contains("const B"),
        "{formatted:?}"
    );
    // CRLF stays one line break.
    let crlf = syntax::parse(SourceId(0), "const A = 1 // c\r\nconst B = A\r\n");
    assert_eq!(crlf.file.items.len(), 2);
}

/// Lines and columns of a diagnostic after a lone CR count it as a line break,
/// in the text rendering and in JSON.
#[test]
fn lone_cr_line_and_column() {
    let (map, parsed) = parse_in_map("cr.fsa", "const A = 1\rconst B = = 2\r");
    let d = &parsed.diagnostics[0];
    let json = fsac::diag::render::to_json(d, &map);
    assert_eq!((json.line, json.column), (Some(2), Some(11)), "{json:?}");
    let text = rendered(&map, &parsed);
    assert!(text.contains("[cr.fsa:2:11]"), "{text}");
    assert!(text.contains(" 2 │ const B = = 2"), "{text}");
    assert!(!text.contains('\r'), "{text:?}");
}
