//! Graphviz DOT of an automaton: states labelled with their names (and
//! parameter count), the start marked as in the paper (an arrow from a dot),
//! exits as terminal nodes, edges labelled with outcomes; nested automata
//! optionally drawn as clusters inside the states that run them.

use crate::fsa::view::{To, View};
use crate::fsa::SkillSig;
use crate::fsa::{Fsa, Value};
use std::fmt::Write;

/// An automaton to draw: its model, the shapes of its skills (by `SkillId`),
/// and the automata some of its skills run, to expand as clusters.
#[derive(Clone, Debug)]
pub struct Drawing<'a> {
    pub fsa: &'a Fsa,
    pub skills: &'a [SkillSig],
    /// `(SkillId, automaton)` for skills that are automata and should be expanded.
    pub nested: Vec<(u32, Drawing<'a>)>,
}

/// Renders a drawing as one DOT digraph.
pub fn to_dot(drawing: &Drawing<'_>) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph {} {{", quote(&drawing.fsa.name));
    out.push_str("    rankdir=LR;\n");
    out.push_str("    node [shape=box, style=rounded, fontname=\"Helvetica\"];\n");
    out.push_str("    edge [fontname=\"Helvetica\", fontsize=10];\n");
    write_body(&mut out, drawing, "", 1);
    out.push_str("}\n");
    out
}

fn write_body(out: &mut String, drawing: &Drawing<'_>, prefix: &str, depth: usize) {
    let fsa = drawing.fsa;
    let view = View::new(fsa, drawing.skills);
    let pad = "    ".repeat(depth);
    let node = |i: usize| quote(&format!("{prefix}{}", view.states[i].name));
    let exit_node = |name: &str| quote(&format!("{prefix}exit:{name}"));
    let start_node = quote(&format!("{prefix}start"));

    let _ = writeln!(
        out,
        "{pad}{start_node} [shape=point, width=0.12, label=\"\"];"
    );
    for (i, (state, seen)) in fsa.states.iter().zip(&view.states).enumerate() {
        let name = &seen.name;
        let mut label = name.clone();
        for p in &seen.params {
            label.push_str(&format!("\n{} = {}", p.name, short(&p.value)));
        }
        match drawing.nested.iter().find(|(id, _)| *id == state.skill.0) {
            Some((_, inner)) => {
                let inner_prefix = format!("{prefix}{name}/");
                let _ = writeln!(
                    out,
                    "{pad}subgraph {} {{",
                    quote(&format!("cluster_{inner_prefix}"))
                );
                let _ = writeln!(out, "{pad}    label={};", quote(name));
                let _ = writeln!(out, "{pad}    style=rounded;");
                let _ = writeln!(out, "{pad}    color=gray50;");
                write_body(out, inner, &inner_prefix, depth + 1);
                let _ = writeln!(out, "{pad}}}");
                // The state stays a node of its own so the outer edges have an end.
                let _ = writeln!(
                    out,
                    "{pad}{} [label={}, style=\"rounded,dashed\"];",
                    node(i),
                    quote(&label)
                );
            }
            None => {
                let _ = writeln!(out, "{pad}{} [label={}];", node(i), quote(&label));
            }
        }
    }
    for exit in &fsa.exits {
        let _ = writeln!(
            out,
            "{pad}{} [label={}, shape=doublecircle, fontsize=10];",
            exit_node(exit),
            quote(exit)
        );
    }
    if view.start < view.states.len() {
        let _ = writeln!(out, "{pad}{start_node} -> {};", node(view.start));
    }
    for (i, state) in view.states.iter().enumerate() {
        for (outcome, to) in &state.edges {
            let to = match to {
                To::State(s) => node(*s),
                To::Exit(e) => exit_node(e),
            };
            let _ = writeln!(out, "{pad}{} -> {to} [label={}];", node(i), quote(outcome));
        }
        for exit in &state.ends {
            let _ = writeln!(
                out,
                "{pad}{} -> {} [label={}];",
                node(i),
                exit_node(exit),
                quote(exit)
            );
        }
    }
}

fn quote(text: &str) -> String {
    let mut res = String::with_capacity(text.len() + 2);
    res.push('"');
    for c in text.chars() {
        match c {
            '"' => res.push_str("\\\""),
            '\\' => res.push_str("\\\\"),
            '\n' => res.push_str("\\n"),
            c => res.push(c),
        }
    }
    res.push('"');
    res
}

/// A value for a picture: reals to 5 significant digits, a long list as its
/// first values and its length (the file has every value exactly).
fn short(value: &Value) -> String {
    let real = |v: f64| {
        let text = format!("{v:.4e}");
        text.parse::<f64>().map_or(text, |r| format!("{r}"))
    };
    match value {
        Value::Real(v) => real(*v),
        Value::Reals(vs) if vs.len() > 3 => format!(
            "[{}, … {} values]",
            vs[..3]
                .iter()
                .map(|v| real(*v))
                .collect::<Vec<_>>()
                .join(", "),
            vs.len()
        ),
        Value::Reals(vs) => format!(
            "[{}]",
            vs.iter().map(|v| real(*v)).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    }
}
