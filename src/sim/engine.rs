//! The engine: a checked program made ready to run ([`Executable`]: small
//! calls inlined, bodies compiled to closures, nested automata bound), and
//! its entry points, the only ways into a program's code: draw a world, run
//! a skill body, score a reward. Which executor runs them (the closures, or
//! with the `reference` feature the tree walk) is decided here and nowhere
//! else.

use super::bind::{PreparedFsa, RunOptions};
use super::compile::{self, compile, Code, SplitSkill};
use super::runtime::{
    is_whole_below, malformed, missing, unwrap_fault, Fault, Interp, Scratch, Unwind,
    MAX_WORLD_ATTEMPTS, R,
};
use crate::check::ir::{OutcomeId, Program, SkillImpl};
use crate::diag::Code as ErrCode;
use crate::fsa::Fsa;
use crate::rng::Rng;
use std::any::Any;

/// The tree walk's result where the program is walked (feature
/// `reference`); elsewhere every program has code, so a missing one is
/// malformed.
macro_rules! walk {
    ($walked:expr, $span:expr) => {{
        #[cfg(feature = "reference")]
        {
            let _ = $span;
            $walked
        }
        #[cfg(not(feature = "reference"))]
        {
            malformed($span, "a program without compiled code")
        }
    }};
}

/// A checked program made ready to run: small calls inlined, compiled to
/// closures once, and the automata it uses as skills prepared once. Every
/// run of an automaton over the program goes through one of these.
pub struct Executable {
    pub(super) program: Program,
    pub(super) code: EngineCode,
    /// The bodies compiled to machine code (`sim::jit`), run instead of
    /// their closures; `None` with `Engine::Closures` or when none could be.
    #[cfg(feature = "jit")]
    pub(super) jit: Option<super::jit::JitCode>,
    /// Why the machine code was not built, when it was asked for.
    pub(super) jit_note: Option<String>,
    /// `SkillImpl::Automaton(i)` runs `automata[i]`.
    pub(super) automata: Vec<PreparedFsa>,
}

pub(super) enum EngineCode {
    Compiled(Code),
    #[cfg(feature = "reference")]
    Walk,
}

impl std::fmt::Debug for Executable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executable")
            .field("skills", &self.program.skills.len())
            .field("automata", &self.automata.len())
            .finish_non_exhaustive()
    }
}

/// Which code runs the skill bodies. Both give the same results, bit for
/// bit, so the choice is the process's (`--engine`), as the thread count is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// Machine code where the host and the body allow it (`sim::jit`),
    /// closures elsewhere.
    Jit,
    /// The closures only (`sim::compile`).
    Closures,
}

/// The engine [`Executable::new`] uses: 0 `Jit`, 1 `Closures`.
static CURRENT: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

impl Engine {
    /// The engine executables of this process are built with (`Jit` unless set).
    pub fn current() -> Engine {
        match CURRENT.load(std::sync::atomic::Ordering::Relaxed) {
            0 => Engine::Jit,
            _ => Engine::Closures,
        }
    }

    /// Chooses the engine of the executables built from now on (`--engine`);
    /// no result depends on it.
    pub fn set_current(engine: Engine) {
        let v = u8::from(engine == Engine::Closures);
        CURRENT.store(v, std::sync::atomic::Ordering::Relaxed);
    }

    /// Reads `jit` or `closures`.
    pub fn parse(text: &str) -> Option<Engine> {
        match text {
            "jit" => Some(Engine::Jit),
            "closures" => Some(Engine::Closures),
            _ => None,
        }
    }
}

impl Executable {
    /// Inlines small calls (`sim::inline`), compiles the program
    /// (`sim::compile`, and `sim::jit` where it can) and prepares its nested
    /// automata; none of it changes any result.
    pub fn new(program: Program) -> Executable {
        Executable::with_engine(program, Engine::current())
    }

    /// As [`Executable::new`], with the bodies run by `engine`'s code.
    pub fn with_engine(mut program: Program, engine: Engine) -> Executable {
        super::inline::inline_calls(&mut program);
        let code = compile(&program);
        let mut exe = Executable::with_code(program, EngineCode::Compiled(code));
        if engine == Engine::Jit {
            exe.build_jit();
        }
        exe
    }

    #[cfg(feature = "jit")]
    fn build_jit(&mut self) {
        match super::jit::compile(&self.program) {
            Ok(j) => self.jit = Some(j),
            Err(e) => {
                self.jit_note = Some(format!("machine code not built ({e}); running closures"))
            }
        }
    }

    /// A build without the backend has the closures only, as it was built
    /// to: nothing to note on every command.
    #[cfg(not(feature = "jit"))]
    fn build_jit(&mut self) {}

    /// Why the machine code asked for was not built (one line), if it was not.
    pub fn jit_note(&self) -> Option<&str> {
        self.jit_note.as_deref()
    }

    /// Whether the world's draw, each of its `reject if` clauses and each
    /// reward (`Program::rewards`) run as machine code.
    pub fn jit_report_world(&self) -> (bool, Vec<bool>, Vec<bool>) {
        #[cfg(feature = "jit")]
        if let Some(j) = &self.jit {
            return j.report_world();
        }
        let p = &self.program;
        (
            false,
            p.world.rejects.iter().map(|_| false).collect(),
            p.rewards.iter().map(|_| false).collect(),
        )
    }

    /// Per skill of the program: whether its body runs as machine code
    /// (`Ok(true)`), runs as closures because the engine or the host gave no
    /// machine code (`Ok(false)`, and automata), or why `sim::jit` refused
    /// it (`Err`).
    pub fn jit_report(&self) -> Vec<Result<bool, String>> {
        #[cfg(feature = "jit")]
        if let Some(j) = &self.jit {
            return j
                .report()
                .into_iter()
                .map(|r| r.map_err(|e| e.0.to_string()))
                .collect();
        }
        self.program.skills.iter().map(|_| Ok(false)).collect()
    }

    /// The same program run by the reference tree walk, exactly as given (not
    /// inlined): the oracle the tests and the engine bench compare with.
    #[cfg(feature = "reference")]
    pub fn walking_the_tree(program: Program) -> Executable {
        Executable::with_code(program, EngineCode::Walk)
    }

    fn with_code(program: Program, code: EngineCode) -> Executable {
        let automata = program
            .automata
            .iter()
            .map(|a| {
                let options = RunOptions {
                    limit: a.limit.unwrap_or(u32::MAX),
                    reward: None,
                };
                PreparedFsa::bind(&program, &a.fsa, options)
            })
            .collect();
        Executable {
            program,
            code,
            #[cfg(feature = "jit")]
            jit: None,
            jit_note: None,
            automata,
        }
    }

    #[inline]
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// The prepared automaton `SkillImpl::Automaton(i)` runs.
    pub fn automaton(&self, i: u32) -> Option<&PreparedFsa> {
        self.automata.get(i as usize)
    }

    /// An evaluation context on this program's executor (tests and tools:
    /// draw a world, run one skill).
    #[inline]
    pub fn interp<'a>(&'a self, scratch: &'a mut Scratch, rng: &'a mut Rng) -> Interp<'a> {
        let code: Option<&(dyn Any + Send + Sync)> = match &self.code {
            EngineCode::Compiled(c) => Some(c),
            #[cfg(feature = "reference")]
            EngineCode::Walk => None,
        };
        let it = Interp::new(&self.program, code, scratch, rng);
        #[cfg(feature = "jit")]
        let it = match &self.jit {
            Some(j) => it.with_jit(j),
            None => it,
        };
        it
    }

    /// The cut body of skill `skill` (`sim::lockstep`), when it has one.
    pub(super) fn split(&self, skill: usize) -> Option<&SplitSkill> {
        match &self.code {
            EngineCode::Compiled(c) => c.split.get(skill).and_then(Option::as_ref),
            #[cfg(feature = "reference")]
            EngineCode::Walk => None,
        }
    }

    /// Binds `fsa` to this program to run trials of it.
    pub fn prepare(&self, fsa: &Fsa, options: RunOptions) -> PreparedFsa {
        PreparedFsa::bind(&self.program, fsa, options)
    }
}

impl PreparedFsa {
    /// Binds `fsa` to `exe`'s program: `SkillId(k)` is `program.skills[k]`
    /// and the endings are `fsa.exits` (the same as [`Executable::prepare`]).
    pub fn new(exe: &Executable, fsa: &Fsa, options: RunOptions) -> PreparedFsa {
        exe.prepare(fsa, options)
    }
}

impl<'a> Interp<'a> {
    /// The closures of the program being run; `None` when it is walked.
    fn compiled(&self) -> Option<&'a Code> {
        self.code.and_then(|c| c.downcast_ref::<Code>())
    }

    /// The machine code of the program being run, if it has any.
    #[cfg(feature = "jit")]
    fn jitted(&self) -> Option<&'a super::jit::JitCode> {
        self.jit
            .and_then(|c| c.downcast_ref::<super::jit::JitCode>())
    }

    /// The value of the compiled expression `pick` chooses (a reject, a
    /// reward), when there is one and it ran.
    #[cfg(feature = "jit")]
    fn jit_value(
        &mut self,
        pick: impl FnOnce(&'a super::jit::JitCode) -> Option<&'a super::jit::Body>,
    ) -> Option<R<f64>> {
        let body = self.jitted().and_then(pick)?;
        super::jit::run(self, body).map(|r| {
            r.and_then(|v| match v {
                Some(v) => Ok(v),
                None => malformed(
                    crate::source::Span::DETACHED,
                    "compiled value without a number",
                ),
            })
        })
    }

    /// Draws the world into `scratch.world`: runs `World::init`, then the
    /// rejects, redrawing the whole world while one is true, at most
    /// `MAX_WORLD_ATTEMPTS` times (then E0601 naming the last rejecting clause).
    pub fn draw_world(&mut self) -> Result<(), Fault> {
        let program = self.program;
        let world = &program.world;
        let mut last = 0usize;
        for _ in 0..MAX_WORLD_ATTEMPTS {
            self.enter_top_frame(world.n_locals);
            self.s.world.clear();
            self.s.world.resize(world.width as usize, 0.0);
            #[cfg(feature = "jit")]
            let jitted = self.jitted().and_then(|j| j.world_init());
            #[cfg(feature = "jit")]
            let ran = jitted.and_then(|body| super::jit::run(self, body));
            #[cfg(not(feature = "jit"))]
            let ran: Option<R<Option<f64>>> = None;
            let drawn = match (ran, self.compiled()) {
                (Some(r), _) => r.map(|_| ()),
                (None, Some(c)) => compile::run(self, &c.world_init),
                (None, None) => walk!(self.block(&world.init), world.span),
            };
            match drawn {
                Ok(()) => {}
                Err(Unwind::Return) => {
                    return Err(Fault::new(
                        ErrCode::MalformedIr,
                        world.span,
                        "`return` in a world",
                    ))
                }
                Err(u) => return Err(unwrap_fault(u, world.span)),
            }
            let mut rejected = None;
            for (k, r) in world.rejects.iter().enumerate() {
                #[cfg(feature = "jit")]
                let jv = self.jit_value(|j| j.reject(k));
                #[cfg(not(feature = "jit"))]
                let jv: Option<R<f64>> = None;
                let v = match (jv, self.compiled()) {
                    (Some(v), _) => v,
                    (None, Some(c)) => match c.rejects.get(k) {
                        Some(f) => compile::value(self, f),
                        None => malformed(r.span, "a reject without code"),
                    },
                    (None, None) => walk!(self.scalar(r), r.span),
                };
                match v {
                    Ok(v) if v != 0.0 => {
                        rejected = Some(k);
                        break;
                    }
                    Ok(_) => {}
                    Err(e) => return Err(unwrap_fault(e, r.span)),
                }
            }
            match rejected {
                None => return Ok(()),
                Some(k) => last = k,
            }
        }
        let span = world.rejects.get(last).map_or(world.span, |r| r.span);
        Err(Fault::new(
            ErrCode::RejectExhausted,
            span,
            format!(
                "all {MAX_WORLD_ATTEMPTS} draws of world `{}` were rejected (this `reject if` rejected the last one)",
                world.name
            ),
        ))
    }

    /// Runs the body of `program.skills[index]` once; the outcome it
    /// returns, or a fault.
    pub fn run_skill(&mut self, index: usize) -> Result<OutcomeId, Fault> {
        let program = self.program;
        let Some(skill) = program.skills.get(index) else {
            return Err(missing("skill", index));
        };
        let body = match &skill.body {
            SkillImpl::Body(b) => b,
            SkillImpl::Automaton(_) => {
                return Err(Fault::new(
                    ErrCode::NotRunnable,
                    skill.span,
                    format!(
                        "skill `{}` is an automaton; it runs only as a state of another automaton",
                        skill.name
                    ),
                ))
            }
        };
        self.enter_top_frame(skill.n_locals);
        #[cfg(feature = "jit")]
        if let Some(body) = self.jitted().and_then(|j| j.skill(index)) {
            if let Some(ran) = super::jit::run(self, body) {
                return self.skill_outcome(index, ran);
            }
        }
        let ran = match self.compiled() {
            Some(c) => match c.skills.get(index) {
                Some(Some(code)) => compile::skill(self, code),
                _ => malformed(body.span, "a skill body without code"),
            },
            None => walk!(
                self.block(body).map(|()| self.s.stack.first().copied()),
                body.span
            ),
        };
        self.skill_outcome(index, ran)
    }

    /// The outcome of skill `index` whose body ended with `ran`: its value,
    /// or the value of a `return`; anything else is a fault at the body.
    pub(super) fn skill_outcome(
        &self,
        index: usize,
        ran: R<Option<f64>>,
    ) -> Result<OutcomeId, Fault> {
        let program = self.program;
        let Some(skill) = program.skills.get(index) else {
            return Err(missing("skill", index));
        };
        let span = match &skill.body {
            SkillImpl::Body(b) => b.span,
            SkillImpl::Automaton(_) => skill.span,
        };
        let value = match ran {
            Ok(v) => v,
            Err(Unwind::Return) => self.s.ret.first().copied(),
            Err(u) => return Err(unwrap_fault(u, span)),
        };
        match value {
            Some(v) if is_whole_below(v, self.program.outcomes.len() as f64) => {
                Ok(OutcomeId(v as u32))
            }
            _ => Err(Fault::new(
                ErrCode::MalformedIr,
                span,
                format!(
                    "internal error: skill `{}` did not end with an outcome",
                    skill.name
                ),
            )),
        }
    }

    /// Evaluates a reward on the current world: `ending` is the outcome id the
    /// trial ended with (`Ending`), `transitions` the skill executions.
    pub fn reward(
        &mut self,
        index: usize,
        ending: OutcomeId,
        transitions: u32,
    ) -> Result<f64, Fault> {
        let program = self.program;
        let Some(reward) = program.rewards.get(index) else {
            return Err(missing("reward", index));
        };
        self.ending = ending.0 as f64;
        self.transitions = transitions as f64;
        self.enter_top_frame(reward.n_locals);
        #[cfg(feature = "jit")]
        let jv = self.jit_value(|j| j.reward(index));
        #[cfg(not(feature = "jit"))]
        let jv: Option<R<f64>> = None;
        let v = match (jv, self.compiled()) {
            (Some(v), _) => v,
            (None, Some(c)) => match c.rewards.get(index) {
                Some(f) => compile::value(self, f),
                None => malformed(reward.span, "a reward without code"),
            },
            (None, None) => walk!(self.scalar(&reward.body), reward.span),
        };
        let v = match v {
            Ok(v) => v,
            Err(e) => return Err(unwrap_fault(e, reward.span)),
        };
        if !v.is_finite() {
            return Err(Fault::new(
                ErrCode::NonFiniteValue,
                reward.span,
                format!("reward `{}` is {v}, not a finite number", reward.name),
            ));
        }
        Ok(v)
    }

    /// A property's `world(...)` atom (`Program::rewards[index]`, role
    /// `Monitor`) on the world as it is: whether it holds (`sim::monitor`).
    pub fn world_atom(&mut self, index: usize) -> Result<bool, Fault> {
        // Its body reads neither `exit` nor `transitions` (`Mode::Monitor`).
        self.reward(index, OutcomeId(u32::MAX), 0).map(|v| v != 0.0)
    }
}
