//! Name resolution, types, the skill table, and lowering to IR.
//!
//! [`check`] loads the entry file and everything it uses, checks them all,
//! and returns the lowered program (if there was no error), the skill table,
//! the automata of that table, the `evolve` items of the entry file, and every diagnostic.
//! The checker never stops at the first error: a broken item is skipped only
//! by what depends on it.
//!
//! This file is the driver (`check` runs the passes in order) and the result
//! types; each pass is an `impl Checker` block in its own file.

mod automata;
pub mod ir;
pub mod limits;
mod lower;
mod models;
mod modules;
mod props;
mod recursion;
mod resolve;
mod reuse;
mod robot;
mod settings;
mod skills;
pub mod suggest;
pub mod table;
mod ty;
mod world;

pub use props::{
    reading, reprove, verdict_diagnostic as props_diagnostic, CheckedProperty, ProofLine,
    PropertyGuard, DEFAULT_LIMIT,
};
pub use table::{render_table, ModelRow, Origin, ParamRow, SkillRow, SkillTable, SlotRow};

use crate::diag::{Code, Diagnostic};
use crate::fsa::{Fsa, SkillId};
use crate::source::{Loader, SourceMap, Span};
use crate::syntax::ast;
use resolve::{Checker, ItemRef};
use std::collections::HashMap;

/// An `fsa` item turned into the automaton model.
#[derive(Clone, Debug)]
pub struct CheckedFsa {
    pub fsa: Fsa,
    /// The automaton's own row in the skill table (it can be used as a skill).
    pub skill: SkillId,
    /// `limit N`: the transition limit when it runs on its own.
    pub limit: Option<u32>,
    /// `reward NAME`: index into `Program::rewards`.
    pub reward: Option<usize>,
    /// `success a | b`: the exits that count as success (empty: the exit
    /// named `success`).
    pub success: Vec<String>,
    pub span: Span,
}

/// A checked `evolve` item of the entry file.
#[derive(Clone, Debug)]
pub struct CheckedEvolve {
    pub name: String,
    /// The world searched in (`Program::world` has the same name).
    pub world: Option<String>,
    pub skills: Vec<SkillId>,
    /// Index into `Program::rewards`.
    pub reward: Option<usize>,
    /// `success: a, b`: the exits that count as success (empty: the exit
    /// named `success`).
    pub success: Vec<String>,
    /// The search's settings: the defaults, then every setting the item gives
    /// (checked against `settings::SETTINGS`).
    pub settings: crate::settings::Settings,
    /// The settings keys the item gives (with a valid value), in order.
    pub given: Vec<String>,
    /// `satisfies: p, q` as written.
    pub satisfies: Vec<ast::Ident>,
    /// Those properties, resolved for the search's skills and translated:
    /// every automaton the search keeps satisfies them.
    pub properties: Vec<CheckedProperty>,
    pub span: Span,
}

/// Everything `check` learned.
#[derive(Clone, Debug)]
pub struct Checked {
    pub sources: SourceMap,
    /// `None` when there is any error.
    pub program: Option<ir::Program>,
    /// One row per skill in scope of the entry file (plus skills that its
    /// automata use); row `i` is `SkillId(i)` and `program.skills[i]`.
    pub table: SkillTable,
    /// The automata of the skill table, in table order (`SkillImpl::Automaton(i)` is `fsas[i]`).
    pub fsas: Vec<CheckedFsa>,
    pub evolve: Vec<CheckedEvolve>,
    /// Every property proved on an automaton (`satisfies`), with its verdict.
    pub proofs: Vec<ProofLine>,
    /// Errors and warnings in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// The entry file's syntax tree, if it parsed without errors (the
    /// language server answers requests from it instead of parsing again).
    pub entry_tree: Option<ast::File>,
    /// For files in the gene format (format 1, E0421): each state value's
    /// span and its text in units, what `fsac upgrade` writes in its place.
    pub upgrade: Vec<(Span, String)>,
}

impl Checked {
    pub fn has_errors(&self) -> bool {
        crate::diag::has_errors(&self.diagnostics)
    }
}

/// Checks `entry_text` (named `entry_name`) and every file it uses, read through `loader`.
pub fn check(entry_name: &str, entry_text: &str, loader: &dyn Loader) -> Checked {
    let loaded = modules::load_all(entry_name, entry_text, loader);
    let mut c = Checker::new(&loaded.files);
    c.diags = loaded.diagnostics;
    c.build_scopes();
    c.collect_signatures();
    c.check_model_data(loader);
    let list = c.skill_list();
    // Outcome ids: the table's skills first (in table order), then `timeout`
    // and `fault`, then outcomes of skills the entry file does not see.
    for &r in &list {
        c.intern_outcomes_of(r);
    }
    c.intern_outcome("timeout");
    c.intern_outcome("fault");
    for (r, _) in c.all_items() {
        c.intern_outcomes_of(r);
    }
    c.program_world = c.choose_world(&list);

    let mut fns = Vec::new();
    let mut calls = Vec::new();
    // Function ids follow this same order (`collect_signatures`).
    for (r, item) in c.all_items() {
        if let ast::Item::Fn(f) = item {
            let (func, cs) = c.lower_fn(c.fn_ids[&r], f);
            fns.push(func);
            calls.push(cs);
        }
    }
    c.check_recursion(&calls);
    c.check_call_chains(&fns, &calls);

    let mut world = None;
    let mut skills: HashMap<ItemRef, ir::Skill> = HashMap::new();
    let mut rewards = Vec::new();
    for (r, item) in c.all_items() {
        match item {
            ast::Item::World(w) => {
                let w = c.lower_world(r, w);
                if c.program_world == Some(r) {
                    world = Some(w);
                }
            }
            ast::Item::Const(_) => {
                c.const_value(r);
            }
            ast::Item::Skill(s) => {
                let s = c.lower_skill(r, s);
                skills.insert(r, s);
            }
            ast::Item::Reward(w) => rewards.push(c.lower_reward(r, w)),
            _ => {}
        }
    }
    c.check_metric_count(&rewards);

    let slot_sets = c.slot_sets(&list);
    let table = c.build_table(&list, &slot_sets);
    let index: HashMap<ItemRef, SkillId> = list
        .iter()
        .enumerate()
        .map(|(i, r)| (*r, SkillId(i as u32)))
        .collect();
    let mut fsas = Vec::new();
    let mut program_skills = Vec::new();
    let mut automata = 0;
    for (i, &r) in list.iter().enumerate() {
        match c.item(r) {
            ast::Item::Fsa(item) => {
                if let Some(f) = c.check_fsa(r, item, &table, &index, SkillId(i as u32)) {
                    fsas.push(f);
                }
                let row = &table.skills[i];
                let (reads, writes) = slot_sets[i].clone();
                let wired = row.wired.iter().map(|o| c.intern_outcome(o)).collect();
                program_skills.push(ir::Skill {
                    name: row.name.clone(),
                    params: Vec::new(),
                    wired,
                    exits: Vec::new(),
                    reads,
                    writes,
                    n_locals: 0,
                    body: ir::SkillImpl::Automaton(automata),
                    span: item.span,
                });
                automata += 1;
            }
            _ => {
                if let Some(s) = skills.remove(&r) {
                    program_skills.push(s);
                }
            }
        }
    }
    c.check_nesting(&list);
    c.check_robot_skills();
    let mut evolve = c.check_evolves(&index, &table);
    c.monitor_base = rewards.len();
    let proofs = c.check_properties(&list, &table, &index, &fsas, &mut evolve);
    // The properties' world atoms, after every item (indices stay put).
    rewards.extend(
        std::mem::take(&mut c.monitor_atoms)
            .into_iter()
            .map(|(_, r, _)| r),
    );
    c.report_world_mismatches(&list);
    c.check_slot_types(&list, &evolve, &slot_sets);
    c.warn_unused_imports();

    let mut diagnostics = std::mem::take(&mut c.diags);
    let upgrade = std::mem::take(&mut c.upgrade);
    diagnostics.sort_by_key(|d| d.primary_span().map(|s| (s.source, s.start)));
    // A property that is refuted or not proved says nothing of the program's
    // lowering: it is still built (`fsac run --outcomes` replays the
    // counterexample), and `Checked::has_errors` still stops every command.
    let verdict =
        |d: &Diagnostic| matches!(d.code, Code::PropertyRefuted | Code::PropertyNotProved);
    let failed = diagnostics.iter().any(|d| d.is_error() && !verdict(d));
    let program = (!failed).then(|| ir::Program {
        world: world.unwrap_or_else(|| empty_world(&loaded.files)),
        slots: c
            .slots
            .iter()
            .map(|s| ir::Slot {
                name: s.name.clone(),
                ty: s.ty.name(&c.records),
                width: s.ty.width(&c.records),
                shape: s.ty.shape(&c.records),
            })
            .collect(),
        fns,
        skills: program_skills,
        rewards,
        // Without errors every model trained (a failed training is E0506).
        models: c
            .models
            .iter_mut()
            .filter_map(|m| m.trained.take().map(ir::Model::Rbf))
            .collect(),
        automata: fsas
            .iter()
            .map(|f| ir::Automaton {
                fsa: f.fsa.clone(),
                limit: f.limit,
            })
            .collect(),
        outcomes: c.outcomes.clone(),
    });
    let entry_tree = loaded
        .files
        .into_iter()
        .next()
        .filter(|f| !f.broken)
        .map(|f| f.ast);
    Checked {
        sources: loaded.sources,
        program,
        table,
        fsas,
        evolve,
        proofs,
        diagnostics,
        entry_tree,
        upgrade,
    }
}

/// A number literal with its optional minus sign (`-4`, `(0.5)`): its spelling and value.
pub(crate) fn signed_number(e: &ast::Expr) -> Option<(String, f64)> {
    match &e.kind {
        ast::ExprKind::Num(n) => n.text.parse::<f64>().ok().map(|v| (n.text.clone(), v)),
        ast::ExprKind::Unary {
            op: ast::UnaryOp::Neg,
            expr,
        } => signed_number(expr).map(|(t, v)| (format!("-{t}"), -v)),
        ast::ExprKind::Paren(inner) => signed_number(inner),
        _ => None,
    }
}

fn empty_world(files: &[modules::LoadedFile]) -> ir::World {
    let span = files
        .first()
        .map_or(Span::DETACHED, |f| Span::new(f.id, 0, 0));
    ir::World {
        name: String::new(),
        width: 0,
        layout: Vec::new(),
        init: ir::Block {
            stmts: Vec::new(),
            tail: None,
            span,
        },
        n_locals: 0,
        rejects: Vec::new(),
        span,
    }
}
