//! The world the program runs on.

use super::resolve::{Checker, ItemRef};
use crate::syntax::ast;

impl<'f> Checker<'f> {
    /// The world the program runs on: the first `evolve`'s, else the one in
    /// scope of the entry file, else the first one the listed skills see.
    pub(super) fn choose_world(&self, list: &[ItemRef]) -> Option<ItemRef> {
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
}
