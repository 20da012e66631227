//! The reference executor: walks the IR tree node by node (feature
//! `reference`). Slow and plain on purpose: it is the oracle the compiled
//! closures are compared with, trial by trial, in the tests and the engine
//! bench. Every value, store, draw and fault goes through the runtime's
//! helpers and `ir::ops`, the same as the closures use.

use super::runtime::{
    check_index, division_by_zero, is_wide, loop_count, malformed, step, unwrap_fault, Fault,
    Interp, LoopExit, Scratch, Unwind, R,
};
use crate::check::ir::ops::{self, bool_f};
use crate::check::ir::{Base, BinOp, Block, Builtin, Expr, ExprKind, FnId, ModelId, Stmt};
use crate::source::Span;
use rand::Rng as _;

impl Interp<'_> {
    /// Evaluates one expression with an empty top frame of `n_locals` and
    /// returns its values (tests and tools).
    pub fn eval_expr(&mut self, e: &Expr, n_locals: u32) -> Result<Vec<f64>, Fault> {
        self.enter_top_frame(n_locals);
        match self.eval(e) {
            Ok(()) => Ok(self.s.stack.clone()),
            Err(u) => Err(unwrap_fault(u, e.span)),
        }
    }

    // ---- blocks and statements ----

    pub(super) fn block(&mut self, b: &Block) -> R<()> {
        for s in &b.stmts {
            self.stmt(s)?;
        }
        if let Some(t) = &b.tail {
            self.eval(t)?;
        }
        Ok(())
    }

    fn stmt(&mut self, s: &Stmt) -> R<()> {
        match s {
            Stmt::Let { offset, value } => {
                let start = self.s.stack.len();
                self.eval(value)?;
                self.store_local(*offset as usize, start, value.span)
            }
            Stmt::LetElse {
                offset,
                slot,
                else_block,
            } => {
                if self.bind_slot(*slot, *offset as usize, else_block.span)? {
                    return Ok(());
                }
                self.block(else_block)?;
                malformed(else_block.span, "the `else` of a let-else did not return")
            }
            Stmt::Store {
                base,
                offset,
                index,
                value,
                span,
            } => {
                let mut dst = *offset as usize;
                for step in index {
                    let i = self.scalar(&step.index)?;
                    let k = check_index(i, step.len as usize, step.index.span)?;
                    dst += k * step.stride as usize;
                }
                let start = self.s.stack.len();
                self.eval(value)?;
                self.store_pushed(*base, dst, start, *span)
            }
            Stmt::WriteSlot { slot, value } => {
                let start = self.s.stack.len();
                self.eval(value)?;
                self.write_slot_pushed(*slot, start, value.span)
            }
            Stmt::Return(e) => {
                let start = self.s.stack.len();
                self.eval(e)?;
                let Scratch { stack, ret, .. } = &mut *self.s;
                ret.clear();
                ret.extend_from_slice(stack.get(start..).unwrap_or(&[]));
                stack.truncate(start);
                Err(Unwind::Return)
            }
            Stmt::Expr(e) => {
                let start = self.s.stack.len();
                self.eval(e)?;
                self.s.stack.truncate(start);
                Ok(())
            }
            Stmt::For {
                var,
                lo,
                hi,
                body,
                span,
            } => {
                let a = self.scalar(lo)?;
                let b = self.scalar(hi)?;
                let n = loop_count(a, b, *span)?;
                let start = self.s.stack.len();
                for k in 0..n {
                    step(&mut self.s.steps, *span, "loop iteration")?;
                    match self.s.locals.get_mut(self.fp + *var as usize) {
                        Some(d) => *d = a + k as f64,
                        None => return malformed(*span, "loop variable out of the frame"),
                    }
                    match self.block(body) {
                        Ok(()) => {}
                        Err(Unwind::Return) if self.loop_exit.is_some() => {
                            self.s.stack.truncate(start);
                            if self.loop_exit.take() == Some(LoopExit::Break) {
                                break;
                            }
                        }
                        Err(u) => return Err(u),
                    }
                }
                Ok(())
            }
            Stmt::Break => {
                self.loop_exit = Some(LoopExit::Break);
                Err(Unwind::Return)
            }
            Stmt::Continue => {
                self.loop_exit = Some(LoopExit::Continue);
                Err(Unwind::Return)
            }
        }
    }

    // ---- expressions ----

    /// Pushes the value of `e` (its `width` numbers) onto the stack.
    fn eval(&mut self, e: &Expr) -> R<()> {
        if is_wide(e) {
            self.eval_wide(e)
        } else {
            let v = self.scalar(e)?;
            self.s.stack.push(v);
            Ok(())
        }
    }

    fn load1(&self, base: Base, offset: usize, span: Span) -> R<f64> {
        let v = match base {
            Base::World => self.s.world.get(offset),
            Base::Local => self.s.locals.get(self.fp + offset),
            Base::Param => self.params.values.get(offset),
        };
        match v {
            Some(&v) => Ok(v),
            None => malformed(span, "load out of bounds"),
        }
    }

    /// The expressions that may be wider than one number (or need the stack).
    fn eval_wide(&mut self, e: &Expr) -> R<()> {
        let w = e.width as usize;
        match &e.kind {
            ExprKind::Const(v) => self.s.stack.extend_from_slice(v),
            ExprKind::Load { base, offset } => self.load(*base, *offset as usize, w, e.span)?,
            ExprKind::Pack(items) => {
                for it in items {
                    self.eval(it)?;
                }
            }
            ExprKind::Fill { value, count } => {
                let start = self.s.stack.len();
                self.eval(value)?;
                let vw = value.width as usize;
                if self.s.stack.len() - start != vw {
                    return malformed(e.span, "fill of a value of the wrong width");
                }
                for _ in 1..*count {
                    self.s.stack.extend_from_within(start..start + vw);
                }
            }
            ExprKind::Inlined { calls, body } => {
                for &span in calls {
                    step(&mut self.s.steps, span, "call")?;
                }
                self.eval(body)?;
            }
            ExprKind::Extract { expr, offset } => {
                if let ExprKind::Load { base, offset: o } = &expr.kind {
                    // Field of a stored record: load only the field.
                    self.load(*base, (*o + *offset) as usize, w, e.span)?;
                } else {
                    let start = self.s.stack.len();
                    self.eval(expr)?;
                    let from = start + *offset as usize;
                    if from + w > self.s.stack.len() {
                        return malformed(e.span, "extract out of the value");
                    }
                    self.s.stack.copy_within(from..from + w, start);
                    self.s.stack.truncate(start + w);
                }
            }
            ExprKind::Index { expr, index } if matches!(expr.kind, ExprKind::Load { .. }) => {
                // An element of a stored array: load only the element.
                let ExprKind::Load { base, offset } = expr.kind else {
                    return malformed(e.span, "index of a load");
                };
                let i = self.scalar(index)?;
                let n = (expr.width as usize).checked_div(w).unwrap_or(0);
                let k = check_index(i, n, index.span)?;
                self.load(base, offset as usize + k * w, w, e.span)?;
            }
            ExprKind::Index { expr, index } => {
                let start = self.s.stack.len();
                self.eval(expr)?;
                let i = self.scalar(index)?;
                let n = (expr.width as usize).checked_div(w).unwrap_or(0);
                let k = check_index(i, n, index.span)?;
                let from = start + k * w;
                if from + w > self.s.stack.len() {
                    return malformed(e.span, "index out of the value");
                }
                self.s.stack.copy_within(from..from + w, start);
                self.s.stack.truncate(start + w);
            }
            ExprKind::Binary { op, lhs, rhs } if matches!(op, BinOp::Eq | BinOp::Ne) => {
                let start = self.s.stack.len();
                self.eval(lhs)?;
                let mid = self.s.stack.len();
                self.eval(rhs)?;
                let (a, b) = self.s.stack[start..].split_at(mid - start);
                let eq = a == b;
                self.s.stack.truncate(start);
                self.s.stack.push(bool_f(eq == (*op == BinOp::Eq)));
            }
            ExprKind::Binary { op, lhs, rhs } => {
                // Element-wise arithmetic on arrays.
                let start = self.s.stack.len();
                self.eval(lhs)?;
                let mid = self.s.stack.len();
                self.eval(rhs)?;
                self.elementwise_pushed(*op, start, mid, e.span)?;
            }
            ExprKind::Call { func, args } => self.call(*func, args, e.span)?,
            ExprKind::Builtin {
                func: Builtin::RandomUnit,
                ..
            } => {
                for _ in 0..w {
                    let v = self.rng.random::<f64>();
                    self.s.stack.push(v);
                }
            }
            ExprKind::Settle {
                param,
                input,
                steps,
            } => self.settle(*param, input, steps, e.span)?,
            ExprKind::Coalesce { slot, default } => {
                let Scratch { stack, slots, .. } = &mut *self.s;
                match slots.get(*slot) {
                    Some(v) => stack.extend_from_slice(v),
                    None => self.eval(default)?,
                }
            }
            ExprKind::If {
                cond,
                then_block,
                else_block,
            } => {
                if self.scalar(cond)? != 0.0 {
                    self.block(then_block)?;
                } else if let Some(b) = else_block {
                    self.block(b)?;
                }
            }
            ExprKind::Block(b) => self.block(b)?,
            _ => return malformed(e.span, "scalar expression on the wide path"),
        }
        Ok(())
    }

    /// The value of a width-1 expression, without touching the stack when possible.
    pub(super) fn scalar(&mut self, e: &Expr) -> R<f64> {
        // The hot kinds only, so this stays a small function (few saved
        // registers per node); everything else is in `scalar_slow`.
        match &e.kind {
            ExprKind::Const(v) if v.len() == 1 => Ok(v[0]),
            ExprKind::Load { base, offset } => self.load1(*base, *offset as usize, e.span),
            ExprKind::Extract { expr, offset } => match &expr.kind {
                ExprKind::Load { base, offset: o } => {
                    self.load1(*base, (*o + *offset) as usize, e.span)
                }
                _ => self.scalar_slow(e),
            },
            ExprKind::Unary { op, expr } => Ok(ops::unary(*op, self.scalar(expr)?)),
            ExprKind::Binary { op, lhs, rhs } => {
                // Short-circuit operators evaluate the right side only when
                // needed; `==` on wide values goes through the stack.
                match op {
                    BinOp::And => {
                        return Ok(bool_f(self.scalar(lhs)? != 0.0 && self.scalar(rhs)? != 0.0))
                    }
                    BinOp::Or => {
                        return Ok(bool_f(self.scalar(lhs)? != 0.0 || self.scalar(rhs)? != 0.0))
                    }
                    BinOp::Eq | BinOp::Ne if lhs.width != 1 => return self.scalar_slow(e),
                    _ => {}
                }
                let a = self.scalar(lhs)?;
                let b = self.scalar(rhs)?;
                match ops::binary(*op, a, b) {
                    Some(v) => Ok(v),
                    None => division_by_zero(*op, e.span),
                }
            }
            ExprKind::Outcome(id) => Ok(id.0 as f64),
            _ => self.scalar_slow(e),
        }
    }

    #[inline(never)]
    fn scalar_slow(&mut self, e: &Expr) -> R<f64> {
        match &e.kind {
            ExprKind::Const(v) => match v.first() {
                Some(&v) => Ok(v),
                None => malformed(e.span, "empty constant used as a number"),
            },
            ExprKind::Builtin { func, args } if func.over_arrays() => {
                let start = self.s.stack.len();
                let mut mid = start;
                for (k, a) in args.iter().enumerate() {
                    self.eval(a)?;
                    if k == 0 {
                        mid = self.s.stack.len();
                    }
                }
                self.reduce_pushed(*func, start, mid, e.span)
            }
            ExprKind::Builtin { func, args } if *func != Builtin::RandomUnit => {
                self.builtin(*func, args, e.span)
            }
            ExprKind::Classify { model, input } => self.classify(*model, input, e.span),
            ExprKind::Ending => Ok(self.ending),
            ExprKind::Transitions => Ok(self.transitions),
            _ => {
                let start = self.s.stack.len();
                self.eval_wide(e)?;
                let v = self.s.stack.get(start).copied();
                self.s.stack.truncate(start);
                match v {
                    Some(v) => Ok(v),
                    None => malformed(e.span, "expression without a value used as a number"),
                }
            }
        }
    }

    fn builtin(&mut self, func: Builtin, args: &[Expr], span: Span) -> R<f64> {
        let Some(want) = func.arity() else {
            return malformed(span, "random_unit as a number");
        };
        if args.len() != want {
            return malformed(span, "builtin called with the wrong number of arguments");
        }
        let mut a = [0.0f64; 3];
        let mut spans = [span; 3];
        for ((slot, sp), arg) in a.iter_mut().zip(&mut spans).zip(args) {
            *slot = self.scalar(arg)?;
            *sp = arg.span;
        }
        self.builtin_values(func, a, &spans, span)
    }

    fn call(&mut self, func: FnId, args: &[Expr], span: Span) -> R<()> {
        let program = self.program;
        let Some(f) = program.fns.get(func.0 as usize) else {
            return malformed(span, "unknown function");
        };
        let start = self.s.stack.len();
        for a in args {
            self.eval(a)?;
        }
        let pw = f.params_width as usize;
        if self.s.stack.len() - start != pw {
            return malformed(span, "call with arguments of the wrong width");
        }
        step(&mut self.s.steps, span, "call")?;
        let base = self.s.locals.len();
        let size = (f.n_locals as usize).max(pw);
        {
            let Scratch { stack, locals, .. } = &mut *self.s;
            locals.resize(base + size, 0.0);
            locals[base..base + pw].copy_from_slice(&stack[start..]);
            stack.truncate(start);
        }
        let saved = self.fp;
        self.fp = base;
        let r = self.block(&f.body);
        self.fp = saved;
        self.s.locals.truncate(base);
        match r {
            Ok(()) => Ok(()),
            Err(Unwind::Return) => {
                let Scratch { stack, ret, .. } = &mut *self.s;
                stack.truncate(start);
                stack.extend_from_slice(ret);
                Ok(())
            }
            Err(f) => Err(f),
        }
    }

    /// `model.classify(input)`: the class index; the input must be finite and as wide as the model's.
    fn classify(&mut self, model: ModelId, input: &Expr, span: Span) -> R<f64> {
        if self.program.models.get(model.0 as usize).is_none() {
            return malformed(span, "unknown model");
        }
        let start = self.s.stack.len();
        self.eval(input)?;
        self.classify_pushed(model, start, span)
    }

    fn settle(&mut self, param: u32, input: &Expr, steps: &Expr, span: Span) -> R<()> {
        let nets = self.params.nets;
        let Some(Some(net)) = nets.get(param as usize) else {
            return malformed(span, "settle on a parameter that is not a network");
        };
        let start = self.s.stack.len();
        self.eval(input)?;
        let n = self.scalar(steps)?;
        self.settle_pushed(net, start, n, input.span, steps.span)
    }
}
