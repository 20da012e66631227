//! `fsac export --to bt`: BehaviorTree.CPP v4 XML. A cyclic automaton is a
//! loop over its states: a `state` variable on the blackboard,
//! `RetryUntilSuccessful num_attempts=-1` around one round, one `Sequence`
//! per state guarded by `_skipIf="state!='S'"` (which runs the skill's
//! action node, then one `Script` per outcome setting the next state from
//! the blackboard's `outcome`, which the node writes), and a condition that
//! ends the loop once an exit or the transition limit is reached. A nested
//! automaton is a `SubTree` with `_autoremap`, with its own state variable.
//! A `TreeNodesModel` lists every skill's action node, so Groot2 opens it.

use super::runtime::{xml, xml_prologue, Export, Kind, Unexpressible};
use std::fmt::Write;

/// Node IDs BehaviorTree.CPP registers itself; a skill of such a name
/// would be taken for the built-in node.
const BUILTIN: &[&str] = &[
    "AlwaysFailure",
    "AlwaysSuccess",
    "Script",
    "ScriptCondition",
    "SetBlackboard",
    "Sleep",
    "SubTree",
    "Sequence",
    "SequenceWithMemory",
    "ReactiveSequence",
    "Fallback",
    "ReactiveFallback",
    "Parallel",
    "ParallelAll",
    "IfThenElse",
    "WhileDoElse",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "Inverter",
    "ForceSuccess",
    "ForceFailure",
    "KeepRunningUntilFailure",
    "Repeat",
    "RetryUntilSuccessful",
    "Timeout",
    "Delay",
    "RunOnce",
    "Precondition",
    "LoopInt",
    "LoopBool",
    "LoopDouble",
    "LoopString",
    "EntryUpdated",
    "WasEntryUpdated",
    "UnsetBlackboard",
    "SkipUnlessUpdated",
    "WaitValueUpdate",
    "TestNode",
    "root",
    "BehaviorTree",
];

pub fn to_bt(ex: &Export<'_>) -> Result<String, Unexpressible> {
    let top = ex.automata[ex.top].fsa;
    let mut out = xml_prologue(ex);
    let _ = writeln!(
        out,
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"{}\">",
        xml(&top.name)
    );
    let limit = ex.automata[ex.top].limit.unwrap_or(30);
    for &a in &ex.order() {
        write_tree(&mut out, ex, a, a == ex.top, limit)?;
    }
    out.push_str("  <TreeNodesModel>\n");
    let mut seen = Vec::new();
    for &a in &ex.order() {
        for st in &ex.automata[a].fsa.states {
            let s = &ex.skills[st.skill.0 as usize];
            if matches!(s.kind, Kind::Automaton(_)) || seen.contains(&s.sig.name) {
                continue;
            }
            seen.push(s.sig.name.clone());
            let who = if s.kind == Kind::Robot {
                "robot skill"
            } else {
                "pure skill (fsac serve --pure)"
            };
            let mut outs = s.sig.wired.clone();
            outs.extend(s.sig.exits.iter().cloned());
            let _ = writeln!(
                out,
                "    <Action ID=\"{}\" editable=\"false\">\n      <metadata>\n        <item key=\"fsac\" value=\"{who}; writes the blackboard entry outcome: {}\"/>\n      </metadata>\n    </Action>",
                xml(&s.sig.name),
                xml(&outs.join(" | "))
            );
        }
    }
    out.push_str("  </TreeNodesModel>\n</root>\n");
    Ok(out)
}

fn write_tree(
    out: &mut String,
    ex: &Export<'_>,
    a: usize,
    top: bool,
    limit: u32,
) -> Result<(), Unexpressible> {
    let auto = &ex.automata[a];
    let fsa = auto.fsa;
    let var = format!("state_{}", fsa.name);
    let own = format!("own_{}", fsa.name);
    let own_limit = auto.limit.unwrap_or(u32::MAX);
    let start = ex.state_name(fsa, fsa.start as usize);
    let _ = writeln!(out, "  <BehaviorTree ID=\"{}\">", xml(&fsa.name));
    out.push_str("    <Sequence>\n");
    let init = if top {
        "steps:=0; ".to_string()
    } else {
        String::new()
    };
    let _ = writeln!(
        out,
        "      <Script code=\"{init}{own}:=0; {var}:='{}'\"/>",
        xml(&start)
    );
    out.push_str("      <RetryUntilSuccessful num_attempts=\"-1\">\n        <Sequence>\n");
    // The limits: the trial's and the automaton's own.
    let over = if own_limit == u32::MAX {
        format!("steps&gt;={limit}")
    } else {
        format!("steps&gt;={limit} || {own}&gt;={own_limit}")
    };
    for i in 0..fsa.states.len() {
        let name = ex.state_name(fsa, i);
        let skill = ex.skill(fsa, i);
        if BUILTIN.contains(&skill.sig.name.as_str()) {
            return Err(Unexpressible {
                automaton: fsa.name.clone(),
                state: name,
                construct: format!(
                    "skill `{}`, a name BehaviorTree.CPP uses for a built-in node",
                    skill.sig.name
                ),
                help: "rename the skill before exporting to BehaviorTree.CPP".into(),
            });
        }
        let _ = writeln!(
            out,
            "          <Sequence _skipIf=\"{var}!='{}' || {over}\">",
            xml(&name)
        );
        let _ = writeln!(
            out,
            "            <Script code=\"steps:=steps+1; {own}:={own}+1; outcome:=''\"/>"
        );
        match skill.kind {
            Kind::Automaton(k) => {
                // Named after the state: BT.CPP then gives the nodes inside
                // the full path `fsac serve --pure` takes (`Explorer_13/NeuralNetwork_49`).
                let _ = writeln!(
                    out,
                    "            <SubTree ID=\"{}\" name=\"{}\" _autoremap=\"true\"/>",
                    xml(&ex.automata[k].fsa.name),
                    xml(&name)
                );
            }
            _ => {
                let _ = writeln!(
                    out,
                    "            <{} name=\"{}\"/>",
                    xml(&skill.sig.name),
                    xml(&name)
                );
            }
        }
        for (o, to) in ex.edges(fsa, i) {
            let next = match to {
                Ok(s) => ex.state_name(fsa, s),
                Err(exit) => format!("exit:{exit}"),
            };
            let _ = writeln!(
                out,
                "            <Script _skipIf=\"outcome!='{}'\" code=\"{var}:='{}'\"/>",
                xml(&o),
                xml(&next)
            );
        }
        // A nested automaton's `timeout` or `fault` ends this one the same way;
        // an outcome the skill does not declare ends it as a fault.
        let _ = writeln!(
            out,
            "            <Script _skipIf=\"outcome!='timeout'\" code=\"{var}:='exit:timeout'\"/>"
        );
        let mut known: Vec<String> = ex
            .edges(fsa, i)
            .iter()
            .map(|(o, _)| format!("outcome=='{}'", xml(o)))
            .collect();
        known.push("outcome=='timeout'".into());
        let _ = writeln!(
            out,
            "            <Script _skipIf=\"{}\" code=\"{var}:='exit:fault'\"/>",
            known.join(" || ")
        );
        out.push_str("          </Sequence>\n");
    }
    let ended = format!(
        "{var}=='exit:timeout' || {var}=='exit:fault'{}",
        fsa.exits
            .iter()
            .map(|e| format!(" || {var}=='exit:{}'", xml(e)))
            .collect::<String>()
    );
    // Out of steps without an exit: the automaton ends with `timeout`. An
    // exit reached on the last allowed step stays that exit, as in fsac.
    let _ = writeln!(
        out,
        "          <Script _skipIf=\"!({over}) || {ended}\" code=\"{var}:='exit:timeout'\"/>"
    );
    let _ = writeln!(out, "          <ScriptCondition code=\"{ended}\"/>");
    out.push_str("        </Sequence>\n      </RetryUntilSuccessful>\n");
    // The automaton's ending, for the state that ran it: `outcome` is the exit.
    let mut endings: Vec<&str> = fsa.exits.iter().map(String::as_str).collect();
    endings.extend(["timeout", "fault"]);
    for e in endings {
        let _ = writeln!(
            out,
            "      <Script _skipIf=\"{var}!='exit:{e}'\" code=\"outcome:='{e}'\"/>",
            e = xml(e)
        );
    }
    out.push_str("    </Sequence>\n  </BehaviorTree>\n");
    Ok(())
}
