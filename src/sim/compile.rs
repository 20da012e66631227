//! Closure compilation of the IR: every expression, statement and block of a
//! program becomes a tree of boxed closures, built once per `Simulation`.
//!
//! The tree interpreter (`interp`) dispatches every node through one `match`,
//! whose indirect jump the CPU cannot predict; here each node's children are
//! called from their own call site, operators are fixed when the closure is
//! built, and constant and load operands are read in place instead of
//! through a call. The meaning is the interpreter's, to the bit: the same
//! evaluation order (so the same random draws), the same faults with the
//! same spans, and the runtime helpers (stores, slots, builtins, networks,
//! models) are the interpreter's own. `tests/it/sim.rs` runs programs both
//! ways and compares trial by trial.
//!
//! [`compile`] builds the code of a program once; `engine::Executable` keeps it
//! beside the program (the IR itself holds no code) and every trial runs it.

use super::runtime::{
    check_index, division_by_zero, is_wide, loop_count, malformed, step, Fault, Interp, LoopExit,
    Scratch, Unwind, R,
};
use crate::check::ir::ops::{self, bool_f};
use crate::check::ir::{
    Base, BinOp, Block, Builtin, Expr, ExprKind, Program, SkillImpl, Stmt, UnOp,
};
use crate::diag::Code as ErrCode;
use crate::source::Span;
use rand::Rng as _;

/// A compiled closure stopped early: the reason (a `return` or a fault) is
/// in `Interp::unwound`. Keeping the reason out of the result lets
/// `Result<f64, Stop>` come back in registers.
pub(super) struct Stop;

type C<T> = Result<T, Stop>;

/// Computes one number.
type Val = Box<dyn Fn(&mut Interp<'_>) -> C<f64> + Send + Sync>;
/// Pushes a value's numbers onto the value stack, or runs a statement.
type Run = Box<dyn Fn(&mut Interp<'_>) -> C<()> + Send + Sync>;

/// An interpreter result as a compiled one: the reason of an early stop
/// goes into `Interp::unwound`.
macro_rules! lift {
    ($it:ident, $e:expr) => {
        match $e {
            Ok(v) => Ok(v),
            Err(u) => {
                $it.unwound = Some(u);
                Err(Stop)
            }
        }
    };
}

/// Runs compiled code for the interpreter: the early stop becomes its reason again.
pub(super) fn run(it: &mut Interp<'_>, f: &Run) -> R<()> {
    f(it).map_err(|Stop| taken(it))
}

/// Computes a compiled value for the interpreter.
pub(super) fn value(it: &mut Interp<'_>, f: &Val) -> R<f64> {
    f(it).map_err(|Stop| taken(it))
}

/// The reason of the last early stop (a fault if, against every closure's
/// contract, none was set).
fn taken(it: &mut Interp<'_>) -> Unwind {
    it.unwound.take().unwrap_or_else(|| {
        Unwind::Fault(Box::new(Fault::new(
            ErrCode::MalformedIr,
            Span::DETACHED,
            "internal error: a compiled closure stopped without a reason",
        )))
    })
}

/// Whether the last stop was a `return` (and clears it, for the caller to take the value).
fn returned(it: &mut Interp<'_>) -> bool {
    if matches!(it.unwound, Some(Unwind::Return)) {
        it.unwound = None;
        true
    } else {
        false
    }
}

/// A compiled function: its body as a pusher and, when its value is one
/// number, as a value.
pub(super) struct CompiledFn {
    pub(super) push: Run,
    pub(super) val: Option<Val>,
    params_width: usize,
    frame: usize,
}

/// The compiled program; indices as in `Program`.
pub(crate) struct Code {
    pub(super) world_init: Run,
    pub(super) rejects: Vec<Val>,
    /// `None` for skills that are automata.
    pub(super) skills: Vec<Option<SkillCode>>,
    pub(super) rewards: Vec<Val>,
    pub(super) fns: Vec<CompiledFn>,
    /// The skills with top-level settles, cut there for `sim::lockstep`.
    pub(super) split: Vec<Option<SplitSkill>>,
}

impl std::fmt::Debug for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Code")
            .field("skills", &self.skills.len())
            .field("fns", &self.fns.len())
            .finish_non_exhaustive()
    }
}

/// A skill body: a value (its outcome) or, when it has no one-number tail, a pusher.
pub(super) enum SkillCode {
    Val(Val),
    Run(Run),
}

/// Runs a skill body: the number it ended with (the outcome), if any.
pub(super) fn skill(it: &mut Interp<'_>, code: &SkillCode) -> R<Option<f64>> {
    match code {
        SkillCode::Val(f) => value(it, f).map(Some),
        SkillCode::Run(f) => run(it, f).map(|()| it.s.stack.first().copied()),
    }
}

/// The code of `p`: the closures of its world, skills, rewards and
/// functions. It runs only with this program (indices are shared).
pub(crate) fn compile(p: &Program) -> Code {
    Code {
        world_init: block_run(&p.world.init),
        rejects: p.world.rejects.iter().map(val).collect(),
        skills: p
            .skills
            .iter()
            .map(|s| match &s.body {
                SkillImpl::Body(b) => Some(match &b.tail {
                    // The usual body ends with its outcome: computed, not pushed.
                    Some(t) if t.width == 1 => SkillCode::Val(block_val(b)),
                    _ => SkillCode::Run(block_run(b)),
                }),
                SkillImpl::Automaton(_) => None,
            })
            .collect(),
        rewards: p.rewards.iter().map(|r| val(&r.body)).collect(),
        fns: p
            .fns
            .iter()
            .map(|f| CompiledFn {
                push: block_run(&f.body),
                val: match &f.body.tail {
                    Some(t) if t.width == 1 => Some(block_val(&f.body)),
                    _ => None,
                },
                params_width: f.params_width as usize,
                frame: (f.n_locals as usize).max(f.params_width as usize),
            })
            .collect(),
        split: p
            .skills
            .iter()
            .map(|s| match &s.body {
                SkillImpl::Body(b) => split_skill(b),
                SkillImpl::Automaton(_) => None,
            })
            .collect(),
    }
}

// ---- skill bodies cut at their settles ----

/// A skill body cut before and after each top-level statement that stores
/// a settle (`net = brain.settle(...)`, `let v = brain.settle(...)`), so that
/// the lockstep path can run the settles of many trials together. Running
/// `pieces[0]`, settle 0, `sites[0]`'s store, `pieces[1]`, ..., then `rest`
/// is running the body: the same closures in the same order, with the
/// settle's checks and draws where the statement makes them.
pub(super) struct SplitSkill {
    /// `pieces[k]`: the statements after site k − 1 (from the start for k = 0) up to site k.
    pieces: Vec<Run>,
    sites: Vec<Site>,
    /// The statements after the last site, and the tail.
    rest: SkillCode,
}

/// One settle statement.
struct Site {
    param: usize,
    input: Run,
    steps: Val,
    input_span: Span,
    steps_span: Span,
    /// The settle expression's span.
    span: Span,
    store: SiteStore,
}

/// Where a site's statement puts the settle's outputs.
enum SiteStore {
    Slot(crate::check::ir::SlotId),
    /// A local of one number (taken as a number) or of several.
    Local {
        offset: usize,
        one: bool,
    },
}

/// How far a cut skill body got.
pub(super) enum Leg {
    /// Waiting at site `site` for the network of parameter `param` (checked
    /// to be one) settled `steps` times on the input on the stack from
    /// `start`; the outputs go back there.
    Settle {
        site: usize,
        param: usize,
        start: usize,
        steps: u32,
    },
    /// The body ended with this number (its outcome), if any.
    Done(Option<f64>),
}

fn split_skill(b: &Block) -> Option<SplitSkill> {
    let site_of = |s: &Stmt| -> Option<Site> {
        let (value, store) = match s {
            Stmt::WriteSlot { slot, value } => (value, SiteStore::Slot(*slot)),
            Stmt::Let { offset, value } => (
                value,
                SiteStore::Local {
                    offset: *offset as usize,
                    one: value.width == 1,
                },
            ),
            _ => return None,
        };
        let ExprKind::Settle {
            param,
            input,
            steps,
        } = &value.kind
        else {
            return None;
        };
        Some(Site {
            param: *param as usize,
            input: push(input),
            steps: val(steps),
            input_span: input.span,
            steps_span: steps.span,
            span: value.span,
            store,
        })
    };
    let mut pieces = Vec::new();
    let mut sites = Vec::new();
    let mut from = 0;
    for (k, s) in b.stmts.iter().enumerate() {
        if let Some(site) = site_of(s) {
            pieces.push(block_run(&Block {
                stmts: b.stmts[from..k].to_vec(),
                tail: None,
                span: b.span,
            }));
            sites.push(site);
            from = k + 1;
        }
    }
    if sites.is_empty() {
        return None;
    }
    let rest = Block {
        stmts: b.stmts[from..].to_vec(),
        tail: b.tail.clone(),
        span: b.span,
    };
    Some(SplitSkill {
        pieces,
        sites,
        rest: match &rest.tail {
            Some(t) if t.width == 1 => SkillCode::Val(block_val(&rest)),
            _ => SkillCode::Run(block_run(&rest)),
        },
    })
}

/// Runs a cut body from its start (the frame entered) to its first settle.
pub(super) fn split_start(it: &mut Interp<'_>, sk: &SplitSkill) -> R<Leg> {
    piece_to_site(it, sk, 0)
}

/// Goes on after site `site`'s settle, whose outputs are on the stack from
/// `start`: its store, then on to the next settle or the end.
pub(super) fn split_resume(
    it: &mut Interp<'_>,
    sk: &SplitSkill,
    site: usize,
    start: usize,
) -> R<Leg> {
    let Some(s) = sk.sites.get(site) else {
        return malformed(Span::DETACHED, "settle site out of range");
    };
    match s.store {
        SiteStore::Slot(slot) => it.write_slot_pushed(slot, start, s.span)?,
        SiteStore::Local { offset, one: false } => it.store_local(offset, start, s.span)?,
        SiteStore::Local { offset, one: true } => {
            // As a one-number `let` takes a pushed value: its first number.
            let v = it.s.stack.get(start).copied();
            it.s.stack.truncate(start);
            let Some(v) = v else {
                return malformed(s.span, "expression without a value used as a number");
            };
            match it.s.locals.get_mut(it.fp + offset) {
                Some(d) => *d = v,
                None => return malformed(s.span, "local store out of the frame"),
            }
        }
    }
    if site + 1 < sk.sites.len() {
        piece_to_site(it, sk, site + 1)
    } else {
        skill(it, &sk.rest).map(Leg::Done)
    }
}

/// Runs `pieces[k]`, then site k's network lookup and arguments and checks.
fn piece_to_site(it: &mut Interp<'_>, sk: &SplitSkill, k: usize) -> R<Leg> {
    let (Some(piece), Some(s)) = (sk.pieces.get(k), sk.sites.get(k)) else {
        return malformed(Span::DETACHED, "settle site out of range");
    };
    run(it, piece)?;
    let nets = it.params.nets;
    let Some(Some(net)) = nets.get(s.param) else {
        return malformed(s.span, "settle on a parameter that is not a network");
    };
    let start = it.s.stack.len();
    run(it, &s.input)?;
    let n = value(it, &s.steps)?;
    let steps = it.settle_args(net, start, n, s.input_span, s.steps_span)?;
    Ok(Leg::Settle {
        site: k,
        param: s.param,
        start,
        steps,
    })
}

// ---- operands read in place ----

/// An operand of an operator: leaves are read without a call.
trait Get: Send + Sync + 'static {
    fn get(&self, it: &mut Interp<'_>) -> C<f64>;
}

struct K(f64);
struct W(usize, Span);
struct L(usize, Span);
struct P(usize, Span);
struct D(Val);

impl Get for K {
    #[inline(always)]
    fn get(&self, _: &mut Interp<'_>) -> C<f64> {
        Ok(self.0)
    }
}

impl Get for W {
    #[inline(always)]
    fn get(&self, it: &mut Interp<'_>) -> C<f64> {
        match it.s.world.get(self.0) {
            Some(&v) => Ok(v),
            None => lift!(it, malformed(self.1, "load out of bounds")),
        }
    }
}

impl Get for L {
    #[inline(always)]
    fn get(&self, it: &mut Interp<'_>) -> C<f64> {
        match it.s.locals.get(it.fp + self.0) {
            Some(&v) => Ok(v),
            None => lift!(it, malformed(self.1, "load out of bounds")),
        }
    }
}

impl Get for P {
    #[inline(always)]
    fn get(&self, it: &mut Interp<'_>) -> C<f64> {
        match it.params.values.get(self.0) {
            Some(&v) => Ok(v),
            None => lift!(it, malformed(self.1, "load out of bounds")),
        }
    }
}

impl Get for D {
    #[inline(always)]
    fn get(&self, it: &mut Interp<'_>) -> C<f64> {
        (self.0)(it)
    }
}

/// A width-1 expression as an operand.
enum Operand {
    K(f64),
    W(usize),
    L(usize),
    P(usize),
    D(Val),
}

fn operand(e: &Expr) -> Operand {
    let leaf = |base: Base, o: u32| match base {
        Base::World => Operand::W(o as usize),
        Base::Local => Operand::L(o as usize),
        Base::Param => Operand::P(o as usize),
    };
    match &e.kind {
        ExprKind::Const(v) if v.len() == 1 => Operand::K(v[0]),
        ExprKind::Outcome(id) => Operand::K(id.0 as f64),
        ExprKind::Load { base, offset } if e.width == 1 => leaf(*base, *offset),
        ExprKind::Extract { expr, offset } if e.width == 1 => match &expr.kind {
            ExprKind::Load { base, offset: o } => leaf(*base, o + offset),
            _ => Operand::D(val(e)),
        },
        _ => Operand::D(val(e)),
    }
}

impl Operand {
    fn into_val(self, span: Span) -> Val {
        match self {
            Operand::K(v) => val_fn(move |_| Ok(v)),
            Operand::W(o) => leaf_val(W(o, span)),
            Operand::L(o) => leaf_val(L(o, span)),
            Operand::P(o) => leaf_val(P(o, span)),
            Operand::D(v) => v,
        }
    }
}

/// Boxes a value closure (the bound gives the closure its signature).
fn val_fn<F: Fn(&mut Interp<'_>) -> C<f64> + Send + Sync + 'static>(f: F) -> Val {
    Box::new(f)
}

/// Boxes a pusher or statement closure.
fn run_fn<F: Fn(&mut Interp<'_>) -> C<()> + Send + Sync + 'static>(f: F) -> Run {
    Box::new(f)
}

fn leaf_val<A: Get>(a: A) -> Val {
    val_fn(move |it| a.get(it))
}

/// Binds `$a` to the operand as its own type, so that `$body` is built once
/// per operand kind (constants and loads read in place, the rest called).
macro_rules! with_operand {
    ($op:expr, $span:expr, |$a:ident| $body:expr) => {
        match $op {
            Operand::K(v) => {
                let $a = K(v);
                $body
            }
            Operand::W(o) => {
                let $a = W(o, $span);
                $body
            }
            Operand::L(o) => {
                let $a = L(o, $span);
                $body
            }
            Operand::P(o) => {
                let $a = P(o, $span);
                $body
            }
            Operand::D(v) => {
                let $a = D(v);
                $body
            }
        }
    };
}

fn binary(op: BinOp, lhs: &Expr, rhs: &Expr, span: Span) -> Val {
    if matches!(op, BinOp::And | BinOp::Or) {
        let mut parts = Vec::new();
        chain(op, lhs, &mut parts);
        chain(op, rhs, &mut parts);
        if parts.len() > 2 {
            return logic_chain(op, parts);
        }
    }
    let (a, b) = (operand(lhs), operand(rhs));
    let (sa, sb) = (lhs.span, rhs.span);
    with_operand!(a, sa, |a| with_operand!(b, sb, |b| binary_op(
        op, a, b, span
    )))
}

/// The operands of a run of one operator (`a && b && c && d`), left to right.
fn chain<'e>(op: BinOp, e: &'e Expr, out: &mut Vec<&'e Expr>) {
    match &e.kind {
        ExprKind::Binary { op: o, lhs, rhs } if *o == op && e.width == 1 => {
            chain(op, lhs, out);
            chain(op, rhs, out);
        }
        _ => out.push(e),
    }
}

/// `a && b && ...` (or `||`) as one closure: the operands in order, stopping
/// at the first that decides, as the nested pairs would.
fn logic_chain(op: BinOp, parts: Vec<&Expr>) -> Val {
    let parts: Vec<Val> = parts.into_iter().map(val).collect();
    if op == BinOp::And {
        val_fn(move |it| {
            for p in &parts {
                if p(it)? == 0.0 {
                    return Ok(0.0);
                }
            }
            Ok(1.0)
        })
    } else {
        val_fn(move |it| {
            for p in &parts {
                if p(it)? != 0.0 {
                    return Ok(1.0);
                }
            }
            Ok(0.0)
        })
    }
}

macro_rules! op2 {
    ($a:ident, $b:ident, $f:path) => {
        val_fn(move |it| {
            let x = $a.get(it)?;
            let y = $b.get(it)?;
            Ok($f(x, y))
        })
    };
}

/// One closure per operator: the operator is fixed when the closure is
/// built, and its meaning is `ops`'.
fn binary_op<A: Get, B: Get>(op: BinOp, a: A, b: B, span: Span) -> Val {
    match op {
        BinOp::Add => op2!(a, b, ops::add),
        BinOp::Sub => op2!(a, b, ops::sub),
        BinOp::Mul => op2!(a, b, ops::mul),
        BinOp::Div => op2!(a, b, ops::div),
        BinOp::Lt => op2!(a, b, ops::lt),
        BinOp::Le => op2!(a, b, ops::le),
        BinOp::Gt => op2!(a, b, ops::gt),
        BinOp::Ge => op2!(a, b, ops::ge),
        BinOp::Eq => op2!(a, b, ops::eq),
        BinOp::Ne => op2!(a, b, ops::ne),
        BinOp::IntDiv | BinOp::Rem => val_fn(move |it| {
            let x = a.get(it)?;
            let y = b.get(it)?;
            let v = if op == BinOp::Rem {
                ops::rem(x, y)
            } else {
                ops::int_div(x, y)
            };
            match v {
                Some(v) => Ok(v),
                None => lift!(it, division_by_zero(op, span)),
            }
        }),
        // Short-circuit: the right side runs only when it decides.
        BinOp::And => val_fn(move |it| Ok(bool_f(a.get(it)? != 0.0 && b.get(it)? != 0.0))),
        BinOp::Or => val_fn(move |it| Ok(bool_f(a.get(it)? != 0.0 || b.get(it)? != 0.0))),
    }
}

fn unary(op: UnOp, x: &Expr) -> Val {
    with_operand!(operand(x), x.span, |a| unary_op(op, a))
}

fn unary_op<A: Get>(op: UnOp, a: A) -> Val {
    match op {
        UnOp::Neg => val_fn(move |it| Ok(ops::unary(UnOp::Neg, a.get(it)?))),
        UnOp::Not => val_fn(move |it| Ok(ops::unary(UnOp::Not, a.get(it)?))),
    }
}

fn builtin(func: Builtin, args: &[Expr], span: Span) -> Val {
    /// One closure per function, so `ops::math` folds to the one call.
    macro_rules! pure {
        ($f:expr, 1) => {{
            let a = val(&args[0]);
            val_fn(move |it: &mut Interp<'_>| {
                let x = a(it)?;
                math(it, $f, [x, 0.0, 0.0], span)
            })
        }};
        ($f:expr, 2) => {{
            let (a, b) = (val(&args[0]), val(&args[1]));
            val_fn(move |it: &mut Interp<'_>| {
                let x = a(it)?;
                let y = b(it)?;
                math(it, $f, [x, y, 0.0], span)
            })
        }};
    }
    match func.arity() {
        Some(n) if n == args.len() => {}
        // Malformed IR: the same faults as the tree walk, before any argument runs.
        Some(_) => {
            return val_fn(move |it| {
                lift!(
                    it,
                    malformed(span, "builtin called with the wrong number of arguments")
                )
            })
        }
        None => return val_fn(move |it| lift!(it, malformed(span, "random_unit as a number"))),
    }
    match func {
        Builtin::Sqrt => pure!(Builtin::Sqrt, 1),
        Builtin::Abs => pure!(Builtin::Abs, 1),
        Builtin::Sin => pure!(Builtin::Sin, 1),
        Builtin::Cos => pure!(Builtin::Cos, 1),
        Builtin::Tan => pure!(Builtin::Tan, 1),
        Builtin::Exp => pure!(Builtin::Exp, 1),
        Builtin::Ln => pure!(Builtin::Ln, 1),
        Builtin::Floor => pure!(Builtin::Floor, 1),
        Builtin::Ceil => pure!(Builtin::Ceil, 1),
        Builtin::Atan2 => pure!(Builtin::Atan2, 2),
        Builtin::Pow => pure!(Builtin::Pow, 2),
        Builtin::Hypot => pure!(Builtin::Hypot, 2),
        Builtin::Min => pure!(Builtin::Min, 2),
        Builtin::Max => pure!(Builtin::Max, 2),
        // The hot draw of world generators; bad arguments take the
        // interpreter's path, which reports them.
        Builtin::Uniform => {
            let (a, b) = (val(&args[0]), val(&args[1]));
            let spans = [args[0].span, args[1].span, span];
            val_fn(move |it| {
                let x = a(it)?;
                let y = b(it)?;
                if x.is_finite() && y.is_finite() {
                    Ok(crate::rng::uniform(it.rng, x, y))
                } else {
                    lift!(it, it.builtin_values(func, [x, y, 0.0], &spans, span))
                }
            })
        }
        // Draws and checked arguments: the interpreter's own code on the values.
        _ => {
            let vals: Vec<Val> = args.iter().map(val).collect();
            let mut spans = [span; 3];
            for (s, a) in spans.iter_mut().zip(args) {
                *s = a.span;
            }
            val_fn(move |it| {
                let mut a = [0.0f64; 3];
                for (slot, v) in a.iter_mut().zip(&vals) {
                    *slot = v(it)?;
                }
                lift!(it, it.builtin_values(func, a, &spans, span))
            })
        }
    }
}

/// A deterministic builtin's value (a random one here is malformed IR).
#[inline(always)]
fn math(it: &mut Interp<'_>, func: Builtin, a: [f64; 3], span: Span) -> C<f64> {
    match ops::math(func, a) {
        Some(v) => Ok(v),
        None => lift!(
            it,
            malformed(span, "a random draw compiled as a pure builtin")
        ),
    }
}

/// The code of function `func` of the program being run.
fn compiled_fn<'a>(it: &Interp<'a>, func: usize) -> Option<&'a CompiledFn> {
    // The runtime holds the code opaquely (it sits below this file).
    let code = it.code?.downcast_ref::<Code>()?;
    code.fns.get(func)
}

// ---- values ----

/// A width-1 expression as a closure computing it.
fn val(e: &Expr) -> Val {
    let span = e.span;
    match &e.kind {
        ExprKind::Const(v) => match v.first() {
            Some(&v) => val_fn(move |_| Ok(v)),
            None => val_fn(move |it| lift!(it, malformed(span, "empty constant used as a number"))),
        },
        ExprKind::Load { .. } | ExprKind::Extract { .. } | ExprKind::Outcome(_) if !is_wide(e) => {
            operand(e).into_val(span)
        }
        ExprKind::Unary { op, expr } => unary(*op, expr),
        ExprKind::Binary { op, lhs, rhs } if !is_wide(e) => binary(*op, lhs, rhs, span),
        ExprKind::Builtin { func, args } if func.over_arrays() => {
            let (func, args): (Builtin, Vec<Run>) = (*func, args.iter().map(push).collect());
            val_fn(move |it| {
                let start = it.s.stack.len();
                let mut mid = start;
                for (k, a) in args.iter().enumerate() {
                    a(it)?;
                    if k == 0 {
                        mid = it.s.stack.len();
                    }
                }
                lift!(it, it.reduce_pushed(func, start, mid, span))
            })
        }
        ExprKind::Builtin { func, args } if *func != Builtin::RandomUnit => {
            builtin(*func, args, span)
        }
        ExprKind::Classify { model, input } => {
            let (model, input) = (*model, push(input));
            val_fn(move |it| {
                let start = it.s.stack.len();
                input(it)?;
                lift!(it, it.classify_pushed(model, start, span))
            })
        }
        ExprKind::Ending => val_fn(|it| Ok(it.ending)),
        ExprKind::Transitions => val_fn(|it| Ok(it.transitions)),
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } if e.width == 1 => {
            let (c, t) = (val(cond), block_val(then_block));
            match else_block {
                Some(b) => {
                    let f = block_val(b);
                    val_fn(move |it| if c(it)? != 0.0 { t(it) } else { f(it) })
                }
                None => val_fn(move |it| {
                    if c(it)? != 0.0 {
                        t(it)
                    } else {
                        lift!(
                            it,
                            malformed(span, "expression without a value used as a number")
                        )
                    }
                }),
            }
        }
        ExprKind::Block(b) if e.width == 1 => block_val(b),
        ExprKind::Inlined { calls, body } if !is_wide(e) => {
            let body = val(body);
            match calls[..] {
                // The usual case: one helper call.
                [call] => val_fn(move |it| {
                    lift!(it, step(&mut it.s.steps, call, "call"))?;
                    body(it)
                }),
                _ => {
                    let calls = calls.clone();
                    val_fn(move |it| {
                        steps(it, &calls)?;
                        body(it)
                    })
                }
            }
        }
        ExprKind::Call { func, args } if e.width == 1 && args.iter().all(|a| a.width == 1) => {
            call_val(func.0 as usize, args, span)
        }
        // Everything else: push its numbers and take the first.
        _ => {
            let p = push(e);
            val_fn(move |it| {
                let start = it.s.stack.len();
                p(it)?;
                let v = it.s.stack.get(start).copied();
                it.s.stack.truncate(start);
                match v {
                    Some(v) => Ok(v),
                    None => lift!(
                        it,
                        malformed(span, "expression without a value used as a number")
                    ),
                }
            })
        }
    }
}

/// The steps of inlined calls, in order (`ExprKind::Inlined`).
fn steps(it: &mut Interp<'_>, calls: &[Span]) -> C<()> {
    for &call in calls {
        lift!(it, step(&mut it.s.steps, call, "call"))?;
    }
    Ok(())
}

/// A call of a function of one-number arguments and result: the arguments go
/// straight into the callee's frame.
fn call_val(func: usize, args: &[Expr], span: Span) -> Val {
    let args: Vec<Val> = args.iter().map(val).collect();
    val_fn(move |it| {
        let Some(f) = compiled_fn(it, func) else {
            return lift!(it, malformed(span, "unknown function"));
        };
        if args.len() != f.params_width {
            // Malformed IR: the tree walk evaluates the arguments first.
            for a in &args {
                a(it)?;
            }
            return lift!(
                it,
                malformed(span, "call with arguments of the wrong width")
            );
        }
        let base = it.s.locals.len();
        it.s.locals.resize(base + f.frame, 0.0);
        for (k, a) in args.iter().enumerate() {
            match a(it) {
                Ok(v) => it.s.locals[base + k] = v,
                Err(e) => {
                    it.s.locals.truncate(base);
                    return Err(e);
                }
            }
        }
        if let Err(e) = step(&mut it.s.steps, span, "call") {
            it.s.locals.truncate(base);
            return lift!(it, Err::<f64, _>(e));
        }
        let saved = it.fp;
        it.fp = base;
        let r = match &f.val {
            Some(body) => body(it),
            None => {
                let start = it.s.stack.len();
                let r = (f.push)(it).map(|()| it.s.stack.get(start).copied());
                it.s.stack.truncate(start);
                r.and_then(|v| match v {
                    Some(v) => Ok(v),
                    None => lift!(
                        it,
                        malformed(span, "expression without a value used as a number")
                    ),
                })
            }
        };
        it.fp = saved;
        it.s.locals.truncate(base);
        match r {
            Err(Stop) if returned(it) => match it.s.ret.first() {
                Some(&v) => Ok(v),
                None => lift!(
                    it,
                    malformed(span, "expression without a value used as a number")
                ),
            },
            r => r,
        }
    })
}

// ---- pushers ----

/// An expression of any width as a closure pushing its numbers.
fn push(e: &Expr) -> Run {
    let (span, w) = (e.span, e.width as usize);
    if !is_wide(e) {
        let v = val(e);
        return run_fn(move |it| {
            let x = v(it)?;
            it.s.stack.push(x);
            Ok(())
        });
    }
    match &e.kind {
        ExprKind::Const(v) => {
            let v = v.clone();
            run_fn(move |it| {
                it.s.stack.extend_from_slice(&v);
                Ok(())
            })
        }
        ExprKind::Load { base, offset } => {
            let (base, offset) = (*base, *offset as usize);
            run_fn(move |it| lift!(it, it.load(base, offset, w, span)))
        }
        ExprKind::Pack(items) => {
            let items: Vec<Run> = items.iter().map(push).collect();
            run_fn(move |it| {
                for i in &items {
                    i(it)?;
                }
                Ok(())
            })
        }
        ExprKind::Fill { value, count } => {
            let (v, vw, n) = (push(value), value.width as usize, *count);
            run_fn(move |it| {
                let start = it.s.stack.len();
                v(it)?;
                if it.s.stack.len() - start != vw {
                    return lift!(it, malformed(span, "fill of a value of the wrong width"));
                }
                for _ in 1..n {
                    it.s.stack.extend_from_within(start..start + vw);
                }
                Ok(())
            })
        }
        ExprKind::Inlined { calls, body } => {
            let (calls, body) = (calls.clone(), push(body));
            run_fn(move |it| {
                steps(it, &calls)?;
                body(it)
            })
        }
        ExprKind::Extract { expr, offset } => {
            if let ExprKind::Load { base, offset: o } = &expr.kind {
                let (base, o) = (*base, (*o + *offset) as usize);
                return run_fn(move |it| lift!(it, it.load(base, o, w, span)));
            }
            let (inner, offset) = (push(expr), *offset as usize);
            run_fn(move |it| {
                let start = it.s.stack.len();
                inner(it)?;
                let from = start + offset;
                if from + w > it.s.stack.len() {
                    return lift!(it, malformed(span, "extract out of the value"));
                }
                it.s.stack.copy_within(from..from + w, start);
                it.s.stack.truncate(start + w);
                Ok(())
            })
        }
        ExprKind::Index { expr, index } if matches!(expr.kind, ExprKind::Load { .. }) => {
            // An element of a stored array: load only the element.
            let n = (expr.width as usize).checked_div(w).unwrap_or(0);
            let (i, ispan) = (val(index), index.span);
            let (base, offset) = match expr.kind {
                ExprKind::Load { base, offset } => (base, offset as usize),
                _ => (Base::Local, usize::MAX),
            };
            run_fn(move |it| {
                let k = lift!(it, check_index(i(it)?, n, ispan))?;
                lift!(it, it.load(base, offset.saturating_add(k * w), w, span))
            })
        }
        ExprKind::Index { expr, index } => {
            let n = (expr.width as usize).checked_div(w).unwrap_or(0);
            let (inner, i, ispan) = (push(expr), val(index), index.span);
            run_fn(move |it| {
                let start = it.s.stack.len();
                inner(it)?;
                let k = lift!(it, check_index(i(it)?, n, ispan))?;
                let from = start + k * w;
                if from + w > it.s.stack.len() {
                    return lift!(it, malformed(span, "index out of the value"));
                }
                it.s.stack.copy_within(from..from + w, start);
                it.s.stack.truncate(start + w);
                Ok(())
            })
        }
        ExprKind::Binary { op, lhs, rhs } if matches!(op, BinOp::Eq | BinOp::Ne) => {
            let (a, b, want) = (push(lhs), push(rhs), *op == BinOp::Eq);
            run_fn(move |it| {
                let start = it.s.stack.len();
                a(it)?;
                let mid = it.s.stack.len();
                b(it)?;
                let (x, y) = it.s.stack[start..].split_at(mid - start);
                let eq = x == y;
                it.s.stack.truncate(start);
                it.s.stack.push(bool_f(eq == want));
                Ok(())
            })
        }
        ExprKind::Binary { op, lhs, rhs } => {
            // Element-wise arithmetic on arrays.
            let (op, a, b) = (*op, push(lhs), push(rhs));
            run_fn(move |it| {
                let start = it.s.stack.len();
                a(it)?;
                let mid = it.s.stack.len();
                b(it)?;
                lift!(it, it.elementwise_pushed(op, start, mid, span))
            })
        }
        ExprKind::Call { func, args } => call_push(func.0 as usize, args, span),
        ExprKind::Builtin {
            func: Builtin::RandomUnit,
            ..
        } => run_fn(move |it| {
            for _ in 0..w {
                let v = it.rng.random::<f64>();
                it.s.stack.push(v);
            }
            Ok(())
        }),
        ExprKind::Settle {
            param,
            input,
            steps,
        } => {
            let param = *param as usize;
            let (input, steps, ispan, sspan) = (push(input), val(steps), input.span, steps.span);
            run_fn(move |it| {
                let nets = it.params.nets;
                let Some(Some(net)) = nets.get(param) else {
                    return lift!(
                        it,
                        malformed(span, "settle on a parameter that is not a network")
                    );
                };
                let start = it.s.stack.len();
                input(it)?;
                let n = steps(it)?;
                lift!(it, it.settle_pushed(net, start, n, ispan, sspan))
            })
        }
        ExprKind::Coalesce { slot, default } => {
            let (slot, default) = (*slot, push(default));
            run_fn(move |it| {
                let Scratch { stack, slots, .. } = &mut *it.s;
                match slots.get(slot) {
                    Some(v) => {
                        stack.extend_from_slice(v);
                        Ok(())
                    }
                    None => default(it),
                }
            })
        }
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } => {
            let (c, t) = (val(cond), block_run(then_block));
            let f = else_block.as_ref().map(block_run);
            run_fn(move |it| {
                if c(it)? != 0.0 {
                    t(it)
                } else if let Some(f) = &f {
                    f(it)
                } else {
                    Ok(())
                }
            })
        }
        ExprKind::Block(b) => block_run(b),
        _ => run_fn(move |it| lift!(it, malformed(span, "scalar expression on the wide path"))),
    }
}

fn call_push(func: usize, args: &[Expr], span: Span) -> Run {
    let args: Vec<Run> = args.iter().map(push).collect();
    run_fn(move |it| {
        let Some(f) = compiled_fn(it, func) else {
            return lift!(it, malformed(span, "unknown function"));
        };
        let start = it.s.stack.len();
        for a in &args {
            a(it)?;
        }
        let pw = f.params_width;
        if it.s.stack.len() - start != pw {
            return lift!(
                it,
                malformed(span, "call with arguments of the wrong width")
            );
        }
        lift!(it, step(&mut it.s.steps, span, "call"))?;
        let base = it.s.locals.len();
        {
            let Scratch { stack, locals, .. } = &mut *it.s;
            locals.resize(base + f.frame, 0.0);
            locals[base..base + pw].copy_from_slice(&stack[start..]);
            stack.truncate(start);
        }
        let saved = it.fp;
        it.fp = base;
        let r = (f.push)(it);
        it.fp = saved;
        it.s.locals.truncate(base);
        match r {
            Err(Stop) if returned(it) => {
                let Scratch { stack, ret, .. } = &mut *it.s;
                stack.truncate(start);
                stack.extend_from_slice(ret);
                Ok(())
            }
            r => r,
        }
    })
}

// ---- blocks and statements ----

/// Values of 2 to 8 numbers whose parts are one-number expressions (vector
/// and record literals, loads): stored part by part, without the value stack.
fn items_of(e: &Expr) -> Option<Vec<Val>> {
    if !(2..=8).contains(&e.width) {
        return None;
    }
    match &e.kind {
        ExprKind::Pack(items) if items.iter().all(|i| i.width == 1) => {
            Some(items.iter().map(val).collect())
        }
        ExprKind::Load { base, offset } => Some(
            (0..e.width)
                .map(|k| {
                    let part = Expr {
                        kind: ExprKind::Load {
                            base: *base,
                            offset: offset + k,
                        },
                        width: 1,
                        span: e.span,
                    };
                    val(&part)
                })
                .collect(),
        ),
        ExprKind::Const(v) if v.len() == e.width as usize => Some(
            v.iter()
                .map(|&x| -> Val { val_fn(move |_| Ok(x)) })
                .collect(),
        ),
        _ => None,
    }
}

/// A store of `items` into a local frame or the world at `offset`: all parts
/// are computed first, in order, then written (world values must be finite;
/// otherwise the general path reports it, with the same message).
fn small_store(base: Base, offset: usize, items: Vec<Val>, span: Span) -> Run {
    fn store<const N: usize>(base: Base, offset: usize, items: Vec<Val>, span: Span) -> Run {
        run_fn(move |it| {
            let mut buf = [0.0f64; N];
            for (b, v) in buf.iter_mut().zip(&items) {
                *b = v(it)?;
            }
            let (dst, ok) = match base {
                Base::Local => (
                    it.s.locals.get_mut(it.fp + offset..it.fp + offset + N),
                    true,
                ),
                _ => (
                    it.s.world.get_mut(offset..offset + N),
                    buf.iter().all(|v| v.is_finite()),
                ),
            };
            match dst {
                Some(d) if ok => {
                    for (d, b) in d.iter_mut().zip(buf) {
                        *d = b;
                    }
                    Ok(())
                }
                _ => {
                    let start = it.s.stack.len();
                    it.s.stack.extend_from_slice(&buf);
                    lift!(it, it.store_pushed(base, offset, start, span))
                }
            }
        })
    }
    match items.len() {
        2 => store::<2>(base, offset, items, span),
        3 => store::<3>(base, offset, items, span),
        4 => store::<4>(base, offset, items, span),
        5 => store::<5>(base, offset, items, span),
        6 => store::<6>(base, offset, items, span),
        7 => store::<7>(base, offset, items, span),
        _ => store::<8>(base, offset, items, span),
    }
}

fn block_run(b: &Block) -> Run {
    let stmts: Vec<Run> = b.stmts.iter().map(stmt).collect();
    let tail = b.tail.as_deref().map(push);
    match (stmts.len(), tail) {
        (0, Some(t)) => t,
        (_, tail) => run_fn(move |it| {
            for s in &stmts {
                s(it)?;
            }
            match &tail {
                Some(t) => t(it),
                None => Ok(()),
            }
        }),
    }
}

fn block_val(b: &Block) -> Val {
    let span = b.span;
    let stmts: Vec<Run> = b.stmts.iter().map(stmt).collect();
    let tail = b.tail.as_deref().map(val);
    match (stmts.len(), tail) {
        (0, Some(t)) => t,
        (_, tail) => val_fn(move |it| {
            for s in &stmts {
                s(it)?;
            }
            match &tail {
                Some(t) => t(it),
                None => lift!(
                    it,
                    malformed(span, "expression without a value used as a number")
                ),
            }
        }),
    }
}

fn stmt(s: &Stmt) -> Run {
    match s {
        Stmt::Let { offset, value } => {
            let (o, span) = (*offset as usize, value.span);
            if value.width == 1 {
                let v = val(value);
                return run_fn(move |it| {
                    let x = v(it)?;
                    match it.s.locals.get_mut(it.fp + o) {
                        Some(d) => {
                            *d = x;
                            Ok(())
                        }
                        None => lift!(it, malformed(span, "local store out of the frame")),
                    }
                });
            }
            if let Some(items) = items_of(value) {
                return small_store(Base::Local, o, items, span);
            }
            let v = push(value);
            run_fn(move |it| {
                let start = it.s.stack.len();
                v(it)?;
                lift!(it, it.store_local(o, start, span))
            })
        }
        Stmt::LetElse {
            offset,
            slot,
            else_block,
        } => {
            let (o, slot, span) = (*offset as usize, *slot, else_block.span);
            let other = block_run(else_block);
            run_fn(move |it| {
                if lift!(it, it.bind_slot(slot, o, span))? {
                    return Ok(());
                }
                other(it)?;
                lift!(
                    it,
                    malformed(span, "the `else` of a let-else did not return")
                )
            })
        }
        Stmt::Store {
            base,
            offset,
            index,
            value,
            span,
        } => {
            let (base, offset, span, vw) = (*base, *offset as usize, *span, value.width as usize);
            let index: Vec<(Val, usize, usize, Span)> = index
                .iter()
                .map(|s| {
                    (
                        val(&s.index),
                        s.len as usize,
                        s.stride as usize,
                        s.index.span,
                    )
                })
                .collect();
            if base == Base::World && index.is_empty() && vw == 1 {
                // One finite number into the world; anything else takes the
                // general path, which reports it.
                let v = val(value);
                return run_fn(move |it| {
                    let x = v(it)?;
                    match it.s.world.get_mut(offset) {
                        Some(d) if x.is_finite() => {
                            *d = x;
                            Ok(())
                        }
                        _ => {
                            let start = it.s.stack.len();
                            it.s.stack.push(x);
                            lift!(it, it.store_pushed(base, offset, start, span))
                        }
                    }
                });
            }
            if base == Base::World && index.is_empty() {
                if let Some(items) = items_of(value) {
                    return small_store(base, offset, items, span);
                }
            }
            let v = push(value);
            run_fn(move |it| {
                let mut dst = offset;
                for (ie, len, stride, ispan) in &index {
                    let k = lift!(it, check_index(ie(it)?, *len, *ispan))?;
                    dst += k * stride;
                }
                let start = it.s.stack.len();
                v(it)?;
                lift!(it, it.store_pushed(base, dst, start, span))
            })
        }
        Stmt::WriteSlot { slot, value } => {
            let (slot, span, v) = (*slot, value.span, push(value));
            run_fn(move |it| {
                let start = it.s.stack.len();
                v(it)?;
                lift!(it, it.write_slot_pushed(slot, start, span))
            })
        }
        Stmt::Return(e) if !is_wide(e) => {
            let v = val(e);
            run_fn(move |it| {
                let x = v(it)?;
                it.s.ret.clear();
                it.s.ret.push(x);
                it.unwound = Some(Unwind::Return);
                Err(Stop)
            })
        }
        Stmt::Return(e) => {
            let v = push(e);
            run_fn(move |it| {
                let start = it.s.stack.len();
                v(it)?;
                let Scratch { stack, ret, .. } = &mut *it.s;
                ret.clear();
                ret.extend_from_slice(stack.get(start..).unwrap_or(&[]));
                stack.truncate(start);
                it.unwound = Some(Unwind::Return);
                Err(Stop)
            })
        }
        Stmt::For {
            var,
            lo,
            hi,
            body,
            span,
        } => {
            let (var, span) = (*var as usize, *span);
            let (lo, hi, body) = (val(lo), val(hi), block_run(body));
            run_fn(move |it| {
                let a = lo(it)?;
                let b = hi(it)?;
                let n = lift!(it, loop_count(a, b, span))?;
                let start = it.s.stack.len();
                for k in 0..n {
                    lift!(it, step(&mut it.s.steps, span, "loop iteration"))?;
                    match it.s.locals.get_mut(it.fp + var) {
                        Some(d) => *d = a + k as f64,
                        None => {
                            return lift!(it, malformed(span, "loop variable out of the frame"))
                        }
                    }
                    if let Err(Stop) = body(it) {
                        let exit = match it.unwound {
                            Some(Unwind::Return) => it.loop_exit.take(),
                            _ => None,
                        };
                        let Some(exit) = exit else {
                            return Err(Stop);
                        };
                        it.unwound = None;
                        it.s.stack.truncate(start);
                        if exit == LoopExit::Break {
                            break;
                        }
                    }
                }
                Ok(())
            })
        }
        Stmt::Break | Stmt::Continue => {
            let exit = if matches!(s, Stmt::Break) {
                LoopExit::Break
            } else {
                LoopExit::Continue
            };
            run_fn(move |it| {
                it.loop_exit = Some(exit);
                it.unwound = Some(Unwind::Return);
                Err(Stop)
            })
        }
        Stmt::Expr(e) => {
            if !is_wide(e) {
                let v = val(e);
                return run_fn(move |it| v(it).map(|_| ()));
            }
            let v = push(e);
            run_fn(move |it| {
                let start = it.s.stack.len();
                v(it)?;
                it.s.stack.truncate(start);
                Ok(())
            })
        }
    }
}
