//! What compiled code calls back into: the context it runs in (`Ctx`), the
//! status codes it returns, and the safe bodies of the helpers it calls
//! (`native` gives each its C entry). Every helper is the runtime's own
//! (`runtime`: stores, slots, draws, faults, settles, classification) or
//! `ops`' own arithmetic, so the compiled code means what the closures do.

use crate::check::ir::ops;
use crate::check::ir::{Base, BinOp, Builtin, ModelId, SlotId};
use crate::diag::Code as ErrCode;
use crate::sim::runtime::{
    check_index, division_by_zero, fault, loop_count as count, malformed as bad, step as stepped,
    Interp, Unwind, R,
};
use crate::source::Span;
use rand::Rng as _;

/// The body ended with the number in `Ctx::val` (its outcome).
pub(super) const DONE: u32 = 0;
/// The body ended without a number.
pub(super) const NONE: u32 = 1;
/// A `return` with the number in `Ctx::val`.
pub(super) const RETURN: u32 = 2;
/// Stopped by a fault, in `Interp::unwound`. A shim returning it has set it.
pub(super) const STOP: u32 = 3;
/// A shim's success (and `slot_set`'s and `bind_slot`'s "empty").
pub(super) const OK: u32 = 0;
/// `bind_slot`: the slot was bound; `slot_set`: it is set.
pub(super) const YES: u32 = 1;

/// What compiled code runs in. `repr(C)`: the code reads and writes `val`
/// at offset 0 (a fallible shim's number, and the body's result), reads
/// `ending` and `transitions` at offsets 8 and 16 (a reward's `exit` and
/// `transitions`, copied from the interpreter), and counts `steps` at
/// offset 24 (the trial's, copied in and back out by `native`).
#[repr(C)]
pub(super) struct Ctx<'i, 'a> {
    pub(super) val: f64,
    pub(super) ending: f64,
    pub(super) transitions: f64,
    pub(super) steps: u64,
    pub(super) it: &'i mut Interp<'a>,
    /// The spans of the body's fault sites; the code passes indices into it.
    pub(super) sites: &'i [Span],
}

impl Ctx<'_, '_> {
    fn span(&self, site: u32) -> Span {
        self.sites
            .get(site as usize)
            .copied()
            .unwrap_or(Span::DETACHED)
    }

    /// A helper's result as a status (the fault kept for the caller).
    fn status(&mut self, r: R<()>) -> u32 {
        match r {
            Ok(()) => OK,
            Err(u) => {
                self.it.unwound = Some(u);
                STOP
            }
        }
    }

    fn value(&mut self, r: R<f64>) -> u32 {
        let r = r.map(|v| self.val = v);
        self.status(r)
    }
}

/// The helpers compiled code calls, by the names it imports them with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Shim {
    Math,
    IntDiv,
    Rem,
    Step,
    Draw,
    DivFault,
    IndexFault,
    LoopCount,
    Push,
    StackLen,
    StackGet,
    Truncate,
    Store,
    WriteSlot,
    BindSlot,
    SlotSet,
    SlotGet,
    Random,
    NetCheck,
    Settle,
    Classify,
    Malformed,
}

/// A shim argument's or result's type: `C` the context pointer, `I` a
/// `u32`, `L` a `u64`, `F` an `f64`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Ty {
    C,
    I,
    L,
    F,
}

impl Shim {
    pub(super) const ALL: &'static [Shim] = &[
        Shim::Math,
        Shim::IntDiv,
        Shim::Rem,
        Shim::Step,
        Shim::Draw,
        Shim::DivFault,
        Shim::IndexFault,
        Shim::LoopCount,
        Shim::Push,
        Shim::StackLen,
        Shim::StackGet,
        Shim::Truncate,
        Shim::Store,
        Shim::WriteSlot,
        Shim::BindSlot,
        Shim::SlotSet,
        Shim::SlotGet,
        Shim::Random,
        Shim::NetCheck,
        Shim::Settle,
        Shim::Classify,
        Shim::Malformed,
    ];

    pub(super) fn name(self) -> &'static str {
        match self {
            Shim::Math => "fsac_jit_math",
            Shim::IntDiv => "fsac_jit_int_div",
            Shim::Rem => "fsac_jit_rem",
            Shim::Step => "fsac_jit_step",
            Shim::Draw => "fsac_jit_draw",
            Shim::DivFault => "fsac_jit_div_fault",
            Shim::IndexFault => "fsac_jit_index_fault",
            Shim::LoopCount => "fsac_jit_loop_count",
            Shim::Push => "fsac_jit_push",
            Shim::StackLen => "fsac_jit_stack_len",
            Shim::StackGet => "fsac_jit_stack_get",
            Shim::Truncate => "fsac_jit_truncate",
            Shim::Store => "fsac_jit_store",
            Shim::WriteSlot => "fsac_jit_write_slot",
            Shim::BindSlot => "fsac_jit_bind_slot",
            Shim::SlotSet => "fsac_jit_slot_set",
            Shim::SlotGet => "fsac_jit_slot_get",
            Shim::Random => "fsac_jit_random",
            Shim::NetCheck => "fsac_jit_net_check",
            Shim::Settle => "fsac_jit_settle",
            Shim::Classify => "fsac_jit_classify",
            Shim::Malformed => "fsac_jit_malformed",
        }
    }

    /// Its arguments and result, as `native` defines it.
    pub(super) fn signature(self) -> (&'static [Ty], Option<Ty>) {
        use Ty::*;
        match self {
            Shim::Math => (&[I, F, F, F], Some(F)),
            Shim::IntDiv | Shim::Rem => (&[F, F], Some(F)),
            Shim::Step => (&[C, I, I], Some(I)),
            Shim::Draw => (&[C, I, F, F, I], Some(I)),
            Shim::DivFault => (&[C, I, I], Some(I)),
            Shim::IndexFault => (&[C, F, L, I], Some(I)),
            Shim::LoopCount => (&[C, F, F, I], Some(I)),
            Shim::Push => (&[C, F], None),
            Shim::StackLen => (&[C], Some(L)),
            Shim::StackGet => (&[C, L], Some(F)),
            Shim::Truncate => (&[C, L], None),
            Shim::Store => (&[C, I, L, L, I], Some(I)),
            Shim::WriteSlot => (&[C, I, L, I], Some(I)),
            Shim::BindSlot => (&[C, I, L, I], Some(I)),
            Shim::SlotSet => (&[C, I], Some(I)),
            Shim::SlotGet => (&[C, I, L], Some(F)),
            Shim::Random => (&[C], Some(F)),
            Shim::NetCheck => (&[C, I, I], Some(I)),
            Shim::Settle => (&[C, I, L, F, L, I], Some(I)),
            Shim::Classify => (&[C, I, L, I], Some(I)),
            Shim::Malformed => (&[C, I, I], Some(I)),
        }
    }
}

/// The deterministic builtins compiled code calls (`Shim::Math`'s first
/// argument indexes this).
pub(super) const MATH: &[Builtin] = &[
    Builtin::Sin,
    Builtin::Cos,
    Builtin::Tan,
    Builtin::Exp,
    Builtin::Ln,
    Builtin::Floor,
    Builtin::Ceil,
    Builtin::Atan2,
    Builtin::Pow,
    Builtin::Hypot,
    Builtin::Min,
    Builtin::Max,
    Builtin::Clamp,
    Builtin::Trunc,
    Builtin::Round,
];

/// The random draws compiled code calls (`Shim::Draw`'s first argument).
pub(super) const DRAWS: &[Builtin] = &[
    Builtin::Uniform,
    Builtin::Normal,
    Builtin::Chance,
    Builtin::UniformInt,
];

/// The messages of `Shim::Malformed`.
pub(super) const MALFORMED: &[&str] = &[
    "the `else` of a let-else did not return",
    "expression without a value used as a number",
];

/// `ops::math` on `MATH[f]` (NaN for an index out of the table, which
/// `lower` never emits).
pub(super) extern "C" fn math(f: u32, x: f64, y: f64, z: f64) -> f64 {
    MATH.get(f as usize)
        .and_then(|&b| ops::math(b, [x, y, z]))
        .unwrap_or(f64::NAN)
}

/// `ops::int_div` on a divisor the code checked is not zero.
pub(super) extern "C" fn int_div(x: f64, y: f64) -> f64 {
    ops::int_div(x, y).unwrap_or(f64::NAN)
}

/// `ops::rem` on a divisor the code checked is not zero.
pub(super) extern "C" fn rem(x: f64, y: f64) -> f64 {
    ops::rem(x, y).unwrap_or(f64::NAN)
}

/// The fault of a step the code counted past the budget (`runtime::step`
/// on the count before it, so the same fault; `OK` should it not be past).
pub(super) fn step(cx: &mut Ctx<'_, '_>, site: u32, what: u32) -> u32 {
    let span = cx.span(site);
    let what = if what == 0 { "call" } else { "loop iteration" };
    let mut n = cx.steps.saturating_sub(1);
    let r = stepped(&mut n, span, what);
    cx.steps = n;
    cx.status(r)
}

pub(super) fn draw(cx: &mut Ctx<'_, '_>, f: u32, x: f64, y: f64, site: u32) -> u32 {
    let Some(&func) = DRAWS.get(f as usize) else {
        let r = bad(cx.span(site), "unknown draw");
        return cx.value(r);
    };
    let spans = [cx.span(site), cx.span(site + 1), cx.span(site + 2)];
    let span = cx.span(site + 3);
    let r = cx.it.builtin_values(func, [x, y, 0.0], &spans, span);
    cx.value(r)
}

pub(super) fn div_fault(cx: &mut Ctx<'_, '_>, rem: u32, site: u32) -> u32 {
    let op = if rem != 0 { BinOp::Rem } else { BinOp::IntDiv };
    let r = division_by_zero(op, cx.span(site));
    cx.status(r)
}

pub(super) fn index_fault(cx: &mut Ctx<'_, '_>, i: f64, len: u64, site: u32) -> u32 {
    let span = cx.span(site);
    let r = match check_index(i, len as usize, span) {
        Ok(_) => bad(span, "an index the code refused is in range"),
        Err(u) => Err(u),
    };
    cx.status(r)
}

pub(super) fn loop_count(cx: &mut Ctx<'_, '_>, lo: f64, hi: f64, site: u32) -> u32 {
    let r = count(lo, hi, cx.span(site)).map(|n| n as f64);
    cx.value(r)
}

pub(super) fn push(cx: &mut Ctx<'_, '_>, v: f64) {
    cx.it.s.stack.push(v);
}

pub(super) fn stack_len(cx: &mut Ctx<'_, '_>) -> u64 {
    cx.it.s.stack.len() as u64
}

pub(super) fn stack_get(cx: &mut Ctx<'_, '_>, k: u64) -> f64 {
    cx.it.s.stack.get(k as usize).copied().unwrap_or(f64::NAN)
}

pub(super) fn truncate(cx: &mut Ctx<'_, '_>, n: u64) {
    cx.it.s.stack.truncate(n as usize);
}

/// The store of the values pushed since `start` at `dst` (the general
/// path: the code takes it when a world value is not finite).
pub(super) fn store(cx: &mut Ctx<'_, '_>, base: u32, dst: u64, start: u64, site: u32) -> u32 {
    let base = if base == 0 { Base::World } else { Base::Local };
    let span = cx.span(site);
    let r = cx.it.store_pushed(base, dst as usize, start as usize, span);
    cx.status(r)
}

pub(super) fn write_slot(cx: &mut Ctx<'_, '_>, slot: u32, start: u64, site: u32) -> u32 {
    let span = cx.span(site);
    let r = cx.it.write_slot_pushed(SlotId(slot), start as usize, span);
    cx.status(r)
}

/// `let x = slot else`: `YES` when bound, `OK` when the slot is empty.
pub(super) fn bind_slot(cx: &mut Ctx<'_, '_>, slot: u32, offset: u64, site: u32) -> u32 {
    let span = cx.span(site);
    match cx.it.bind_slot(SlotId(slot), offset as usize, span) {
        Ok(true) => YES,
        Ok(false) => OK,
        Err(u) => {
            cx.it.unwound = Some(u);
            STOP
        }
    }
}

pub(super) fn slot_set(cx: &mut Ctx<'_, '_>, slot: u32) -> u32 {
    if cx.it.s.slots.get(SlotId(slot)).is_some() {
        YES
    } else {
        OK
    }
}

pub(super) fn slot_get(cx: &mut Ctx<'_, '_>, slot: u32, k: u64) -> f64 {
    cx.it
        .s
        .slots
        .get(SlotId(slot))
        .and_then(|v| v.get(k as usize))
        .copied()
        .unwrap_or(f64::NAN)
}

/// One number of `random_unit`.
pub(super) fn random(cx: &mut Ctx<'_, '_>) -> f64 {
    cx.it.rng.random::<f64>()
}

/// Whether the state's parameter `param` is a network (checked before a
/// settle's arguments, as the closures do).
pub(super) fn net_check(cx: &mut Ctx<'_, '_>, param: u32, site: u32) -> u32 {
    let nets = cx.it.params.nets;
    let r = match nets.get(param as usize) {
        Some(Some(_)) => Ok(()),
        _ => bad(cx.span(site), "settle on a parameter that is not a network"),
    };
    cx.status(r)
}

/// A settle on the input pushed since `start`: its `width` outputs are left
/// there. Sites: the input's span, the steps', the settle's.
pub(super) fn settle(
    cx: &mut Ctx<'_, '_>,
    param: u32,
    start: u64,
    n: f64,
    width: u64,
    site: u32,
) -> u32 {
    let (ispan, sspan, span) = (cx.span(site), cx.span(site + 1), cx.span(site + 2));
    let nets = cx.it.params.nets;
    let r = match nets.get(param as usize) {
        Some(Some(net)) => cx
            .it
            .settle_pushed(net, start as usize, n, ispan, sspan)
            .and_then(|()| {
                if cx.it.s.stack.len() == (start + width) as usize {
                    Ok(())
                } else {
                    bad(span, "settle outputs of the wrong width")
                }
            }),
        _ => bad(span, "settle on a parameter that is not a network"),
    };
    cx.status(r)
}

pub(super) fn classify(cx: &mut Ctx<'_, '_>, model: u32, start: u64, site: u32) -> u32 {
    let span = cx.span(site);
    let r = cx.it.classify_pushed(ModelId(model), start as usize, span);
    cx.value(r)
}

pub(super) fn malformed(cx: &mut Ctx<'_, '_>, site: u32, what: u32) -> u32 {
    let what = MALFORMED.get(what as usize).copied().unwrap_or("?");
    let r = bad(cx.span(site), what);
    cx.status(r)
}

/// The reason of a stop (a fault if, against the shims' contract, none was set).
pub(super) fn taken(it: &mut Interp<'_>) -> Unwind {
    it.unwound.take().unwrap_or_else(|| {
        match fault::<()>(
            ErrCode::MalformedIr,
            Span::DETACHED,
            "internal error: compiled code stopped without a reason",
        ) {
            Err(u) => u,
            Ok(()) => Unwind::Return,
        }
    })
}
