//! Emitting an automaton as syntax: `Fsa` → an `fsa` item (and its `use` lines) that prints as source.
//!
//! States are written in ascending state number, so a state keeps its place
//! and its name (`RobotMove_88`) for its whole life and a small change to the
//! automaton is a small diff. Genes print in the shortest form that reads back
//! to the same `f64`.

use super::model::{Fsa, SkillSig, Target};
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
}

/// The name a state is written with.
pub fn state_name(fsa: &Fsa, state_idx: usize, skills: &[SkillSig]) -> String {
    let state = &fsa.states[state_idx];
    match &state.name {
        Some(name) => name.clone(),
        None => format!("{}_{}", skills[state.skill.0 as usize].name, state.number),
    }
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
    let names: Vec<String> = (0..fsa.states.len())
        .map(|i| state_name(fsa, i, skills))
        .collect();

    let states = order
        .iter()
        .map(|&i| {
            let state = &fsa.states[i];
            let skill = &skills[state.skill.0 as usize];
            let mut args = Vec::new();
            let mut at = 0;
            for (param, n_genes) in &skill.params {
                let genes =
                    &state.genes[at.min(state.genes.len())..(at + n_genes).min(state.genes.len())];
                at += n_genes;
                let elems = genes
                    .iter()
                    .map(|g| expr(ExprKind::Num(num(&gene_text(*g)))))
                    .collect();
                args.push(Arg {
                    name: Some(ident(param)),
                    value: expr(ExprKind::Vector(elems)),
                    span: Span::DETACHED,
                });
            }
            let transitions = state
                .next
                .iter()
                .enumerate()
                .map(|(k, target)| Transition {
                    outcome: ident(skill.wired.get(k).map_or("?", String::as_str)),
                    target: match *target {
                        Target::State(s) => AstTarget::State(ident(&names[s as usize])),
                        Target::Exit(e) => AstTarget::Exit(ident(&fsa.exits[e as usize])),
                    },
                    span: Span::DETACHED,
                })
                .collect();
            StateDecl {
                name: ident(&names[i]),
                skill: ident(&skill.name),
                args,
                transitions,
                span: Span::DETACHED,
            }
        })
        .collect();

    items.push(Item::Fsa(FsaItem {
        name: ident(&fsa.name),
        outcomes: fsa.exits.iter().map(|e| ident(e)).collect(),
        start: ident(&names[fsa.start as usize]),
        limit: options.limit.map(|l| num(&l.to_string())),
        reward: options.reward.as_deref().map(ident),
        states,
        span: Span::DETACHED,
    }));
    File {
        items,
        span: Span::DETACHED,
    }
}

/// Shortest text that reads back to the same `f64`, always with a decimal point.
pub fn gene_text(gene: f64) -> String {
    let text = format!("{gene}");
    if text.contains('.') || text.contains('e') || text.contains("inf") || text.contains("NaN") {
        text
    } else {
        format!("{text}.0")
    }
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

#[cfg(test)]
mod tests {
    use super::gene_text;

    #[test]
    fn genes_round_trip_and_read_as_reals() {
        for g in [0.0, 1.0, 0.1, 0.123456789012345, 1e-7, 0.5 + f64::EPSILON] {
            let text = gene_text(g);
            assert!(text.contains('.') || text.contains('e'), "{text}");
            assert_eq!(text.parse::<f64>().ok(), Some(g));
        }
    }
}
