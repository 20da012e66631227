//! `fsac export --to yasmin`: YASMIN's XML state-machine format (as its
//! factory and editor read it, checked against YASMIN 6.1.1's loader and
//! validator): `<StateMachine outcomes= start_state=>`, one `<State name=
//! type="py" module= class=>` per state with its `<Transition from= to=>`s,
//! `<Param name= default_type= default_value=>`s (parameter values in units,
//! in their declared types, and the state path for pure skills) and one
//! `<Key name= type="in|out|in/out">` per slot it uses (a direction: the
//! slot's data type is its `description`), nested automata as nested
//! `<StateMachine>`s, exits as `<FinalOutcome>`.

use super::runtime::{num, xml, xml_prologue, Export, Kind, Unexpressible};
use crate::fsa::param::Value;
use crate::fsa::Fsa;
use std::fmt::Write;

/// The Python module the state classes are looked up in (docs/export.md).
const MODULE: &str = "fsac_yasmin_states";

pub fn to_yasmin(ex: &Export<'_>) -> Result<String, Unexpressible> {
    ex.check_inlined("YASMIN")?;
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
            // Slots start empty each trial and states read and write them.
            let _ = writeln!(
                out,
                "{pad}  <Key name=\"{}\" type=\"in/out\" description=\"{}\"/>",
                xml(slot),
                xml(&format!("fsac slot of type {ty}"))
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
                let param = |out: &mut String, name: &str, (ty, value): (&str, String)| {
                    let _ = writeln!(
                        out,
                        "{pad}    <Param name=\"{}\" default_type=\"{ty}\" default_value=\"{}\"/>",
                        xml(name),
                        xml(&value)
                    );
                };
                param(out, "fsac_kind", ("str", who.into()));
                param(out, "fsac_state", ("str", format!("{path}{sname}")));
                if kind == Kind::Robot {
                    for p in &ex.automata[a].view.states[i].params {
                        param(out, &p.name, typed(&p.value));
                    }
                }
                // One key per slot, with the direction the skill uses it in.
                let mut keys: Vec<(&str, bool, bool)> = Vec::new();
                for (k, _) in &skill.reads {
                    keys.push((k, true, skill.writes.iter().any(|(w, _)| w == k)));
                }
                for (k, _) in &skill.writes {
                    if !keys.iter().any(|(r, _, _)| r == k) {
                        keys.push((k, false, true));
                    }
                }
                for (k, reads, writes) in keys {
                    let dir = match (reads, writes) {
                        (true, true) => "in/out",
                        (true, false) => "in",
                        _ => "out",
                    };
                    let _ = writeln!(out, "{pad}    <Key name=\"{}\" type=\"{dir}\"/>", xml(k));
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

/// A parameter value as YASMIN's factory reads it: `default_type` (`float`,
/// `int`, `bool`, `str` for an enum's variant, `list[float]` for `real[N]`
/// and networks, whose value is a JSON array) and `default_value`.
fn typed(v: &Value) -> (&'static str, String) {
    match v {
        Value::Real(x) => ("float", num(*x)),
        Value::Reals(xs) => (
            "list[float]",
            format!(
                "[{}]",
                xs.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
            ),
        ),
        Value::Int(i) => ("int", i.to_string()),
        Value::Bool(b) => ("bool", b.to_string()),
        Value::Choice(name) => ("str", name.clone()),
    }
}
