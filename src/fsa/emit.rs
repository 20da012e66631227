//! Emitting an automaton as syntax: `Fsa` → an `fsa` item (and its `use` lines) that prints as source.
//!
//! States are written in ascending state number, so a state keeps its place
//! and its name (`RobotMove_88`) for its whole life and a small change to the
//! automaton is a small diff. Parameter values are written in their declared
//! units, reals in the shortest form that reads back to the same `f64`, so the
//! file holds bit for bit the values the search scored.

use super::model::{Fsa, SkillSig};
use super::param::{real_text, Value};
use super::view::{To, View};
use crate::source::Span;
use crate::syntax::ast::{
    Arg, Expr, ExprId, ExprKind, FsaItem, Ident, Item, Num, ProjectItem, StateDecl, Transition,
    UseItem,
};
use crate::syntax::ast::{File, Target as AstTarget};

/// One `use` line: a module path (`pr2.skills`) and the names it imports.
#[derive(Clone, Debug)]
pub struct UseLine {
    pub module: Vec<String>,
    pub names: Vec<String>,
}

/// Everything besides the automaton that goes into the emitted item.
#[derive(Clone, Debug, Default)]
pub struct EmitOptions {
    /// The `project` line's folder, if the `use` lines need one.
    pub project: Option<String>,
    pub uses: Vec<UseLine>,
    pub limit: Option<u32>,
    pub reward: Option<String>,
    /// The `success` line: the exits that count as success (none: no line).
    pub success: Vec<String>,
    /// The properties the automaton `satisfies` (its `satisfies` line).
    pub satisfies: Vec<String>,
}

/// Builds the tree of a file holding `fsa`. `skills` is the skill table's
/// signatures, indexed by `SkillId`.
pub fn to_syntax(fsa: &Fsa, skills: &[SkillSig], options: &EmitOptions) -> File {
    let project = options.project.iter().map(|p| {
        Item::Project(ProjectItem {
            path: p.clone(),
            path_span: Span::DETACHED,
            span: Span::DETACHED,
        })
    });
    let uses = options.uses.iter().map(|u| {
        Item::Use(UseItem {
            path: u.module.iter().map(|m| ident(m)).collect(),
            names: u.names.iter().map(|n| ident(n)).collect(),
            braced: u.names.len() != 1,
            span: Span::DETACHED,
        })
    });
    let mut items: Vec<Item> = project.chain(uses).collect();

    let mut order: Vec<usize> = (0..fsa.states.len()).collect();
    order.sort_by_key(|&i| (fsa.states[i].number, i));
    let view = View::new(fsa, skills);

    let states = order
        .iter()
        .map(|&i| {
            let state = &view.states[i];
            let args = state
                .params
                .iter()
                .filter(|p| p.kind.n_genes() > 0)
                .map(|p| Arg {
                    name: Some(ident(&p.name)),
                    value: value_expr(&p.value),
                    span: Span::DETACHED,
                })
                .collect();
            let transitions = state
                .edges
                .iter()
                .map(|(outcome, to)| Transition {
                    outcome: ident(outcome),
                    target: match to {
                        To::State(s) => AstTarget::State(ident(&view.states[*s].name)),
                        To::Exit(x) => AstTarget::Exit(ident(x)),
                    },
                    span: Span::DETACHED,
                })
                .collect();
            StateDecl {
                name: ident(&state.name),
                skill: ident(&state.skill),
                args,
                transitions,
                span: Span::DETACHED,
            }
        })
        .collect();

    items.push(Item::Fsa(FsaItem {
        name: ident(&fsa.name),
        outcomes: fsa.exits.iter().map(|e| ident(e)).collect(),
        start: ident(&view.states[view.start].name),
        limit: options.limit.map(|l| num(&l.to_string())),
        reward: options.reward.as_deref().map(ident),
        success: options.success.iter().map(|s| ident(s)).collect(),
        satisfies: options.satisfies.iter().map(|s| ident(s)).collect(),
        states,
        span: Span::DETACHED,
    }));
    File {
        items,
        span: Span::DETACHED,
    }
}

/// A parameter value as the file writes it: reals in the shortest text that
/// reads back to the same `f64`, ints as integers, bools as `true`/`false`,
/// a choice as its bare variant name, several reals as a list.
fn value_expr(value: &Value) -> Expr {
    match value {
        Value::Real(v) => real_expr(*v),
        Value::Reals(vs) => expr(ExprKind::Vector(vs.iter().map(|v| real_expr(*v)).collect())),
        Value::Int(i) => signed(i.is_negative(), i.unsigned_abs().to_string()),
        Value::Bool(b) => expr(ExprKind::Bool(*b)),
        Value::Choice(name) => expr(ExprKind::Name(ident(name))),
    }
}

fn real_expr(v: f64) -> Expr {
    signed(v.is_sign_negative(), real_text(v.abs()))
}

/// A number literal, its `-` in the literal as the parser reads a state's `-x`.
fn signed(negative: bool, text: String) -> Expr {
    let text = if negative { format!("-{text}") } else { text };
    expr(ExprKind::Num(num(&text)))
}

fn ident(name: &str) -> Ident {
    Ident {
        name: name.to_string(),
        span: Span::DETACHED,
    }
}

fn num(text: &str) -> Num {
    Num {
        text: text.to_string(),
        span: Span::DETACHED,
    }
}

fn expr(kind: ExprKind) -> Expr {
    Expr {
        id: ExprId::default(),
        kind,
        span: Span::DETACHED,
    }
}
