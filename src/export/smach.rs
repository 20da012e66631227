//! `fsac export --to smach`: a Python module with one `smach.StateMachine`
//! per automaton (nested automata as nested machines), one state class
//! for all skills (`FsacState`, configured per state), userdata keys for
//! slots, and the transition limit kept by a shared counter. Robot skills
//! call the functions registered on a `fsac_bridge.Robot`; pure skills
//! call fsac through the bridge (`fsac serve --pure`), bit for bit.
//! The runtime part lives in the client package (`fsac_bridge.smach_runtime`).

use super::runtime::{py, py_value, Export, Kind, Unexpressible};
use std::fmt::Write;

/// Python keywords and the names the module defines itself.
const RESERVED: &[&str] = &[
    "False",
    "None",
    "True",
    "and",
    "as",
    "assert",
    "async",
    "await",
    "break",
    "class",
    "continue",
    "def",
    "del",
    "elif",
    "else",
    "except",
    "finally",
    "for",
    "from",
    "global",
    "if",
    "import",
    "in",
    "is",
    "lambda",
    "nonlocal",
    "not",
    "or",
    "pass",
    "raise",
    "return",
    "try",
    "while",
    "with",
    "yield",
    "smach",
    "build",
    "FsacState",
];

pub fn to_smach(ex: &Export<'_>) -> Result<String, Unexpressible> {
    let mut out = String::new();
    let top = ex.automata[ex.top].fsa;
    // The docstring holds only the automaton's name (an identifier): the
    // spec's path, which may hold any character, is the literal `SOURCE`.
    let _ = writeln!(
        out,
        "\"\"\"Automaton `{}` as SMACH state machines, exported by fsac from the spec SOURCE.\n\nbuild(runtime) returns the top machine; see docs/export.md.\n\"\"\"\n",
        top.name
    );
    out.push_str("import smach\n\nfrom fsac_bridge.smach_runtime import FsacState, Runtime  # noqa: F401\n\n");
    let _ = writeln!(out, "SOURCE = {}", py(&ex.source));
    let _ = writeln!(out, "AUTOMATON = {}", py(&top.name));
    let slots: Vec<String> = ex.slots.iter().map(|(n, _)| py(n)).collect();
    let _ = writeln!(out, "SLOTS = [{}]\n", slots.join(", "));
    for &a in ex.order().iter().rev() {
        write_machine(&mut out, ex, a)?;
    }
    let _ = writeln!(
        out,
        "\ndef build(runtime):\n    \"\"\"The top machine.\"\"\"\n    return build_{}(runtime, \"\")\n\n\ndef run(runtime, trial, world=None):\n    \"\"\"One trial: the robot reset, a fresh machine, every slot empty.\n\n    Pass the userdata explicitly: `execute()`'s default one is shared by\n    every call, so slots would leak from one trial into the next.\n    \"\"\"\n    runtime.start_trial(trial, world)\n    sm = build(runtime)\n    userdata = smach.UserData()\n    for key in SLOTS:\n        userdata[key] = None\n    return sm.execute(userdata)",
        top.name
    );
    Ok(out)
}

fn write_machine(out: &mut String, ex: &Export<'_>, a: usize) -> Result<(), Unexpressible> {
    let auto = &ex.automata[a];
    let fsa = auto.fsa;
    let mut outcomes: Vec<String> = fsa.exits.clone();
    outcomes.extend(["timeout".into(), "fault".into()]);
    let mut keys: Vec<String> = Vec::new();
    for i in 0..fsa.states.len() {
        let s = ex.skill(fsa, i);
        for (k, _) in s.reads.iter().chain(&s.writes) {
            if !keys.contains(k) {
                keys.push(k.clone());
            }
        }
    }
    let list = |v: &[String]| v.iter().map(|s| py(s)).collect::<Vec<_>>().join(", ");
    let _ = writeln!(out, "\ndef build_{}(runtime, prefix):", fsa.name);
    let _ = writeln!(
        out,
        "    sm = smach.StateMachine(outcomes=[{}], input_keys=[{k}], output_keys=[{k}])",
        list(&outcomes),
        k = list(&keys)
    );
    let limit = auto.limit.map_or("None".to_string(), |l| l.to_string());
    let _ = writeln!(
        out,
        "    runtime.machine(sm, {}, prefix, {limit})",
        py(&fsa.name)
    );
    let start = ex.state_name(fsa, fsa.start as usize);
    let _ = writeln!(out, "    sm.set_initial_state([{}])", py(&start));
    out.push_str("    with sm:\n");
    for i in 0..fsa.states.len() {
        let name = ex.state_name(fsa, i);
        let skill = ex.skill(fsa, i);
        if RESERVED.contains(&name.as_str()) || RESERVED.contains(&skill.sig.name.as_str()) {
            return Err(Unexpressible {
                automaton: fsa.name.clone(),
                state: name,
                construct: format!(
                    "the name `{}`, which the SMACH module reserves",
                    skill.sig.name
                ),
                help: "rename the skill or the state".into(),
            });
        }
        let mut transitions: Vec<String> = ex
            .edges(fsa, i)
            .into_iter()
            .map(|(o, to)| {
                let to = match to {
                    Ok(s) => ex.state_name(fsa, s),
                    Err(exit) => exit,
                };
                format!("{}: {}", py(&o), py(&to))
            })
            .collect();
        transitions.push("\"timeout\": \"timeout\"".into());
        transitions.push("\"fault\": \"fault\"".into());
        let state = match skill.kind {
            Kind::Automaton(k) => format!(
                "build_{}(runtime, prefix + {} + \"/\")",
                ex.automata[k].fsa.name,
                py(&name)
            ),
            kind => {
                let names = |v: &[(String, String)]| {
                    v.iter().map(|(n, _)| py(n)).collect::<Vec<_>>().join(", ")
                };
                let mut outs = skill.sig.wired.clone();
                outs.extend(skill.sig.exits.iter().cloned());
                // Pure skills' parameters stay in fsac, which runs them.
                let own = if kind == Kind::Robot {
                    &auto.view.states[i].params[..]
                } else {
                    &[]
                };
                let params: Vec<String> = own
                    .iter()
                    .map(|p| format!("{}: {}", py(&p.name), py_value(&p.value)))
                    .collect();
                format!(
                    "FsacState(runtime, prefix + {}, {}, {}, outcomes=[{}], reads=[{}], writes=[{}], params={{{}}}, machine={})",
                    py(&name),
                    py(&skill.sig.name),
                    if kind == Kind::Robot { "\"robot\"" } else { "\"pure\"" },
                    list(&outs),
                    names(&skill.reads),
                    names(&skill.writes),
                    params.join(", "),
                    py(&fsa.name),
                )
            }
        };
        let _ = writeln!(
            out,
            "        smach.StateMachine.add({}, {state}, transitions={{{}}})",
            py(&name),
            transitions.join(", ")
        );
    }
    out.push_str("    return sm\n");
    Ok(())
}
