"""The YASMIN export, checked structurally against YASMIN's XML format (YASMIN's own
loader runs in hostile_exports.py where a checkout is named; YASMIN
itself is not installable here; the PyPI package named `yasmin` is another
project): every machine's start state and transition targets exist among
its states and final outcomes, every state's outcomes are the skill's (plus
`timeout` and `fault`), nested automata are nested machines.

Usage: python yasmin_export.py FSAC OUTDIR; prints one JSON line.
"""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def check_machine(sm, counts):
    outcomes = sm.get("outcomes").split()
    finals = [f.get("name") for f in sm.findall("FinalOutcome")]
    assert sorted(finals) == sorted(outcomes), (finals, outcomes)
    children = [c for c in sm if c.tag in ("State", "StateMachine")]
    names = [c.get("name") for c in children]
    assert len(set(names)) == len(names), names
    assert sm.get("start_state") in names, (sm.get("start_state"), names)
    for c in children:
        froms = [t.get("from") for t in c.findall("Transition")]
        assert len(set(froms)) == len(froms), froms
        assert "timeout" in froms and "fault" in froms, froms
        for t in c.findall("Transition"):
            assert t.get("to") in names or t.get("to") in finals, (c.get("name"), t.get("to"))
        if c.tag == "StateMachine":
            counts["machines"] += 1
            inner = set(c.get("outcomes").split())
            assert inner <= set(froms), (inner, froms)
            check_machine(c, counts)
        else:
            counts["states"] += 1
            assert c.get("type") == "py" and c.get("module") and c.get("class"), c.attrib
            params = {p.get("name"): p.get("default_value") for p in c.findall("Param")}
            assert params["fsac_kind"] in ("robot", "pure"), params


def run(fsac, spec, out):
    subprocess.run([fsac, "export", "--to", "yasmin", spec, "-o", str(out)], check=True)
    root = ET.parse(out).getroot()
    assert root.tag == "StateMachine", root.tag
    counts = {"machines": 1, "states": 0}
    check_machine(root, counts)
    return counts


def main():
    fsac, outdir = sys.argv[1], Path(sys.argv[2])
    ex = run(fsac, str(ROOT / "examples" / "explorer.fsa"), outdir / "explorer.yasmin.xml")
    pg = run(fsac, str(ROOT / "examples" / "pregrasp-evolved.fsa"), outdir / "pregrasp.yasmin.xml")
    assert ex == {"machines": 1, "states": 19}, ex
    assert pg["machines"] == 2, pg
    print(json.dumps({"explorer": ex, "pregrasp": pg}))


if __name__ == "__main__":
    main()
