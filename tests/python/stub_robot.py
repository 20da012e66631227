"""A stub robot for the bridge benchmark (benches/bridge.rs): every robot
skill answers `failure` at once, so each explorer trial runs its 30 steps
(two thirds of them round trips) and times out.

Usage: python stub_robot.py FSAC TRIALS; fsac's summary line goes to stdout.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bindings" / "python"))

from fsac_bridge import Robot  # noqa: E402

robot = Robot()
for name in ("RobotMove", "ExitSuccess"):
    robot.skill(name)(lambda params, slots: "failure")
spec = str(Path(__file__).resolve().parents[2] / "examples" / "explorer.fsa")
s = robot.run([sys.argv[1], "serve", spec, "--trials", sys.argv[2]])
assert s.returncode == 0, s.stderr
print(s.stderr.strip().splitlines()[-1])
