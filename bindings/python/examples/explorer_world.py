"""The exploration experiment's robot skills in plain Python, with their own
world (the room of examples/pr2/world.fsa re-written here, not fsac's code).

Run: python3 explorer_world.py [TRIALS] [path/to/fsac] (from the repository root).
"""

import math
import random
import sys

from fsac_bridge import Robot


class Room:
    """A random room: a table with an object on it; the robot starts at the origin."""

    def __init__(self, rng: random.Random):
        while True:
            self.size_x = rng.uniform(3.3, 5.0)
            self.size_y = rng.uniform(3.3, 5.0)
            self.room = box(self.size_x / 2, 0, self.size_x, self.size_y)
            tx = rng.uniform(1.5, self.size_x - 1.1)
            ty = rng.uniform(-self.size_y / 2 + 1.1, self.size_y / 2 - 1.1)
            self.table = box(tx, ty, rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2))
            t = self.table
            ox = rng.uniform(t[0] - t[2] / 2, t[0] + t[2] / 2)
            oy = rng.uniform(t[1] - t[3] / 2, t[1] + t[3] / 2)
            self.object = box(ox, oy, 0.03, 0.03)
            self.robot = (0.0, 0.0, 0.0)
            self.seen = False
            if not (in_view(self.robot, ox, oy) or in_view(self.robot, tx, ty)):
                return


def _from_fsac(world):
    room = Room.__new__(Room)
    g = lambda k: world[k]
    room.size_x, room.size_y = g("size_x"), g("size_y")
    room.room = box(g("room.x"), g("room.y"), g("room.w"), g("room.l"))
    room.table = box(g("table.x"), g("table.y"), g("table.w"), g("table.l"))
    room.object = box(g("object.x"), g("object.y"), g("object.w"), g("object.l"))
    room.robot = (g("robot.x"), g("robot.y"), g("robot.theta"))
    room.seen = g("seen")
    return room


Room.from_fsac = staticmethod(_from_fsac)


def box(x, y, w, l):
    return (x, y, w, l)


def wrap(a):
    if a > math.pi:
        return a - 2 * math.pi
    if a < -math.pi:
        return a + 2 * math.pi
    return a


def in_view(pose, x, y):
    """A 90 degree cone, 1.5 m deep."""
    bearing = wrap(math.atan2(y - pose[1], x - pose[0]) - pose[2])
    return abs(bearing) <= math.pi / 4 and math.hypot(x - pose[0], y - pose[1]) < 1.5


def contains(b, x, y):
    return b[0] - b[2] / 2 <= x <= b[0] + b[2] / 2 and b[1] - b[3] / 2 <= y <= b[1] + b[3] / 2


def overlaps(a, b):
    return (
        a[0] - a[2] / 2 <= b[0] + b[2] / 2
        and b[0] - b[2] / 2 <= a[0] + a[2] / 2
        and a[1] - a[3] / 2 <= b[1] + b[3] / 2
        and b[1] - b[3] / 2 <= a[1] + a[3] / 2
    )


def footprint(pose):
    return box(pose[0], pose[1], 0.5, 0.5)


def lerp(a, b, t):
    return a + (b - a) * t


def exploration_robot(seed: int = 7, use_fsac_world: bool = False) -> Robot:
    """A Robot implementing RobotMove and ExitSuccess on its own rooms (or,
    with `use_fsac_world`, on the room fsac drew, which must then give
    exactly `fsac eval`'s trials)."""
    robot = Robot()
    rng = random.Random(seed)
    state = {}

    @robot.on_trial_start
    def reset(trial, world):
        state["room"] = Room(rng) if not use_fsac_world else Room.from_fsac(world)

    @robot.skill("RobotMove")
    def move(params, slots):
        room = state["room"]
        target = slots.get("net")
        if target is None:
            return "failure"
        goal = (lerp(0, 5, target[0]), lerp(-2.5, 2.5, target[1]), lerp(-math.pi, math.pi, target[2]))
        if (
            not contains(room.room, goal[0], goal[1])
            or overlaps(footprint(goal), room.table)
            or overlaps(footprint(goal), room.object)
        ):
            return "failure"
        room.robot = goal
        return "success"

    @robot.skill("ExitSuccess")
    def exit_success(params, slots):
        room = state["room"]
        if in_view(room.robot, room.object[0], room.object[1]):
            room.seen = True
            return "success"
        return "failure"

    return robot


if __name__ == "__main__":
    trials = sys.argv[1] if len(sys.argv) > 1 else "500"
    fsac = sys.argv[2] if len(sys.argv) > 2 else "fsac"
    s = exploration_robot().run([fsac, "serve", "examples/explorer.fsa", "--trials", trials])
    print(f"{s.successes} of {s.trials} trials succeeded (fsac exit {s.returncode})")
    sys.stderr.write(s.stderr)
