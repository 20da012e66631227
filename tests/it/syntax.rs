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
    let mut ids = Vec::new();
    collect_ids(&parsed.file, &mut ids);
    let expected: Vec<u32> = (0..ids.len() as u32).collect();
    assert_eq!(ids, expected);
}

/// ExprIds in source pre-order, as a walk over the tree sees them.
fn collect_ids(file: &ast::File, out: &mut Vec<u32>) {
    fn block(b: &ast::Block, out: &mut Vec<u32>) {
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
            }
        }
        if let Some(t) = &b.tail {
            expr(t, out);
        }
    }
    fn expr(e: &ast::Expr, out: &mut Vec<u32>) {
        use ast::ExprKind::*;
        out.push(e.id.0);
        match &e.kind {
            Num(_) | Bool(_) | Str(_) | Name(_) => {}
            Vector(v) => v.iter().for_each(|e| expr(e, out)),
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
    for item in &file.items {
        if let ast::Item::Fn(f) = item {
            block(&f.body, out);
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
