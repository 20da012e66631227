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

/// The compiled code of a program; indices as in `Program`.
pub(crate) struct JitCode {
    skills: Vec<Option<Body>>,
    world_init: Option<Body>,
    rejects: Vec<Option<Body>>,
    rewards: Vec<Option<Body>>,
    /// Why each skill body without code was refused (`None`: compiled, or
    /// an automaton).
    refused: Vec<Option<Refused>>,
    /// Holds the code's memory; dropped after the bodies (field order).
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

    /// The code of the world's draw, when it was compiled.
    pub(super) fn world_init(&self) -> Option<&Body> {
        self.world_init.as_ref()
    }

    /// The code of `reject if` clause `index`, when it was compiled.
    pub(super) fn reject(&self, index: usize) -> Option<&Body> {
        self.rejects.get(index).and_then(Option::as_ref)
    }

    /// The code of reward `index`, when it was compiled.
    pub(super) fn reward(&self, index: usize) -> Option<&Body> {
        self.rewards.get(index).and_then(Option::as_ref)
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

    /// Whether the world's draw, each reject and each reward are machine code.
    pub(super) fn report_world(&self) -> (bool, Vec<bool>, Vec<bool>) {
        (
            self.world_init.is_some(),
            self.rejects.iter().map(Option::is_some).collect(),
            self.rewards.iter().map(Option::is_some).collect(),
        )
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

/// What one compiled function computes.
enum Unit<'p> {
    /// A block: a skill body (its outcome, or none), the world's draw.
    Block(&'p crate::check::ir::Block),
    /// A one-number expression: a reject, a reward.
    Value(&'p crate::check::ir::Expr),
}

/// The module being filled, with the shims it imports.
struct Builder {
    m: JITModule,
    imports: lower::Imports,
    ctx: cranelift_codegen::Context,
    defined: Vec<(cranelift_module::FuncId, Need, Vec<Span>)>,
}

impl Builder {
    /// Compiles `unit` (with a frame of `n_locals`): the index of its code
    /// in `defined`, or why it was refused.
    fn unit(&mut self, p: &Program, unit: Unit<'_>, n_locals: u32) -> Result<usize, Refused> {
        self.m.clear_context(&mut self.ctx);
        self.ctx.func.signature = lower::entry_signature(&self.m);
        // A fresh builder context: a refused body leaves its own unfinished.
        let mut fctx = FunctionBuilderContext::new();
        let (sites, need) = {
            let mut b = FunctionBuilder::new(&mut self.ctx.func, &mut fctx);
            let mut l = lower::Lower::new(&mut b, &mut self.m, &self.imports, p, n_locals as usize);
            let r = match unit {
                Unit::Block(body) => l.body(body),
                Unit::Value(e) => l.value(e),
            };
            let r = r.map(|()| (l.sites, l.need));
            if r.is_ok() {
                b.seal_all_blocks();
                b.finalize(self.m.target_config());
            }
            r?
        };
        let name = format!("unit{}", self.defined.len());
        let sig = self.ctx.func.signature.clone();
        let id = self
            .m
            .declare_function(&name, Linkage::Local, &sig)
            .map_err(|_| Refused("a name Cranelift did not accept"))?;
        // Cranelift refusing what `lower` built leaves the unit its closures.
        self.m
            .define_function(id, &mut self.ctx)
            .map_err(|_| Refused("code Cranelift did not accept"))?;
        self.defined.push((id, need, sites));
        Ok(self.defined.len() - 1)
    }
}

/// Compiles every skill body, the world's draw, its rejects and the rewards
/// of `p` that `lower` takes. `Err`: no code at all (the host is not
/// supported, or Cranelift failed), with the reason.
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
    let ctx = m.make_context();
    let mut b = Builder {
        m,
        imports: lower::Imports { ids },
        ctx,
        defined: Vec::new(),
    };
    let mut refused = Vec::new();
    let mut skills = Vec::new();
    for skill in &p.skills {
        let SkillImpl::Body(body) = &skill.body else {
            refused.push(None);
            skills.push(None);
            continue;
        };
        match b.unit(p, Unit::Block(body), skill.n_locals) {
            Ok(k) => {
                refused.push(None);
                skills.push(Some(k));
            }
            Err(r) => {
                refused.push(Some(r));
                skills.push(None);
            }
        }
    }
    let w = &p.world;
    let world_init = b.unit(p, Unit::Block(&w.init), w.n_locals).ok();
    let rejects: Vec<_> = w
        .rejects
        .iter()
        .map(|r| b.unit(p, Unit::Value(r), w.n_locals).ok())
        .collect();
    let rewards: Vec<_> = p
        .rewards
        .iter()
        .map(|r| b.unit(p, Unit::Value(&r.body), r.n_locals).ok())
        .collect();
    let Builder {
        m,
        mut ctx,
        defined,
        ..
    } = b;
    m.clear_context(&mut ctx);
    let finished: Vec<_> = defined.iter().map(|(id, need, _)| (*id, *need)).collect();
    let (machine, entries) = native::Machine::finish(m, &finished)?;
    let mut bodies: Vec<Option<Body>> = defined
        .into_iter()
        .zip(entries)
        .map(|((_, _, sites), entry)| Some(Body { entry, sites }))
        .collect();
    let mut take = |k: Option<usize>| k.and_then(|k| bodies.get_mut(k).and_then(Option::take));
    Ok(JitCode {
        skills: skills.into_iter().map(&mut take).collect(),
        world_init: take(world_init),
        rejects: rejects.into_iter().map(&mut take).collect(),
        rewards: rewards.into_iter().map(&mut take).collect(),
        refused,
        _machine: machine,
    })
}

/// Runs compiled code in `it`'s frame (entered by the caller): as
/// `compile::skill`, `run` or `value` would, the number it ended with, if
/// any. `None`: not run (its buffers are shorter than its code reads), for
/// the closures to run.
pub(super) fn run(it: &mut Interp<'_>, body: &Body) -> Option<R<Option<f64>>> {
    let (status, val) = body.entry.call(it, &body.sites)?;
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
