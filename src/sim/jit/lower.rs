//! The IR of one skill body as a Cranelift function, in safe Rust.
//!
//! The meaning is the closures' (`compile`), node by node: operands left to
//! right, the same IEEE operations in the same order (Cranelift neither
//! fuses nor reassociates them), every builtin that is not one exact
//! instruction (`sqrt`, `abs`) called through `ops`, random draws, stores
//! of non-finite world values, slots, networks and models through the
//! runtime's own helpers (`shims`), and each fault at the span the closures
//! report. A value of `width` numbers is `width` SSA values. A node this
//! file does not compile, or a shape the closures would report as
//! malformed IR, refuses the whole body ([`Refused`]): it keeps its closures.
//!
//! Memory: every load and store at a fixed offset is checked here to lie
//! inside its buffer ([`Need`] is what the body reads); a computed index is
//! checked by the code against its array, which is checked here to lie
//! inside the buffer. That is what `native`'s `SAFETY` comments rely on.

use super::shims::{self, Shim, Ty, DONE, NONE, RETURN, STOP, YES};
use super::Need;
use crate::check::ir::{Base, BinOp, Block, Builtin, Expr, ExprKind, Program, Stmt, UnOp};
use crate::source::Span;
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{
    types, AbiParam, BlockArg, FuncRef, InstBuilder, MemFlagsData, Signature, StackSlotData,
    StackSlotKind, Type, Value,
};
use cranelift_frontend::FunctionBuilder;
use cranelift_module::{FuncId, Module};

/// Why a body was not compiled: the first node it could not take.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refused(pub &'static str);

type L<T> = Result<T, Refused>;

/// Values wider than this are not kept in registers; their bodies keep their closures.
const MAX_WIDTH: usize = 256;

/// Nodes one function may lower (calls are compiled into their callers,
/// so a tree of calls could otherwise grow the code exponentially).
const MAX_NODES: usize = 4_000;

/// The shims as the module declared them.
pub(super) struct Imports {
    pub(super) ids: Vec<(Shim, FuncId)>,
}

/// A shim's signature in the host's calling convention.
pub(super) fn shim_signature(m: &impl Module, s: Shim) -> Signature {
    let ptr = m.target_config().pointer_type();
    let ty = |t: Ty| match t {
        Ty::C => ptr,
        Ty::I => types::I32,
        Ty::L => types::I64,
        Ty::F => types::F64,
    };
    let mut sig = m.make_signature();
    let (args, ret) = s.signature();
    sig.params
        .extend(args.iter().map(|&t| AbiParam::new(ty(t))));
    sig.returns.extend(ret.map(|t| AbiParam::new(ty(t))));
    sig
}

/// The signature of a compiled body (`native::EntryFn`).
pub(super) fn entry_signature(m: &impl Module) -> Signature {
    let ptr = m.target_config().pointer_type();
    let mut sig = m.make_signature();
    for _ in 0..4 {
        sig.params.push(AbiParam::new(ptr));
    }
    sig.returns.push(AbiParam::new(types::I32));
    sig
}

/// How far a loop's `break` and `continue` jump.
struct Loop {
    next: cranelift_codegen::ir::Block,
    exit: cranelift_codegen::ir::Block,
}

/// The state of lowering one body.
pub(super) struct Lower<'b, 'f, 'p, M: Module> {
    pub(super) b: &'b mut FunctionBuilder<'f>,
    pub(super) m: &'b mut M,
    pub(super) imports: &'b Imports,
    pub(super) p: &'p Program,
    pub(super) ptr: Type,
    /// The entry's arguments.
    pub(super) cx: Value,
    pub(super) world: Value,
    pub(super) params: Value,
    /// The spans the code's fault sites index.
    pub(super) sites: Vec<Span>,
    pub(super) need: Need,
    refs: Vec<(Shim, FuncRef)>,
    loops: Vec<Loop>,
    /// The locals of the running frame: the body's, or a called function's
    /// (a slot of the code's own stack frame), and how many numbers it has.
    frame: Value,
    frame_len: usize,
    /// Inside a called function: where its `return` goes, and its width.
    ret_to: Option<(cranelift_codegen::ir::Block, usize)>,
    /// Calls being compiled one inside another.
    depth: usize,
    /// Expression and statement nodes lowered so far (`MAX_NODES`).
    nodes: usize,
    /// Returns `STOP` (the fault is in `Interp::unwound`).
    stop: Option<cranelift_codegen::ir::Block>,
}

fn args(v: &[Value]) -> Vec<BlockArg> {
    v.iter().map(|&v| BlockArg::Value(v)).collect()
}

fn flags() -> MemFlagsData {
    MemFlagsData::trusted()
}

impl<'b, 'f, 'p, M: Module> Lower<'b, 'f, 'p, M> {
    pub(super) fn new(
        b: &'b mut FunctionBuilder<'f>,
        m: &'b mut M,
        imports: &'b Imports,
        p: &'p Program,
        n_locals: usize,
    ) -> Self {
        let ptr = m.target_config().pointer_type();
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        let ps = b.block_params(entry).to_vec();
        Lower {
            b,
            m,
            imports,
            p,
            ptr,
            cx: ps[0],
            world: ps[1],
            params: ps[3],
            sites: Vec::new(),
            need: Need {
                world: p.world.width as usize,
                locals: n_locals,
                params: 0,
            },
            refs: Vec::new(),
            loops: Vec::new(),
            frame: ps[2],
            frame_len: n_locals,
            ret_to: None,
            depth: 0,
            nodes: 0,
            stop: None,
        }
    }

    /// A skill body: its statements, then its tail (the outcome) or none.
    pub(super) fn body(&mut self, body: &Block) -> L<()> {
        let v = self.block(body)?;
        match v.len() {
            // No value: the closures' pushing form finds none either.
            0 => {
                let s = self.b.ins().iconst(types::I32, i64::from(NONE));
                self.b.ins().return_(&[s]);
            }
            1 => {
                self.b.ins().store(flags(), v[0], self.cx, 0);
                let s = self.b.ins().iconst(types::I32, i64::from(DONE));
                self.b.ins().return_(&[s]);
            }
            _ => return Err(Refused("a body ending with a value wider than one number")),
        }
        if let Some(stop) = self.stop {
            self.b.switch_to_block(stop);
            let s = self.b.ins().iconst(types::I32, i64::from(STOP));
            self.b.ins().return_(&[s]);
        }
        Ok(())
    }

    /// A one-number expression (a reject, a reward): its value.
    pub(super) fn value(&mut self, e: &Expr) -> L<()> {
        let v = self.scalar(e)?;
        self.b.ins().store(flags(), v, self.cx, 0);
        let s = self.b.ins().iconst(types::I32, i64::from(DONE));
        self.b.ins().return_(&[s]);
        if let Some(stop) = self.stop {
            self.b.switch_to_block(stop);
            let s = self.b.ins().iconst(types::I32, i64::from(STOP));
            self.b.ins().return_(&[s]);
        }
        Ok(())
    }

    // ---- helpers ----

    fn site(&mut self, span: Span) -> u32 {
        self.sites.push(span);
        (self.sites.len() - 1) as u32
    }

    fn i32(&mut self, v: u32) -> Value {
        self.b.ins().iconst(types::I32, i64::from(v))
    }

    fn i64(&mut self, v: usize) -> Value {
        self.b.ins().iconst(types::I64, v as i64)
    }

    fn f64(&mut self, v: f64) -> Value {
        self.b.ins().f64const(v)
    }

    fn call(&mut self, s: Shim, a: &[Value]) -> Option<Value> {
        let r = match self.refs.iter().find(|(t, _)| *t == s) {
            Some(&(_, r)) => r,
            None => {
                let id = self
                    .imports
                    .ids
                    .iter()
                    .find(|(t, _)| *t == s)
                    .map(|&(_, id)| id)
                    .expect("every shim is declared");
                let r = self.m.declare_func_in_func(id, self.b.func);
                self.refs.push((s, r));
                r
            }
        };
        let mut all = Vec::with_capacity(a.len() + 1);
        if s.signature().0.first() == Some(&Ty::C) {
            all.push(self.cx);
        }
        all.extend_from_slice(a);
        let inst = self.b.ins().call(r, &all);
        self.b.inst_results(inst).first().copied()
    }

    fn call_v(&mut self, s: Shim, a: &[Value]) -> Value {
        // Every shim but `Push` and `Truncate` has a result; those are
        // called with `call`.
        match self.call(s, a) {
            Some(v) => v,
            None => self.f64(0.0),
        }
    }

    fn stop_block(&mut self) -> cranelift_codegen::ir::Block {
        match self.stop {
            Some(b) => b,
            None => {
                let b = self.b.create_block();
                self.stop = Some(b);
                b
            }
        }
    }

    /// Goes on only when `status` is `OK`; otherwise the body stops.
    fn check(&mut self, status: Value) {
        let stop = self.stop_block();
        let go = self.b.create_block();
        self.b.ins().brif(status, stop, &[], go, &[]);
        self.b.switch_to_block(go);
    }

    /// A shim returning a status and, when `OK`, its number in `Ctx::val`.
    fn fallible(&mut self, s: Shim, a: &[Value]) -> Value {
        let st = self.call_v(s, a);
        self.check(st);
        self.b.ins().load(types::F64, flags(), self.cx, 0)
    }

    /// After a jump or a return: the code that follows is unreachable.
    fn dead(&mut self) {
        let b = self.b.create_block();
        self.b.switch_to_block(b);
    }

    fn bool_f(&mut self, c: Value) -> Value {
        let (one, zero) = (self.f64(1.0), self.f64(0.0));
        self.b.ins().select(c, one, zero)
    }

    fn base_ptr(&mut self, base: Base, offset: usize, width: usize) -> L<Value> {
        let end = offset
            .checked_add(width)
            .ok_or(Refused("an offset out of range"))?;
        match base {
            Base::World if end <= self.need.world => Ok(self.world),
            Base::Local if end <= self.frame_len => Ok(self.frame),
            Base::Param => {
                self.need.params = self.need.params.max(end);
                Ok(self.params)
            }
            _ => Err(Refused("a load or store outside its buffer")),
        }
    }

    fn byte_offset(offset: usize) -> L<i32> {
        offset
            .checked_mul(8)
            .and_then(|o| i32::try_from(o).ok())
            .ok_or(Refused("an offset out of range"))
    }

    fn load(&mut self, base: Base, offset: usize, width: usize) -> L<Vec<Value>> {
        let p = self.base_ptr(base, offset, width)?;
        (0..width)
            .map(|k| {
                let o = Self::byte_offset(offset + k)?;
                Ok(self.b.ins().load(types::F64, flags(), p, o))
            })
            .collect()
    }

    /// `is_whole_below(i, len)` as the code computes it; the index as an
    /// `i64` when it holds, else the fault at `span` (`check_index`'s).
    fn index(&mut self, i: Value, len: usize, span: Span) -> Value {
        let zero = self.f64(0.0);
        let lim = self.f64(len as f64);
        let ge = self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, i, zero);
        let lt = self.b.ins().fcmp(FloatCC::LessThan, i, lim);
        let k = self.b.ins().fcvt_to_sint_sat(types::I64, i);
        let back = self.b.ins().fcvt_from_sint(types::F64, k);
        let whole = self.b.ins().fcmp(FloatCC::Equal, back, i);
        let ok = self.b.ins().band(ge, lt);
        let ok = self.b.ins().band(ok, whole);
        let (go, bad) = (self.b.create_block(), self.b.create_block());
        self.b.ins().brif(ok, go, &[], bad, &[]);
        self.b.switch_to_block(bad);
        let site = self.site(span);
        let (n, s) = (self.i64(len), self.i32(site));
        self.call(Shim::IndexFault, &[i, n, s]);
        let stop = self.stop_block();
        self.b.ins().jump(stop, &[]);
        self.b.switch_to_block(go);
        k
    }

    /// A one-number value.
    fn scalar(&mut self, e: &Expr) -> L<Value> {
        if e.width != 1 {
            return Err(Refused("a wide value where a number is taken"));
        }
        let v = self.expr(e)?;
        v.first().copied().ok_or(Refused("a value without numbers"))
    }

    // ---- expressions ----

    /// Counts one node against `MAX_NODES`.
    fn count(&mut self) -> L<()> {
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return Err(Refused("a body larger than the compiled code takes"));
        }
        Ok(())
    }

    pub(super) fn expr(&mut self, e: &Expr) -> L<Vec<Value>> {
        self.count()?;
        let w = e.width as usize;
        if w > MAX_WIDTH {
            return Err(Refused("a value wider than the compiled code keeps"));
        }
        let v = match &e.kind {
            ExprKind::Const(v) => {
                if v.len() != w {
                    return Err(Refused("a constant of the wrong width"));
                }
                v.iter().map(|&x| self.f64(x)).collect()
            }
            ExprKind::Outcome(id) => vec![self.f64(f64::from(id.0))],
            ExprKind::Load { base, offset } => self.load(*base, *offset as usize, w)?,
            ExprKind::Pack(items) => {
                let mut out = Vec::with_capacity(w);
                for i in items {
                    out.extend(self.expr(i)?);
                }
                out
            }
            ExprKind::Fill { value, count } => {
                let v = self.expr(value)?;
                let mut out = Vec::with_capacity(w);
                for _ in 0..*count {
                    out.extend_from_slice(&v);
                }
                out
            }
            ExprKind::Extract { expr, offset } => match &expr.kind {
                ExprKind::Load { base, offset: o } => {
                    self.load(*base, (*o + *offset) as usize, w)?
                }
                _ => {
                    let v = self.expr(expr)?;
                    let o = *offset as usize;
                    v.get(o..o + w)
                        .ok_or(Refused("an extract out of its value"))?
                        .to_vec()
                }
            },
            ExprKind::Index { expr, index } => self.index_expr(expr, index, w)?,
            ExprKind::Unary { op, expr } => {
                let x = self.scalar(expr)?;
                vec![match op {
                    UnOp::Neg => self.b.ins().fneg(x),
                    UnOp::Not => {
                        let zero = self.f64(0.0);
                        let c = self.b.ins().fcmp(FloatCC::Equal, x, zero);
                        self.bool_f(c)
                    }
                }]
            }
            ExprKind::Binary { op, lhs, rhs } => self.binary(*op, lhs, rhs, e)?,
            ExprKind::Inlined { calls, body } => {
                for &c in calls {
                    self.step(c, 0);
                }
                self.expr(body)?
            }
            ExprKind::Builtin { func, args } => self.builtin(*func, args, e)?,
            ExprKind::Settle {
                param,
                input,
                steps,
            } => self.settle(*param, input, steps, e)?,
            ExprKind::Classify { model, input } => {
                let x = self.expr(input)?;
                let start = self.call_v(Shim::StackLen, &[]);
                for v in x {
                    self.call(Shim::Push, &[v]);
                }
                let (m, s) = (self.i32(model.0), self.site(e.span));
                let s = self.i32(s);
                vec![self.fallible(Shim::Classify, &[m, start, s])]
            }
            ExprKind::Coalesce { slot, default } => self.coalesce(slot.0, default, w)?,
            ExprKind::If {
                cond,
                then_block,
                else_block,
            } => self.if_expr(cond, then_block, else_block.as_ref(), w)?,
            ExprKind::Block(b) => self.block(b)?,
            ExprKind::Call { func, args } => self.call_fn(func.0 as usize, args, e)?,
            // Copied into the context for the call (`Ctx::ending`, `Ctx::transitions`).
            ExprKind::Ending => vec![self.b.ins().load(types::F64, flags(), self.cx, 8)],
            ExprKind::Transitions => vec![self.b.ins().load(types::F64, flags(), self.cx, 16)],
        };
        if v.len() != w {
            return Err(Refused("a value of another width than its node's"));
        }
        Ok(v)
    }

    /// One step of the trial at `span` (`what`: 0 a call, 1 a loop
    /// iteration): `Ctx::steps` counted in place, as `runtime::step` counts
    /// them; past the budget, `Shim::Step` reports the fault.
    fn step(&mut self, span: Span, what: u32) {
        use crate::check::limits::MAX_TRIAL_STEPS;
        let n = self.b.ins().load(types::I64, flags(), self.cx, 24);
        let n = self.b.ins().iadd_imm_s(n, 1);
        self.b.ins().store(flags(), n, self.cx, 24);
        let over = self
            .b
            .ins()
            .icmp_imm_u(IntCC::UnsignedGreaterThan, n, MAX_TRIAL_STEPS as i64);
        let (spent, go) = (self.b.create_block(), self.b.create_block());
        self.b.ins().brif(over, spent, &[], go, &[]);
        self.b.set_cold_block(spent);
        self.b.switch_to_block(spent);
        let site = self.site(span);
        let (s, w) = (self.i32(site), self.i32(what));
        let st = self.call_v(Shim::Step, &[s, w]);
        let stop = self.stop_block();
        self.b.ins().brif(st, stop, &[], go, &[]);
        self.b.switch_to_block(go);
    }

    /// A call: the arguments in order into a fresh frame of zeros (a stack
    /// slot of the code), the call's step, then the body with `return`s
    /// jumping out with their value, as `compile::call_val` and `call_push`.
    fn call_fn(&mut self, func: usize, call_args: &[Expr], e: &Expr) -> L<Vec<Value>> {
        const MAX_DEPTH: usize = 6;
        let p = self.p;
        let f = p.fns.get(func).ok_or(Refused("an unknown function"))?;
        if self.depth >= MAX_DEPTH {
            return Err(Refused("calls nested deeper than the compiled code goes"));
        }
        let pw = f.params_width as usize;
        let frame = (f.n_locals as usize).max(pw);
        let mut a = Vec::with_capacity(pw);
        for x in call_args {
            a.extend(self.expr(x)?);
        }
        if a.len() != pw {
            return Err(Refused("a call with arguments of the wrong width"));
        }
        self.step(e.span, 0);
        let bytes = u32::try_from(frame.max(1) * 8).map_err(|_| Refused("a frame too large"))?;
        let slot = self.b.create_sized_stack_slot(StackSlotData::new(
            StackSlotKind::ExplicitSlot,
            bytes,
            3,
        ));
        let zero = self.f64(0.0);
        for k in 0..frame {
            let v = a.get(k).copied().unwrap_or(zero);
            self.b
                .ins()
                .stack_store(self.ptr, v, slot, Self::byte_offset(k)?);
        }
        let fp = self.b.ins().stack_addr(self.ptr, slot, 0);
        let w = e.width as usize;
        let done = self.b.create_block();
        for _ in 0..w {
            self.b.append_block_param(done, types::F64);
        }
        let saved = (
            std::mem::replace(&mut self.frame, fp),
            std::mem::replace(&mut self.frame_len, frame),
            self.ret_to.replace((done, w)),
            std::mem::take(&mut self.loops),
        );
        self.depth += 1;
        let r = self.block(&f.body);
        self.depth -= 1;
        (self.frame, self.frame_len, self.ret_to, self.loops) = saved;
        let v = r?;
        if f.body.tail.is_none() {
            // Every path of a checked body returns: this end is not reached.
            let (si, what) = (self.site(e.span), self.i32(1));
            let si = self.i32(si);
            self.call(Shim::Malformed, &[si, what]);
            let stop = self.stop_block();
            self.b.ins().jump(stop, &[]);
            self.b.switch_to_block(done);
            return Ok(self.b.block_params(done).to_vec());
        }
        if v.len() != w {
            return Err(Refused("a function body of another width than its call"));
        }
        self.b.ins().jump(done, &args(&v));
        self.b.switch_to_block(done);
        Ok(self.b.block_params(done).to_vec())
    }

    fn index_expr(&mut self, inner: &Expr, index: &Expr, w: usize) -> L<Vec<Value>> {
        let n = (inner.width as usize).checked_div(w).unwrap_or(0);
        if let ExprKind::Load { base, offset } = &inner.kind {
            let (base, offset) = (*base, *offset as usize);
            let p = self.base_ptr(base, offset, inner.width as usize)?;
            let i = self.scalar(index)?;
            let k = self.index(i, n, index.span);
            let kw = self.b.ins().imul_imm_s(k, (w * 8) as i64);
            let a = self.b.ins().iadd(p, kw);
            return (0..w)
                .map(|j| {
                    let o = Self::byte_offset(offset + j)?;
                    Ok(self.b.ins().load(types::F64, flags(), a, o))
                })
                .collect();
        }
        let v = self.expr(inner)?;
        let i = self.scalar(index)?;
        let k = self.index(i, n, index.span);
        if v.is_empty() || w == 0 {
            return Ok(Vec::new());
        }
        // The array in a slot of the frame, the element read at its index.
        let bytes = u32::try_from(v.len() * 8).map_err(|_| Refused("an array too large"))?;
        let slot = self.b.create_sized_stack_slot(StackSlotData::new(
            StackSlotKind::ExplicitSlot,
            bytes,
            3,
        ));
        for (j, &x) in v.iter().enumerate() {
            self.b
                .ins()
                .stack_store(self.ptr, x, slot, Self::byte_offset(j)?);
        }
        let base = self.b.ins().stack_addr(self.ptr, slot, 0);
        let kw = self.b.ins().imul_imm_s(k, (w * 8) as i64);
        let a = self.b.ins().iadd(base, kw);
        (0..w)
            .map(|j| {
                let o = Self::byte_offset(j)?;
                Ok(self.b.ins().load(types::F64, flags(), a, o))
            })
            .collect()
    }

    fn binary(&mut self, op: BinOp, lhs: &Expr, rhs: &Expr, e: &Expr) -> L<Vec<Value>> {
        let scalar = e.width == 1 && lhs.width == 1 && rhs.width == 1;
        if scalar && matches!(op, BinOp::And | BinOp::Or) {
            // Short-circuit: the right side runs only when it decides.
            let a = self.scalar(lhs)?;
            let zero = self.f64(0.0);
            let a_true = self.b.ins().fcmp(FloatCC::NotEqual, a, zero);
            let (right, done) = (self.b.create_block(), self.b.create_block());
            self.b.append_block_param(done, types::F64);
            let decided = self.bool_f(a_true);
            if op == BinOp::And {
                self.b
                    .ins()
                    .brif(a_true, right, &[], done, &args(&[decided]));
            } else {
                self.b
                    .ins()
                    .brif(a_true, done, &args(&[decided]), right, &[]);
            }
            self.b.switch_to_block(right);
            let c = self.scalar(rhs)?;
            let zero = self.f64(0.0);
            let c_true = self.b.ins().fcmp(FloatCC::NotEqual, c, zero);
            let r = self.bool_f(c_true);
            self.b.ins().jump(done, &args(&[r]));
            self.b.switch_to_block(done);
            return Ok(vec![self.b.block_params(done)[0]]);
        }
        if scalar {
            let a = self.scalar(lhs)?;
            let b = self.scalar(rhs)?;
            return Ok(vec![self.op(op, a, b, e.span)]);
        }
        if matches!(op, BinOp::Eq | BinOp::Ne) && e.width == 1 {
            // All the values of two wide operands.
            let a = self.expr(lhs)?;
            let b = self.expr(rhs)?;
            let mut eq = self
                .b
                .ins()
                .iconst(types::I8, i64::from(a.len() == b.len()));
            if a.len() == b.len() {
                for (&x, &y) in a.iter().zip(&b) {
                    let c = self.b.ins().fcmp(FloatCC::Equal, x, y);
                    eq = self.b.ins().band(eq, c);
                }
            }
            if op == BinOp::Ne {
                eq = self.b.ins().bxor_imm_s(eq, 1);
            }
            return Ok(vec![self.bool_f(eq)]);
        }
        if !matches!(op, BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div) {
            return Err(Refused("a wide operator other than + - * /"));
        }
        let a = self.expr(lhs)?;
        let b = self.expr(rhs)?;
        let f = |l: &mut Self, x: Value, y: Value| match op {
            BinOp::Add => l.b.ins().fadd(x, y),
            BinOp::Sub => l.b.ins().fsub(x, y),
            BinOp::Mul => l.b.ins().fmul(x, y),
            _ => l.b.ins().fdiv(x, y),
        };
        let out: Vec<Value> = if a.len() == b.len() {
            a.iter().zip(&b).map(|(&x, &y)| f(self, x, y)).collect()
        } else if a.len() == 1 {
            b.iter().map(|&y| f(self, a[0], y)).collect()
        } else if b.len() == 1 {
            a.iter().map(|&x| f(self, x, b[0])).collect()
        } else {
            return Err(Refused("element-wise operands of different widths"));
        };
        Ok(out)
    }

    /// A one-number operator on two numbers (not `&&` and `||`).
    fn op(&mut self, op: BinOp, a: Value, b: Value, span: Span) -> Value {
        let cmp = |l: &mut Self, cc: FloatCC| {
            let c = l.b.ins().fcmp(cc, a, b);
            l.bool_f(c)
        };
        match op {
            BinOp::Add => self.b.ins().fadd(a, b),
            BinOp::Sub => self.b.ins().fsub(a, b),
            BinOp::Mul => self.b.ins().fmul(a, b),
            BinOp::Div => self.b.ins().fdiv(a, b),
            BinOp::Lt => cmp(self, FloatCC::LessThan),
            BinOp::Le => cmp(self, FloatCC::LessThanOrEqual),
            BinOp::Gt => cmp(self, FloatCC::GreaterThan),
            BinOp::Ge => cmp(self, FloatCC::GreaterThanOrEqual),
            BinOp::Eq => cmp(self, FloatCC::Equal),
            BinOp::Ne => cmp(self, FloatCC::NotEqual),
            BinOp::IntDiv | BinOp::Rem => {
                let zero = self.f64(0.0);
                let by_zero = self.b.ins().fcmp(FloatCC::Equal, b, zero);
                let (bad, go) = (self.b.create_block(), self.b.create_block());
                self.b.ins().brif(by_zero, bad, &[], go, &[]);
                self.b.switch_to_block(bad);
                let site = self.site(span);
                let (r, s) = (self.i32(u32::from(op == BinOp::Rem)), self.i32(site));
                self.call(Shim::DivFault, &[r, s]);
                let stop = self.stop_block();
                self.b.ins().jump(stop, &[]);
                self.b.switch_to_block(go);
                let s = if op == BinOp::Rem {
                    Shim::Rem
                } else {
                    Shim::IntDiv
                };
                self.call_v(s, &[a, b])
            }
            // Evaluated operands (the short-circuit forms are `binary`'s).
            BinOp::And | BinOp::Or => {
                let zero = self.f64(0.0);
                let x = self.b.ins().fcmp(FloatCC::NotEqual, a, zero);
                let y = self.b.ins().fcmp(FloatCC::NotEqual, b, zero);
                let c = if op == BinOp::And {
                    self.b.ins().band(x, y)
                } else {
                    self.b.ins().bor(x, y)
                };
                self.bool_f(c)
            }
        }
    }

    fn builtin(&mut self, func: Builtin, args: &[Expr], e: &Expr) -> L<Vec<Value>> {
        if func == Builtin::RandomUnit {
            return Ok((0..e.width)
                .map(|_| self.call_v(Shim::Random, &[]))
                .collect());
        }
        if func.over_arrays() {
            return self.reduce(func, args).map(|v| vec![v]);
        }
        if func.arity() != Some(args.len()) {
            return Err(Refused("a builtin with the wrong number of arguments"));
        }
        let mut a = Vec::with_capacity(3);
        for x in args {
            a.push(self.scalar(x)?);
        }
        let v = match func {
            Builtin::Sqrt => self.b.ins().sqrt(a[0]),
            Builtin::Abs => self.b.ins().fabs(a[0]),
            _ if shims::DRAWS.contains(&func) => {
                let f = shims::DRAWS.iter().position(|&d| d == func).unwrap_or(0);
                let mut spans = [e.span; 3];
                for (s, x) in spans.iter_mut().zip(args) {
                    *s = x.span;
                }
                let site = self.site(spans[0]);
                self.site(spans[1]);
                self.site(spans[2]);
                self.site(e.span);
                let zero = self.f64(0.0);
                let (f, s) = (self.i32(f as u32), self.i32(site));
                let y = a.get(1).copied().unwrap_or(zero);
                self.fallible(Shim::Draw, &[f, a[0], y, s])
            }
            _ => {
                let f = shims::MATH
                    .iter()
                    .position(|&d| d == func)
                    .ok_or(Refused("a builtin the compiled code does not call"))?;
                let zero = self.f64(0.0);
                let f = self.i32(f as u32);
                let y = a.get(1).copied().unwrap_or(zero);
                let z = a.get(2).copied().unwrap_or(zero);
                self.call_v(Shim::Math, &[f, a[0], y, z])
            }
        };
        Ok(vec![v])
    }

    /// A builtin over whole arrays, left to right as `ops::reduce`.
    fn reduce(&mut self, func: Builtin, args: &[Expr]) -> L<Value> {
        let want = if func == Builtin::Dot { 2 } else { 1 };
        if args.len() != want {
            return Err(Refused(
                "an array builtin with the wrong number of arguments",
            ));
        }
        let a = self.expr(&args[0])?;
        let b = match args.get(1) {
            Some(x) => self.expr(x)?,
            None => Vec::new(),
        };
        let Some((&first, rest)) = a.split_first() else {
            return Err(Refused("an array builtin on an empty array"));
        };
        let zero = self.f64(0.0);
        let is_true = |l: &mut Self, x: Value| l.b.ins().fcmp(FloatCC::NotEqual, x, zero);
        let dot = |l: &mut Self, a: &[Value], b: &[Value]| -> L<Value> {
            if a.len() != b.len() {
                return Err(Refused("`dot` of arrays of different lengths"));
            }
            let mut s = l.b.ins().fmul(a[0], b[0]);
            for (&x, &y) in a.iter().zip(b).skip(1) {
                let p = l.b.ins().fmul(x, y);
                s = l.b.ins().fadd(s, p);
            }
            Ok(s)
        };
        Ok(match func {
            Builtin::Sum => rest.iter().fold(first, |s, &x| self.b.ins().fadd(s, x)),
            Builtin::MinOf | Builtin::MaxOf => {
                let two = if func == Builtin::MinOf {
                    Builtin::Min
                } else {
                    Builtin::Max
                };
                let f = shims::MATH.iter().position(|&d| d == two).unwrap_or(0);
                let mut s = first;
                for &x in rest {
                    let f = self.i32(f as u32);
                    s = self.call_v(Shim::Math, &[f, s, x, zero]);
                }
                s
            }
            Builtin::ArgMin | Builtin::ArgMax => {
                let cc = if func == Builtin::ArgMin {
                    FloatCC::LessThan
                } else {
                    FloatCC::GreaterThan
                };
                let (mut best, mut at) = (first, self.f64(0.0));
                for (i, &x) in a.iter().enumerate().skip(1) {
                    let c = self.b.ins().fcmp(cc, x, best);
                    best = self.b.ins().select(c, x, best);
                    let k = self.f64(i as f64);
                    at = self.b.ins().select(c, k, at);
                }
                at
            }
            Builtin::Any | Builtin::All => {
                let mut c = is_true(self, first);
                for &x in rest {
                    let t = is_true(self, x);
                    c = if func == Builtin::Any {
                        self.b.ins().bor(c, t)
                    } else {
                        self.b.ins().band(c, t)
                    };
                }
                self.bool_f(c)
            }
            Builtin::Count => {
                let mut n = self.i64(0);
                for &x in &a {
                    let t = is_true(self, x);
                    let t = self.b.ins().uextend(types::I64, t);
                    n = self.b.ins().iadd(n, t);
                }
                self.b.ins().fcvt_from_sint(types::F64, n)
            }
            Builtin::Dot => dot(self, &a, &b)?,
            Builtin::Norm => {
                let d = dot(self, &a, &a)?;
                self.b.ins().sqrt(d)
            }
            _ => return Err(Refused("an array builtin the compiled code does not know")),
        })
    }

    fn settle(&mut self, param: u32, input: &Expr, steps: &Expr, e: &Expr) -> L<Vec<Value>> {
        // As the closures: the parameter is looked up before the arguments run.
        let site = self.site(input.span);
        self.site(steps.span);
        self.site(e.span);
        let (p, s) = (self.i32(param), self.i32(site + 2));
        let st = self.call_v(Shim::NetCheck, &[p, s]);
        self.check(st);
        let x = self.expr(input)?;
        let n = self.scalar(steps)?;
        let start = self.call_v(Shim::StackLen, &[]);
        for v in x {
            self.call(Shim::Push, &[v]);
        }
        let (p, w, s) = (self.i32(param), self.i64(e.width as usize), self.i32(site));
        let st = self.call_v(Shim::Settle, &[p, start, n, w, s]);
        self.check(st);
        let mut out = Vec::with_capacity(e.width as usize);
        for k in 0..e.width as i64 {
            let at = self.b.ins().iadd_imm_s(start, k);
            out.push(self.call_v(Shim::StackGet, &[at]));
        }
        self.call(Shim::Truncate, &[start]);
        Ok(out)
    }

    fn coalesce(&mut self, slot: u32, default: &Expr, w: usize) -> L<Vec<Value>> {
        let sw = self
            .p
            .slots
            .get(slot as usize)
            .map(|s| s.width as usize)
            .ok_or(Refused("an unknown slot"))?;
        if sw != w || default.width as usize != w {
            return Err(Refused("a `??` of values of different widths"));
        }
        let s = self.i32(slot);
        let set = self.call_v(Shim::SlotSet, &[s]);
        let (from_slot, other, done) = (
            self.b.create_block(),
            self.b.create_block(),
            self.b.create_block(),
        );
        for _ in 0..w {
            self.b.append_block_param(done, types::F64);
        }
        self.b.ins().brif(set, from_slot, &[], other, &[]);
        self.b.switch_to_block(from_slot);
        let mut v = Vec::with_capacity(w);
        for k in 0..w {
            let (s, k) = (self.i32(slot), self.i64(k));
            v.push(self.call_v(Shim::SlotGet, &[s, k]));
        }
        self.b.ins().jump(done, &args(&v));
        self.b.switch_to_block(other);
        let d = self.expr(default)?;
        self.b.ins().jump(done, &args(&d));
        self.b.switch_to_block(done);
        Ok(self.b.block_params(done).to_vec())
    }

    fn if_expr(
        &mut self,
        cond: &Expr,
        then_block: &Block,
        else_block: Option<&Block>,
        w: usize,
    ) -> L<Vec<Value>> {
        let c = self.scalar(cond)?;
        let (t, f, done) = (
            self.b.create_block(),
            self.b.create_block(),
            self.b.create_block(),
        );
        for _ in 0..w {
            self.b.append_block_param(done, types::F64);
        }
        let zero = self.f64(0.0);
        let c = self.b.ins().fcmp(FloatCC::NotEqual, c, zero);
        self.b.ins().brif(c, t, &[], f, &[]);
        self.b.switch_to_block(t);
        let v = self.block(then_block)?;
        self.branch_end(done, v, w)?;
        self.b.switch_to_block(f);
        match else_block {
            Some(b) => {
                let v = self.block(b)?;
                self.branch_end(done, v, w)?;
            }
            None if w == 0 => {
                self.b.ins().jump(done, &[]);
            }
            None => return Err(Refused("an `if` without `else` used as a value")),
        }
        self.b.switch_to_block(done);
        Ok(self.b.block_params(done).to_vec())
    }

    /// The end of a branch of an `if` of width `w` (a statement's values are dropped).
    fn branch_end(&mut self, done: cranelift_codegen::ir::Block, v: Vec<Value>, w: usize) -> L<()> {
        if w == 0 {
            self.b.ins().jump(done, &[]);
        } else if v.len() == w {
            self.b.ins().jump(done, &args(&v));
        } else {
            return Err(Refused("an `if` branch of another width"));
        }
        Ok(())
    }

    // ---- blocks and statements ----

    fn block(&mut self, b: &Block) -> L<Vec<Value>> {
        for s in &b.stmts {
            self.stmt(s)?;
        }
        match &b.tail {
            Some(t) => self.expr(t),
            None => Ok(Vec::new()),
        }
    }

    fn store_at(&mut self, p: Value, offset: usize, v: &[Value]) -> L<()> {
        for (k, &x) in v.iter().enumerate() {
            let o = Self::byte_offset(offset + k)?;
            self.b.ins().store(flags(), x, p, o);
        }
        Ok(())
    }

    fn stmt(&mut self, s: &Stmt) -> L<()> {
        self.count()?;
        match s {
            Stmt::Let { offset, value } => {
                let v = self.expr(value)?;
                let p = self.base_ptr(Base::Local, *offset as usize, v.len())?;
                self.store_at(p, *offset as usize, &v)?;
            }
            Stmt::LetElse { .. } if self.depth > 0 => {
                // The runtime binds into its own frame, which a called function's is not.
                return Err(Refused("a let-else inside a called function"));
            }
            Stmt::LetElse {
                offset,
                slot,
                else_block,
            } => {
                let sw = self
                    .p
                    .slots
                    .get(slot.0 as usize)
                    .map(|s| s.width as usize)
                    .ok_or(Refused("an unknown slot"))?;
                self.base_ptr(Base::Local, *offset as usize, sw)?;
                let site = self.site(else_block.span);
                let (sl, o, si) = (self.i32(slot.0), self.i64(*offset as usize), self.i32(site));
                let st = self.call_v(Shim::BindSlot, &[sl, o, si]);
                let (bound, other, stop) = (
                    self.b.create_block(),
                    self.b.create_block(),
                    self.stop_block(),
                );
                let is_stop = self.b.ins().icmp_imm_s(IntCC::Equal, st, i64::from(STOP));
                let next = self.b.create_block();
                self.b.ins().brif(is_stop, stop, &[], next, &[]);
                self.b.switch_to_block(next);
                let is_bound = self.b.ins().icmp_imm_s(IntCC::Equal, st, i64::from(YES));
                self.b.ins().brif(is_bound, bound, &[], other, &[]);
                self.b.switch_to_block(other);
                self.block(else_block)?;
                let (si, what) = (self.i32(site), self.i32(0));
                self.call(Shim::Malformed, &[si, what]);
                self.b.ins().jump(stop, &[]);
                self.b.switch_to_block(bound);
            }
            Stmt::Store {
                base,
                offset,
                index,
                value,
                span,
            } => self.store(*base, *offset as usize, index, value, *span)?,
            Stmt::WriteSlot { slot, value } => {
                let v = self.expr(value)?;
                let start = self.call_v(Shim::StackLen, &[]);
                for x in v {
                    self.call(Shim::Push, &[x]);
                }
                let site = self.site(value.span);
                let (sl, si) = (self.i32(slot.0), self.i32(site));
                let st = self.call_v(Shim::WriteSlot, &[sl, start, si]);
                self.check(st);
            }
            Stmt::Return(e) if self.ret_to.is_some() => {
                let Some((to, w)) = self.ret_to else {
                    return Err(Refused("a return outside a body"));
                };
                let v = self.expr(e)?;
                if v.len() != w {
                    return Err(Refused("a return of another width than its function's"));
                }
                self.b.ins().jump(to, &args(&v));
                self.dead();
            }
            Stmt::Return(e) => {
                let v = self.scalar(e)?;
                self.b.ins().store(flags(), v, self.cx, 0);
                let s = self.i32(RETURN);
                self.b.ins().return_(&[s]);
                self.dead();
            }
            Stmt::Expr(e) => {
                self.expr(e)?;
            }
            Stmt::For {
                var,
                lo,
                hi,
                body,
                span,
            } => self.for_loop(*var as usize, lo, hi, body, *span)?,
            Stmt::Break | Stmt::Continue => {
                let Some(l) = self.loops.last() else {
                    return Err(Refused("a `break` or `continue` outside a loop"));
                };
                let to = if matches!(s, Stmt::Break) {
                    l.exit
                } else {
                    l.next
                };
                self.b.ins().jump(to, &[]);
                self.dead();
            }
        }
        Ok(())
    }

    fn store(
        &mut self,
        base: Base,
        offset: usize,
        index: &[crate::check::ir::IndexStep],
        value: &Expr,
        span: Span,
    ) -> L<()> {
        if base == Base::Param {
            return Err(Refused("a store into a parameter"));
        }
        // The farthest the steps can move the destination, checked against the buffer.
        let mut reach = offset;
        for s in index {
            let step = (s.len.max(1) as usize - 1)
                .checked_mul(s.stride as usize)
                .ok_or(Refused("an offset out of range"))?;
            reach = reach
                .checked_add(step)
                .ok_or(Refused("an offset out of range"))?;
        }
        let p = self.base_ptr(base, reach, value.width as usize)?;
        self.base_ptr(base, offset, value.width as usize)?;
        let mut moved = self.i64(0);
        for s in index {
            let i = self.scalar(&s.index)?;
            let k = self.index(i, s.len as usize, s.index.span);
            let d = self.b.ins().imul_imm_s(k, i64::from(s.stride));
            moved = self.b.ins().iadd(moved, d);
        }
        let v = self.expr(value)?;
        let bytes = self.b.ins().imul_imm_s(moved, 8);
        let at = self.b.ins().iadd(p, bytes);
        if base == Base::Local {
            return self.store_at(at, offset, &v);
        }
        // World values must be finite; the general path reports the first that is not.
        let inf = self.f64(f64::INFINITY);
        let mut finite = self.b.ins().iconst(types::I8, 1);
        for &x in &v {
            let a = self.b.ins().fabs(x);
            let c = self.b.ins().fcmp(FloatCC::LessThan, a, inf);
            finite = self.b.ins().band(finite, c);
        }
        let (go, slow) = (self.b.create_block(), self.b.create_block());
        self.b.ins().brif(finite, go, &[], slow, &[]);
        self.b.switch_to_block(slow);
        let start = self.call_v(Shim::StackLen, &[]);
        for &x in &v {
            self.call(Shim::Push, &[x]);
        }
        let site = self.site(span);
        let (b0, si) = (self.i32(0), self.i32(site));
        let dst = self.b.ins().iadd_imm_s(moved, offset as i64);
        let st = self.call_v(Shim::Store, &[b0, dst, start, si]);
        // The general path stored when it did not fault (it never does not).
        let stop = self.stop_block();
        let after = self.b.create_block();
        self.b.ins().brif(st, stop, &[], after, &[]);
        self.b.switch_to_block(go);
        self.store_at(at, offset, &v)?;
        self.b.ins().jump(after, &[]);
        self.b.switch_to_block(after);
        Ok(())
    }

    fn for_loop(&mut self, var: usize, lo: &Expr, hi: &Expr, body: &Block, span: Span) -> L<()> {
        let vp = self.base_ptr(Base::Local, var, 1)?;
        let a = self.scalar(lo)?;
        let h = self.scalar(hi)?;
        let site = self.site(span);
        let si = self.i32(site);
        let n = self.fallible(Shim::LoopCount, &[a, h, si]);
        let n = self.b.ins().fcvt_to_sint_sat(types::I64, n);
        let (head, run, next, exit) = (
            self.b.create_block(),
            self.b.create_block(),
            self.b.create_block(),
            self.b.create_block(),
        );
        self.b.append_block_param(head, types::I64);
        self.b.append_block_param(next, types::I64);
        let zero = self.i64(0);
        self.b.ins().jump(head, &args(&[zero]));
        self.b.switch_to_block(head);
        let k = self.b.block_params(head)[0];
        let more = self.b.ins().icmp(IntCC::SignedLessThan, k, n);
        self.b.ins().brif(more, run, &[], exit, &[]);
        self.b.switch_to_block(run);
        self.step(span, 1);
        let kf = self.b.ins().fcvt_from_sint(types::F64, k);
        let x = self.b.ins().fadd(a, kf);
        self.store_at(vp, var, &[x])?;
        // `continue` jumps to `next` with the counter of this iteration.
        let cont = self.b.create_block();
        self.loops.push(Loop { next: cont, exit });
        let r = self.block(body);
        self.loops.pop();
        r?;
        self.b.ins().jump(cont, &[]);
        self.b.switch_to_block(cont);
        self.b.ins().jump(next, &args(&[k]));
        self.b.switch_to_block(next);
        let k = self.b.block_params(next)[0];
        let k1 = self.b.ins().iadd_imm_s(k, 1);
        self.b.ins().jump(head, &args(&[k1]));
        self.b.switch_to_block(exit);
        Ok(())
    }
}
