//! `fsac export --to scxml`: W3C SCXML. Each state is an SCXML `state`
//! whose transitions are the skill's outcomes as events; exits are `final`
//! states; a nested automaton is a compound state holding its states, whose
//! finals raise `exited.NAME`, on which the compound state moves on; the
//! slots are the data model (`<data>`, ecmascript, values set by the
//! executive). Events `timeout` and `fault` end the whole machine from any
//! state. The executive runs each state's skill on entry and submits the
//! outcome as an event (docs/export.md).

use super::runtime::{xml, xml_prologue, Export, Kind, Unexpressible};
use crate::fsa::Fsa;
use std::fmt::Write;

pub fn to_scxml(ex: &Export<'_>) -> Result<String, Unexpressible> {
    let top = ex.automata[ex.top].fsa;
    let mut out = xml_prologue(ex);
    let _ = writeln!(
        out,
        "<scxml xmlns=\"http://www.w3.org/2005/07/scxml\" version=\"1.0\" name=\"{}\" datamodel=\"ecmascript\" initial=\"{}\">",
        xml(&top.name),
        xml(&top.name)
    );
    out.push_str("  <datamodel>\n");
    for (slot, ty) in &ex.slots {
        let _ = writeln!(
            out,
            "    <data id=\"{}\" expr=\"null\"/> <!-- slot: {} -->",
            xml(slot),
            xml(ty)
        );
    }
    out.push_str("  </datamodel>\n");
    let start = format!("{}.{}", top.name, ex.state_name(top, top.start as usize));
    let _ = writeln!(
        out,
        "  <state id=\"{}\" initial=\"{}\">",
        xml(&top.name),
        xml(&start)
    );
    out.push_str("    <transition event=\"timeout\" target=\"exit.timeout\"/>\n    <transition event=\"fault\" target=\"exit.fault\"/>\n");
    write_states(&mut out, ex, top, &top.name, 2, &|exit| {
        format!("exit.{exit}")
    });
    out.push_str("  </state>\n");
    let mut finals = top.exits.clone();
    finals.extend(["timeout".into(), "fault".into()]);
    for e in finals {
        let _ = writeln!(out, "  <final id=\"exit.{}\"/>", xml(&e));
    }
    out.push_str("</scxml>\n");
    Ok(out)
}

/// The states of `fsa`, ids prefixed by `prefix.`; `exit(name)` is where an exit leads.
fn write_states(
    out: &mut String,
    ex: &Export<'_>,
    fsa: &Fsa,
    prefix: &str,
    depth: usize,
    exit: &dyn Fn(&str) -> String,
) {
    let pad = "  ".repeat(depth);
    for i in 0..fsa.states.len() {
        let id = format!("{prefix}.{}", ex.state_name(fsa, i));
        let skill = ex.skill(fsa, i);
        let edges = ex.edges(fsa, i);
        let target = |to: &Result<usize, String>| match to {
            Ok(s) => format!("{prefix}.{}", ex.state_name(fsa, *s)),
            Err(e) => exit(e),
        };
        match skill.kind {
            Kind::Automaton(k) => {
                let inner = ex.automata[k].fsa;
                let start = format!("{id}.{}", ex.state_name(inner, inner.start as usize));
                let _ = writeln!(
                    out,
                    "{pad}<state id=\"{}\" initial=\"{}\"> <!-- automaton {} -->",
                    xml(&id),
                    xml(&start),
                    xml(&inner.name)
                );
                for (o, to) in &edges {
                    let _ = writeln!(
                        out,
                        "{pad}  <transition event=\"exited.{}\" target=\"{}\"/>",
                        xml(o),
                        xml(&target(to))
                    );
                }
                let inner_id = id.clone();
                write_states(out, ex, inner, &id, depth + 1, &|e| {
                    format!("{inner_id}.exit.{e}")
                });
                for e in &inner.exits {
                    let _ = writeln!(
                        out,
                        "{pad}  <final id=\"{}.exit.{}\"><onentry><raise event=\"exited.{}\"/></onentry></final>",
                        xml(&id),
                        xml(e),
                        xml(e)
                    );
                }
                let _ = writeln!(out, "{pad}</state>");
            }
            kind => {
                let who = if kind == Kind::Robot { "robot" } else { "pure" };
                let _ = writeln!(
                    out,
                    "{pad}<state id=\"{}\"> <!-- {who} skill {} -->",
                    xml(&id),
                    xml(&skill.sig.name)
                );
                for (o, to) in &edges {
                    let _ = writeln!(
                        out,
                        "{pad}  <transition event=\"{}\" target=\"{}\"/>",
                        xml(o),
                        xml(&target(to))
                    );
                }
                let _ = writeln!(out, "{pad}</state>");
            }
        }
    }
}
