//! Items: the entry points that lower a constant, function, world, skill or
//! reward body, each in its own `Body`.

use super::{end_span, Body, Local, Mode};
use crate::check::ir::{self, Base, FnId};
use crate::check::resolve::{Checker, ItemRef};
use crate::check::ty::Ty;
use crate::diag::{Code, Diagnostic};
use crate::fsa::ParamKind;
use crate::source::Span;
use crate::syntax::ast;

impl<'f> Checker<'f> {
    /// The value of a constant, computed on first use.
    pub(crate) fn const_value(&mut self, r: ItemRef) -> Option<(Ty, Vec<f64>)> {
        let ast::Item::Const(c) = self.item(r) else {
            return None;
        };
        match self.consts.get(&r) {
            Some(crate::check::resolve::ConstState::Done(v)) => return v.clone(),
            Some(crate::check::resolve::ConstState::InProgress) => {
                let d = Diagnostic::new(
                    Code::NotConstant,
                    format!("constant `{}` depends on itself", c.name.name),
                )
                .at(c.name.span, "its value uses itself");
                self.report(d);
                return None;
            }
            None => {}
        }
        self.consts
            .insert(r, crate::check::resolve::ConstState::InProgress);
        let mut b = Body::new(r.file, Mode::Const);
        let (mut t, x) = self.expr(&mut b, &c.value);
        if let Some(te) = &c.ty {
            let want = self.resolve_type(r.file, te);
            self.warn_int_division(&want, &t, &c.value);
            if self.expect(&want, &t, c.value.span, "the declared type") && !t.is_quiet() {
                t = want;
            }
        }
        let result = match (super::fold::const_values(&x), t.is_quiet()) {
            (_, true) => None,
            (Some(v), false) => Some((t, v)),
            _ => {
                let d = Diagnostic::new(
                    Code::NotConstant,
                    format!(
                        "the value of constant `{}` is not known before the run",
                        c.name.name
                    ),
                )
                .at(c.value.span, "computed at run time")
                .with_help(
                    "constants may use numbers, other constants, arithmetic and math functions",
                );
                self.report(d);
                None
            }
        };
        self.consts
            .insert(r, crate::check::resolve::ConstState::Done(result.clone()));
        result
    }

    pub(crate) fn lower_fn(
        &mut self,
        id: FnId,
        f: &'f ast::FnItem,
    ) -> (ir::Function, Vec<(FnId, Span)>) {
        let sig = &self.fns[id.0 as usize];
        let r = sig.item;
        let params = sig.params.clone();
        let ret = sig.ret.clone();
        let name = sig.name.clone();
        let mut b = Body::new(r.file, Mode::Fn(id));
        for (pname, pty) in &params {
            let offset = b.alloc(self.width(pty));
            b.locals.push(Local {
                name: pname.clone(),
                offset,
                ty: pty.clone(),
            });
        }
        let params_width = b.n_locals;
        let (t, body) = self.block(&mut b, &f.body);
        if t == Ty::Unit && ret != Ty::Unit {
            let d = Diagnostic::new(
                Code::TypeMismatch,
                format!(
                    "function `{name}` must give a `{}`, but its body has no final value",
                    self.ty_name(&ret)
                ),
            )
            .at(end_span(f.body.span), "the body ends here")
            .with_help("end the body with the value to return");
            self.report(d);
        } else if let Some(tail) = &f.body.tail {
            self.warn_int_division(&ret, &t, tail);
            self.expect(&ret, &t, tail.span, "the function's result");
        }
        self.check_frame(&b, "function", &f.name);
        let func = ir::Function {
            name,
            params_width,
            n_locals: b.n_locals,
            body,
            span: f.span,
        };
        (func, b.calls)
    }

    pub(crate) fn lower_world(&mut self, r: ItemRef, w: &'f ast::WorldItem) -> ir::World {
        let mut b = Body::new(r.file, Mode::World { world: r, drawn: 0 });
        let mut stmts = Vec::new();
        let mut rejects = Vec::new();
        let mut next = 0;
        let total = self.worlds[&r].fields.len();
        for m in &w.members {
            match m {
                ast::WorldMember::Field {
                    name, init, span, ..
                } => {
                    let sig = &self.worlds[&r];
                    let field = sig
                        .fields
                        .get(next)
                        .filter(|f| f.name == name.name)
                        .map(|f| (f.offset, f.ty.clone()));
                    b.mode = Mode::World {
                        world: r,
                        drawn: next,
                    };
                    let (t, x) = self.expr(&mut b, init);
                    // A duplicate field was reported already; its initialiser is still checked.
                    let Some((offset, ty)) = field else { continue };
                    next += 1;
                    let label = format!("field `{}` is a `{}`", name.name, self.ty_name(&ty));
                    self.warn_int_division(&ty, &t, init);
                    self.expect(&ty, &t, init.span, &label);
                    stmts.push(ir::Stmt::Store {
                        base: Base::World,
                        offset,
                        index: Vec::new(),
                        value: x,
                        span: *span,
                    });
                }
                ast::WorldMember::Reject { cond, .. } => {
                    b.mode = Mode::World {
                        world: r,
                        drawn: total,
                    };
                    let (t, x) = self.expr(&mut b, cond);
                    self.expect(&Ty::Bool, &t, cond.span, "`reject if` needs a condition");
                    rejects.push(x);
                }
            }
        }
        self.check_frame(&b, "the initialiser of world", &w.name);
        let sig = &self.worlds[&r];
        ir::World {
            name: sig.name.clone(),
            width: sig.width,
            layout: sig.layout.clone(),
            init: ir::Block {
                stmts,
                tail: None,
                span: w.span,
            },
            n_locals: b.n_locals,
            rejects,
            span: w.span,
        }
    }

    pub(crate) fn lower_skill(&mut self, r: ItemRef, s: &'f ast::SkillItem) -> ir::Skill {
        let mut b = Body::new(r.file, Mode::Skill(r));
        let body = match &s.body {
            Some(blk) => {
                let (t, x) = self.block(&mut b, blk);
                match t {
                    Ty::Outcome | Ty::Never | Ty::Error => {}
                    Ty::Unit => {
                        let d = Diagnostic::new(Code::MissingOutcome, format!("skill `{}` can end without an outcome", s.name.name))
                            .at(end_span(blk.span), "the body can reach its end here")
                            .with_help("end the body with an outcome, as in `success`, or `return` one on every path");
                        self.report(d);
                    }
                    t => {
                        let span = blk.tail.as_ref().map_or(blk.span, |e| e.span);
                        let d = Diagnostic::new(
                            Code::NotAnOutcome,
                            format!("a skill ends with an outcome, found `{}`", self.ty_name(&t)),
                        )
                        .at(span, "not an outcome")
                        .with_help("end the body with one of the skill's outcomes");
                        self.report(d);
                    }
                }
                x
            }
            None => ir::Block {
                stmts: Vec::new(),
                tail: None,
                span: s.span,
            },
        };
        self.check_frame(&b, "skill", &s.name);
        let sig = &self.skills[&r];
        let params = sig
            .params
            .iter()
            .map(|p| ir::Param {
                name: p.name.clone(),
                kind: p.kind.clone().unwrap_or(ParamKind::Real {
                    len: 0,
                    lo: 0.0,
                    hi: 1.0,
                }),
                offset: p.offset,
            })
            .collect();
        let (wired_names, exit_names) = (sig.wired.clone(), sig.exits.clone());
        let (reads, writes, name) = (sig.reads.clone(), sig.writes.clone(), sig.name.clone());
        let wired = wired_names.iter().map(|o| self.intern_outcome(o)).collect();
        let exits = exit_names.iter().map(|o| self.intern_outcome(o)).collect();
        ir::Skill {
            name,
            params,
            wired,
            exits,
            reads,
            writes,
            n_locals: b.n_locals,
            body: ir::SkillImpl::Body(body),
            span: s.span,
        }
    }

    pub(crate) fn lower_reward(&mut self, r: ItemRef, w: &'f ast::RewardItem) -> ir::Reward {
        let mut b = Body::new(r.file, Mode::Reward);
        let (t, x) = self.expr(&mut b, &w.value);
        let role = match w.kind {
            ast::RewardKind::Metric if t == Ty::Bool => ir::RewardRole::Rate,
            ast::RewardKind::Metric => ir::RewardRole::Mean,
            ast::RewardKind::Cost => ir::RewardRole::Cost,
            ast::RewardKind::Reward => ir::RewardRole::Reward,
        };
        if role != ir::RewardRole::Rate {
            self.warn_int_division(&Ty::Real, &t, &w.value);
            let what = match w.kind {
                ast::RewardKind::Metric => "a metric is a `bool` or a `real`",
                ast::RewardKind::Cost => "a cost is a `real`",
                ast::RewardKind::Reward => "a reward is a `real`",
            };
            self.expect(&Ty::Real, &t, w.value.span, what);
        }
        self.check_frame(&b, w.kind.keyword(), &w.name);
        ir::Reward {
            name: w.name.name.clone(),
            n_locals: b.n_locals,
            body: x,
            span: w.span,
            role,
        }
    }

    /// A property's `world(EXPR)` atom: EXPR typed as a `bool` over the
    /// world's fields, lowered like a metric (`property`: for its name).
    pub(crate) fn lower_world_atom(
        &mut self,
        file: usize,
        e: &'f ast::Expr,
        property: &ast::Ident,
    ) -> ir::Reward {
        let mut b = Body::new(file, Mode::Monitor);
        let (t, x) = self.expr(&mut b, e);
        self.expect(
            &Ty::Bool,
            &t,
            e.span,
            "a `world(...)` atom is a `bool` (true or false after each step)",
        );
        self.check_frame(&b, "property", property);
        ir::Reward {
            name: format!("{} (world atom)", property.name),
            n_locals: b.n_locals,
            body: x,
            span: e.span,
            role: ir::RewardRole::Monitor,
        }
    }
}
