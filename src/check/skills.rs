//! The skill list of the entry file and its table: which skills are in
//! scope, their outcomes, the slots they use, and their rows with doc comments.

use super::ir;
use super::modules;
use super::resolve::{self, Checker, ItemRef};
use super::table::{ModelRow, Origin, ParamRow, SkillRow, SkillTable, SlotRow};
use crate::source::Span;
use crate::syntax::ast;
use std::collections::HashMap;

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
    pub(super) fn intern_outcomes_of(&mut self, r: ItemRef) {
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
    pub(super) fn skill_list(&self) -> Vec<ItemRef> {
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

    /// The slots each listed skill reads and writes; an automaton uses those
    /// of its states' skills (nested automata too).
    pub(super) fn slot_sets(&self, list: &[ItemRef]) -> Vec<(Vec<ir::SlotId>, Vec<ir::SlotId>)> {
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

    pub(super) fn build_table(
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
                            let kind = p.kind.clone().unwrap_or(crate::fsa::ParamKind::Real {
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
                        origin: if s.robot {
                            Origin::Robot
                        } else if s.body.is_some() {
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
}
