//! Checks for automata reused as skills: the world their skills act on and
//! the types of the slots they share with their parent, each reported with
//! a label in the nested automaton's file and one in the parent's.
//!
//! Cycles of automata are `check_nesting` (E0413) in `check/mod.rs`.

use super::resolve::{item_name, Checker, ItemRef};
use crate::check::ir::SlotId;
use crate::check::CheckedEvolve;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast;
use std::collections::HashMap;

/// Where an automaton is used as a skill: the parent's state (or the `evolve`
/// entry) naming it, and the automaton.
struct Use {
    span: Span,
    /// The parent: an `fsa` item, or `None` for an `evolve` item's `skills`.
    parent: Option<ItemRef>,
    nested: ItemRef,
}

impl<'f> Checker<'f> {
    /// The item a state's skill name refers to in `file`.
    fn skill_item(&self, file: usize, name: &str) -> Option<ItemRef> {
        let (t, _) = self.scopes[file].names.get(name)?;
        matches!(self.item(*t), ast::Item::Skill(_) | ast::Item::Fsa(_)).then_some(*t)
    }

    /// Every skill an automaton runs, through nested automata too (itself excluded).
    fn skills_run_by(&self, fsa: ItemRef) -> Vec<ItemRef> {
        let mut out: Vec<ItemRef> = Vec::new();
        let mut todo = vec![fsa];
        while let Some(r) = todo.pop() {
            let ast::Item::Fsa(f) = self.item(r) else {
                continue;
            };
            for s in &f.states {
                if let Some(t) = self.skill_item(r.file, &s.skill.name) {
                    if t != fsa && !out.contains(&t) {
                        out.push(t);
                        todo.push(t);
                    }
                }
            }
        }
        out
    }

    /// Every place an automaton is used as a skill, in source order: states
    /// of the listed automata, then the entry file's `evolve` skill lists.
    fn reuses(&self, list: &[ItemRef]) -> Vec<Use> {
        let mut uses = Vec::new();
        for &p in list {
            let ast::Item::Fsa(f) = self.item(p) else {
                continue;
            };
            for s in &f.states {
                if let Some(t) = self.skill_item(p.file, &s.skill.name) {
                    if t != p && matches!(self.item(t), ast::Item::Fsa(_)) {
                        uses.push(Use {
                            span: s.skill.span,
                            parent: Some(p),
                            nested: t,
                        });
                    }
                }
            }
        }
        for (_, item) in self.items_of(0) {
            let ast::Item::Evolve(e) = item else {
                continue;
            };
            for s in e.settings.iter().filter(|s| s.key.name == "skills") {
                for v in &s.values {
                    let ast::ExprKind::Name(n) = &v.kind else {
                        continue;
                    };
                    if let Some(t) = self.skill_item(0, &n.name) {
                        if matches!(self.item(t), ast::Item::Fsa(_)) {
                            uses.push(Use {
                                span: n.span,
                                parent: None,
                                nested: t,
                            });
                        }
                    }
                }
            }
        }
        uses
    }

    /// Reports the E0315 of skill bodies; one run by an automaton reused in
    /// another file gets a second label there, where the program's world is.
    pub(crate) fn report_world_mismatches(&mut self, list: &[ItemRef]) {
        let pending = std::mem::take(&mut self.world_mismatches);
        if pending.is_empty() {
            return;
        }
        let uses = self.reuses(list);
        let world = self
            .program_world
            .and_then(|w| self.worlds.get(&w))
            .map_or(String::new(), |w| w.name.clone());
        for (skill, mut d) in pending {
            let found = uses.iter().find(|u| {
                u.span.source != self.files[skill.file].id
                    && (u.nested == skill || self.skills_run_by(u.nested).contains(&skill))
            });
            if let Some(u) = found {
                let name = item_name(self.item(u.nested)).map_or("", |n| n.name.as_str());
                d = d
                    .with_label(
                        u.span,
                        format!("automaton `{name}` is reused here, in a program on `{world}`"),
                    )
                    .with_help(format!(
                        "a reused automaton runs on its parent's world: make `{name}`'s skills act on `{world}`"
                    ));
            }
            self.report(d);
        }
    }

    /// Slots of a reused automaton and of the skills beside it that have the
    /// same name but are two declarations, so data written to one never
    /// reaches the other: E0317 when their types differ, else W0301.
    pub(crate) fn check_slot_types(
        &mut self,
        list: &[ItemRef],
        evolve: &[CheckedEvolve],
        slot_sets: &[(Vec<SlotId>, Vec<SlotId>)],
    ) {
        let index: HashMap<ItemRef, usize> =
            list.iter().enumerate().map(|(i, r)| (*r, i)).collect();
        let slots_of = |r: ItemRef| -> Vec<SlotId> {
            index.get(&r).map_or_else(Vec::new, |&i| {
                let (reads, writes) = &slot_sets[i];
                let mut all = reads.clone();
                all.extend(writes.iter().filter(|s| !reads.contains(s)));
                all
            })
        };
        // Collected into another map: the order of the iteration cannot show.
        #[allow(clippy::disallowed_methods)]
        let decl: HashMap<SlotId, ItemRef> = self.slot_ids.iter().map(|(r, s)| (*s, *r)).collect();
        let mut reported: Vec<(SlotId, SlotId)> = Vec::new();
        for u in self.reuses(list) {
            // The skills beside the reused automaton: the parent's other
            // states, or the other skills the search may use.
            let siblings: Vec<ItemRef> = match u.parent {
                Some(p) => {
                    let ast::Item::Fsa(f) = self.item(p) else {
                        continue;
                    };
                    f.states
                        .iter()
                        .filter_map(|s| self.skill_item(p.file, &s.skill.name))
                        .filter(|t| *t != u.nested)
                        .collect()
                }
                None => evolve
                    .iter()
                    .flat_map(|e| &e.skills)
                    .filter_map(|id| list.get(id.0 as usize).copied())
                    .filter(|t| *t != u.nested)
                    .collect(),
            };
            let mine = slots_of(u.nested);
            for sib in siblings {
                for theirs in slots_of(sib) {
                    for &m in &mine {
                        let (a, b) = (&self.slots[m.0 as usize], &self.slots[theirs.0 as usize]);
                        if m == theirs
                            || a.name != b.name
                            || reported.contains(&(m, theirs))
                            || reported.contains(&(theirs, m))
                        {
                            continue;
                        }
                        let same_type = a.ty == b.ty;
                        reported.push((m, theirs));
                        let (ta, tb) = (a.ty.name(&self.records), b.ty.name(&self.records));
                        let name = a.name.clone();
                        let nested = item_name(self.item(u.nested))
                            .map_or(String::new(), |n| n.name.clone());
                        let span_of = |s: SlotId| {
                            decl.get(&s).and_then(|r| match self.item(*r) {
                                ast::Item::Slot(x) => Some(x.span),
                                _ => None,
                            })
                        };
                        // Same type: legal, but the two never exchange data, which is rarely meant.
                        let mut d = if same_type {
                            Diagnostic::new(
                                Code::SeparateSlots,
                                format!(
                                    "automaton `{nested}` and the skills beside it use two different slots named `{name}`"
                                ),
                            )
                        } else {
                            Diagnostic::new(
                                Code::SlotTypeMismatch,
                                format!(
                                    "automaton `{nested}` uses a slot `{name}: {ta}`, but the skills beside it use a slot `{name}: {tb}`"
                                ),
                            )
                        };
                        if let Some(s) = span_of(m) {
                            d = d.at(s, format!("`{name}` is `{ta}` for `{nested}`"));
                        }
                        if let Some(s) = span_of(theirs) {
                            d = d.with_label(s, format!("`{name}` is `{tb}` here"));
                        }
                        d = d
                            .with_label(u.span, format!("`{nested}` is reused here"))
                            .with_help(format!(
                                "declare `slot {name}` once, in a file both import, so that they share it"
                            ));
                        self.report(d);
                    }
                }
            }
        }
    }
}
