"""The Python client against the real `fsac` (issue 23 item 21).

late: a skill that answers after fsac's time-out: `Robot.run` returns the
  summary (fsac's exit 1 and its message), no BrokenPipeError.
warnings: a spec with 400 warnings (W0201, well over a pipe's 64 KiB of
  stderr): `Robot.run` and `PureSkills` still run it (they read fsac's
  stderr as it comes), and the summary carries the warnings.

Usage: python bridge_client.py FSAC DIR; each case prints one line. A
watchdog fails the script after 60 s, so a deadlock is a failure, not a hang.
"""

import os
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bindings" / "python"))

from fsac_bridge import Robot  # noqa: E402
from fsac_bridge.pure import PureSkills  # noqa: E402


def watchdog(seconds: float) -> None:
    def fire() -> None:
        print(f"deadlock: still running after {seconds} s", file=sys.stderr, flush=True)
        os._exit(3)

    t = threading.Timer(seconds, fire)
    t.daemon = True
    t.start()


def late(fsac: str) -> None:
    robot = Robot()

    @robot.skill("RobotMove")
    def move(params, slots):
        time.sleep(1.0)
        return "failure"

    robot.skill("ExitSuccess")(lambda params, slots: "failure")
    spec = str(ROOT / "examples" / "explorer.fsa")
    s = robot.run([fsac, "serve", spec, "--trials", "3", "--timeout", "0.2"])
    assert s.returncode == 1, (s.returncode, s.stderr)
    assert "did not answer `skill/run`" in s.stderr, s.stderr
    print("late:", s.stderr.strip().splitlines()[-1])


WARNED = """
world W { x: real = 0 }
robot skill Go -> exit done { done }
fsa M -> done {
    start G
    state G = Go { }
}
"""


def warnings(fsac: str, folder: str) -> None:
    spec = Path(folder) / "warned.fsa"
    fns = "".join(f"fn share{i}(count: int, n: int) -> real {{ count / n * 0.5 }}\n" for i in range(400))
    spec.write_text(WARNED + fns)
    robot = Robot()
    robot.skill("Go")(lambda params, slots: "done")
    s = robot.run([fsac, "serve", str(spec), "--trials", "2"])
    assert s.returncode == 0, (s.returncode, s.stderr[-2000:])
    assert s.successes == 0 and s.trials == 2, s
    assert s.stderr.count("W0201") >= 400 and len(s.stderr) > 64 * 1024, len(s.stderr)
    print("warnings: Robot.run served with", len(s.stderr), "bytes of stderr")
    pure = PureSkills([fsac, "serve", "--pure", str(spec)])
    world = pure.trial(0)
    assert world == {"x": 0}, world
    pure.close()
    print("warnings: PureSkills served with", len(pure.stderr), "bytes of stderr")
    assert pure.stderr.count("W0201") >= 400


def main() -> None:
    watchdog(60)
    fsac, folder = sys.argv[1], sys.argv[2]
    late(fsac)
    warnings(fsac, folder)


if __name__ == "__main__":
    main()
