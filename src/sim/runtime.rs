//! The runtime both executors share: a trial's buffers (`Scratch`, `Slots`),
//! faults, and `Interp`, the evaluation context, with every helper whose
//! meaning must not differ between the executors (stores, slot writes,
//! loads, random draws, network settles, classification).
//!
//! This is the bottom of `sim`'s stack: it names neither executor. The
//! closures (`compile`) and the tree walk (`walk`) build on it, and
//! `engine` chooses between them and holds the entry points (draw a world,
//! run a skill body, score a reward).
//!
//! `return` unwinds through `Err(Unwind::Return)` (its value in
//! `Scratch::ret`) to the enclosing function or skill; a run-time fault
//! unwinds through `Err(Unwind::Fault)` and ends the trial. Nothing here
//! panics on any IR: malformed IR is a fault too (E0607).
//!
//! Evaluation order (it fixes the order of random draws): arguments, pack
//! items and operands left to right; `a[i] = v` evaluates `i` then `v`;
//! `reject if` clauses in order, stopping at the first true one.

use super::ctrnn::{Ctrnn, SettleError, SettleScratch};
use crate::check::ir::ops::{self, bool_f};
use crate::check::ir::{Base, BinOp, Builtin, Expr, ExprKind, Model, ModelId, Program, SlotId};
use crate::diag::{Code as ErrCode, Diagnostic};
use crate::rng::{self, Rng};
use crate::source::Span;
use rand::Rng as _;
use serde::Serialize;
use std::any::Any;

/// Draws of a world before `reject if` is declared unsatisfiable (E0601).
pub const MAX_WORLD_ATTEMPTS: u32 = 10_000;

/// Upper bound on `settle(steps: n)`, so a wild value cannot hang a trial.
pub const MAX_SETTLE_STEPS: f64 = 1_000_000.0;

/// A run-time fault: it ends the trial (outcome `fault`) and is reported with its span.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fault {
    /// Always one of the E06xx codes.
    #[serde(serialize_with = "ser_code")]
    pub code: ErrCode,
    pub span: Span,
    pub message: String,
}

fn ser_code<S: serde::Serializer>(code: &ErrCode, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(code.as_str())
}

impl Fault {
    pub fn new(code: ErrCode, span: Span, message: impl Into<String>) -> Fault {
        Fault {
            code,
            span,
            message: message.into(),
        }
    }

    /// The fault as a diagnostic pointing at its span.
    pub fn to_diagnostic(&self) -> Diagnostic {
        let d = Diagnostic::new(self.code, self.message.clone());
        if self.span.is_detached() {
            d
        } else {
            d.at(self.span, self.code.title())
        }
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.code.as_str(), self.message)
    }
}

/// How evaluation leaves an expression early.
#[derive(Debug)]
pub(crate) enum Unwind {
    /// A `return` (the value is in `Scratch::ret`), or, when
    /// `Interp::loop_exit` is set, a `break` or `continue` to the innermost
    /// `for`: one unit variant keeps `Unwind` one pointer wide.
    Return,
    Fault(Box<Fault>),
}

pub(super) type R<T> = Result<T, Unwind>;

#[cold]
pub(super) fn division_by_zero<T>(op: BinOp, span: Span) -> R<T> {
    let what = if op == BinOp::Rem {
        "remainder by zero"
    } else {
        "integer division by zero"
    };
    fault(ErrCode::DivisionByZero, span, what)
}

#[cold]
pub(super) fn fault<T>(code: ErrCode, span: Span, message: impl Into<String>) -> R<T> {
    Err(Unwind::Fault(Box::new(Fault::new(code, span, message))))
}

#[cold]
pub(super) fn malformed<T>(span: Span, what: &str) -> R<T> {
    fault(
        ErrCode::MalformedIr,
        span,
        format!("internal error: malformed IR: {what}"),
    )
}

/// The slots of one trial: flat values plus a set/empty flag per slot.
#[derive(Clone, Debug, Default)]
pub struct Slots {
    values: Vec<f64>,
    offsets: Vec<u32>,
    widths: Vec<u32>,
    set: Vec<bool>,
}

impl Slots {
    /// Slots laid out for `program`, all empty.
    pub fn new(program: &Program) -> Slots {
        let mut s = Slots::default();
        s.reset(program);
        s
    }

    /// Lays out for `program` (reusing storage) and empties every slot.
    pub fn reset(&mut self, program: &Program) {
        self.offsets.clear();
        self.widths.clear();
        let mut total = 0u32;
        for slot in &program.slots {
            self.offsets.push(total);
            self.widths.push(slot.width);
            total = total.saturating_add(slot.width);
        }
        self.values.clear();
        self.values.resize(total as usize, 0.0);
        self.set.clear();
        self.set.resize(program.slots.len(), false);
    }

    /// The slot's values, or `None` while it is empty (or does not exist).
    pub fn get(&self, slot: SlotId) -> Option<&[f64]> {
        let i = slot.0 as usize;
        if !*self.set.get(i)? {
            return None;
        }
        let o = *self.offsets.get(i)? as usize;
        self.values.get(o..o + *self.widths.get(i)? as usize)
    }

    /// Fills a slot with `values` (a robot's slot write, `src/bridge`);
    /// false, changing nothing, when the slot does not exist or the width differs.
    pub fn put(&mut self, slot: SlotId, values: &[f64]) -> bool {
        match self.range(slot) {
            Some(r) if r.len() == values.len() => {
                self.values[r].copy_from_slice(values);
                self.set[slot.0 as usize] = true;
                true
            }
            _ => false,
        }
    }

    /// Empties a slot (a robot's `null` slot write).
    pub fn clear(&mut self, slot: SlotId) {
        if let Some(s) = self.set.get_mut(slot.0 as usize) {
            *s = false;
        }
    }

    fn range(&self, slot: SlotId) -> Option<std::ops::Range<usize>> {
        let i = slot.0 as usize;
        let o = *self.offsets.get(i)? as usize;
        Some(o..o + *self.widths.get(i)? as usize)
    }

    pub fn len(&self) -> usize {
        self.set.len()
    }

    pub fn is_empty(&self) -> bool {
        self.set.is_empty()
    }
}

/// Reusable buffers for running trials; one per thread. Holds the world
/// and slots of the trial being run.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    pub world: Vec<f64>,
    pub slots: Slots,
    pub(super) stack: Vec<f64>,
    pub(super) locals: Vec<f64>,
    pub(super) ret: Vec<f64>,
    /// Steps the trial has taken (`limits::MAX_TRIAL_STEPS`).
    pub(super) steps: u64,
    net: SettleScratch,
}

impl Scratch {
    pub fn new() -> Scratch {
        Scratch::default()
    }

    /// Sizes the world and slots for `program`: world zeroed, slots empty.
    pub fn reset(&mut self, program: &Program) {
        self.world.clear();
        self.world.resize(program.world.width as usize, 0.0);
        self.slots.reset(program);
        self.steps = 0;
    }

    /// The steps (loop iterations and calls) the trial on this scratch has
    /// taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

/// What a running state can see besides the world and slots.
#[derive(Clone, Copy, Debug)]
pub struct StateParams<'a> {
    /// The state's mapped `Real` parameter values (`Base::Param`).
    pub values: &'a [f64],
    /// One entry per skill parameter: its network when the parameter is a ctrnn.
    pub nets: &'a [Option<Ctrnn>],
}

impl StateParams<'_> {
    pub const NONE: StateParams<'static> = StateParams {
        values: &[],
        nets: &[],
    };
}

/// One evaluation context: the program, its executor, the trial's buffers and stream.
pub struct Interp<'a> {
    pub(super) program: &'a Program,
    /// The closures `compile` built for the program, opaque here (the
    /// runtime sits below the closure compiler and never names its types);
    /// `None` when the tree walk runs the program.
    pub(super) code: Option<&'a (dyn Any + Send + Sync)>,
    /// The machine code `jit` built for the program, opaque here too.
    #[cfg(feature = "jit")]
    pub(super) jit: Option<&'a (dyn Any + Send + Sync)>,
    pub(super) params: StateParams<'a>,
    pub(super) rng: &'a mut Rng,
    pub(super) s: &'a mut Scratch,
    /// Base of the current locals frame in `s.locals`.
    pub(super) fp: usize,
    /// For rewards: the ending outcome id and the number of transitions.
    pub(super) ending: f64,
    pub(super) transitions: f64,
    /// Why compiled code stopped early (see `compile::Stop`).
    pub(super) unwound: Option<Unwind>,
    /// Set with `Unwind::Return` by `break` and `continue`.
    pub(super) loop_exit: Option<LoopExit>,
}

/// How a loop body was left early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum LoopExit {
    Break,
    Continue,
}

impl<'a> Interp<'a> {
    #[inline]
    pub(crate) fn new(
        program: &'a Program,
        code: Option<&'a (dyn Any + Send + Sync)>,
        scratch: &'a mut Scratch,
        rng: &'a mut Rng,
    ) -> Interp<'a> {
        Interp {
            program,
            code,
            #[cfg(feature = "jit")]
            jit: None,
            params: StateParams::NONE,
            rng,
            s: scratch,
            fp: 0,
            ending: -1.0,
            transitions: 0.0,
            unwound: None,
            loop_exit: None,
        }
    }

    /// Runs the bodies `jit` compiled as machine code.
    #[cfg(feature = "jit")]
    #[inline]
    pub(super) fn with_jit(mut self, jit: &'a (dyn Any + Send + Sync)) -> Interp<'a> {
        self.jit = Some(jit);
        self
    }

    /// The parameters of the state whose skill runs next.
    #[inline]
    pub fn with_params(mut self, params: StateParams<'a>) -> Interp<'a> {
        self.params = params;
        self
    }

    pub(super) fn enter_top_frame(&mut self, n_locals: u32) {
        self.s.stack.clear();
        self.s.locals.clear();
        self.s.locals.resize(n_locals as usize, 0.0);
        self.fp = 0;
    }

    /// Moves the values pushed since `start` into `base` at flat offset
    /// `dst` (world values must be finite).
    pub(super) fn store_pushed(
        &mut self,
        base: Base,
        dst: usize,
        start: usize,
        span: Span,
    ) -> R<()> {
        match base {
            Base::Local => self.store_local(dst, start, span),
            Base::World => {
                let Scratch { stack, world, .. } = &mut *self.s;
                let src = stack.get(start..).unwrap_or(&[]);
                if let Some(bad) = src.iter().find(|v| !v.is_finite()) {
                    let field = field_name(self.program, dst);
                    return fault(
                        ErrCode::NonFiniteValue,
                        span,
                        format!(
                            "stored {bad} into world field `{field}`; world fields must be finite"
                        ),
                    );
                }
                match world.get_mut(dst..dst + src.len()) {
                    Some(d) => d.copy_from_slice(src),
                    None => return malformed(span, "world store out of bounds"),
                }
                stack.truncate(start);
                Ok(())
            }
            Base::Param => malformed(span, "store into a parameter"),
        }
    }

    /// `let x = slot else ...`: copies the slot into the frame at `offset`;
    /// `false` when the slot is empty (the `else` runs).
    pub(super) fn bind_slot(&mut self, slot: SlotId, offset: usize, span: Span) -> R<bool> {
        let Some(r) = self.s.slots.range(slot) else {
            return malformed(span, "unknown slot");
        };
        if self.s.slots.set.get(slot.0 as usize) != Some(&true) {
            return Ok(false);
        }
        let base = self.fp + offset;
        let Scratch { slots, locals, .. } = &mut *self.s;
        match (locals.get_mut(base..base + r.len()), slots.values.get(r)) {
            (Some(dst), Some(src)) => {
                dst.copy_from_slice(src);
                Ok(true)
            }
            _ => malformed(span, "let-else target out of the frame"),
        }
    }

    /// Writes the values pushed since `start` into `slot` (they must be finite).
    pub(super) fn write_slot_pushed(&mut self, slot: SlotId, start: usize, span: Span) -> R<()> {
        let Some(r) = self.s.slots.range(slot) else {
            return malformed(span, "unknown slot");
        };
        let Scratch { stack, slots, .. } = &mut *self.s;
        let src = stack.get(start..).unwrap_or(&[]);
        if let Some(bad) = src.iter().find(|v| !v.is_finite()) {
            let name = self
                .program
                .slots
                .get(slot.0 as usize)
                .map_or("?", |s| s.name.as_str());
            return fault(
                ErrCode::NonFiniteValue,
                span,
                format!("wrote {bad} into slot `{name}`; slot values must be finite"),
            );
        }
        if src.len() != r.len() {
            return malformed(span, "slot write of the wrong width");
        }
        slots.values[r].copy_from_slice(src);
        slots.set[slot.0 as usize] = true;
        stack.truncate(start);
        Ok(())
    }

    /// Moves the values pushed since `start` into the current frame at `offset`.
    pub(super) fn store_local(&mut self, offset: usize, start: usize, span: Span) -> R<()> {
        let base = self.fp + offset;
        let Scratch { stack, locals, .. } = &mut *self.s;
        let src = stack.get(start..).unwrap_or(&[]);
        match locals.get_mut(base..base + src.len()) {
            Some(d) => d.copy_from_slice(src),
            None => return malformed(span, "local store out of the frame"),
        }
        stack.truncate(start);
        Ok(())
    }

    /// A builtin over whole arrays on the operands pushed since `start` (the
    /// second, for `dot`, from `mid`), which it pops.
    pub(super) fn reduce_pushed(
        &mut self,
        func: Builtin,
        start: usize,
        mid: usize,
        span: Span,
    ) -> R<f64> {
        let stack = &mut self.s.stack;
        let v = match (stack.get(start..mid), stack.get(mid..)) {
            (Some(a), Some(b)) => ops::reduce(func, a, b),
            _ => None,
        };
        stack.truncate(start);
        match v {
            Some(v) => Ok(v),
            None => malformed(span, "an array builtin on operands it does not take"),
        }
    }

    /// Element-wise arithmetic on the operands pushed since `start` and `mid`,
    /// replaced by the result.
    pub(super) fn elementwise_pushed(
        &mut self,
        op: BinOp,
        start: usize,
        mid: usize,
        span: Span,
    ) -> R<()> {
        match ops::elementwise(op, &mut self.s.stack, start, mid) {
            Some(()) => Ok(()),
            None => malformed(span, "element-wise operands of different widths"),
        }
    }

    pub(super) fn load(&mut self, base: Base, offset: usize, width: usize, span: Span) -> R<()> {
        let Scratch {
            stack,
            locals,
            world,
            ..
        } = &mut *self.s;
        let src: &[f64] = match base {
            Base::World => world,
            Base::Local => locals.get(self.fp..).unwrap_or(&[]),
            Base::Param => self.params.values,
        };
        match src.get(offset..offset + width) {
            Some(v) => {
                stack.extend_from_slice(v);
                Ok(())
            }
            None => malformed(span, "load out of bounds"),
        }
    }

    /// A builtin on its evaluated arguments (`spans`: where each argument is written).
    pub(super) fn builtin_values(
        &mut self,
        func: Builtin,
        a: [f64; 3],
        spans: &[Span; 3],
        span: Span,
    ) -> R<f64> {
        if let Some(v) = ops::math(func, a) {
            return Ok(v);
        }
        let [x, y, _] = a;
        Ok(match func {
            Builtin::Uniform => {
                finite_args(&a[..2], spans, "uniform")?;
                rng::uniform(self.rng, x, y)
            }
            Builtin::Normal => {
                finite_args(&a[..2], spans, "normal")?;
                if y < 0.0 {
                    return fault(
                        ErrCode::InvalidArgument,
                        spans[1],
                        format!("`normal` needs a standard deviation >= 0, got {y}"),
                    );
                }
                let n: f64 = self.rng.sample(rand_distr::StandardNormal);
                x + y * n
            }
            Builtin::Chance => {
                finite_args(&a[..1], spans, "chance")?;
                bool_f(self.rng.random::<f64>() < x)
            }
            Builtin::UniformInt => {
                finite_args(&a[..2], spans, "uniform_int")?;
                const EXACT: f64 = 9_007_199_254_740_992.0;
                for (v, &sp) in [x, y].iter().zip(spans) {
                    if v.fract() != 0.0 || v.abs() > EXACT {
                        return fault(
                            ErrCode::InvalidArgument,
                            sp,
                            format!("`uniform_int` needs whole numbers within ±2^53, got {v}"),
                        );
                    }
                }
                if x > y {
                    return fault(
                        ErrCode::InvalidArgument,
                        span,
                        format!("`uniform_int` needs lo <= hi, got {x} and {y}"),
                    );
                }
                rng::uniform_int(self.rng, x as i64, y as i64) as f64
            }
            _ => return malformed(span, "random_unit as a number"),
        })
    }

    /// `classify` on the input values pushed since `start`.
    pub(super) fn classify_pushed(&mut self, model: ModelId, start: usize, span: Span) -> R<f64> {
        let Some(Model::Rbf(m)) = self.program.models.get(model.0 as usize) else {
            return malformed(span, "unknown model");
        };
        let x = self.s.stack.get(start..).unwrap_or(&[]);
        if x.len() != m.n_inputs {
            return malformed(span, "classify input of the wrong width");
        }
        if let Some(v) = x.iter().find(|v| !v.is_finite()) {
            return fault(
                ErrCode::NonFiniteValue,
                span,
                format!("a `classify` input is {v}, not a finite number"),
            );
        }
        let class = m.classify(x);
        self.s.stack.truncate(start);
        Ok(class as f64)
    }

    /// Settles `net` on the input pushed since `start` for `n` steps and
    /// leaves its outputs there instead.
    pub(super) fn settle_pushed(
        &mut self,
        net: &Ctrnn,
        start: usize,
        n: f64,
        input_span: Span,
        steps_span: Span,
    ) -> R<()> {
        let steps = self.settle_args(net, start, n, input_span, steps_span)?;
        let Scratch {
            stack, net: buf, ..
        } = &mut *self.s;
        if net
            .settle(stack.get(start..).unwrap_or(&[]), steps, self.rng, buf)
            .is_err()
        {
            return malformed(input_span, "network input rejected after its check");
        }
        stack.truncate(start);
        for &v in net.output(buf) {
            stack.push(v);
        }
        Ok(())
    }

    /// The checks of a settle whose input is on the stack from `start` and
    /// whose step count is `n`, in the order every executor makes them: the
    /// steps, then the input. The steps as a count when both pass.
    pub(super) fn settle_args(
        &self,
        net: &Ctrnn,
        start: usize,
        n: f64,
        input_span: Span,
        steps_span: Span,
    ) -> R<u32> {
        if !(n <= MAX_SETTLE_STEPS && is_whole_below(n, MAX_SETTLE_STEPS + 1.0)) {
            return fault(
                ErrCode::InvalidArgument,
                steps_span,
                format!(
                    "`settle` needs a whole number of steps in 0..={MAX_SETTLE_STEPS}, got {n}"
                ),
            );
        }
        match net.check_input(self.s.stack.get(start..).unwrap_or(&[])) {
            Ok(()) => Ok(n as u32),
            Err(SettleError::InputOutOfRange { index, value }) => fault(
                ErrCode::NetworkInputOutOfRange,
                input_span,
                format!("network input {index} is {value}; inputs must be numbers in [0, 1]"),
            ),
            Err(SettleError::WrongInputWidth { .. }) => {
                malformed(input_span, "network input of the wrong width")
            }
        }
    }
}

/// Kinds that go through `eval_wide` (everything else is a scalar kind).
pub(super) fn is_wide(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Const(v) => v.len() != 1,
        ExprKind::Load { .. } => e.width != 1,
        ExprKind::Extract { expr, .. } => {
            e.width != 1 || !matches!(expr.kind, ExprKind::Load { .. })
        }
        ExprKind::Binary { op, lhs, .. } => e.width != 1 || is_wide_eq(*op, lhs),
        ExprKind::Builtin { func, .. } => *func == Builtin::RandomUnit,
        ExprKind::Unary { .. }
        | ExprKind::Classify { .. }
        | ExprKind::Outcome(_)
        | ExprKind::Ending
        | ExprKind::Transitions => false,
        ExprKind::Inlined { body, .. } => is_wide(body),
        ExprKind::Pack(_)
        | ExprKind::Fill { .. }
        | ExprKind::Index { .. }
        | ExprKind::Call { .. }
        | ExprKind::Settle { .. }
        | ExprKind::Coalesce { .. }
        | ExprKind::If { .. }
        | ExprKind::Block(_) => true,
    }
}

/// `==`/`!=` on operands wider than one number compare all their values.
fn is_wide_eq(op: BinOp, lhs: &Expr) -> bool {
    matches!(op, BinOp::Eq | BinOp::Ne) && lhs.width != 1
}

/// A skill or reward index the program does not have (malformed IR).
#[cold]
pub(super) fn missing(what: &str, index: usize) -> Fault {
    Fault::new(
        ErrCode::MalformedIr,
        Span::DETACHED,
        format!("internal error: {what} {index} does not exist"),
    )
}

/// Whether `v` is one of 0, 1, ..., below `limit` (at most 2^53): a cast
/// and back instead of `fract`, which is a libm call on baseline x86-64
/// (and through `i64`, which converts in one instruction there; `u64` does not).
#[inline]
pub(super) fn is_whole_below(v: f64, limit: f64) -> bool {
    v >= 0.0 && v < limit && (v as i64) as f64 == v
}

/// The number of iterations of `for _ in lo..hi` (none when `hi <= lo`);
/// more than `MAX_LOOP_ITERATIONS`, or bounds that are not finite, is a fault.
pub(super) fn loop_count(lo: f64, hi: f64, span: Span) -> R<usize> {
    use crate::check::limits::MAX_LOOP_ITERATIONS;
    if !(lo.is_finite() && hi.is_finite()) {
        return fault(
            ErrCode::NonFiniteValue,
            span,
            format!("a `for` range from {lo} to {hi}: its bounds must be finite"),
        );
    }
    let n = (hi - lo).max(0.0).ceil();
    if n > f64::from(MAX_LOOP_ITERATIONS) {
        return fault(
            ErrCode::LoopTooLong,
            span,
            format!(
                "a `for` range from {lo} to {hi} runs {n} times, more than the {MAX_LOOP_ITERATIONS} a loop may"
            ),
        );
    }
    Ok(n as usize)
}

/// Counts one step of the trial (a loop iteration or a call, inlined or
/// not: `what`); the step past `MAX_TRIAL_STEPS` is a fault at `span`.
#[inline]
pub(super) fn step(steps: &mut u64, span: Span, what: &str) -> R<()> {
    use crate::check::limits::MAX_TRIAL_STEPS;
    *steps += 1;
    if *steps > MAX_TRIAL_STEPS {
        return budget_spent(span, what);
    }
    Ok(())
}

#[cold]
fn budget_spent(span: Span, what: &str) -> R<()> {
    use crate::check::limits::MAX_TRIAL_STEPS;
    fault(
        ErrCode::StepBudget,
        span,
        format!(
            "this {what} is step {} of the trial, past the {MAX_TRIAL_STEPS} steps (loop iterations and calls) a trial may take",
            MAX_TRIAL_STEPS + 1
        ),
    )
}

pub(super) fn check_index(i: f64, len: usize, span: Span) -> R<usize> {
    if is_whole_below(i, len as f64) {
        Ok(i as usize)
    } else {
        fault(
            ErrCode::IndexOutOfRange,
            span,
            format!("index {i} is out of range for an array of {len}"),
        )
    }
}

fn finite_args(values: &[f64], spans: &[Span; 3], name: &str) -> R<()> {
    for (v, &span) in values.iter().zip(spans) {
        if !v.is_finite() {
            return fault(
                ErrCode::NonFiniteValue,
                span,
                format!("`{name}` needs finite arguments, got {v}"),
            );
        }
    }
    Ok(())
}

/// The world field containing flat offset `o` (fault messages only).
fn field_name(program: &Program, o: usize) -> String {
    program
        .world
        .layout
        .iter()
        .find(|f| (f.offset as usize) <= o && o < (f.offset + f.width.max(1)) as usize)
        .map_or_else(|| format!("@{o}"), |f| f.name.clone())
}

pub(super) fn unwrap_fault(u: Unwind, span: Span) -> Fault {
    match u {
        Unwind::Fault(f) => *f,
        Unwind::Return => Fault::new(
            ErrCode::MalformedIr,
            span,
            "internal error: malformed IR: `return` outside a body",
        ),
    }
}
