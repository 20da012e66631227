"""The BehaviorTree.CPP export, loaded and ticked by behaviortreepy (the real
C++ library): stub skills answer a scripted outcome sequence, and the path
of states the tree runs must be the automaton's path for that sequence.

Usage: python bt_export.py FSAC OUTDIR; prints one JSON line.
"""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import behaviortreepy as bt

ROOT = Path(__file__).resolve().parents[2]


def run(fsac, spec, out, skills, script):
    subprocess.run([fsac, "export", "--to", "bt", spec, "-o", str(out)], check=True)
    text = out.read_text()
    model = ET.fromstring(text).find("TreeNodesModel")
    declared = sorted(a.get("ID") for a in model.findall("Action"))
    assert declared == sorted(skills), (declared, skills)
    factory = bt.BehaviorTreeFactory()
    path, holder = [], {}
    outcomes = iter(script) if isinstance(script, list) else None

    def stub_for(skill):
        def stub(node):
            path.append(node.name())
            o = next(outcomes) if outcomes else script[skill]
            holder["tree"].root_blackboard().set_string("outcome", o)
            return bt.NodeStatus.SUCCESS
        return stub

    for s in skills:
        factory.register_simple_action(s, stub_for(s))
    tree = factory.create_tree_from_text(text)
    holder["tree"] = tree
    status = tree.tick_while_running()
    return path, str(status), tree.root_blackboard().get_string("outcome")


def main():
    fsac, outdir = sys.argv[1], Path(sys.argv[2])
    # The explorer: NN_49 -> RobotMove_76 (failure) -> RobotMove_69 (success)
    # -> ExitSuccess_43 (failure) -> NN_20 -> ExitSuccess_33 (success: exit).
    path, status, outcome = run(
        fsac, str(ROOT / "examples" / "explorer.fsa"), outdir / "explorer.xml",
        ["NeuralNetwork", "RobotMove", "ExitSuccess"],
        ["success", "failure", "success", "failure", "success", "success"],
    )
    want = ["NeuralNetwork_49", "RobotMove_76", "RobotMove_69", "ExitSuccess_43", "NeuralNetwork_20", "ExitSuccess_33"]
    assert path == want, path
    assert outcome == "success", outcome

    # A robot whose moves and tests all fail runs into the limit of 30.
    fail = {"NeuralNetwork": "success", "RobotMove": "failure", "ExitSuccess": "failure"}
    path2, _, outcome2 = run(
        fsac, str(ROOT / "examples" / "explorer.fsa"), outdir / "explorer2.xml",
        ["NeuralNetwork", "RobotMove", "ExitSuccess"], fail,
    )
    assert len(path2) == 30 and outcome2 == "timeout", (len(path2), outcome2)

    # Pre-grasp, with the explorer nested as a SubTree: the explorer's path
    # above, then Approach_15 and ExitGraspable_14 (success: exit).
    pg = ROOT / "examples" / "pregrasp-evolved.fsa"
    text = pg.read_text()
    start = text.split("start ", 1)[1].split()[0]
    path3, _, outcome3 = run(
        fsac, str(pg), outdir / "pregrasp.xml",
        ["NeuralNetwork", "RobotMove", "ExitSuccess", "Approach", "RobotMoveTorso", "ExitGraspable"],
        ["success", "failure", "success", "failure", "success", "success"] + ["success", "failure"] * 100,
    )
    assert path3[:6] == want, (start, path3)
    after = text.split("state Explorer_13 = Explorer {", 1)[1].split("success -> ", 1)[1].split()[0]
    assert path3[6] == after, (after, path3)
    assert outcome3 in ("success", "timeout"), outcome3
    print(json.dumps({"explorer_path": path, "explorer_outcome": outcome, "timeout_steps": len(path2),
                      "pregrasp_start": start, "pregrasp_steps": len(path3), "pregrasp_outcome": outcome3}))


if __name__ == "__main__":
    main()
