"""The SCXML export run in Qt's SCXML interpreter (PySide2 QtScxml, Debian's
python3-pyside2.qtscxml, system python3): outcomes submitted as events on a
scripted sequence; the path of active states and the final state are checked.

Usage: python3 scxml_export.py FSAC OUTDIR; prints one JSON line.
"""

import json
import subprocess
import sys
from pathlib import Path

from PySide2.QtCore import QCoreApplication
from PySide2.QtScxml import QScxmlStateMachine

ROOT = Path(__file__).resolve().parents[2]
app = QCoreApplication.instance() or QCoreApplication(sys.argv)


def leaf(machine, prefix):
    names = [n for n in machine.activeStateNames(False) if n.startswith(prefix)]
    return names


def run(fsac, spec, out, events):
    subprocess.run([fsac, "export", "--to", "scxml", spec, "-o", str(out)], check=True)
    machine = QScxmlStateMachine.fromFile(str(out))
    errors = [e.description() for e in machine.parseErrors()]
    assert not errors, errors
    machine.start()
    app.processEvents()
    path = []
    for e in events:
        active = [n for n in machine.activeStateNames(True)]
        path.append(active[-1] if active else None)
        machine.submitEvent(e)
        for _ in range(5):
            app.processEvents()
    final = machine.activeStateNames(True)
    return path, final, machine.isRunning()


def main():
    fsac, outdir = sys.argv[1], Path(sys.argv[2])
    ex = str(ROOT / "examples" / "explorer.fsa")
    path, final, running = run(fsac, ex, outdir / "explorer.scxml",
                               ["success", "failure", "success", "failure", "success", "success"])
    want = ["Explorer." + s for s in ["NeuralNetwork_49", "RobotMove_76", "RobotMove_69", "ExitSuccess_43", "NeuralNetwork_20", "ExitSuccess_33"]]
    assert path == want, path
    assert not running and final == ["exit.success"], (final, running)
    # `timeout` from any state ends the machine in its timeout final state.
    path2, final2, running2 = run(fsac, ex, outdir / "explorer2.scxml", ["success", "timeout"])
    assert path2 == want[:2] and not running2 and final2 == ["exit.timeout"], (path2, final2)

    pg = str(ROOT / "examples" / "pregrasp-evolved.fsa")
    path3, final3, running3 = run(fsac, pg, outdir / "pregrasp.scxml",
                                  ["success", "failure", "success", "failure", "success", "success", "success"])
    nested = ["PreGrasp.Explorer_13." + s for s in want_states()]
    assert path3[:6] == nested, path3
    # The nested explorer's exit `success` leaves the compound state for the
    # target of `Explorer_13`'s `success`.
    text = Path(pg).read_text()
    after = text.split("state Explorer_13 = Explorer {", 1)[1].split("success -> ", 1)[1].split()[0]
    assert path3[6] == "PreGrasp." + after, (after, path3)
    print(json.dumps({"explorer_path": path, "pregrasp_path": path3, "pregrasp_running": running3}))


def want_states():
    return ["NeuralNetwork_49", "RobotMove_76", "RobotMove_69", "ExitSuccess_43", "NeuralNetwork_20", "ExitSuccess_33"]


if __name__ == "__main__":
    main()
