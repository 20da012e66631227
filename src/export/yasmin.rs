//! `fsac export --to yasmin`: YASMIN's XML state-machine format (as its
//! factory and editor read it): `<StateMachine outcomes= start_state=>`,
//! one `<State name= type="py" module= class=>` per state with its
//! `<Transition from= to=>`s and `<Param>`s (parameter values in units, and
//! the state path for pure skills), `<Key>`s for slots, nested automata as
//! nested `<StateMachine>`s, exits as `<FinalOutcome>`. YASMIN is not
//! installable here: the tests check the output structurally.

use super::runtime::{num, xml, xml_prologue, Export, Kind, Unexpressible};
use crate::fsa::Fsa;
use std::fmt::Write;

/// The Python module the state classes are looked up in (docs/export.md).
const MODULE: &str = "fsac_yasmin_states";

pub fn to_yasmin(ex: &Export<'_>) -> Result<String, Unexpressible> {
    let top = ex.automata[ex.top].fsa;
    let mut out = xml_prologue(ex);
    write_machine(&mut out, ex, top, "", 0);
    Ok(out)
}

fn write_machine(out: &mut String, ex: &Export<'_>, fsa: &Fsa, path: &str, depth: usize) {
    let pad = "  ".repeat(depth);
    let mut outcomes = fsa.exits.clone();
    outcomes.extend(["timeout".into(), "fault".into()]);
    let name = if path.is_empty() {
        fsa.name.clone()
    } else {
        path.trim_end_matches('/')
            .rsplit('/')
            .next()
            .unwrap_or("")
            .to_string()
    };
    let _ = writeln!(
        out,
        "{pad}<StateMachine name=\"{}\" outcomes=\"{}\" start_state=\"{}\">",
        xml(&name),
        xml(&outcomes.join(" ")),
        xml(&ex.state_name(fsa, fsa.start as usize))
    );
    if depth == 0 {
        for (slot, ty) in &ex.slots {
            let _ = writeln!(
                out,
                "{pad}  <Key name=\"{}\" type=\"{}\"/>",
                xml(slot),
                xml(ty)
            );
        }
    }
    let a = ex
        .automata
        .iter()
        .position(|a| std::ptr::eq(a.fsa, fsa))
        .unwrap_or(ex.top);
    for i in 0..fsa.states.len() {
        let sname = ex.state_name(fsa, i);
        let skill = ex.skill(fsa, i);
        let transitions: Vec<String> = ex
            .edges(fsa, i)
            .into_iter()
            .map(|(o, to)| {
                let to = match to {
                    Ok(s) => ex.state_name(fsa, s),
                    Err(e) => e,
                };
                format!("<Transition from=\"{}\" to=\"{}\"/>", xml(&o), xml(&to))
            })
            .chain(["timeout", "fault"].map(|e| format!("<Transition from=\"{e}\" to=\"{e}\"/>")))
            .collect();
        match skill.kind {
            Kind::Automaton(k) => {
                let inner = ex.automata[k].fsa;
                let mut sub = String::new();
                write_machine(&mut sub, ex, inner, &format!("{path}{sname}/"), depth + 1);
                // The nested machine carries the state's transitions, before its closing tag.
                let close = format!("{pad}  </StateMachine>\n");
                let body = sub.strip_suffix(&close).unwrap_or(&sub);
                out.push_str(body);
                for t in &transitions {
                    let _ = writeln!(out, "{pad}    {t}");
                }
                out.push_str(&close);
            }
            kind => {
                let _ = writeln!(
                    out,
                    "{pad}  <State name=\"{}\" type=\"py\" module=\"{MODULE}\" class=\"{}\">",
                    xml(&sname),
                    xml(&skill.sig.name)
                );
                let who = if kind == Kind::Robot { "robot" } else { "pure" };
                let _ = writeln!(out, "{pad}    <Param name=\"fsac_kind\" value=\"{who}\"/>");
                let _ = writeln!(
                    out,
                    "{pad}    <Param name=\"fsac_state\" value=\"{}\"/>",
                    xml(&format!("{path}{sname}"))
                );
                if kind == Kind::Robot {
                    for (p, v) in &ex.automata[a].params[i] {
                        let v: Vec<String> = v.iter().map(|x| num(*x)).collect();
                        let _ = writeln!(
                            out,
                            "{pad}    <Param name=\"{}\" value=\"{}\"/>",
                            xml(p),
                            xml(&v.join(" "))
                        );
                    }
                }
                for (k, _) in skill.reads.iter().chain(&skill.writes) {
                    let _ = writeln!(out, "{pad}    <Key name=\"{}\"/>", xml(k));
                }
                for t in &transitions {
                    let _ = writeln!(out, "{pad}    {t}");
                }
                let _ = writeln!(out, "{pad}  </State>");
            }
        }
    }
    for e in &outcomes {
        let _ = writeln!(out, "{pad}  <FinalOutcome name=\"{}\"/>", xml(e));
    }
    let _ = writeln!(out, "{pad}</StateMachine>");
}
