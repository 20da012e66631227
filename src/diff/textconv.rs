//! `fsac diff --textconv FILE`: an `.fsa` file as lines for git's own diff.
//!
//! git hands a textconv a temporary copy outside the repository, so nothing
//! here resolves `use`: the file is only parsed. Every state becomes a few
//! lines (`state NAME = SKILL`, one per parameter with its numbers in four
//! significant digits, one per transition), so a line diff shows which
//! state changed and the `xfuncname` pattern of docs/vcs.md names it in the
//! hunk header. Other items are printed as written.

use crate::diag::Diagnostic;
use crate::source::SourceId;
use crate::syntax::ast::{ExprKind, Item, Target};

pub fn textconv(text: &str) -> Result<String, Vec<Diagnostic>> {
    let parsed = crate::syntax::parse(SourceId(0), text);
    if parsed.has_errors() {
        return Err(parsed.diagnostics);
    }
    let text = &*crate::source::lone_cr_as_lf(text);
    let slice = |s: crate::source::Span| text.get(s.range()).unwrap_or("");
    let mut out = String::new();
    for item in &parsed.file.items {
        let Item::Fsa(f) = item else {
            out.push_str(slice(crate::syntax::item_span(item)).trim_end());
            out.push('\n');
            continue;
        };
        let outcomes: Vec<&str> = f.outcomes.iter().map(|o| o.name.as_str()).collect();
        out.push_str(&format!(
            "fsa {} -> {}\n",
            f.name.name,
            outcomes.join(" | ")
        ));
        out.push_str(&format!("    start {}\n", f.start.name));
        if let Some(l) = &f.limit {
            out.push_str(&format!("    limit {}\n", l.text));
        }
        if let Some(r) = &f.reward {
            out.push_str(&format!("    reward {}\n", r.name));
        }
        for s in &f.states {
            out.push_str(&format!("state {} = {}\n", s.name.name, s.skill.name));
            for a in &s.args {
                let name = a.name.as_ref().map_or("_", |n| n.name.as_str());
                let value = match &a.value.kind {
                    ExprKind::Vector(elems) => elems
                        .iter()
                        .map(|e| match &e.kind {
                            ExprKind::Num(n) => short(&n.text),
                            _ => one_line(slice(e.span)),
                        })
                        .collect::<Vec<_>>()
                        .join(" "),
                    ExprKind::Num(n) => short(&n.text),
                    _ => one_line(slice(a.value.span)),
                };
                out.push_str(&format!("    {name}: {value}\n"));
            }
            for t in &s.transitions {
                let to = match &t.target {
                    Target::State(n) => n.name.clone(),
                    Target::Exit(n) => format!("exit {}", n.name),
                };
                out.push_str(&format!("    {} -> {to}\n", t.outcome.name));
            }
        }
    }
    Ok(out)
}

/// A number literal in four significant digits (as written if it is not one).
fn short(text: &str) -> String {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => {
            let s = format!("{x:.3e}");
            // `1.234e-1` → `0.1234`; keep the exponent form only for large or tiny numbers.
            match s.parse::<f64>() {
                Ok(r) if r == 0.0 || (1e-4..1e6).contains(&r.abs()) => format!("{r}"),
                _ => s,
            }
        }
        _ => text.to_string(),
    }
}

fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}
