//! `fsac evolve --from`: the automata that seed a search's first generation.
//! Each file is read and checked as any other, then every automaton it
//! declares is fitted to the `evolve` item's skills by name: each state's
//! skill, outcome and parameter that does not fit is a diagnostic at its
//! span (E0580), all before the search starts.

use super::load::checked_reading;
use super::Status;
use crate::check::{Checked, CheckedFsa};
use crate::diag::{Code, Diagnostic};
use crate::evolve::{Genome, Problem, Shape};
use crate::fsa::{self, Fsa, ParamKind, SkillSig, State, Target};
use crate::sim::Simulation;
use crate::source::Span;
use crate::syntax::ast;
use std::path::PathBuf;

/// The genomes of every automaton the files declare, in file order; on any
/// diagnostic, prints them all and fails with exit 1.
pub fn read(paths: &[PathBuf], problem: &Simulation, color: bool) -> Result<Vec<Genome>, Status> {
    let mut genomes = Vec::new();
    let mut failed = false;
    for path in paths {
        let (checked, _, _) = checked_reading(path, color)?;
        let entry = checked.sources.iter().next().map(|(id, _)| id);
        let own: Vec<&CheckedFsa> = checked
            .fsas
            .iter()
            .filter(|f| Some(f.span.source) == entry)
            .collect();
        if own.is_empty() {
            eprintln!(
                "error: `{}` declares no `fsa` item to start from",
                path.display()
            );
            return Err(Status::Problems);
        }
        let mut diagnostics = Vec::new();
        for f in own {
            match fit(&checked, f, problem) {
                Ok(g) => genomes.push(g),
                Err(d) => diagnostics.extend(d),
            }
        }
        if !diagnostics.is_empty() {
            let options = super::render_options(color);
            let shown = crate::diag::render::render_all(&diagnostics, &checked.sources, options);
            eprintln!("{shown}");
            failed = true;
        }
    }
    if failed {
        eprintln!("error: `--from` automata must fit the `evolve` item's skills (above)");
        return Err(Status::Problems);
    }
    Ok(genomes)
}

/// The automaton as a genome of the search, or why it does not fit.
pub fn fit(
    checked: &Checked,
    f: &CheckedFsa,
    problem: &Simulation,
) -> Result<Genome, Vec<Diagnostic>> {
    let theirs = checked.table.signatures();
    let ours = problem.skills();
    let item = checked.entry_tree.as_ref().and_then(|t| {
        t.items.iter().find_map(|i| match i {
            ast::Item::Fsa(a) if a.name.name == f.fsa.name => Some(a),
            _ => None,
        })
    });
    let head = item.map_or(f.span, |a| a.name.span);
    let mut diags = Vec::new();
    if f.fsa.exits != problem.exits() {
        diags.push(
            Diagnostic::new(
                Code::SeedDoesNotFit,
                format!(
                    "`{}` ends with {}, the search's automata with {}",
                    f.fsa.name,
                    names(&f.fsa.exits),
                    names(problem.exits())
                ),
            )
            .at(head, "its exit outcomes")
            .with_help("seed a search with automata of the same exits (`fsa Name -> exit, ...`)"),
        );
    }
    let view = fsa::View::new(&f.fsa, &theirs);
    let mut states = Vec::with_capacity(f.fsa.states.len());
    for (i, state) in f.fsa.states.iter().enumerate() {
        let name = fsa::model::state_name(&f.fsa, i, &theirs);
        let decl = item.and_then(|a| a.states.iter().find(|s| s.name.name == name));
        let fitted = Fitting {
            sig: &theirs[state.skill.0 as usize],
            state,
            params: &view.states[i].params,
            decl,
            span: decl.map_or(f.span, |d| d.span),
            exits: &f.fsa.exits,
        }
        .into(ours);
        match fitted {
            Ok(s) => states.push(s),
            Err(d) => diags.extend(d),
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let fitted = Fsa {
        name: f.fsa.name.clone(),
        exits: problem.exits().to_vec(),
        start: f.fsa.start,
        states,
    };
    // A seed must keep the spec's properties, as every automaton the search keeps does.
    if let Some((p, _)) = problem.violation(&fitted) {
        return Err(vec![Diagnostic::new(
            Code::SeedDoesNotFit,
            format!(
                "`{}` does not satisfy the property `{}` the search keeps",
                f.fsa.name, p.name
            ),
        )
        .at(head, "this automaton")
        .with_help(format!(
            "`fsac check` on a copy that claims it (`satisfies {}`) prints the counterexample",
            p.name
        ))]);
    }
    let shape = Shape::from_skills(ours);
    let genome = Genome::from_fsa(&fitted, &shape)
        .and_then(|g| g.check(&shape, false).map(|()| g))
        .map_err(|e| {
            vec![Diagnostic::new(
                Code::SeedDoesNotFit,
                format!("`{}` cannot seed the search: {e}", f.fsa.name),
            )
            .at(head, "this automaton")]
        })?;
    Ok(genome)
}

/// One state of a `--from` automaton, to be fitted to the search's skills.
struct Fitting<'a> {
    /// Its skill as the file declares it.
    sig: &'a SkillSig,
    state: &'a State,
    /// Its parameters as the file gives them, through the one view.
    params: &'a [fsa::view::Param],
    decl: Option<&'a ast::StateDecl>,
    span: Span,
    exits: &'a [String],
}

impl Fitting<'_> {
    /// The state with the search's skill row, outcome order and parameter values.
    fn into(self, ours: &[SkillSig]) -> Result<State, Vec<Diagnostic>> {
        let skill_span = self.decl.map_or(self.span, |d| d.skill.span);
        let Some(our) = ours.iter().find(|s| s.name == self.sig.name) else {
            let all: Vec<String> = ours.iter().map(|s| s.name.clone()).collect();
            return Err(vec![Diagnostic::new(
                Code::SeedDoesNotFit,
                format!("skill `{}` is not one the search uses", self.sig.name),
            )
            .at(skill_span, "not among the `evolve` item's skills")
            .with_help(format!("the search uses {}", names(&all)))]);
        };
        let mut diags = Vec::new();
        let next = self.outcomes(our, &mut diags);
        let values = self.values(our, &mut diags);
        if !diags.is_empty() {
            return Err(diags);
        }
        Ok(State {
            number: self.state.number,
            skill: our.id,
            values,
            next,
            name: self.state.name.clone(),
        })
    }

    fn transition_span(&self, outcome: &str) -> Span {
        self.decl
            .and_then(|d| d.transitions.iter().find(|t| t.outcome.name == outcome))
            .map_or(self.span, |t| t.span)
    }

    /// The targets in the search's outcome order.
    fn outcomes(&self, our: &SkillSig, diags: &mut Vec<Diagnostic>) -> Vec<Target> {
        let mut next = Vec::with_capacity(our.wired.len());
        for outcome in &our.wired {
            let k = self.sig.wired.iter().position(|o| o == outcome);
            match k.map(|k| self.state.next[k]) {
                Some(Target::State(t)) => next.push(Target::State(t)),
                Some(Target::Exit(e)) => diags.push(
                    Diagnostic::new(
                        Code::SeedDoesNotFit,
                        format!(
                            "`{outcome}` leads straight to the exit `{}`, which a search cannot hold",
                            self.exits[e as usize]
                        ),
                    )
                    .at(self.transition_span(outcome), "a transition to an exit")
                    .with_help(
                        "the search ends automata through states of an exit skill (as `ExitSuccess`): wire the outcome to such a state",
                    ),
                ),
                None => diags.push(
                    Diagnostic::new(
                        Code::SeedDoesNotFit,
                        format!(
                            "the search's `{}` has the outcome `{outcome}`, which this state's skill does not",
                            our.name
                        ),
                    )
                    .at(self.span, "its skill was declared otherwise")
                    .with_help("check the automaton against the spec it seeds, or re-evolve it"),
                ),
            }
        }
        for outcome in &self.sig.wired {
            if !our.wired.contains(outcome) {
                diags.push(
                    Diagnostic::new(
                        Code::SeedDoesNotFit,
                        format!("the search's `{}` has no outcome `{outcome}`", our.name),
                    )
                    .at(
                        self.transition_span(outcome),
                        "an outcome the spec's skill does not have",
                    )
                    .with_help("check the automaton against the spec it seeds, or re-evolve it"),
                );
            }
        }
        next
    }

    /// The values in the search's parameter order, each in its range.
    fn values(&self, our: &SkillSig, diags: &mut Vec<Diagnostic>) -> Vec<f64> {
        let theirs: Vec<(&String, &ParamKind, &[f64])> = self
            .params
            .iter()
            .map(|p| (&p.name, &p.kind, p.units.as_slice()))
            .collect();
        let mut values = Vec::with_capacity(our.n_genes());
        for (name, kind) in &our.params {
            let span = self
                .decl
                .and_then(|d| {
                    d.args
                        .iter()
                        .find(|a| a.name.as_ref().is_some_and(|n| n.name == *name))
                })
                .map_or(self.span, |a| a.span);
            let found = theirs.iter().find(|(n, _, _)| *n == name);
            let why = match found {
                None => Some(format!(
                    "this state gives no `{name}`, which the search's `{}` has",
                    our.name
                )),
                // A choice is stored as its variant's index: only the same variants mean the same.
                Some((_, k @ ParamKind::Choice { .. }, _)) if *k != kind => {
                    Some(format!("`{name}` has other variants in the spec"))
                }
                Some((_, _, v)) => fits(kind, v).err().map(|e| format!("`{name}` {e}")),
            };
            let found = found.map(|(_, _, v)| *v);
            match why {
                Some(why) => {
                    diags.push(
                        Diagnostic::new(Code::SeedDoesNotFit, why)
                            .at(span, "does not fit the spec's parameter")
                            .with_help(format!(
                                "the spec declares `{name}` as {}",
                                kind_text(kind)
                            )),
                    );
                    values.extend(std::iter::repeat_n(0.0, kind.n_genes()));
                }
                None => values.extend_from_slice(found.unwrap_or(&[])),
            }
        }
        values
    }
}

/// Whether values in units fit a parameter of the spec.
fn fits(kind: &ParamKind, values: &[f64]) -> Result<(), String> {
    if values.len() != kind.n_genes() {
        return Err(format!(
            "has {} values, the spec's {}",
            values.len(),
            kind.n_genes()
        ));
    }
    let ok = |v: f64| match kind {
        ParamKind::Real { lo, hi, .. } | ParamKind::Ctrnn { lo, hi, .. } => *lo <= v && v <= *hi,
        ParamKind::Int { lo, hi } => v.fract() == 0.0 && (*lo as f64) <= v && v <= *hi as f64,
        ParamKind::Bool => v == 0.0 || v == 1.0,
        ParamKind::Choice { variants, .. } => {
            v.fract() == 0.0 && v >= 0.0 && v < variants.len() as f64
        }
    };
    match values.iter().find(|v| !ok(**v)) {
        Some(v) => Err(format!("is {v}, outside the spec's range")),
        None => Ok(()),
    }
}

fn kind_text(kind: &ParamKind) -> String {
    match kind {
        ParamKind::Real { len: 1, lo, hi } => format!("`real in {lo}..{hi}`"),
        ParamKind::Real { len, lo, hi } => format!("`real[{len}] in {lo}..{hi}`"),
        ParamKind::Ctrnn { lo, hi, .. } => format!("a network with weights in {lo}..{hi}"),
        ParamKind::Int { lo, hi } => format!("`int in {lo}..{hi}`"),
        ParamKind::Bool => "`bool`".into(),
        ParamKind::Choice { name, .. } => format!("`{name}`"),
    }
}

fn names(list: &[String]) -> String {
    let quoted: Vec<String> = list.iter().map(|n| format!("`{n}`")).collect();
    match quoted.is_empty() {
        true => "no outcome".into(),
        false => quoted.join(", "),
    }
}
