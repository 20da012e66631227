//! `fsac export --to scxml`: W3C SCXML. Each state is an SCXML `state`
//! whose transitions are the skill's outcomes as events; exits are `final`
//! states; a nested automaton is a compound state holding its states, whose
//! finals raise `exited.NAME`, on which the compound state moves on; the
//! slots are the data model (`<data>`, ecmascript, values set by the
//! executive). Events `timeout` and `fault` end the whole machine from any
//! state. The executive runs each state's skill on entry and submits the
//! outcome as an event (docs/export.md). The transition limit is data:
//! `fsac_steps` (the trial's) and `fsac_own_K` (each nested automaton
//! instance's own), counted on entry; a state entered past a limit leaves at
//! once, before the executive sees it, for `exit.timeout`.

use super::runtime::{xml, xml_prologue, Export, Kind, Unexpressible};
use crate::fsa::Fsa;
use std::fmt::Write;

pub fn to_scxml(ex: &Export<'_>) -> Result<String, Unexpressible> {
    ex.check_inlined("SCXML")?;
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
    out.push_str("    <data id=\"fsac_steps\" expr=\"0\"/>\n");
    let mut counters = Counters {
        limit: ex.automata[ex.top].limit.unwrap_or(30),
        own: Vec::new(),
    };
    let mut body = String::new();
    let top_own = counters.add(None);
    write_states(
        &mut body,
        ex,
        top,
        &top.name,
        2,
        top_own,
        &mut counters,
        &|exit| format!("exit.{exit}"),
    );
    for (k, _) in counters.own.iter().enumerate() {
        let _ = writeln!(out, "    <data id=\"fsac_own_{k}\" expr=\"0\"/>");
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
    out.push_str(&body);
    out.push_str("  </state>\n");
    let mut finals = top.exits.clone();
    finals.extend(["timeout".into(), "fault".into()]);
    for e in finals {
        let _ = writeln!(out, "  <final id=\"exit.{}\"/>", xml(&e));
    }
    out.push_str("</scxml>\n");
    Ok(out)
}

/// The transition limits: the trial's, and per automaton instance its own (if any).
struct Counters {
    limit: u32,
    own: Vec<Option<u32>>,
}

impl Counters {
    /// A new instance's counter `fsac_own_K`: its K.
    fn add(&mut self, limit: Option<u32>) -> usize {
        self.own.push(limit);
        self.own.len() - 1
    }

    /// What a state (or nested automaton) of instance `own` does on entry:
    /// count one step, and leave for `exit.timeout` when past a limit.
    fn entry(&self, pad: &str, own: usize) -> String {
        let mut cond = format!("fsac_steps &gt; {}", self.limit);
        if let Some(l) = self.own[own] {
            let _ = write!(cond, " || fsac_own_{own} &gt; {l}");
        }
        format!(
            "{pad}  <onentry><assign location=\"fsac_steps\" expr=\"fsac_steps + 1\"/><assign location=\"fsac_own_{own}\" expr=\"fsac_own_{own} + 1\"/></onentry>\n{pad}  <transition cond=\"{cond}\" target=\"exit.timeout\"/>\n"
        )
    }
}

/// The states of `fsa` (automaton instance `own`), ids prefixed by
/// `prefix.`; `exit(name)` is where an exit leads.
#[allow(clippy::too_many_arguments)]
fn write_states(
    out: &mut String,
    ex: &Export<'_>,
    fsa: &Fsa,
    prefix: &str,
    depth: usize,
    own: usize,
    counters: &mut Counters,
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
                let inner_own = counters.add(ex.automata[k].limit);
                // Entering it is a step of this automaton; its own count starts afresh.
                let _ = writeln!(
                    out,
                    "{pad}  <onentry><assign location=\"fsac_own_{inner_own}\" expr=\"0\"/></onentry>"
                );
                out.push_str(&counters.entry(&pad, own));
                let inner_id = id.clone();
                write_states(out, ex, inner, &id, depth + 1, inner_own, counters, &|e| {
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
                out.push_str(&counters.entry(&pad, own));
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
