//! The only module of fsac allowed `unsafe` (the tidy test checks it): the
//! lines that turn code Cranelift finished into a callable function, call
//! it, free it, and the one line through which the helpers the code calls
//! back into (`shims`) see their context again.
//!
//! Why the code cannot touch memory it was not handed: `lower` emits a load
//! or a store only at an offset it checked, when it built the code, to lie
//! inside the buffer of its base (the world's width, the frame's locals, the
//! parameters the body reads: `Need`), or at a computed index that the code
//! itself bounds-checks against the array's length before using it (and the
//! array was checked to lie inside the buffer). [`Entry::call`] checks the
//! buffers are at least that long before it runs the code. The code writes
//! nothing else but `Ctx::val` and `Ctx::steps` (offsets 0 and 24 of the
//! context it is handed; it reads offsets 0 to 31) and the stack slots of
//! its own frame; everything
//! else it does through the shims, which are safe Rust.
#![allow(unsafe_code)]

use super::shims::{self, Ctx, Shim};
use super::Need;
use crate::sim::runtime::Interp;
use crate::source::Span;
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::FuncId;

/// The compiled body's signature: the context, the world, the frame's
/// locals, the state's parameters; the status (`super::DONE`, ...).
// SAFETY: `unsafe` to call: only `Entry::call`, after its checks, calls one.
type EntryFn = unsafe extern "C" fn(*mut u8, *mut f64, *mut f64, *const f64) -> u32;

/// A finished body's code.
#[derive(Clone, Copy)]
pub(super) struct Entry {
    f: EntryFn,
    need: Need,
}

impl Entry {
    /// Runs the code in `it`'s current frame: its status and `Ctx::val`.
    /// `None` (nothing run) when a buffer is shorter than the code reads,
    /// which the closures then report.
    pub(super) fn call(self, it: &mut Interp<'_>, sites: &[Span]) -> Option<(u32, f64)> {
        let fp = it.fp;
        let world = (it.s.world.as_mut_ptr(), it.s.world.len());
        let frame = it.s.locals.get_mut(fp..)?;
        let locals = (frame.as_mut_ptr(), frame.len());
        let params = (it.params.values.as_ptr(), it.params.values.len());
        if world.1 < self.need.world || locals.1 < self.need.locals || params.1 < self.need.params {
            return None;
        }
        let mut cx = Ctx {
            val: 0.0,
            ending: it.ending,
            transitions: it.transitions,
            steps: it.s.steps,
            it,
            sites,
        };
        let p: *mut Ctx<'_, '_> = &mut cx;
        // SAFETY: `f` was finished by `finish` from a function `lower` built
        // with exactly this signature (`super::lower::entry_signature`) and
        // is alive while the `Machine` holding its module is (the caller's
        // `JitCode` owns both). The code reads and writes the world, the
        // frame's locals and the parameters only inside the lengths checked
        // just above (see the module comment); of the `repr(C)` context it
        // writes `val` (offset 0) and `steps` (24), reads the numbers at
        // offsets 0 to 31, and passes it on, untouched otherwise, to the shims. The three
        // buffers are live `Vec`s and a slice, which no shim resizes or
        // moves while the code runs (they read, and write in place).
        let status = unsafe { (self.f)(p.cast(), world.0, locals.0, params.0) };
        cx.it.s.steps = cx.steps;
        Some((status, cx.val))
    }
}

/// The JIT module whose memory holds the finished code.
pub(super) struct Machine {
    module: Option<std::sync::Mutex<JITModule>>,
}

impl Machine {
    /// The finished functions `ids` of `module`, each with what it reads.
    pub(super) fn finish(
        mut module: JITModule,
        ids: &[(FuncId, Need)],
    ) -> Result<(Machine, Vec<Entry>), String> {
        module
            .finalize_definitions()
            .map_err(|e| format!("finishing the code: {e}"))?;
        let entries = ids
            .iter()
            .map(|&(id, need)| {
                let p = module.get_finalized_function(id);
                // SAFETY: `p` is the start of function `id`, finished just
                // above, which `lower` declared and built with `EntryFn`'s
                // signature (`super::entry_signature`, the host's C
                // convention); a pointer to code of that signature is such a
                // function pointer.
                let f = unsafe { std::mem::transmute::<*const u8, EntryFn>(p) };
                Entry { f, need }
            })
            .collect();
        Ok((
            Machine {
                module: Some(std::sync::Mutex::new(module)),
            },
            entries,
        ))
    }
}

impl Drop for Machine {
    fn drop(&mut self) {
        if let Some(m) = self.module.take() {
            let m = m.into_inner().unwrap_or_else(|e| e.into_inner());
            // SAFETY: the entries into this memory live in the same
            // `JitCode` as this machine and are dropped with it; nothing can
            // call them once the machine is being dropped.
            unsafe { m.free_memory() }
        }
    }
}

/// The shims' addresses, under the names `lower` imports them by.
pub(super) fn symbols(builder: &mut JITBuilder) {
    for &s in Shim::ALL {
        builder.symbol(s.name(), address(s));
    }
}

/// The context a shim is called with, back as a reference.
///
/// # Safety
/// `cx` must be the pointer `Entry::call` passed to the code it runs.
#[inline(always)]
unsafe fn with<T>(cx: *mut u8, f: impl FnOnce(&mut Ctx<'_, '_>) -> T) -> T {
    // SAFETY: the caller passes on the pointer `Entry::call` made from the
    // `&mut Ctx` it holds for the whole call of the code; no other reference
    // to the context is used while the code runs, and this one ends when
    // the shim returns.
    let cx = unsafe { &mut *cx.cast::<Ctx<'_, '_>>() };
    f(cx)
}

/// The shims taking the context: each hands it, as a reference, to its safe
/// body in `shims`. `unsafe` to call: only compiled code calls them, with
/// the context pointer it was handed.
macro_rules! ctx_shims {
    ($($name:ident($($a:ident: $t:ty),*) $(-> $r:ty)?;)*) => {
        $(
            // SAFETY: `unsafe` to call: the pointer must be the code's context.
            unsafe extern "C" fn $name(cx: *mut u8 $(, $a: $t)*) $(-> $r)? {
                // SAFETY: called only by compiled code, with its context.
                unsafe { with(cx, |cx| shims::$name(cx $(, $a)*)) }
            }
        )*
    };
}

ctx_shims! {
    step(site: u32, what: u32) -> u32;
    draw(f: u32, x: f64, y: f64, site: u32) -> u32;
    div_fault(rem: u32, site: u32) -> u32;
    index_fault(i: f64, len: u64, site: u32) -> u32;
    loop_count(lo: f64, hi: f64, site: u32) -> u32;
    push(v: f64);
    stack_len() -> u64;
    stack_get(k: u64) -> f64;
    truncate(n: u64);
    store(base: u32, dst: u64, start: u64, site: u32) -> u32;
    write_slot(slot: u32, start: u64, site: u32) -> u32;
    bind_slot(slot: u32, offset: u64, site: u32) -> u32;
    slot_set(slot: u32) -> u32;
    slot_get(slot: u32, k: u64) -> f64;
    random() -> f64;
    net_check(param: u32, site: u32) -> u32;
    settle(param: u32, start: u64, n: f64, width: u64, site: u32) -> u32;
    classify(model: u32, start: u64, site: u32) -> u32;
    malformed(site: u32, what: u32) -> u32;
}

/// Where a shim's code is.
fn address(s: Shim) -> *const u8 {
    match s {
        Shim::Math => shims::math as *const u8,
        Shim::IntDiv => shims::int_div as *const u8,
        Shim::Rem => shims::rem as *const u8,
        Shim::Step => step as *const u8,
        Shim::Draw => draw as *const u8,
        Shim::DivFault => div_fault as *const u8,
        Shim::IndexFault => index_fault as *const u8,
        Shim::LoopCount => loop_count as *const u8,
        Shim::Push => push as *const u8,
        Shim::StackLen => stack_len as *const u8,
        Shim::StackGet => stack_get as *const u8,
        Shim::Truncate => truncate as *const u8,
        Shim::Store => store as *const u8,
        Shim::WriteSlot => write_slot as *const u8,
        Shim::BindSlot => bind_slot as *const u8,
        Shim::SlotSet => slot_set as *const u8,
        Shim::SlotGet => slot_get as *const u8,
        Shim::Random => random as *const u8,
        Shim::NetCheck => net_check as *const u8,
        Shim::Settle => settle as *const u8,
        Shim::Classify => classify as *const u8,
        Shim::Malformed => malformed as *const u8,
    }
}
