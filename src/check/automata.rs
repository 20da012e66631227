//! Automata as a checker pass: an `fsa` item checked and turned into its
//! automaton, and cycles of automata running each other.

use super::resolve::{self, Checker, ItemRef};
use super::CheckedFsa;
use crate::check::table::SkillTable;
use crate::diag::{Code, Diagnostic};
use crate::fsa::SkillId;
use crate::source::Span;
use crate::syntax::ast;
use std::collections::HashMap;

impl<'f> Checker<'f> {
    pub(super) fn check_fsa(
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

    /// Automata that run each other in a cycle would never end (an automaton
    /// using itself is reported by `check_fsa`).
    pub(super) fn check_nesting(&mut self, list: &[ItemRef]) {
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
}
