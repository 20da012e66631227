"""The SMACH export against the real library (standalone-smach, import `smach`).

1. The explorer, exported, runs 500 trials with the Python robot of
   bindings/python/examples/explorer_world.py (pure skills through
   `fsac serve --pure`): on fsac's worlds exactly `fsac eval`'s successes;
   on the robot's own worlds a rate that does not differ from eval's
   (two-proportion z-test, 95%). `check_consistency()` passes.
2. The pre-grasp automaton (the explorer nested) exports and runs with stub
   robot skills; every trial ends with one of its outcomes.

Usage: python smach_export.py FSAC OUTDIR [TRIALS]; prints one JSON line.
"""

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bindings" / "python" / "examples"))

import smach  # noqa: E402
from fsac_bridge import Robot  # noqa: E402
from fsac_bridge.smach_runtime import Runtime  # noqa: E402
from explorer_world import exploration_robot  # noqa: E402

smach.set_loggers(lambda *a: None, lambda *a: None, lambda *a: None, lambda *a: None)


def export(fsac, spec, out):
    subprocess.run([fsac, "export", "--to", "smach", spec, "-o", str(out)], check=True)
    name = out.stem
    module_spec = importlib.util.spec_from_file_location(name, out)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    return module


def run(module, runtime, trials, world=None):
    endings = []
    module.build(runtime).check_consistency()
    for t in range(trials):
        endings.append(module.run(runtime, t, world))
    return endings


def main():
    fsac, outdir = sys.argv[1], Path(sys.argv[2])
    trials = int(sys.argv[3]) if len(sys.argv) > 3 else 500
    spec = str(ROOT / "examples" / "explorer.fsa")
    ev = json.loads(subprocess.run([fsac, "eval", spec, "--trials", str(trials), "--seed", "1", "--format", "json"],
                                   check=True, capture_output=True, text=True).stdout)
    explorer = export(fsac, spec, outdir / "explorer_smach.py")

    rt = Runtime(exploration_robot(use_fsac_world=True), source=spec, fsac=fsac, seed=1)
    same = run(explorer, rt, trials)
    rt.close()
    same_successes = same.count("success")
    assert same_successes == ev["successes"], (same_successes, ev["successes"], rt.last_fault)
    assert same.count("timeout") == ev["timeouts"], (same.count("timeout"), ev["timeouts"])

    rt = Runtime(exploration_robot(seed=2025), source=spec, fsac=fsac, seed=1)
    own = run(explorer, rt, trials, world={})
    rt.close()
    p1, p2 = ev["successes"] / trials, own.count("success") / trials
    pooled = (p1 + p2) / 2
    z = (p2 - p1) / math.sqrt(max(pooled * (1 - pooled) * 2 / trials, 1e-12))

    # The pre-grasp automaton: stub robot skills on a fixed pattern, the
    # networks (Approach reads fsac's world mirror) through fsac.
    pg_spec = str(ROOT / "examples" / "pregrasp-evolved.fsa")
    pregrasp = export(fsac, pg_spec, outdir / "pregrasp_smach.py")
    stub = Robot()
    calls = {"n": 0}

    def pattern(params, slots):
        calls["n"] += 1
        return "success" if calls["n"] % 3 == 0 else "failure"

    for name in ("RobotMove", "ExitSuccess", "RobotMoveTorso", "ExitGraspable"):
        stub.skill(name)(pattern)
    rt = Runtime(stub, source=pg_spec, fsac=fsac, seed=1)
    pg = run(pregrasp, rt, 20)
    rt.close()
    assert all(e in ("success", "timeout", "fault") for e in pg), pg
    assert "fault" not in pg, rt.last_fault

    print(json.dumps({
        "trials": trials, "eval_rate": p1, "eval_interval": ev["success_ci95"],
        "same_world_successes": same_successes, "python_world_rate": p2, "z": z,
        "python_rate_in_eval_interval": ev["success_ci95"][0] <= p2 <= ev["success_ci95"][1],
        "pregrasp_endings": {e: pg.count(e) for e in set(pg)},
    }))
    assert abs(z) < 1.96, f"SMACH on the robot's worlds {p2:.4f} vs eval {p1:.4f}: z = {z:.2f}"


if __name__ == "__main__":
    main()
