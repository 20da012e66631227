"""The explorer through the bridge from Python (issue 11 item 3).

1. A Python robot that runs the exploration skills on the world fsac drew
   must give exactly `fsac eval`'s trials (the bridge changes nothing).
2. A Python robot with its own world code (its own random rooms) must reach
   `fsac eval`'s success rate: the two rates may not differ significantly
   (two-proportion z-test at 95%), and the Python rate is reported against
   eval's 95% interval.

Usage: python explorer_bridge.py FSAC [TRIALS]; prints one JSON line of results.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bindings" / "python" / "examples"))

from explorer_world import exploration_robot  # noqa: E402


def main() -> None:
    fsac = sys.argv[1]
    trials = int(sys.argv[2]) if len(sys.argv) > 2 else 500
    spec = str(ROOT / "examples" / "explorer.fsa")
    ev = json.loads(
        subprocess.run(
            [fsac, "eval", spec, "--trials", str(trials), "--seed", "1", "--format", "json"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    eval_successes = ev["successes"]
    cmd = [fsac, "serve", spec, "--trials", str(trials), "--seed", "1"]

    same = exploration_robot(use_fsac_world=True).run(cmd)
    assert same.returncode == 0, same.stderr
    assert same.trials == trials, same.stderr
    assert same.successes == eval_successes, (same.successes, eval_successes)

    own = exploration_robot(seed=2024).run(cmd)
    assert own.returncode == 0, own.stderr
    assert own.trials == trials
    p1, p2 = eval_successes / trials, own.successes / trials
    pooled = (eval_successes + own.successes) / (2 * trials)
    se = math.sqrt(max(pooled * (1 - pooled) * 2 / trials, 1e-12))
    z = (p2 - p1) / se
    lo, hi = ev["success_ci95"]
    print(json.dumps({
        "trials": trials,
        "eval_rate": p1,
        "eval_interval": [lo, hi],
        "same_world_successes": same.successes,
        "python_world_rate": p2,
        "z": z,
        "python_rate_in_eval_interval": lo <= p2 <= hi,
        "served": own.stderr.strip().splitlines()[-1] if own.stderr.strip() else "",
    }))
    assert abs(z) < 1.96, f"python world {p2:.4f} vs eval {p1:.4f}: z = {z:.2f}"


if __name__ == "__main__":
    main()
