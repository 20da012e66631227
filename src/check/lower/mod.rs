//! Bodies: type checking and lowering to IR in one walk.
//!
//! Every expression is checked and lowered at once, returning its type and
//! its IR. A mistake is reported where it is found and yields `Ty::Error`,
//! which fits everywhere, so one mistake gives one diagnostic and the walk
//! goes on to find the others. Constant subexpressions are folded as the IR
//! is built.
//!
//! - `expr.rs`: expressions: literals, names, operators, fields, indexing and `if`.
//! - `call.rs`: calls of functions, record types and builtins (the table `BUILTINS`), and methods.
//! - `stmt.rs`: blocks, statements and assignment targets (places).
//! - `item.rs`: the entry points, one per item: constants, functions, worlds, skills, rewards.
//! - `fold.rs`: constant folding of the IR as it is built.
//! - `exact.rs`: `int`s within ±2^53, and integer division used as a real.
//!
//! This file holds the body being lowered (`Body`, `Mode`), the type helpers, and
//! what a name in a body refers to (slot, world field), for reading and assigning alike.

mod call;
mod exact;
mod expr;
mod fold;
mod item;
mod stmt;

use super::limits::MAX_FRAME_WIDTH;
use super::resolve::{Checker, ItemRef};
use super::ty::Ty;
use crate::check::ir::{self, FnId, SlotId};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};
use fold::konst;

/// What kind of body is being lowered; it decides which names exist.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Mode {
    Skill(ItemRef),
    Fn(FnId),
    /// A world initialiser; `drawn` fields are available (the earlier ones).
    World {
        world: ItemRef,
        drawn: usize,
    },
    Reward,
    /// A property's `world(...)` atom: world fields and constants, but not
    /// a reward's `exit`, `transitions` or outcome names.
    Monitor,
    Const,
}

struct Local {
    name: String,
    offset: u32,
    ty: Ty,
}

pub(crate) struct Body {
    pub file: usize,
    pub mode: Mode,
    locals: Vec<Local>,
    pub n_locals: u32,
    /// Functions called, for the recursion check.
    pub calls: Vec<(FnId, Span)>,
    world_checked: bool,
    /// `for` loops around the statement being lowered (`break` needs one).
    loops: u32,
    /// The element copies of the `for x in array` loops around the statement:
    /// the copy's local offset, the array as written (E0230 names it).
    loop_copies: Vec<(u32, String)>,
}

impl Body {
    pub fn new(file: usize, mode: Mode) -> Body {
        Body {
            file,
            mode,
            locals: Vec::new(),
            n_locals: 0,
            calls: Vec::new(),
            world_checked: false,
            loops: 0,
            loop_copies: Vec::new(),
        }
    }

    fn alloc(&mut self, width: u32) -> u32 {
        let offset = self.n_locals;
        // Saturating: a frame past `MAX_FRAME_WIDTH` is reported by `check_frame`.
        self.n_locals = self.n_locals.saturating_add(width);
        offset
    }

    /// Declares a local whose value is broken (already reported), so later
    /// uses of the name are not reported again.
    fn declare_broken(&mut self, name: &str) {
        let offset = self.alloc(0);
        self.locals.push(Local {
            name: name.to_string(),
            offset,
            ty: Ty::Error,
        });
    }

    fn local(&self, name: &str) -> Option<&Local> {
        self.locals.iter().rev().find(|l| l.name == name)
    }
}

/// A world field as seen from a body.
enum FieldLookup {
    Found {
        offset: u32,
        ty: Ty,
    },
    /// Drawn after the initialiser being lowered (`index` is the field's position).
    Later {
        index: usize,
    },
    Ambiguous(Vec<String>),
    None,
}

fn mk(kind: ir::ExprKind, width: u32, span: Span) -> ir::Expr {
    ir::Expr { kind, width, span }
}

fn error(span: Span) -> (Ty, ir::Expr) {
    (Ty::Error, konst(Vec::new(), span))
}

fn unparen(e: &ast::Expr) -> &ast::Expr {
    match &e.kind {
        ExprKind::Paren(inner) => unparen(inner),
        _ => e,
    }
}

fn end_span(span: Span) -> Span {
    Span {
        source: span.source,
        start: span.end.saturating_sub(1).max(span.start),
        end: span.end,
    }
}

impl<'f> Checker<'f> {
    /// Reports a body whose locals together are wider than a run allocates
    /// for one frame (`what` and `name` say whose).
    fn check_frame(&mut self, b: &Body, what: &str, name: &ast::Ident) {
        if b.n_locals <= MAX_FRAME_WIDTH {
            return;
        }
        let d = Diagnostic::new(
            Code::FrameTooWide,
            format!(
                "the locals of {what} `{}` are wider than {MAX_FRAME_WIDTH} numbers",
                name.name
            ),
        )
        .at(
            name.span,
            format!("its parameters and `let`s take {} numbers", b.n_locals),
        )
        .with_help("every call allocates them; use fewer or smaller locals, or split the body");
        self.report(d);
    }

    fn ty_name(&self, t: &Ty) -> String {
        t.name(&self.records)
    }

    fn width(&self, t: &Ty) -> u32 {
        t.width(&self.records)
    }

    /// Reports "expected X, found Y" unless `found` fits `want`.
    pub(crate) fn expect(&mut self, want: &Ty, found: &Ty, span: Span, label: &str) -> bool {
        if want.accepts(found) {
            return true;
        }
        // Arrays of one element type but two lengths: say so.
        let code = match (want.elements(), found.elements()) {
            (Some((a, n)), Some((b, m))) if n != m && a.accepts(&b) => Code::ArrayLenMismatch,
            _ => Code::TypeMismatch,
        };
        let d = Diagnostic::new(
            code,
            format!(
                "expected `{}`, found `{}`",
                self.ty_name(want),
                self.ty_name(found)
            ),
        )
        .at(span, label);
        self.report(d);
        false
    }

    /// Whether `name` in this body is a slot (and not shadowed by anything nearer).
    fn slot_ref(&mut self, b: &Body, name: &str) -> Option<ItemRef> {
        if b.local(name).is_some() {
            return None;
        }
        if let Mode::Skill(r) = b.mode {
            let sig = &self.skills[&r];
            if sig.params.iter().any(|p| p.name == name) || sig.has_outcome(name) {
                return None;
            }
        }
        if self.names_world_field(b, name) {
            return None;
        }
        let r = *self.scopes[b.file].names.get(name).map(|(r, _)| r)?;
        if !matches!(self.item(r), ast::Item::Slot(_)) {
            return None;
        }
        self.lookup(b.file, name)
    }

    /// Whether `name` is a field of a world this body sees (which shadows items), without
    /// reporting or marking anything.
    fn names_world_field(&self, b: &Body, name: &str) -> bool {
        let has = |w: &ItemRef| {
            self.worlds
                .get(w)
                .is_some_and(|s| s.fields.iter().any(|f| f.name == name))
        };
        match b.mode {
            Mode::World { world, .. } => has(&world),
            // `any` gives the same answer in every order.
            #[allow(clippy::disallowed_methods)]
            Mode::Skill(_) | Mode::Reward | Mode::Monitor => self.scopes[b.file]
                .names
                .values()
                .any(|(r, _)| matches!(self.item(*r), ast::Item::World(_)) && has(r)),
            Mode::Fn(_) | Mode::Const => false,
        }
    }

    /// Checks that this body may read the slot; returns its id and type.
    fn read_slot(&mut self, b: &Body, id: &ast::Ident, r: ItemRef) -> Option<(SlotId, Ty)> {
        let slot = self.slot_ids[&r];
        let ty = self.slots[slot.0 as usize].ty.clone();
        match b.mode {
            Mode::Skill(s) if self.skills[&s].reads.contains(&slot) => Some((slot, ty)),
            Mode::Skill(s) => {
                let skill = self.skills[&s].name.clone();
                let d = Diagnostic::new(
                    Code::SlotNotRead,
                    format!(
                        "skill `{skill}` reads slot `{}` without declaring it",
                        id.name
                    ),
                )
                .at(id.span, "read here")
                .with_help(format!(
                    "add `reads {}` to the signature of `{skill}`",
                    id.name
                ));
                self.report(d);
                None
            }
            _ => {
                let d = Diagnostic::new(
                    Code::SlotNotRead,
                    format!("slot `{}` is read outside a skill body", id.name),
                )
                .at(id.span, "read here")
                .with_help("slots exist while an automaton runs; only skill bodies can read them");
                self.report(d);
                None
            }
        }
    }

    /// A world field of the world this body acts on.
    fn world_field(&mut self, b: &mut Body, name: &str, span: Span) -> FieldLookup {
        let world = match b.mode {
            Mode::World { world, drawn } => {
                let sig = &self.worlds[&world];
                return match sig.fields.iter().position(|f| f.name == name) {
                    Some(i) if i < drawn => FieldLookup::Found {
                        offset: sig.fields[i].offset,
                        ty: sig.fields[i].ty.clone(),
                    },
                    Some(index) => FieldLookup::Later { index },
                    None => FieldLookup::None,
                };
            }
            Mode::Skill(_) | Mode::Reward | Mode::Monitor => {
                let worlds = self.scope_names(b.file, |i| matches!(i, ast::Item::World(_)));
                match worlds.len() {
                    0 => return FieldLookup::None,
                    1 => {
                        let Some(w) = self.lookup(b.file, &worlds[0]) else {
                            return FieldLookup::None;
                        };
                        w
                    }
                    _ => {
                        let has = worlds.iter().any(|w| {
                            let r = self.scopes[b.file].names[w].0;
                            self.worlds
                                .get(&r)
                                .is_some_and(|s| s.fields.iter().any(|f| f.name == name))
                        });
                        return if has {
                            FieldLookup::Ambiguous(worlds)
                        } else {
                            FieldLookup::None
                        };
                    }
                }
            }
            Mode::Fn(_) | Mode::Const => return FieldLookup::None,
        };
        let Some(sig) = self.worlds.get(&world) else {
            return FieldLookup::None;
        };
        let Some(f) = sig.fields.iter().find(|f| f.name == name) else {
            return FieldLookup::None;
        };
        let found = FieldLookup::Found {
            offset: f.offset,
            ty: f.ty.clone(),
        };
        if self.program_world.is_some_and(|p| p != world) && !b.world_checked {
            b.world_checked = true;
            let (this, program) = (
                sig.name.clone(),
                self.worlds[&self.program_world.unwrap_or(world)]
                    .name
                    .clone(),
            );
            let d = Diagnostic::new(
                Code::WorldMismatch,
                format!("this acts on world `{this}`, but the program runs on `{program}`"),
            )
            .at(span, format!("`{name}` is a field of `{this}`"))
            .with_help("use one world for every skill and reward of a program");
            // A skill's mismatch gets a label where it is reused (`check::reuse`).
            match b.mode {
                Mode::Skill(r) => self.world_mismatches.push((r, d)),
                _ => self.report(d),
            }
        }
        found
    }
}
