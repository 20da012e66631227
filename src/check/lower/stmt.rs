//! Statements: blocks, `let` and `let ... else`, `return`, and assignment
//! with its target (a place: a local, a world field or a slot, or part of one).

use super::fold::konst;
use super::{end_span, mk, unparen, Body, FieldLookup, Local, Mode};
use crate::check::ir::{self, Base, SlotId};
use crate::check::resolve::{item_kind, Checker};
use crate::check::ty::Ty;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};

/// Where an assignment stores.
struct Place {
    root: Root,
    offset: u32,
    ty: Ty,
    /// Computed indices, in order (`grid[i][j]`); constant ones are in `offset`.
    index: Vec<ir::IndexStep>,
}

#[derive(Clone, Copy)]
enum Root {
    Local,
    World,
    Slot(SlotId),
}

impl<'f> Checker<'f> {
    /// A block's type is its tail's, `Never` if it always returns, else unit.
    pub(crate) fn block(&mut self, b: &mut Body, blk: &'f ast::Block) -> (Ty, ir::Block) {
        let mark = b.locals.len();
        let mut diverges = false;
        let mut stmts = Vec::new();
        for s in &blk.stmts {
            let (st, div) = self.stmt(b, s);
            stmts.extend(st);
            diverges |= div;
        }
        let (ty, tail) = match &blk.tail {
            Some(t) => {
                let (tt, tx) = self.expr(b, t);
                (if diverges { Ty::Never } else { tt }, Some(Box::new(tx)))
            }
            None => (if diverges { Ty::Never } else { Ty::Unit }, None),
        };
        b.locals.truncate(mark);
        (
            ty,
            ir::Block {
                stmts,
                tail,
                span: blk.span,
            },
        )
    }

    /// Lowers one statement; the flag says whether it always returns.
    fn stmt(&mut self, b: &mut Body, s: &'f ast::Stmt) -> (Option<ir::Stmt>, bool) {
        match s {
            ast::Stmt::Let {
                name,
                value,
                else_block: None,
                ..
            } => {
                let (t, x) = self.expr(b, value);
                if t == Ty::Unit {
                    let d = Diagnostic::new(Code::TypeMismatch, "expected a value, found `()`")
                        .at(value.span, "this has no value")
                        .with_help("give the `if` an `else` branch, or drop the `let`");
                    self.report(d);
                }
                let never = t == Ty::Never;
                let offset = b.alloc(self.width(&t));
                b.locals.push(Local {
                    name: name.name.clone(),
                    offset,
                    ty: t,
                });
                (Some(ir::Stmt::Let { offset, value: x }), never)
            }
            ast::Stmt::Let {
                name,
                value,
                else_block: Some(eb),
                ..
            } => {
                let slot = match &unparen(value).kind {
                    ExprKind::Name(id) => self.slot_ref(b, &id.name).map(|r| (id, r)),
                    _ => None,
                };
                let Some((id, r)) = slot else {
                    let (t, _) = self.expr(b, value);
                    self.block(b, eb);
                    if !t.is_quiet() {
                        let d = Diagnostic::new(
                            Code::TypeMismatch,
                            format!(
                                "expected a slot after `let ... =`, found `{}`",
                                self.ty_name(&t)
                            ),
                        )
                        .at(value.span, "this value is never empty")
                        .with_help(
                            "`let ... else` is for slots that may be empty; use a plain `let`",
                        );
                        self.report(d);
                    }
                    b.declare_broken(&name.name);
                    return (None, false);
                };
                let read = self.read_slot(b, id, r);
                let (et, eblk) = self.block(b, eb);
                if !et.is_quiet() {
                    let d = Diagnostic::new(
                        Code::LetElseFallsThrough,
                        "the `else` block of `let ... else` must end in `return`",
                    )
                    .at(end_span(eb.span), "the block can end here")
                    .with_help("end it with `return` and an outcome, as in `return failure`");
                    self.report(d);
                }
                let Some((slot, ty)) = read else {
                    b.declare_broken(&name.name);
                    return (None, false);
                };
                let offset = b.alloc(self.width(&ty));
                b.locals.push(Local {
                    name: name.name.clone(),
                    offset,
                    ty,
                });
                (
                    Some(ir::Stmt::LetElse {
                        offset,
                        slot,
                        else_block: eblk,
                    }),
                    false,
                )
            }
            ast::Stmt::Assign {
                target,
                value,
                span,
            } => (self.assign(b, target, value, *span), false),
            ast::Stmt::Return { value, span } => {
                let (t, x) = self.expr(b, value);
                match b.mode {
                    Mode::Skill(r) => {
                        if t != Ty::Outcome && !t.is_quiet() {
                            let outcomes = {
                                let sig = &self.skills[&r];
                                sig.wired
                                    .iter()
                                    .chain(&sig.exits)
                                    .map(|o| format!("`{o}`"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            };
                            let d = Diagnostic::new(
                                Code::NotAnOutcome,
                                format!("a skill returns an outcome, found `{}`", self.ty_name(&t)),
                            )
                            .at(value.span, "not an outcome")
                            .with_help(format!("return one of {outcomes}"));
                            self.report(d);
                        }
                    }
                    Mode::Fn(id) => {
                        let ret = self.fns[id.0 as usize].ret.clone();
                        self.expect(&ret, &t, value.span, "the function's result");
                    }
                    _ => {
                        let d = Diagnostic::new(
                            Code::ReturnOutsideBody,
                            "`return` outside a skill or function body",
                        )
                        .at(*span, "nothing to return from")
                        .with_help("use an `if ... else` expression to choose a value");
                        self.report(d);
                    }
                }
                (Some(ir::Stmt::Return(x)), true)
            }
            ast::Stmt::Expr { expr, .. } => {
                let (t, x) = self.expr(b, expr);
                (Some(ir::Stmt::Expr(x)), t == Ty::Never)
            }
            ast::Stmt::For {
                var,
                iter,
                hi,
                body,
                span,
            } => (self.for_loop(b, var, iter, hi.as_ref(), body, *span), false),
            ast::Stmt::Break(span) | ast::Stmt::Continue(span) => {
                let brk = matches!(s, ast::Stmt::Break(_));
                if b.loops == 0 {
                    let word = if brk { "break" } else { "continue" };
                    let d = Diagnostic::new(
                        Code::OutsideLoop,
                        format!("`{word}` outside a `for` loop"),
                    )
                    .at(*span, "no loop to leave here")
                    .with_help(
                        if matches!(b.mode, Mode::Skill(_) | Mode::Fn(_)) {
                            "use it inside `for ... { }`, or `return` to end the body"
                        } else {
                            "use it inside `for ... { }`"
                        },
                    );
                    self.report(d);
                    return (None, true);
                }
                (
                    Some(if brk {
                        ir::Stmt::Break
                    } else {
                        ir::Stmt::Continue
                    }),
                    true,
                )
            }
        }
    }

    /// `for var in lo..hi { }` over ints, or `for var in array { }` over
    /// copies of the elements (of the array as it was when the loop began).
    fn for_loop(
        &mut self,
        b: &mut Body,
        var: &'f ast::Ident,
        iter: &'f ast::Expr,
        hi: Option<&'f ast::Expr>,
        body: &'f ast::Block,
        span: Span,
    ) -> Option<ir::Stmt> {
        let (it, ix) = self.expr(b, iter);
        let mark = b.locals.len();
        let (lo, hi_x, pre, elem) = match hi {
            Some(h) => {
                let (ht, hx) = self.expr(b, h);
                let mut ok = true;
                for (t, s) in [(&it, iter.span), (&ht, h.span)] {
                    if *t != Ty::Int && !t.is_quiet() {
                        let d = Diagnostic::new(
                            Code::LoopBoundNotInt,
                            format!(
                                "a `for` range bound must be an `int`, found `{}`",
                                self.ty_name(t)
                            ),
                        )
                        .at(s, "not an `int`")
                        .with_help(
                            "count with ints, as in `for i in 0..n`; `int(x)` truncates a real",
                        );
                        self.report(d);
                        ok = false;
                    }
                }
                ok &= !it.is_quiet() && !ht.is_quiet();
                (ix, hx, None, ok.then_some(None))
            }
            None => match it.elements() {
                Some((elem, n)) => {
                    // The array, copied once; the hidden counter walks it.
                    let width = self.width(&it);
                    let copy = b.alloc(width);
                    let zero = konst(vec![0.0], iter.span);
                    let len = konst(vec![f64::from(n)], iter.span);
                    let pre = ir::Stmt::Let {
                        offset: copy,
                        value: ix,
                    };
                    (zero, len, Some((pre, copy, width)), Some(Some(elem)))
                }
                None => {
                    if !it.is_quiet() {
                        let d = Diagnostic::new(
                            Code::NotIterable,
                            format!(
                                "`for` runs over an array or a range, found `{}`",
                                self.ty_name(&it)
                            ),
                        )
                        .at(iter.span, "not an array")
                        .with_help("write `for i in 0..n` to count, or loop over an array value");
                        self.report(d);
                    }
                    (ix, konst(Vec::new(), span), None, None)
                }
            },
        };
        let counter = b.alloc(1);
        let mut stmts = Vec::new();
        match &elem {
            Some(Some(et)) => {
                let (copy, width) = pre.as_ref().map_or((0, 0), |p| (p.1, p.2));
                let ew = self.width(et);
                let offset = b.alloc(ew);
                let load = |offset, width| {
                    mk(
                        ir::ExprKind::Load {
                            base: Base::Local,
                            offset,
                        },
                        width,
                        iter.span,
                    )
                };
                let value = mk(
                    ir::ExprKind::Index {
                        expr: Box::new(load(copy, width)),
                        index: Box::new(load(counter, 1)),
                    },
                    ew,
                    iter.span,
                );
                stmts.push(ir::Stmt::Let { offset, value });
                b.locals.push(Local {
                    name: var.name.clone(),
                    offset,
                    ty: et.clone(),
                });
                let text = &self.files[b.file].text;
                let array = text
                    .get(iter.span.start as usize..iter.span.end as usize)
                    .unwrap_or("the array")
                    .to_string();
                b.loop_copies.push((offset, array));
            }
            Some(None) => b.locals.push(Local {
                name: var.name.clone(),
                offset: counter,
                ty: Ty::Int,
            }),
            // Broken: the name is known, its uses are not reported again.
            None => b.declare_broken(&var.name),
        }
        b.loops += 1;
        let copies = b.loop_copies.len();
        let (_, mut blk) = self.block(b, body);
        b.loop_copies.truncate(copies);
        b.loops -= 1;
        b.locals.truncate(mark);
        elem.as_ref()?;
        // The body's value, if any, is dropped each time.
        if let Some(tail) = blk.tail.take() {
            blk.stmts.push(ir::Stmt::Expr(*tail));
        }
        stmts.append(&mut blk.stmts);
        let lp = ir::Stmt::For {
            var: counter,
            lo,
            hi: hi_x,
            body: ir::Block {
                stmts,
                tail: None,
                span: blk.span,
            },
            span: hi.map_or(iter.span, |h| iter.span.to(h.span)),
        };
        Some(match pre {
            None => lp,
            // The copy and the loop, as one statement.
            Some((copy, _, _)) => ir::Stmt::Expr(mk(
                ir::ExprKind::Block(ir::Block {
                    stmts: vec![copy, lp],
                    tail: None,
                    span,
                }),
                0,
                span,
            )),
        })
    }

    fn assign(
        &mut self,
        b: &mut Body,
        target: &'f ast::Expr,
        value: &'f ast::Expr,
        span: Span,
    ) -> Option<ir::Stmt> {
        let through_copy = self.through_loop_copy(b, target);
        let place = self.place(b, target);
        let (vt, vx) = self.expr(b, value);
        if through_copy {
            return None;
        }
        let place = place?;
        self.warn_int_division(&place.ty, &vt, value);
        let label = format!("assigned to a `{}`", self.ty_name(&place.ty));
        if !self.expect(&place.ty, &vt, value.span, &label) {
            return None;
        }
        Some(match place.root {
            Root::Slot(slot) => ir::Stmt::WriteSlot { slot, value: vx },
            Root::Local => ir::Stmt::Store {
                base: Base::Local,
                offset: place.offset,
                index: place.index,
                value: vx,
                span,
            },
            Root::World => ir::Stmt::Store {
                base: Base::World,
                offset: place.offset,
                index: place.index,
                value: vx,
                span,
            },
        })
    }

    /// `t.tidied = true` in `for t in toys { }` stores into the loop's copy
    /// of the element, which the next iteration overwrites: a no-op the user
    /// did not mean. Reports it (E0230) with the index form, and says so.
    fn through_loop_copy(&mut self, b: &Body, target: &ast::Expr) -> bool {
        let mut root = unparen(target);
        let mut depth = 0;
        while let ExprKind::Field { expr, .. } | ExprKind::Index { expr, .. } = &root.kind {
            root = unparen(expr);
            depth += 1;
        }
        let ExprKind::Name(id) = &root.kind else {
            return false;
        };
        if depth == 0 {
            return false;
        }
        let Some(local) = b.local(&id.name) else {
            return false;
        };
        let Some((_, array)) = b.loop_copies.iter().rev().find(|(o, _)| *o == local.offset) else {
            return false;
        };
        let text = &self.files[b.file].text;
        let written = text
            .get(target.span.start as usize..target.span.end as usize)
            .unwrap_or(&id.name);
        let rest = written.strip_prefix(id.name.as_str()).unwrap_or("");
        let d = Diagnostic::new(
            Code::AssignThroughLoopCopy,
            format!(
                "`{written}` changes a copy: `{}` is a copy of each element of `{array}`, so the array does not change",
                id.name
            ),
        )
        .at(target.span, "assigns to the loop's copy")
        .with_help(format!(
            "loop over the indices and assign through the array: `for i in 0..len({array}) {{ {array}[i]{rest} = ... }}`"
        ));
        self.report(d);
        true
    }

    fn not_assignable(&mut self, span: Span, msg: String, help: &str) -> Option<Place> {
        let d = Diagnostic::new(Code::NotAssignable, msg)
            .at(span, "cannot be assigned")
            .with_help(help);
        self.report(d);
        None
    }

    fn place(&mut self, b: &mut Body, e: &'f ast::Expr) -> Option<Place> {
        match &e.kind {
            ExprKind::Paren(inner) => self.place(b, inner),
            ExprKind::Name(id) => {
                let n = id.name.as_str();
                if let Some(l) = b.local(n) {
                    return Some(Place {
                        root: Root::Local,
                        offset: l.offset,
                        ty: l.ty.clone(),
                        index: Vec::new(),
                    });
                }
                if let Mode::Skill(r) = b.mode {
                    let sig = &self.skills[&r];
                    if sig.params.iter().any(|p| p.name == n) {
                        return self.not_assignable(
                            id.span,
                            format!("parameter `{n}` cannot be assigned"),
                            "copy it into a local with `let`",
                        );
                    }
                    if sig.has_outcome(n) {
                        return self.not_assignable(
                            id.span,
                            format!("outcome `{n}` cannot be assigned"),
                            "return it, or make it the body's last value",
                        );
                    }
                }
                if let FieldLookup::Found { offset, ty } = self.world_field(b, n, id.span) {
                    if !matches!(b.mode, Mode::Skill(_)) {
                        let d = Diagnostic::new(Code::WorldAssignOutsideSkill, format!("world field `{n}` is assigned outside a skill body"))
                            .at(id.span, "assigned here")
                            .with_help("only skills change the world; compute the value in the initialiser instead");
                        self.report(d);
                        return None;
                    }
                    return Some(Place {
                        root: Root::World,
                        offset,
                        ty,
                        index: Vec::new(),
                    });
                }
                if let Some(r) = self.scopes[b.file].names.get(n).map(|(r, _)| *r) {
                    match self.item(r) {
                        ast::Item::Slot(_) => {
                            self.lookup(b.file, n);
                            let slot = self.slot_ids[&r];
                            let ty = self.slots[slot.0 as usize].ty.clone();
                            match b.mode {
                                Mode::Skill(s) if self.skills[&s].writes.contains(&slot) => {
                                    return Some(Place {
                                        root: Root::Slot(slot),
                                        offset: 0,
                                        ty,
                                        index: Vec::new(),
                                    })
                                }
                                Mode::Skill(s) => {
                                    let skill = self.skills[&s].name.clone();
                                    let d = Diagnostic::new(Code::SlotNotWritten, format!("skill `{skill}` writes slot `{n}` without declaring it"))
                                        .at(id.span, "written here")
                                        .with_help(format!("add `writes {n}` to the signature of `{skill}`"));
                                    self.report(d);
                                }
                                _ => {
                                    let d = Diagnostic::new(
                                        Code::SlotNotWritten,
                                        format!("slot `{n}` is written outside a skill body"),
                                    )
                                    .at(id.span, "written here")
                                    .with_help(
                                        "only skills that declare `writes` can write a slot",
                                    );
                                    self.report(d);
                                }
                            }
                            return None;
                        }
                        item => {
                            self.lookup(b.file, n);
                            let kind = item_kind(item);
                            return self.not_assignable(
                                id.span,
                                format!("{kind} `{n}` cannot be assigned"),
                                "assign to a local, a world field or a slot",
                            );
                        }
                    }
                }
                // Unknown, or a world field of a world not in scope: let `name` explain.
                self.name(b, id);
                None
            }
            ExprKind::Field { expr, name } => {
                let p = self.place(b, expr)?;
                if let Root::Slot(_) = p.root {
                    return self.not_assignable(
                        e.span,
                        "part of a slot cannot be assigned".into(),
                        "build the whole value in a local, then write the slot",
                    );
                }
                let (offset, ty) = self.field_of(&p.ty, name)?;
                Some(Place {
                    root: p.root,
                    offset: p.offset + offset,
                    ty,
                    index: p.index,
                })
            }
            ExprKind::Index { expr, index } => {
                let p = self.place(b, expr)?;
                let (it, ix) = self.expr(b, index);
                if let Root::Slot(_) = p.root {
                    return self.not_assignable(
                        e.span,
                        "part of a slot cannot be assigned".into(),
                        "build the whole value in a local, then write the slot",
                    );
                }
                let (elem, len) = self.array_of(&p.ty, expr.span)?;
                self.expect(&Ty::Int, &it, index.span, "an index is an `int`");
                let stride = self.width(&elem);
                let mut p = p;
                match self.const_index(&ix, &p.ty, len, index.span) {
                    Some(Some(i)) => p.offset += i * stride,
                    Some(None) => return None,
                    None => p.index.push(ir::IndexStep {
                        index: ix,
                        len,
                        stride,
                    }),
                }
                p.ty = elem;
                Some(p)
            }
            _ => self.not_assignable(
                e.span,
                "this expression cannot be assigned".into(),
                "assign to a local, a world field or a slot",
            ),
        }
    }
}
