//! Properties: `property` items resolved where they are used (an `fsa`
//! item's `satisfies` line, an `evolve` item's `satisfies` setting),
//! translated to DFAs (`props::dfa`), and proved on the automata that
//! claim them (`props::product`), a refutation reported with its shortest
//! counterexample. Names resolve in the property's own file; a skill that
//! the automaton never runs is an atom that never holds.

use super::limits::{max_limit, MAX_NESTING, MAX_PROOF_NODES};
use super::resolve::{Checker, ItemRef};
use super::suggest;
use super::{ir, CheckedEvolve, CheckedFsa, SkillTable};
use crate::diag::{Code, Diagnostic};
use crate::fsa::model::state_name;
use crate::fsa::{Fsa, SkillId, SkillSig, Target};
use crate::props::dfa::{translate, MAX_PROPERTY_ATOMS};
use crate::props::{
    prove, Atom, Cmp, Dfa, Ltl, Machine, Nested, Property, TranslateError, Verdict,
};
use crate::source::Span;
use crate::syntax::ast::{self, FormulaKind, LtlBinary, LtlUnary};
use std::collections::{HashMap, HashSet};
use std::sync::Mutex;

/// The transition limit of an automaton without `limit`, as `fsac run` and
/// `fsac eval` use it: its proofs bound traces by this.
pub const DEFAULT_LIMIT: u32 = 30;

/// A property resolved for one use and translated.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedProperty {
    pub name: String,
    /// `warn property`: a refutation is a warning.
    pub warn: bool,
    pub property: Property,
    pub dfa: Dfa,
    /// The property item's formula, for labels.
    pub span: Span,
    /// The formula as written.
    pub text: String,
    /// The property in words (hover, `fsac check --proofs`).
    pub reading: String,
}

/// One property proved on one automaton by `fsac check`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ProofLine {
    pub automaton: String,
    pub property: String,
    /// `holds`, `refuted`, `not proved`, or `monitored` (a property with a
    /// world atom: not proved, `fsac eval` measures its violation rate).
    pub verdict: &'static str,
    /// Product nodes visited.
    pub nodes: usize,
    pub dfa_states: usize,
    /// The automaton's row in the skill table.
    #[serde(skip)]
    pub skill: SkillId,
    /// The property as resolved for this automaton.
    #[serde(skip)]
    pub resolved: CheckedProperty,
}

/// Proves `line`'s property on its automaton again, from `checked` (what
/// `fsac check` did; for the benches). `None` for a monitored property.
pub fn reprove(checked: &super::Checked, line: &ProofLine) -> Option<Verdict> {
    if line.resolved.property.is_monitored() {
        return None;
    }
    let f = checked.fsas.iter().find(|f| f.skill == line.skill)?;
    let sigs = checked.table.signatures();
    let nested = nested_automata(&checked.fsas, sigs.len());
    let machine = Machine {
        top: &f.fsa,
        limit: f.limit.unwrap_or(DEFAULT_LIMIT),
        skills: &sigs,
        nested: &nested,
        max_depth: MAX_NESTING as usize,
    };
    let p = &line.resolved;
    Some(prove(&machine, &p.property, &p.dfa, MAX_PROOF_NODES))
}

/// Where a property is used: what `state` and `exit` atoms mean there.
enum Ctx<'a> {
    Fsa {
        fsa: &'a Fsa,
        sigs: &'a [SkillSig],
    },
    Evolve {
        skills: &'a [SkillId],
    },
    /// A property nothing claims: only what does not depend on an automaton is checked.
    Free,
}

/// Everything resolution needs besides the checker.
struct Env<'a> {
    table: &'a SkillTable,
    index: &'a HashMap<ItemRef, SkillId>,
    fsas: &'a [CheckedFsa],
    sigs: &'a [SkillSig],
}

/// A skill the table does not hold: it never runs, so its atoms never hold.
const ABSENT: SkillId = SkillId(u32::MAX);

impl Checker<'_> {
    /// Resolves and proves every `satisfies` of the automata in `list`, and
    /// resolves the entry file's `evolve` items' (the search enforces those).
    pub(super) fn check_properties(
        &mut self,
        list: &[ItemRef],
        table: &SkillTable,
        index: &HashMap<ItemRef, SkillId>,
        fsas: &[CheckedFsa],
        evolve: &mut [CheckedEvolve],
    ) -> Vec<ProofLine> {
        let sigs = table.signatures();
        let env = Env {
            table,
            index,
            fsas,
            sigs: &sigs,
        };
        let mut reported = HashSet::new();
        let mut proofs = Vec::new();
        // A property resolved for several uses reports a bad name once.
        let before = self.diags.len();
        let nested = nested_automata(fsas, sigs.len());
        for (i, &r) in list.iter().enumerate() {
            let ast::Item::Fsa(item) = self.item(r) else {
                continue;
            };
            if item.satisfies.is_empty() {
                continue;
            }
            let Some(f) = fsas.iter().find(|f| f.skill == SkillId(i as u32)) else {
                continue;
            };
            let machine = Machine {
                top: &f.fsa,
                limit: f.limit.unwrap_or(DEFAULT_LIMIT),
                skills: &sigs,
                nested: &nested,
                max_depth: MAX_NESTING as usize,
            };
            for name in &item.satisfies {
                let ctx = Ctx::Fsa {
                    fsa: &f.fsa,
                    sigs: &sigs,
                };
                let Some(p) = self.use_property(r.file, name, &ctx, &env, &mut reported) else {
                    continue;
                };
                if p.property.is_monitored() {
                    // The abstraction cannot decide a world atom: `fsac eval` monitors it.
                    proofs.push(ProofLine {
                        automaton: f.fsa.name.clone(),
                        property: p.name.clone(),
                        verdict: "monitored",
                        nodes: 0,
                        dfa_states: p.dfa.states(),
                        skill: f.skill,
                        resolved: p,
                    });
                    continue;
                }
                let verdict = prove(&machine, &p.property, &p.dfa, MAX_PROOF_NODES);
                proofs.push(ProofLine {
                    automaton: f.fsa.name.clone(),
                    property: p.name.clone(),
                    verdict: match verdict {
                        Verdict::Holds { .. } => "holds",
                        Verdict::Refuted(_) => "refuted",
                        Verdict::TooLarge { .. } => "not proved",
                    },
                    nodes: match &verdict {
                        Verdict::Holds { nodes } | Verdict::TooLarge { nodes } => *nodes,
                        Verdict::Refuted(_) => 0,
                    },
                    dfa_states: p.dfa.states(),
                    skill: f.skill,
                    resolved: p.clone(),
                });
                if let Some(d) = verdict_diagnostic(&f.fsa.name, &p, &verdict, name.span) {
                    self.report(d);
                }
            }
        }
        // Every property once on its own, so that one nothing uses is checked too.
        for (r, item) in self.all_items() {
            if let ast::Item::Property(p) = item {
                let name = p.name.clone();
                let _ = self.use_property(r.file, &name, &Ctx::Free, &env, &mut reported);
            }
        }
        for e in evolve.iter_mut() {
            let names = e.satisfies.clone();
            let skills = e.skills.clone();
            for name in &names {
                let ctx = Ctx::Evolve { skills: &skills };
                if let Some(p) = self.use_property(0, name, &ctx, &env, &mut reported) {
                    if p.property.is_monitored() {
                        self.report(monitored_in_search(&p, name.span));
                    }
                    e.properties.push(p);
                }
            }
        }
        let mut mine = self.diags.split_off(before);
        let mut kept: Vec<Diagnostic> = Vec::with_capacity(mine.len());
        for d in mine.drain(..) {
            if !kept.contains(&d) {
                kept.push(d);
            }
        }
        self.diags.extend(kept);
        proofs
    }

    /// The property `name` (looked up in `file`), resolved for `ctx`.
    fn use_property(
        &mut self,
        file: usize,
        name: &ast::Ident,
        ctx: &Ctx<'_>,
        env: &Env<'_>,
        reported: &mut HashSet<(Span, Code)>,
    ) -> Option<CheckedProperty> {
        let r = self.expect_item(file, name, "property", |i| {
            matches!(i, ast::Item::Property(_))
        })?;
        let ast::Item::Property(item) = self.item(r) else {
            return None;
        };
        let mut res = Resolve {
            file: r.file,
            name: item.name.clone(),
            atoms: Vec::new(),
            errors: Vec::new(),
            broken: false,
        };
        let formula = res.formula(self, &item.formula, ctx, env);
        let mut ok = res.errors.is_empty() && !res.broken;
        for d in std::mem::take(&mut res.errors) {
            if let Some(s) = d.primary_span() {
                if reported.insert((s, d.code)) {
                    self.report(d);
                }
            }
        }
        if res.atoms.len() > MAX_PROPERTY_ATOMS && ok {
            ok = false;
            let d = Diagnostic::new(
                Code::IllFormedProperty,
                format!(
                    "property `{}` uses {} distinct atoms, more than the {MAX_PROPERTY_ATOMS} a property may",
                    item.name.name,
                    res.atoms.len()
                ),
            )
            .at(item.formula.span, "this formula")
            .with_help("split it into several properties; the automaton reads 2^atoms letters");
            if reported.insert((item.formula.span, d.code)) {
                self.report(d);
            }
        }
        let formula = formula.filter(|_| ok)?;
        let dfa = match translate(&formula, res.atoms.len()) {
            Ok(d) => d,
            Err(e) => {
                let why = match e {
                    TranslateError::TooManyAtoms(n) => format!("{n} atoms are too many"),
                    TranslateError::TooManyStates => format!(
                        "its automaton would have more than {} states",
                        crate::props::dfa::MAX_DFA_STATES
                    ),
                };
                let d = Diagnostic::new(
                    Code::IllFormedProperty,
                    format!("property `{}` cannot be translated: {why}", item.name.name),
                )
                .at(item.formula.span, "this formula")
                .with_help("split it into smaller properties, or use smaller `within` bounds");
                if reported.insert((item.formula.span, d.code)) {
                    self.report(d);
                }
                return None;
            }
        };
        Some(CheckedProperty {
            name: item.name.name.clone(),
            warn: item.warn,
            property: Property {
                name: item.name.name.clone(),
                atoms: res.atoms,
                formula,
            },
            dfa,
            span: item.formula.span,
            text: item.formula.text(),
            reading: reading(&item.formula),
        })
    }
}

/// The automaton each skill of the table stands for, by `SkillId`.
pub(crate) fn nested_automata(fsas: &[CheckedFsa], skills: usize) -> Vec<Option<Nested<'_>>> {
    let mut nested = vec![None; skills];
    for f in fsas {
        if let Some(slot) = nested.get_mut(f.skill.0 as usize) {
            *slot = Some(Nested {
                fsa: &f.fsa,
                limit: f.limit.unwrap_or(u32::MAX),
            });
        }
    }
    nested
}

/// W0476: the search screens bred automata on the abstraction, which cannot
/// decide a world atom; the answer claims the property and `fsac eval`
/// reports its violation rate.
fn monitored_in_search(p: &CheckedProperty, at: Span) -> Diagnostic {
    Diagnostic::new(
        Code::MonitoredNotEnforced,
        format!(
            "the search cannot enforce property `{}`: a `world(...)` atom is not decided before trials",
            p.name
        ),
    )
    .at(at, "not enforced by the search")
    .with_label(p.span, "this property reads the world")
    .with_help("the answer claims it, and `fsac eval` on the answer reports its violation rate; state what the search must keep without world atoms")
}

/// The diagnostic of a verdict (`None` when the property holds).
pub fn verdict_diagnostic(
    automaton: &str,
    p: &CheckedProperty,
    verdict: &Verdict,
    at: Span,
) -> Option<Diagnostic> {
    match verdict {
        Verdict::Holds { .. } => None,
        Verdict::Refuted(cx) => {
            let code = if p.warn {
                Code::PropertyRefutedWarning
            } else {
                Code::PropertyRefuted
            };
            let mut trace = String::from(
                "a shortest trace that violates it (any skill may return any outcome it declares):",
            );
            for l in cx.lines() {
                trace.push_str("\n  ");
                trace.push_str(&l);
            }
            trace.push_str(&format!(
                "\nreplay it in the simulator, to see the world along it: fsac run FILE --name {automaton} --trace --outcomes {}",
                cx.outcomes_arg()
            ));
            Some(
                Diagnostic::new(
                    code,
                    format!("automaton `{automaton}` can violate property `{}`", p.name),
                )
                .at(at, "claimed here")
                .with_label(p.span, format!("this property: {}", p.reading))
                .with_note(trace)
                .with_help(if p.warn {
                    "change the automaton so that no trace does this"
                } else {
                    "change the automaton so that no trace does this, or write `warn property` to report it as a warning"
                }),
            )
        }
        Verdict::TooLarge { nodes } => Some(
            Diagnostic::new(
                Code::PropertyNotProved,
                format!(
                    "property `{}` is not proved on `{automaton}`: the proof would visit more than {nodes} product states",
                    p.name
                ),
            )
            .at(at, "claimed here")
            .with_label(p.span, "this property")
            .with_help("lower the automaton's `limit`, or split the property into smaller ones"),
        ),
    }
}

struct Resolve {
    file: usize,
    /// The property's name (for a world atom's frame diagnostic).
    name: ast::Ident,
    atoms: Vec<Atom>,
    errors: Vec<Diagnostic>,
    /// A world atom did not type-check (its diagnostics are reported).
    broken: bool,
}

impl Resolve {
    fn atom(&mut self, a: Atom) -> Ltl {
        let k = match self.atoms.iter().position(|b| *b == a) {
            Some(k) => k,
            None => {
                self.atoms.push(a);
                self.atoms.len() - 1
            }
        };
        Ltl::Atom(k)
    }

    /// The skill `name` names in the property's file: its table row (or
    /// `ABSENT`) and its outcomes.
    fn skill(
        &mut self,
        c: &mut Checker<'_>,
        name: &ast::Ident,
        env: &Env<'_>,
    ) -> Option<(SkillId, Vec<String>)> {
        let r = c.expect_item(self.file, name, "skill", |i| {
            matches!(i, ast::Item::Skill(_) | ast::Item::Fsa(_))
        })?;
        let outcomes = match c.item(r) {
            ast::Item::Skill(s) => s.outcomes.iter().map(|o| o.name.name.clone()).collect(),
            ast::Item::Fsa(f) => f.outcomes.iter().map(|o| o.name.clone()).collect(),
            _ => Vec::new(),
        };
        let _ = env.table;
        Some((env.index.get(&r).copied().unwrap_or(ABSENT), outcomes))
    }

    /// A `world(EXPR)` atom: EXPR lowered once (by its span) into the
    /// checker's monitor expressions, the atom their index in the program.
    fn world<'f>(&mut self, c: &mut Checker<'f>, e: &'f ast::Expr) -> Ltl {
        let k = match c.monitor_atoms.iter().position(|(s, ..)| *s == e.span) {
            Some(k) => k,
            None => {
                let before = c.diags.len();
                let x = c.lower_world_atom(self.file, e, &self.name);
                let broken = crate::diag::has_errors(&c.diags[before..]);
                c.monitor_atoms.push((e.span, x, broken));
                c.monitor_atoms.len() - 1
            }
        };
        // Broken at its first use: every use leaves the property unresolved.
        self.broken |= c.monitor_atoms[k].2;
        self.atom(Atom::World((c.monitor_base + k) as u32))
    }

    fn formula<'f>(
        &mut self,
        c: &mut Checker<'f>,
        f: &'f ast::Formula,
        ctx: &Ctx<'_>,
        env: &Env<'_>,
    ) -> Option<Ltl> {
        let b = |x: Ltl| Box::new(x);
        Some(match &f.kind {
            FormulaKind::Const(true) => Ltl::True,
            FormulaKind::Const(false) => Ltl::False,
            FormulaKind::Timeout => self.atom(Atom::Timeout),
            FormulaKind::Atom { skill, outcome } => {
                let (id, outcomes) = self.skill(c, skill, env)?;
                match outcome {
                    None => self.atom(Atom::Runs(id)),
                    Some(o) if outcomes.contains(&o.name) => {
                        self.atom(Atom::Outcome(id, o.name.clone()))
                    }
                    Some(o) => {
                        let mut d = Diagnostic::new(
                            Code::PropertyOutcome,
                            format!("skill `{}` has no outcome `{}`", skill.name, o.name),
                        )
                        .at(o.span, "not one of its outcomes")
                        .with_note(format!("its outcomes: {}", outcomes.join(", ")));
                        if let Some(h) =
                            suggest::did_you_mean(&o.name, outcomes.iter().map(String::as_str))
                        {
                            d = d.with_help(h);
                        }
                        self.errors.push(d);
                        return None;
                    }
                }
            }
            FormulaKind::State(path) => return self.state(c, path, f.span, ctx, env),
            FormulaKind::Exit(e) => {
                let exits: Vec<String> = match ctx {
                    Ctx::Fsa { fsa, .. } => fsa.exits.clone(),
                    Ctx::Free => return Some(self.atom(Atom::Exit(e.name.clone()))),
                    Ctx::Evolve { skills } => {
                        let mut v: Vec<String> = Vec::new();
                        for s in skills.iter() {
                            for x in &env.table.skills[s.0 as usize].exits {
                                if !v.contains(x) {
                                    v.push(x.clone());
                                }
                            }
                        }
                        v
                    }
                };
                if !exits.contains(&e.name) {
                    let mut d = Diagnostic::new(
                        Code::PropertyExit,
                        format!("the automaton has no exit `{}`", e.name),
                    )
                    .at(e.span, "not one of its exits")
                    .with_note(format!("its exits: {}", exits.join(", ")));
                    if let Some(h) =
                        suggest::did_you_mean(&e.name, exits.iter().map(String::as_str))
                    {
                        d = d.with_help(h);
                    }
                    self.errors.push(d);
                    return None;
                }
                self.atom(Atom::Exit(e.name.clone()))
            }
            FormulaKind::Step { op, n } => {
                let cmp = match op.as_str() {
                    "<" => Cmp::Lt,
                    "<=" => Cmp::Le,
                    "==" => Cmp::Eq,
                    "!=" => Cmp::Ne,
                    ">=" => Cmp::Ge,
                    _ => Cmp::Gt,
                };
                let v = self.bound(n, 0)?;
                self.atom(Atom::Step(cmp, v))
            }
            FormulaKind::World(e) => self.world(c, e),
            FormulaKind::Paren(inner) => self.formula(c, inner, ctx, env)?,
            FormulaKind::Unary { op, operand } => {
                let x = self.formula(c, operand, ctx, env);
                let k = match op {
                    LtlUnary::Within(n) => Some(self.bound(n, 1)?),
                    _ => None,
                };
                let x = x?;
                match op {
                    LtlUnary::Not => Ltl::Not(b(x)),
                    LtlUnary::Always => Ltl::Always(b(x)),
                    LtlUnary::Eventually => Ltl::Eventually(b(x)),
                    LtlUnary::Never => Ltl::Always(b(Ltl::Not(b(x)))),
                    LtlUnary::Next => Ltl::Next(b(x)),
                    LtlUnary::WeakNext => Ltl::WeakNext(b(x)),
                    LtlUnary::Within(_) => Ltl::Within(k.unwrap_or(1), b(x)),
                }
            }
            FormulaKind::Binary { op, lhs, rhs } => {
                let x = self.formula(c, lhs, ctx, env);
                let y = self.formula(c, rhs, ctx, env);
                let (x, y) = (x?, y?);
                match op {
                    LtlBinary::And => Ltl::And(b(x), b(y)),
                    LtlBinary::Or => Ltl::Or(b(x), b(y)),
                    LtlBinary::Implies => Ltl::Implies(b(x), b(y)),
                    LtlBinary::Until => Ltl::Until(b(x), b(y)),
                    LtlBinary::Before => Ltl::Before(b(x), b(y)),
                }
            }
        })
    }

    /// A whole number for `within` or `step`, at least `min` and at most the largest limit.
    fn bound(&mut self, n: &ast::Num, min: u32) -> Option<u32> {
        let max = max_limit();
        match n.text.parse::<u64>() {
            Ok(v) if v >= u64::from(min) && v <= u64::from(max) => Some(v as u32),
            _ => {
                self.errors.push(
                    Diagnostic::new(
                        Code::IllFormedProperty,
                        format!("`{}` is not a bound between {min} and {max}", n.text),
                    )
                    .at(n.span, "out of range")
                    .with_help(format!(
                        "a `within` bound is at least 1; steps and bounds are at most the largest `limit`, {max}"
                    )),
                );
                None
            }
        }
    }

    fn state(
        &mut self,
        c: &mut Checker<'_>,
        path: &[ast::Ident],
        span: Span,
        ctx: &Ctx<'_>,
        env: &Env<'_>,
    ) -> Option<Ltl> {
        let (auto, fsa, name) = match (path, ctx) {
            ([s], Ctx::Fsa { fsa, .. }) => (None, *fsa, s),
            ([_], Ctx::Evolve { .. }) => {
                self.errors.push(
                    Diagnostic::new(
                        Code::PropertyState,
                        "a property an `evolve` item enforces cannot name the evolved automaton's states",
                    )
                    .at(span, "evolved states have no fixed names")
                    .with_help("name skills (`Grasp`), outcomes (`Grasp.failure`) or states of a nested automaton (`state Explorer.S`)"),
                );
                return None;
            }
            ([_], Ctx::Free) => {
                return Some(self.atom(Atom::State {
                    automaton: None,
                    state: u32::MAX,
                }))
            }
            ([a, s], _) => {
                let r = c.expect_item(self.file, a, "automaton", |i| {
                    matches!(i, ast::Item::Fsa(_))
                })?;
                let id = env.index.get(&r).copied();
                let Some(f) = env.fsas.iter().find(|f| Some(f.skill) == id) else {
                    // Not run by this automaton at all: the state is never entered.
                    return Some(self.atom(Atom::State {
                        automaton: Some(ABSENT),
                        state: 0,
                    }));
                };
                (id, &f.fsa, s)
            }
            _ => return None,
        };
        let sigs = match ctx {
            Ctx::Fsa { sigs, .. } => sigs,
            Ctx::Evolve { .. } | Ctx::Free => env.sigs,
        };
        let names: Vec<String> = (0..fsa.states.len())
            .map(|i| state_name(fsa, i, sigs))
            .collect();
        match names.iter().position(|n| *n == name.name) {
            Some(i) => Some(self.atom(Atom::State {
                automaton: auto,
                state: i as u32,
            })),
            None => {
                let mut d = Diagnostic::new(
                    Code::PropertyState,
                    format!("automaton `{}` has no state `{}`", fsa.name, name.name),
                )
                .at(name.span, "not one of its states");
                if let Some(h) = suggest::did_you_mean(&name.name, names.iter().map(String::as_str))
                {
                    d = d.with_help(h);
                }
                self.errors.push(d);
                None
            }
        }
    }
}

/// A formula in words: what the hover and the proofs show. Binary
/// operands that are themselves binary are bracketed.
pub fn reading(f: &ast::Formula) -> String {
    fn inner(f: &ast::Formula) -> String {
        match &f.kind {
            FormulaKind::Binary { .. } => format!("({})", reading(f)),
            FormulaKind::Paren(x) => inner(x),
            _ => reading(f),
        }
    }
    match &f.kind {
        FormulaKind::Const(true) => "true".into(),
        FormulaKind::Const(false) => "false".into(),
        FormulaKind::Timeout => "the trial stops at its transition limit".into(),
        FormulaKind::Atom {
            skill,
            outcome: None,
        } => format!("`{}` runs", skill.name),
        FormulaKind::Atom {
            skill,
            outcome: Some(o),
        } => format!("`{}` returns `{}`", skill.name, o.name),
        FormulaKind::State(path) => {
            let names: Vec<&str> = path.iter().map(|i| i.name.as_str()).collect();
            format!("state `{}` is entered", names.join("."))
        }
        FormulaKind::Exit(e) => format!("the trial ends with exit `{}`", e.name),
        FormulaKind::World(e) => format!("`{}` holds in the world", crate::syntax::expr_text(e)),
        FormulaKind::Step { op, n } => {
            let rel = match op.as_str() {
                "<" => "below",
                "<=" => "at most",
                "==" => "exactly",
                "!=" => "not",
                ">=" => "at least",
                _ => "above",
            };
            format!("the step number is {rel} {}", n.text)
        }
        FormulaKind::Paren(x) => reading(x),
        FormulaKind::Unary { op, operand } => {
            let x = inner(operand);
            match op {
                LtlUnary::Not => format!("not: {x}"),
                LtlUnary::Always => format!("at every step, {x}"),
                LtlUnary::Eventually => format!("at some step, {x}"),
                LtlUnary::Never => format!("at no step, {x}"),
                LtlUnary::Next => format!("there is a next step, and there {x}"),
                LtlUnary::WeakNext => format!("at the next step, if there is one, {x}"),
                LtlUnary::Within(n) => format!("within {} steps from here, {x}", n.text),
            }
        }
        FormulaKind::Binary { op, lhs, rhs } => {
            let (a, c) = (inner(lhs), inner(rhs));
            match op {
                LtlBinary::And => format!("{a}, and {c}"),
                LtlBinary::Or => format!("{a}, or {c}"),
                LtlBinary::Implies => format!("if {a}, then {c}"),
                LtlBinary::Until => format!("{a} at every step until {c} (which must happen)"),
                LtlBinary::Before => format!("not before {a}: {c}"),
            }
        }
    }
}

/// The properties a search enforces, ready to prove on the automata it
/// breeds (`sim::Simulation::with_properties`): every skill's signature and
/// the automata skills stand for, taken from the program once.
#[derive(Debug)]
pub struct PropertyGuard {
    properties: Vec<CheckedProperty>,
    sigs: Vec<SkillSig>,
    nested: Vec<Option<(Fsa, u32)>>,
    limit: u32,
    /// Verdicts by [`structure_key`]: a child that differs from its parent
    /// only in parameters, or in states it cannot reach, is not proved again.
    admitted: Mutex<HashMap<Vec<u32>, bool>>,
}

/// Verdicts kept at most; past it the memo starts again (its hits come from
/// parents and children of the last generations).
const MAX_MEMO: usize = 50_000;

/// What a proof on `fsa` depends on: its start, and its states reachable
/// from it (each by its index and number, with its skill and transitions), in the
/// order a walk from the start meets them. Parameters and unreachable
/// states are left out: no atom reads them, and no trace visits them.
pub fn structure_key(fsa: &Fsa) -> Vec<u32> {
    let n = fsa.states.len();
    let mut seen = vec![false; n];
    let mut order = Vec::new();
    let mut key = vec![fsa.start, n as u32];
    if (fsa.start as usize) < n {
        seen[fsa.start as usize] = true;
        order.push(fsa.start as usize);
    }
    let mut i = 0;
    while let Some(&at) = order.get(i) {
        i += 1;
        let st = &fsa.states[at];
        key.extend([at as u32, st.number, st.skill.0, st.next.len() as u32]);
        for t in &st.next {
            match *t {
                Target::State(to) => {
                    key.push(to << 1);
                    if let Some(s) = seen.get_mut(to as usize).filter(|s| !**s) {
                        *s = true;
                        order.push(to as usize);
                    }
                }
                Target::Exit(x) => key.push((x << 1) | 1),
            }
        }
    }
    key
}

impl PropertyGuard {
    /// `limit`: the transition limit the search's trials run with.
    pub fn new(program: &ir::Program, properties: &[CheckedProperty], limit: u32) -> PropertyGuard {
        let name = |o: &ir::OutcomeId| {
            program
                .outcomes
                .get(o.0 as usize)
                .cloned()
                .unwrap_or_default()
        };
        let sigs = program
            .skills
            .iter()
            .enumerate()
            .map(|(i, s)| SkillSig {
                id: SkillId(i as u32),
                name: s.name.clone(),
                params: s
                    .params
                    .iter()
                    .map(|p| (p.name.clone(), p.kind.clone()))
                    .collect(),
                wired: s.wired.iter().map(name).collect(),
                exits: s.exits.iter().map(name).collect(),
            })
            .collect();
        let nested = program
            .skills
            .iter()
            .map(|s| match s.body {
                ir::SkillImpl::Automaton(i) => program
                    .automata
                    .get(i as usize)
                    .map(|a| (a.fsa.clone(), a.limit.unwrap_or(u32::MAX))),
                ir::SkillImpl::Body(_) => None,
            })
            .collect();
        PropertyGuard {
            properties: properties.to_vec(),
            sigs,
            nested,
            limit,
            admitted: Mutex::new(HashMap::new()),
        }
    }

    /// Whether `fsa` satisfies every property not marked `warn` (what
    /// [`PropertyGuard::violation`] says, remembered by structure).
    pub fn admits(&self, fsa: &Fsa) -> bool {
        let key = structure_key(fsa);
        // A poisoned lock only means another thread panicked; the map is whole.
        let memo = |m: &Mutex<HashMap<Vec<u32>, bool>>| {
            m.lock()
                .unwrap_or_else(|e| e.into_inner())
                .get(&key)
                .copied()
        };
        if let Some(ok) = memo(&self.admitted) {
            return ok;
        }
        let ok = self.violation(fsa).is_none();
        let mut map = self.admitted.lock().unwrap_or_else(|e| e.into_inner());
        if map.len() >= MAX_MEMO {
            map.clear();
        }
        map.insert(key, ok);
        ok
    }

    pub fn properties(&self) -> &[CheckedProperty] {
        &self.properties
    }

    /// The first property (not marked `warn`) `fsa` violates, with the verdict
    /// (a refutation, or a proof too large to finish); `None` when it
    /// satisfies them all.
    pub fn violation(&self, fsa: &Fsa) -> Option<(&CheckedProperty, Verdict)> {
        let nested: Vec<Option<Nested<'_>>> = self
            .nested
            .iter()
            .map(|n| n.as_ref().map(|(fsa, limit)| Nested { fsa, limit: *limit }))
            .collect();
        let machine = Machine {
            top: fsa,
            limit: self.limit,
            skills: &self.sigs,
            nested: &nested,
            max_depth: MAX_NESTING as usize,
        };
        // A monitored property (a world atom) cannot be screened before
        // trials: the search does not enforce it.
        let screened = self.properties.iter();
        let mut screened = screened.filter(|p| !p.warn && !p.property.is_monitored());
        screened.find_map(|p| {
            let v = prove(&machine, &p.property, &p.dfa, MAX_PROOF_NODES);
            (!matches!(v, Verdict::Holds { .. })).then_some((p, v))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fsa::State;

    fn state(number: u32, skill: u32, value: f64, next: Vec<Target>) -> State {
        State {
            number,
            skill: SkillId(skill),
            values: vec![value],
            next,
            name: None,
        }
    }

    fn fsa(states: Vec<State>) -> Fsa {
        Fsa {
            name: "A".into(),
            exits: vec!["success".into()],
            start: 0,
            states,
        }
    }

    #[test]
    fn the_structure_key_ignores_parameters_and_unreachable_states() {
        let base = || {
            vec![
                state(1, 0, 0.5, vec![Target::State(1), Target::Exit(0)]),
                state(2, 1, 0.1, vec![Target::State(0)]),
                state(3, 1, 0.2, vec![Target::State(2)]),
            ]
        };
        let key = structure_key(&fsa(base()));
        let mut other = base();
        other[0].values = vec![0.9];
        other[2] = state(3, 0, 0.7, vec![Target::Exit(0), Target::Exit(0)]);
        assert_eq!(structure_key(&fsa(other)), key);
        // A transition, a skill, a start: another structure.
        let mut moved = base();
        moved[1].next = vec![Target::State(2)];
        assert_ne!(structure_key(&fsa(moved)), key);
        let mut skill = base();
        skill[1].skill = SkillId(0);
        assert_ne!(structure_key(&fsa(skill)), key);
        let mut start = fsa(base());
        start.start = 1;
        assert_ne!(structure_key(&start), key);
        // An exit is not a state of the same index.
        let mut exit = base();
        exit[1].next = vec![Target::Exit(0)];
        assert_ne!(structure_key(&fsa(exit)), key);
    }
}
