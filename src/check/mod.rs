//! Name resolution, types, the skill table, and lowering to IR.
//!
//! [`check`] loads the entry file and everything it uses, checks them all,
//! and returns the lowered program (if there was no error), the skill table,
//! the automata of that table, the `evolve` items of the entry file, and every diagnostic.
//! The checker never stops at the first error: a broken item is skipped only
//! by what depends on it.

pub mod ir;
mod lower;
mod modules;
mod resolve;
mod reuse;
mod settings;
pub mod suggest;
pub mod table;
mod ty;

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
    /// The search's settings: the defaults, then every setting the item gives
    /// (checked against `settings::SETTINGS`).
    pub settings: crate::settings::Settings,
    /// The settings keys the item gives (with a valid value), in order.
    pub given: Vec<String>,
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
    /// Errors and warnings in source order.
    pub diagnostics: Vec<Diagnostic>,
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
    let evolve = c.check_evolves(&index);
    c.report_world_mismatches(&list);
    c.check_slot_types(&list, &evolve, &slot_sets);
    c.warn_unused_imports();

    let mut diagnostics = std::mem::take(&mut c.diags);
    diagnostics.sort_by_key(|d| d.primary_span().map(|s| (s.source, s.start)));
    let failed = crate::diag::has_errors(&diagnostics);
    let program = (!failed).then(|| ir::Program {
        world: world.unwrap_or_else(|| empty_world(&loaded.files)),
        slots: c
            .slots
            .iter()
            .map(|s| ir::Slot {
                name: s.name.clone(),
                ty: s.ty.name(&c.records),
                width: s.ty.width(&c.records),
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
        code: None,
    });
    Checked {
        sources: loaded.sources,
        program,
        table,
        fsas,
        evolve,
        diagnostics,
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

/// The `///` comments directly above `span`, without their markers.
fn doc_comment(file: &modules::LoadedFile, text: &str, span: Span) -> Option<String> {
    let mut lines = Vec::new();
    let mut end = span.start as usize;
    for c in file.trivia.comments.iter().rev() {
        if c.span.end as usize > end {
            continue;
        }
        let between = text.get(c.span.end as usize..end).unwrap_or("x");
        if !c.doc || !between.trim().is_empty() || between.matches('\n').count() > 1 {
            break;
        }
        let body = c.text.trim_start_matches("///");
        lines.push(
            body.strip_prefix(' ')
                .unwrap_or(body)
                .trim_end()
                .to_string(),
        );
        end = c.span.start as usize;
    }
    if lines.is_empty() {
        return None;
    }
    lines.reverse();
    Some(lines.join("\n"))
}

impl<'f> Checker<'f> {
    fn intern_outcomes_of(&mut self, r: ItemRef) {
        let names: Vec<String> = match self.item(r) {
            ast::Item::Skill(_) => self
                .skills
                .get(&r)
                .map(|s| s.wired.iter().chain(&s.exits).cloned().collect())
                .unwrap_or_default(),
            ast::Item::Fsa(f) => f.outcomes.iter().map(|o| o.name.clone()).collect(),
            _ => Vec::new(),
        };
        for n in names {
            self.intern_outcome(&n);
        }
    }

    /// The skills in scope of the entry file in declaration order (imports where
    /// they are written), then any further skill their automata use.
    fn skill_list(&self) -> Vec<ItemRef> {
        let mut list: Vec<ItemRef> = Vec::new();
        let is_skill = |i: &ast::Item| matches!(i, ast::Item::Skill(_) | ast::Item::Fsa(_));
        for (r, item) in self.items_of(0) {
            match item {
                ast::Item::Use(u) => {
                    for n in &u.names {
                        if let Some((t, _)) = self.scopes[0].names.get(&n.name) {
                            if is_skill(self.item(*t)) && !list.contains(t) {
                                list.push(*t);
                            }
                        }
                    }
                }
                i if is_skill(i)
                    && self.scopes[0]
                        .names
                        .get(resolve::item_name(i).map_or("", |n| &n.name))
                        .is_some_and(|(x, _)| *x == r) =>
                {
                    list.push(r)
                }
                _ => {}
            }
        }
        let mut i = 0;
        while i < list.len() {
            let r = list[i];
            if let ast::Item::Fsa(f) = self.item(r) {
                for s in &f.states {
                    if let Some((t, _)) = self.scopes[r.file].names.get(&s.skill.name) {
                        if is_skill(self.item(*t)) && !list.contains(t) {
                            list.push(*t);
                        }
                    }
                }
            }
            i += 1;
        }
        list
    }

    /// The world the program runs on: the first `evolve`'s, else the one in
    /// scope of the entry file, else the first one the listed skills see.
    fn choose_world(&self, list: &[ItemRef]) -> Option<ItemRef> {
        let world_named = |file: usize, name: &str| {
            self.scopes[file]
                .names
                .get(name)
                .map(|(r, _)| *r)
                .filter(|r| matches!(self.item(*r), ast::Item::World(_)))
        };
        for (_, item) in self.items_of(0) {
            if let ast::Item::Evolve(e) = item {
                for s in e.settings.iter().filter(|s| s.key.name == "world") {
                    if let Some(ast::ExprKind::Name(n)) = s.values.first().map(|v| &v.kind) {
                        if let Some(r) = world_named(0, &n.name) {
                            return Some(r);
                        }
                    }
                }
            }
        }
        let in_scope = |file: usize| -> Vec<ItemRef> {
            self.scopes[file]
                .order
                .iter()
                .filter_map(|n| world_named(file, n))
                .collect()
        };
        if let Some(r) = in_scope(0).first() {
            return Some(*r);
        }
        for r in list {
            if let Some(w) = in_scope(r.file).first() {
                return Some(*w);
            }
        }
        self.all_items()
            .into_iter()
            .find(|(_, i)| matches!(i, ast::Item::World(_)))
            .map(|(r, _)| r)
    }

    fn check_recursion(&mut self, calls: &[Vec<(ir::FnId, Span)>]) {
        let n = calls.len();
        let mut graph = petgraph::graph::DiGraph::<usize, ()>::new();
        let nodes: Vec<_> = (0..n).map(|i| graph.add_node(i)).collect();
        for (from, cs) in calls.iter().enumerate() {
            for (to, _) in cs {
                graph.update_edge(nodes[from], nodes[to.0 as usize], ());
            }
        }
        let mut sccs = petgraph::algo::tarjan_scc(&graph);
        for scc in &mut sccs {
            scc.sort();
        }
        sccs.sort();
        for scc in sccs {
            let members: Vec<usize> = scc.iter().map(|x| graph[*x]).collect();
            let start = members[0];
            let self_loop = calls[start].iter().any(|(t, _)| t.0 as usize == start);
            if members.len() == 1 && !self_loop {
                continue;
            }
            // Shortest cycle through `start` within the component, by breadth-first search.
            let mut prev: HashMap<usize, usize> = HashMap::new();
            let mut queue = std::collections::VecDeque::from([start]);
            let mut closing = None;
            'search: while let Some(f) = queue.pop_front() {
                for (t, _) in &calls[f] {
                    let t = t.0 as usize;
                    if t == start {
                        closing = Some(f);
                        break 'search;
                    }
                    if members.contains(&t) && !prev.contains_key(&t) {
                        prev.insert(t, f);
                        queue.push_back(t);
                    }
                }
            }
            let mut path = vec![closing.unwrap_or(start)];
            while let Some(&p) = path.last().and_then(|at| prev.get(at)) {
                path.push(p);
            }
            if path.last() != Some(&start) {
                path.push(start);
            }
            path.reverse();
            path.push(start);
            let names: Vec<String> = path
                .iter()
                .map(|f| format!("`{}`", self.fns[*f].name))
                .collect();
            let sig = &self.fns[start];
            let ast::Item::Fn(item) = self.item(sig.item) else {
                continue;
            };
            let next = path.get(1).copied().unwrap_or(start);
            let call_span = calls[start]
                .iter()
                .find(|(t, _)| t.0 as usize == next)
                .map(|(_, s)| *s);
            let msg = if path.len() == 2 {
                format!("function `{}` calls itself", sig.name)
            } else {
                format!(
                    "functions call each other in a cycle: {}",
                    names.join(" -> ")
                )
            };
            let mut d =
                Diagnostic::new(Code::RecursiveFn, msg).at(item.name.span, "recursive function");
            if let Some(s) = call_span {
                d = d.with_label(s, "the cycle starts with this call");
            }
            d = d.with_help("functions cannot recurse; rewrite it with a fixed number of steps");
            self.report(d);
        }
    }

    /// The slots each listed skill reads and writes; an automaton uses those
    /// of its states' skills (nested automata too).
    fn slot_sets(&self, list: &[ItemRef]) -> Vec<(Vec<ir::SlotId>, Vec<ir::SlotId>)> {
        let mut sets: Vec<(Vec<ir::SlotId>, Vec<ir::SlotId>)> = list
            .iter()
            .map(|r| {
                self.skills
                    .get(r)
                    .map_or_else(Default::default, |s| (s.reads.clone(), s.writes.clone()))
            })
            .collect();
        let index: HashMap<ItemRef, usize> =
            list.iter().enumerate().map(|(i, r)| (*r, i)).collect();
        let mut changed = true;
        while changed {
            changed = false;
            for (i, &r) in list.iter().enumerate() {
                let ast::Item::Fsa(f) = self.item(r) else {
                    continue;
                };
                for s in &f.states {
                    let Some((t, _)) = self.scopes[r.file].names.get(&s.skill.name) else {
                        continue;
                    };
                    let Some(&j) = index.get(t).filter(|j| **j != i) else {
                        continue;
                    };
                    let (reads, writes) = sets[j].clone();
                    let (mine_r, mine_w) = &mut sets[i];
                    for (mine, theirs) in [(mine_r, reads), (mine_w, writes)] {
                        for slot in theirs {
                            if !mine.contains(&slot) {
                                mine.push(slot);
                                changed = true;
                            }
                        }
                    }
                }
            }
        }
        sets
    }

    fn build_table(
        &self,
        list: &[ItemRef],
        slot_sets: &[(Vec<ir::SlotId>, Vec<ir::SlotId>)],
    ) -> SkillTable {
        let slot_row = |id: &ir::SlotId| {
            let s = &self.slots[id.0 as usize];
            SlotRow {
                name: s.name.clone(),
                ty: s.ty.name(&self.records),
            }
        };
        let mut rows = Vec::new();
        for &r in list {
            let file = &self.files[r.file];
            let text = &file.text;
            match self.item(r) {
                ast::Item::Skill(s) => {
                    let sig = &self.skills[&r];
                    let params: Vec<ParamRow> = sig
                        .params
                        .iter()
                        .map(|p| {
                            let kind = p.kind.clone().unwrap_or(ir::ParamKind::Real {
                                len: 0,
                                lo: 0.0,
                                hi: 1.0,
                            });
                            ParamRow {
                                name: p.name.clone(),
                                ty: p.text.clone(),
                                genes: kind.n_genes(),
                                kind,
                            }
                        })
                        .collect();
                    rows.push(SkillRow {
                        name: sig.name.clone(),
                        origin: if s.body.is_some() {
                            Origin::Body
                        } else {
                            Origin::Builtin
                        },
                        wired: sig.wired.clone(),
                        exits: sig.exits.clone(),
                        genes: params.iter().map(|p| p.genes).sum(),
                        params,
                        reads: Vec::new(),
                        writes: Vec::new(),
                        file: file.name.clone(),
                        doc: doc_comment(file, text, s.span),
                    });
                }
                ast::Item::Fsa(f) => rows.push(SkillRow {
                    name: f.name.name.clone(),
                    origin: Origin::Automaton,
                    wired: f.outcomes.iter().map(|o| o.name.clone()).collect(),
                    exits: Vec::new(),
                    params: Vec::new(),
                    genes: 0,
                    reads: Vec::new(),
                    writes: Vec::new(),
                    file: file.name.clone(),
                    doc: doc_comment(file, text, f.span),
                }),
                _ => {}
            }
        }
        for (row, (reads, writes)) in rows.iter_mut().zip(slot_sets) {
            row.reads = reads.iter().map(slot_row).collect();
            row.writes = writes.iter().map(slot_row).collect();
        }
        let models = self
            .models
            .iter()
            .zip(self.model_items())
            .map(|(m, r)| {
                let t = m.trained.as_ref();
                ModelRow {
                    name: m.name.clone(),
                    file: self.files[r.file].name.clone(),
                    inputs: m.inputs as usize,
                    classes: m.classes as usize,
                    centers: t.map_or(0, |t| t.centres.len()),
                    train_rows: t.map_or(0, |t| t.train_rows),
                    validation_rows: t.map_or(0, |t| t.validation_rows),
                    seed: m.seed.unwrap_or(1),
                    train_accuracy: t.map(|t| t.train_accuracy),
                    validation_accuracy: t.map(|t| t.validation_accuracy),
                }
            })
            .collect();
        SkillTable {
            skills: rows,
            models,
        }
    }

    /// Automata that run each other in a cycle would never end (an automaton
    /// using itself is reported by `check_fsa`).
    fn check_nesting(&mut self, list: &[ItemRef]) {
        let uses = |c: &Self, r: ItemRef| -> Vec<(ItemRef, Span)> {
            let ast::Item::Fsa(f) = c.item(r) else {
                return Vec::new();
            };
            f.states
                .iter()
                .filter_map(|s| {
                    c.scopes[r.file]
                        .names
                        .get(&s.skill.name)
                        .map(|(t, _)| (*t, s.skill.span))
                })
                .filter(|(t, _)| *t != r && matches!(c.item(*t), ast::Item::Fsa(_)))
                .collect()
        };
        // Depth-first search from every automaton, in list order; a path back to the start is a cycle.
        let mut reported: Vec<ItemRef> = Vec::new();
        for &start in list {
            if reported.contains(&start) || !matches!(self.item(start), ast::Item::Fsa(_)) {
                continue;
            }
            let mut stack: Vec<(ItemRef, Vec<ItemRef>)> = vec![(start, vec![start])];
            let mut seen: Vec<ItemRef> = Vec::new();
            while let Some((at, path)) = stack.pop() {
                for (next, span) in uses(self, at) {
                    if next == start {
                        let mut names: Vec<String> = path
                            .iter()
                            .filter_map(|r| resolve::item_name(self.item(*r)))
                            .map(|n| format!("`{}`", n.name))
                            .collect();
                        names.push(names[0].clone());
                        let d = Diagnostic::new(
                            Code::RecursiveAutomaton,
                            format!("automata run each other in a cycle: {}", names.join(" -> ")),
                        )
                        .at(span, "this state closes the cycle")
                        .with_help("an automaton cannot run itself, directly or through others");
                        self.report(d);
                        reported.extend(path.iter().copied());
                        stack.clear();
                        break;
                    }
                    if !seen.contains(&next) {
                        seen.push(next);
                        let mut longer = path.clone();
                        longer.push(next);
                        stack.push((next, longer));
                    }
                }
            }
        }
    }

    /// Reads each model's data through the loader, so a missing or malformed
    /// file is reported at check time, where the model is declared.
    /// Every `model` item, in `ModelId` order.
    fn model_items(&self) -> Vec<ItemRef> {
        let mut items: Vec<ItemRef> = self
            .all_items()
            .into_iter()
            .filter(|(_, i)| matches!(i, ast::Item::Model(_)))
            .map(|(r, _)| r)
            .collect();
        items.sort_by_key(|r| self.model_ids[r]);
        items
    }

    fn check_model_data(&mut self, loader: &dyn Loader) {
        for r in self.model_items() {
            let sig = &self.models[self.model_ids[&r].0 as usize];
            let (Some((path, span)), inputs, classes) = (sig.data.clone(), sig.inputs, sig.classes)
            else {
                continue;
            };
            let d = match loader.load(&self.files[r.file].name, &path) {
                Err(why) => {
                    Diagnostic::new(Code::BadModel, format!("cannot read model data `{path}`"))
                        .at(span, "looked for this file beside the model's file")
                        .with_note(why)
                }
                // Sizes already reported as wrong make every row look wrong; skip the rows then.
                Ok(_) if inputs == 0 || classes == 0 => continue,
                Ok((name, text)) => {
                    match crate::rbf::parse_csv(&text, inputs as usize, classes as usize) {
                        Ok(data) => match self.train_model(r, &name, &data) {
                            Ok(()) => continue,
                            Err(d) => d,
                        },
                        Err(e) => Diagnostic::new(
                            Code::BadModel,
                            format!(
                                "model data `{name}`, line {}, column {}: {}",
                                e.line, e.column, e.message
                            ),
                        )
                        .at(
                            span,
                            format!("rows of {inputs} inputs and a class below {classes}"),
                        ),
                    }
                }
            };
            self.report(d);
        }
    }

    /// Trains model `r` on its parsed data (defaults: every row not
    /// validating trains, 40 centres at most, seed 1), keeping the result in its signature.
    fn train_model(
        &mut self,
        r: ItemRef,
        file: &str,
        data: &crate::rbf::Dataset,
    ) -> Result<(), Diagnostic> {
        let sig = &self.models[self.model_ids[&r].0 as usize];
        let rows = data.inputs.len();
        let validate = sig.validate.map_or(0, |v| v as usize);
        let train = sig
            .train
            .map_or(rows.saturating_sub(validate), |v| v as usize);
        let config = crate::rbf::RbfConfig {
            centers: sig.centers.map_or(train.min(40), |v| v as usize),
            train,
            validate,
            seed: sig.seed.unwrap_or(1),
        };
        match crate::rbf::train(data, sig.classes as usize, config) {
            Ok(model) => {
                let id = self.model_ids[&r].0 as usize;
                self.models[id].trained = Some(model);
                Ok(())
            }
            Err(why) => Err(Diagnostic::new(
                Code::BadModel,
                format!("model `{}` cannot be trained on `{file}`: {why}", sig.name),
            )
            .at(sig.span, "this model")
            .with_help("check `centers`, `train` and `validate` against the rows of the data")),
        }
    }

    fn check_fsa(
        &mut self,
        r: ItemRef,
        item: &'f ast::FsaItem,
        table: &SkillTable,
        index: &HashMap<ItemRef, SkillId>,
        own: SkillId,
    ) -> Option<CheckedFsa> {
        let file = r.file;
        let mut resolve = |ident: &ast::Ident| -> Option<SkillId> {
            let t = self.expect_item(file, ident, "skill", |i| {
                matches!(i, ast::Item::Skill(_) | ast::Item::Fsa(_))
            });
            let t = t?;
            if t == r {
                let d = Diagnostic::new(
                    Code::RecursiveAutomaton,
                    format!("automaton `{}` uses itself as a state", ident.name),
                )
                .at(ident.span, "used inside itself")
                .with_help("an automaton can use other automata as skills, not itself");
                self.report(d);
                return None;
            }
            index.get(&t).copied()
        };
        let (fsa, diags) = crate::fsa::from_syntax::from_syntax(item, table, &mut resolve);
        self.diags.extend(diags);
        let limit = item
            .limit
            .as_ref()
            .and_then(|n| n.text.parse::<u32>().ok())
            .filter(|n| *n >= 1);
        let reward = match &item.reward {
            Some(name) => {
                let rr =
                    self.expect_item(file, name, "reward", |i| matches!(i, ast::Item::Reward(_)))?;
                Some(self.reward_ids[&rr])
            }
            None => None,
        };
        Some(CheckedFsa {
            fsa: fsa?,
            skill: own,
            limit,
            reward,
            span: item.span,
        })
    }

    fn warn_unused_imports(&mut self) {
        let mut out = Vec::new();
        for (file, scope) in self.scopes.iter().enumerate() {
            for (i, imp) in scope.imports.iter().enumerate() {
                if !self.used_imports.contains(&(file, i)) {
                    out.push(
                        Diagnostic::new(
                            Code::UnusedImport,
                            format!("unused import `{}`", imp.name),
                        )
                        .at(imp.span, "never used in this file")
                        .with_help("remove it from the `use`"),
                    );
                }
            }
        }
        self.diags.extend(out);
    }
}
