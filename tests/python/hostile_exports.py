"""Exports of hostile specs loaded by the real libraries (issue 23, items 1,
13-16). The spec tests/data/export/hostile.fsa (names that mean something to
Python and the runtimes, typed parameters, a nested automaton) is saved
under file names that once broke out of a docstring or an XML comment, each
is exported to TARGET, and the output is read by the target's own library:

  smach   import the module (standalone-smach): nothing runs on import, the
          SOURCE literal is the path given, check_consistency() passes, the
          robot state's params keep their types (int, bool, enum name).
  bt      behaviortreepy builds and ticks the tree; the nested states' full
          paths are the state paths `fsac serve --pure` takes; limit2.fsa
          ends in its exit on the last allowed step, else in timeout.
  scxml   Qt's SCXML interpreter loads it without parse errors; limit2.fsa
          ends in exit.done, or exit.timeout past the limit.
  yasmin  ElementTree and what YASMIN reads: one Key per slot per state with
          a direction, typed default_value params; with YASMIN_EDITOR (a
          yasmin_editor checkout) also YASMIN's own loader and validator.

Usage: python hostile_exports.py FSAC OUTDIR TARGET [YASMIN_EDITOR]; prints one JSON line.
"""

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "export"

NAMES = [
    'x"""; import os; os.system("echo INJECTED > pwned.txt"); """.fsa',
    "a\\N.fsa",
    "pick--v2.fsa",
    "ctl\x1b\x07\x7f.fsa",
    "q'\"<&>]]>-.fsa",
    "nl\nline\r.fsa",
    "tab\tuni\u00e9\u2028\U0001f916.fsa",
]


def export(fsac, spec, target, out, name=None, cwd=None):
    args = [fsac, "export", "--to", target, spec, "-o", str(out)]
    if name:
        args += ["--name", name]
    subprocess.run(args, check=True, cwd=cwd)
    return Path(out).read_bytes().decode("utf-8")


def hostile(fsac, outdir, target):
    """(file name, exported text) for each hostile name, exported from inside its folder."""
    d = outdir / "specs"
    d.mkdir(exist_ok=True)
    out = []
    for i, n in enumerate(NAMES):
        shutil.copy(DATA / "hostile.fsa", d / n)
        o = outdir / f"out{i}.{'py' if target == 'smach' else target}"
        out.append((n, o, export(fsac, n, target, o, name="Top", cwd=d)))
    assert not (d / "pwned.txt").exists() and not (outdir / "pwned.txt").exists()
    return out


def walk_smach(sm, found):
    for label, child in sm.get_children().items():
        if hasattr(child, "get_children"):
            walk_smach(child, found)
        else:
            found[child.path] = child


def smach_target(fsac, outdir):
    import smach
    from fsac_bridge import Robot
    from fsac_bridge.smach_runtime import Runtime

    smach.set_loggers(lambda *a: None, lambda *a: None, lambda *a: None, lambda *a: None)
    cwd = os.getcwd()
    os.chdir(outdir)
    try:
        for i, (name, path, _) in enumerate(hostile(fsac, outdir, "smach")):
            spec = importlib.util.spec_from_file_location(f"hostile{i}", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            assert not Path("pwned.txt").exists(), "importing the module ran code"
            assert module.SOURCE == name, (module.SOURCE, name)
            sm = module.build(Runtime(Robot()))
            sm.check_consistency()
            states = {}
            walk_smach(sm, states)
            assert sorted(states) == ["class_", "sub/os_system", "sub/print"], sorted(states)
            params = states["sub/print"].params
            assert params == {"what": "lambda", "tries": 2, "careful": True, "at": [0.25, 0.75]}, params
            assert type(params["tries"]) is int and type(params["careful"]) is bool, params
    finally:
        os.chdir(cwd)
    return {"specs": len(NAMES)}


def bt_target(fsac, outdir):
    import behaviortreepy as bt

    def tick(text, script):
        factory = bt.BehaviorTreeFactory()
        paths, holder = [], {}
        outcomes = iter(script)

        def stub(node):
            paths.append(node.full_path())
            holder["tree"].root_blackboard().set_string("outcome", next(outcomes))
            return bt.NodeStatus.SUCCESS

        for s in ("exec", "eval", "True_", "Go"):
            factory.register_simple_action(s, stub)
        tree = factory.create_tree_from_text(text)
        holder["tree"] = tree
        tree.tick_while_running()
        return paths, tree.root_blackboard().get_string("outcome")

    for name, path, text in hostile(fsac, outdir, "bt"):
        ET.fromstring(text.encode("utf-8"))
        paths, outcome = tick(text, ["print", "None_", "done", "__import__", "__import__"])
        assert paths == ["sub/print", "sub/print", "sub/os_system", "sub/print", "class_"], paths
        assert outcome == "__import__", outcome
    spec = str(DATA / "limit2.fsa")
    text = export(fsac, spec, "bt", outdir / "limit2.xml")
    last = tick(text, ["next", "done"])
    over = tick(text, ["next", "next", "next"])
    assert last == (["A", "B"], "done"), last
    assert over == (["A", "B"], "timeout"), over
    return {"specs": len(NAMES), "last_step": last[1], "past_limit": over[1]}


def scxml_target(fsac, outdir):
    from PySide2.QtCore import QCoreApplication
    from PySide2.QtScxml import QScxmlStateMachine

    app = QCoreApplication.instance() or QCoreApplication(sys.argv)

    def run(path, events):
        machine = QScxmlStateMachine.fromFile(str(path))
        errors = [e.description() for e in machine.parseErrors()]
        assert not errors, errors
        machine.start()
        app.processEvents()
        for e in events:
            machine.submitEvent(e)
            for _ in range(5):
                app.processEvents()
        return machine.activeStateNames(True)

    for name, path, text in hostile(fsac, outdir, "scxml"):
        ET.fromstring(text.encode("utf-8"))
        final = run(path, ["None_", "done", "__import__", "__import__"])
        assert final == ["exit.__import__"], final
    spec = str(DATA / "limit2.fsa")
    export(fsac, spec, "scxml", outdir / "limit2.scxml")
    last = run(outdir / "limit2.scxml", ["next", "done"])
    over = run(outdir / "limit2.scxml", ["next", "next"])
    assert last == ["exit.done"], last
    assert over == ["exit.timeout"], over
    return {"specs": len(NAMES), "last_step": last, "past_limit": over}


def check_yasmin(sm, counts):
    children = [c for c in sm if c.tag in ("State", "StateMachine")]
    names = {c.get("name") for c in children}
    finals = {f.get("name") for f in sm.findall("FinalOutcome")}
    assert not names & finals, names & finals
    for c in children:
        keys = [k.get("name") for k in c.findall("Key")]
        assert len(keys) == len(set(keys)), keys
        for k in c.findall("Key"):
            assert k.get("type") in ("in", "out", "in/out"), k.attrib
        for p in c.findall("Param"):
            assert p.get("value") is None and p.get("default_type") and p.get("default_value") is not None, p.attrib
        if c.tag == "StateMachine":
            check_yasmin(c, counts)
        else:
            counts[c.get("name")] = {p.get("name"): (p.get("default_type"), p.get("default_value")) for p in c.findall("Param")}


def yasmin_target(fsac, outdir, editor):
    loaded = []
    specs = [(n, p, t) for n, p, t in hostile(fsac, outdir, "yasmin")]
    for spec in ("explorer.fsa", "pregrasp-evolved.fsa"):
        o = outdir / f"{spec}.xml"
        specs.append((spec, o, export(fsac, str(ROOT / "examples" / spec), "yasmin", o)))
    for name, path, text in specs:
        root = ET.fromstring(text.encode("utf-8"))
        states = {}
        check_yasmin(root, states)
        if name in NAMES:
            assert states["print"] == {
                "fsac_kind": ("str", "robot"), "fsac_state": ("str", "sub/print"),
                "what": ("str", "lambda"), "tries": ("int", "2"), "careful": ("bool", "true"),
                "at": ("list[float]", "[0.25, 0.75]"),
            }, states["print"]
        if editor:
            sys.path.insert(0, editor)
            from yasmin_editor.io import model_from_xml
            from yasmin_editor.model import validate_model
            result = validate_model(model_from_xml(str(path)))
            assert result.is_valid and not result.warnings, (name, str(result))
            loaded.append(name)
    return {"specs": len(specs), "yasmin_loader": len(loaded) if editor else "not run (no checkout named)"}


def main():
    fsac, outdir, target = sys.argv[1], Path(sys.argv[2]).resolve(), sys.argv[3]
    editor = sys.argv[4] if len(sys.argv) > 4 else None
    result = {
        "smach": lambda: smach_target(fsac, outdir),
        "bt": lambda: bt_target(fsac, outdir),
        "scxml": lambda: scxml_target(fsac, outdir),
        "yasmin": lambda: yasmin_target(fsac, outdir, editor),
    }[target]()
    print(json.dumps({"target": target, **result}))


if __name__ == "__main__":
    main()
