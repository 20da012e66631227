//! The machine-code backend (feature `jit`): skill bodies compiled with
//! Cranelift, once per program, beside the closures (`compile`), giving
//! their results bit for bit.
//!
//! A body is compiled only when `lower` takes every node in it; any other
//! body keeps its closures, and so does a body whose buffers, at run time,
//! are shorter than its code reads (the closures then report the malformed
//! IR as they always do). So what is compiled can grow node by node without
//! changing any result: `tests/it/jit.rs` runs both ways, and the walk,
//! trial by trial, and checks which bodies compiled.
//!
//! `lower` builds the code (safe), `shims` holds the context and the
//! helpers the code calls back into (safe), `native` is the one module that
//! may use `unsafe`: turning finished code into a function, calling it,
//! freeing it, and handing the shims their context.

mod lower;
mod native;
mod shims;

pub use lower::Refused;

use super::runtime::{Interp, Unwind, R};
use crate::check::ir::{Program, SkillImpl};
use crate::source::Span;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, Linkage, Module};

/// How many numbers of each buffer a body's code reads or writes at most.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Need {
    pub(super) world: usize,
    pub(super) locals: usize,
    pub(super) params: usize,
}

/// One compiled body.
pub(super) struct Body {
    entry: native::Entry,
    sites: Vec<Span>,
}

/// The compiled bodies of a program; indices as in `Program::skills`.
pub(crate) struct JitCode {
    skills: Vec<Option<Body>>,
    /// Why each skill body without code was refused (`None`: compiled, or
    /// an automaton).
    refused: Vec<Option<Refused>>,
    /// Holds the code's memory; dropped after `skills` (field order).
    _machine: native::Machine,
}

impl std::fmt::Debug for JitCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JitCode")
            .field("refused", &self.refused)
            .finish_non_exhaustive()
    }
}

impl JitCode {
    /// The code of skill `index`'s body, when it was compiled.
    pub(super) fn skill(&self, index: usize) -> Option<&Body> {
        self.skills.get(index).and_then(Option::as_ref)
    }

    /// Per skill: compiled (`Ok`), or why not (`Err`); automata are `Ok(false)`.
    pub(super) fn report(&self) -> Vec<Result<bool, Refused>> {
        self.skills
            .iter()
            .zip(&self.refused)
            .map(|(s, r)| match (s, r) {
                (Some(_), _) => Ok(true),
                (None, Some(r)) => Err(r.clone()),
                (None, None) => Ok(false),
            })
            .collect()
    }
}

/// A JIT module for the host, or why Cranelift cannot build one here.
fn host_module() -> Result<JITModule, String> {
    let mut flags = settings::builder();
    let set = |f: &mut settings::Builder, k: &str, v: &str| {
        f.set(k, v).map_err(|e| format!("setting {k}: {e}"))
    };
    set(&mut flags, "opt_level", "speed")?;
    set(&mut flags, "use_colocated_libcalls", "false")?;
    set(&mut flags, "is_pic", "false")?;
    let isa = cranelift_native::builder()
        .map_err(|e| format!("this host is not supported: {e}"))?
        .finish(settings::Flags::new(flags))
        .map_err(|e| format!("this host is not supported: {e}"))?;
    let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
    native::symbols(&mut builder);
    Ok(JITModule::new(builder))
}

/// Compiles every skill body of `p` that `lower` takes. `Err`: no code at
/// all (the host is not supported, or Cranelift failed), with the reason.
pub(crate) fn compile(p: &Program) -> Result<JitCode, String> {
    let mut m = host_module()?;
    let mut ids = Vec::new();
    for &s in shims::Shim::ALL {
        let sig = lower::shim_signature(&m, s);
        let id = m
            .declare_function(s.name(), Linkage::Import, &sig)
            .map_err(|e| format!("declaring {}: {e}", s.name()))?;
        ids.push((s, id));
    }
    let imports = lower::Imports { ids };
    let mut ctx = m.make_context();
    let mut defined = Vec::new();
    let mut refused = Vec::new();
    for (k, skill) in p.skills.iter().enumerate() {
        let SkillImpl::Body(body) = &skill.body else {
            refused.push(None);
            continue;
        };
        m.clear_context(&mut ctx);
        ctx.func.signature = lower::entry_signature(&m);
        // A fresh builder context: a refused body leaves its own unfinished.
        let mut fctx = FunctionBuilderContext::new();
        let built = {
            let mut b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
            let mut l = lower::Lower::new(&mut b, &mut m, &imports, p, skill.n_locals as usize);
            let r = l.body(body).map(|()| (l.sites, l.need));
            if r.is_ok() {
                b.seal_all_blocks();
                b.finalize(m.target_config());
            }
            r
        };
        let (sites, need) = match built {
            Ok(x) => x,
            Err(r) => {
                refused.push(Some(r));
                continue;
            }
        };
        let id = m
            .declare_function(&format!("skill{k}"), Linkage::Local, &ctx.func.signature)
            .map_err(|e| format!("declaring skill {k}: {e}"))?;
        if m.define_function(id, &mut ctx).is_err() {
            // Cranelift refused what `lower` built: that body keeps its closures.
            refused.push(Some(Refused("code Cranelift did not accept")));
            continue;
        }
        refused.push(None);
        defined.push((k, id, need, sites));
    }
    m.clear_context(&mut ctx);
    let finished: Vec<_> = defined
        .iter()
        .map(|(_, id, need, _)| (*id, *need))
        .collect();
    let (machine, entries) = native::Machine::finish(m, &finished)?;
    let mut skills: Vec<Option<Body>> = p.skills.iter().map(|_| None).collect();
    for ((k, _, _, sites), entry) in defined.into_iter().zip(entries) {
        skills[k] = Some(Body { entry, sites });
    }
    Ok(JitCode {
        skills,
        refused,
        _machine: machine,
    })
}

/// Runs a compiled skill body in `it`'s frame (entered by the caller): as
/// `compile::skill` would, the number it ended with, if any. `None`: not
/// run (its buffers are shorter than its code reads), for the closures to run.
pub(super) fn run_skill(it: &mut Interp<'_>, body: &Body) -> Option<R<Option<f64>>> {
    let fp = it.fp;
    let world = (it.s.world.as_mut_ptr(), it.s.world.len());
    let frame = it.s.locals.get_mut(fp..)?;
    let locals = (frame.as_mut_ptr(), frame.len());
    let params = (it.params.values.as_ptr(), it.params.values.len());
    let mut cx = shims::Ctx {
        val: 0.0,
        it: &mut *it,
        sites: &body.sites,
    };
    let status = body.entry.call(&mut cx, world, locals, params)?;
    let val = cx.val;
    Some(match status {
        shims::DONE => Ok(Some(val)),
        // As the closures' pushing form: the value stack holds nothing of its own here.
        shims::NONE => Ok(it.s.stack.first().copied()),
        shims::RETURN => {
            it.s.ret.clear();
            it.s.ret.push(val);
            Err(Unwind::Return)
        }
        _ => Err(shims::taken(it)),
    })
}
