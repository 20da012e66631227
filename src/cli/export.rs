//! `fsac export --to smach|bt|scxml|yasmin FSA -o OUT`: an automaton for a
//! robot runtime (`docs/export.md`). Builds the exporters' view of the
//! program from the skill table; a construct the target cannot express is
//! a diagnostic (E0800) and no file is written.

use super::load::{checked_fsa_reading, guard};
use super::Status;
use crate::check::{Checked, Origin};
use crate::diag::{Code, Diagnostic};
pub use crate::export::runtime::Unexpressible;
use crate::export::runtime::{Automaton, Export, Kind, Skill};
use crate::fsa::View;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Target {
    /// A Python module of SMACH state machines.
    Smach,
    /// BehaviorTree.CPP v4 XML (opens in Groot2).
    Bt,
    /// W3C SCXML.
    Scxml,
    /// YASMIN's XML state-machine format.
    Yasmin,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The runtime to export to.
    #[arg(long, value_enum)]
    to: Target,
    /// A .fsa file declaring the automaton.
    fsa: PathBuf,
    /// The file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Which automaton, when the file declares several.
    #[arg(long)]
    name: Option<String>,
}

pub fn run(args: ExportArgs, color: bool) -> Status {
    let (checked, idx, inputs) =
        match checked_fsa_reading(&args.fsa, args.name.as_deref(), color, &[]) {
            Ok(c) => c,
            Err(s) => return s,
        };
    if let Err(s) = guard(&[&args.output], &inputs) {
        return s;
    }
    let source = args.fsa.display().to_string();
    match render(&checked, idx, source, args.to) {
        Ok(text) => match super::fs::write_atomic(&args.output, text.as_bytes()) {
            Ok(()) => Status::Ok,
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", args.output.display());
                Status::Failed
            }
        },
        Err(u) => {
            let d = diagnostic(&checked, &u, args.to);
            eprintln!(
                "{}",
                crate::diag::render::render(&d, &checked.sources, super::render_options(color))
            );
            Status::Problems
        }
    }
}

/// The text of automaton `checked.fsas[idx]` for `to`, `source` naming its
/// spec; what `fsac export` writes (public for the fuzz target `export`).
pub fn render(
    checked: &Checked,
    idx: usize,
    source: String,
    to: Target,
) -> Result<String, Unexpressible> {
    let ex = view(checked, idx, source);
    match to {
        Target::Smach => crate::export::smach::to_smach(&ex),
        Target::Bt => crate::export::bt::to_bt(&ex),
        Target::Scxml => crate::export::scxml::to_scxml(&ex),
        Target::Yasmin => crate::export::yasmin::to_yasmin(&ex),
    }
}

fn diagnostic(checked: &Checked, u: &Unexpressible, to: Target) -> Diagnostic {
    let target = format!("{to:?}").to_lowercase();
    let span = checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == u.automaton)
        .map(|f| f.span);
    let d = Diagnostic::new(
        Code::ExportUnexpressible,
        format!(
            "the {target} export cannot express state `{}` of `{}`: {}",
            u.state, u.automaton, u.construct
        ),
    )
    .with_help(u.help.clone());
    match span {
        Some(s) => d.at(s, format!("automaton `{}`", u.automaton)),
        None => d,
    }
}

/// The exporters' view of the program: skills by table row, automata in
/// `Checked::fsas` order, parameters of robot skills' states in units.
fn view(checked: &Checked, top: usize, source: String) -> Export<'_> {
    let sigs = checked.table.signatures();
    let skills: Vec<Skill> = checked
        .table
        .skills
        .iter()
        .zip(sigs.iter().cloned())
        .enumerate()
        .map(|(i, (row, sig))| {
            let kind = match row.origin {
                Origin::Robot => Kind::Robot,
                Origin::Automaton => checked
                    .fsas
                    .iter()
                    .position(|f| f.skill.0 as usize == i)
                    .map_or(Kind::Pure, Kind::Automaton),
                Origin::Body | Origin::Builtin => Kind::Pure,
            };
            let slots = |v: &[crate::check::SlotRow]| {
                v.iter().map(|s| (s.name.clone(), s.ty.clone())).collect()
            };
            Skill {
                sig,
                kind,
                reads: slots(&row.reads),
                writes: slots(&row.writes),
            }
        })
        .collect();
    let automata = checked
        .fsas
        .iter()
        .map(|f| Automaton {
            fsa: &f.fsa,
            limit: f.limit,
            view: View::new(&f.fsa, &sigs),
        })
        .collect();
    let slots = checked
        .program
        .as_ref()
        .map(|p| {
            p.slots
                .iter()
                .map(|s| (s.name.clone(), s.ty.clone()))
                .collect()
        })
        .unwrap_or_default();
    Export {
        skills,
        automata,
        top,
        source,
        slots,
    }
}
