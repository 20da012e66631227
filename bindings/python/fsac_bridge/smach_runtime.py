"""What a module from `fsac export --to smach` runs on: `FsacState` (one
state of the automaton, robot or pure) and `Runtime` (the robot's skills,
fsac for the pure ones, and the transition counters). See docs/export.md."""

from typing import Any, Callable, Dict, List, Optional

import smach

from . import Reply, Robot
from .pure import PureSkills


class Runtime:
    """Runs the states of exported machines.

    robot: a `fsac_bridge.Robot` whose registered functions implement the
    robot skills. fsac/source/seed: how to start `fsac serve --pure` for the
    pure skills. world: an optional function returning the world fields the
    pure skills read (by name, `robot.x`), as the robot perceives them.
    """

    def __init__(self, robot: Robot, source: Optional[str] = None, fsac: str = "fsac", seed: int = 1,
                 limit: Optional[int] = None, world: Optional[Callable[[], dict]] = None):
        self.robot = robot
        self.pure = PureSkills([fsac, "serve", "--pure", source, "--seed", str(seed)]) if source else None
        self.limit = limit
        self.world = world
        self.steps = 0
        self.own: Dict[str, int] = {}
        self.limits: Dict[str, Optional[int]] = {}
        self.last_fault: Optional[str] = None

    def machine(self, sm: smach.StateMachine, name: str, prefix: str, limit: Optional[int]) -> None:
        """Registers a machine: its own limit, and its entry as one step of its parent."""
        self.limits[prefix] = limit
        if prefix == "" and self.limit is None:
            self.limit = limit if limit is not None else 30

        def entered(userdata, initial_states, *args):
            if prefix:
                parent = prefix[: prefix[:-1].rfind("/") + 1]
                self.steps += 1
                self.own[parent] = self.own.get(parent, 0) + 1
            self.own[prefix] = 0

        sm.register_start_cb(entered)

    def start_trial(self, trial: int, world: Optional[dict] = None) -> None:
        self.steps = 0
        self.own = {}
        self.last_fault = None
        drawn = self.pure.trial(trial) if self.pure else {}
        if self.robot._trial_start:
            self.robot._trial_start(trial, world if world is not None else drawn)

    def may_run(self, prefix: str) -> bool:
        own = self.limits.get(prefix)
        return self.steps < (self.limit or 30) and (own is None or self.own.get(prefix, 0) < own)

    def close(self) -> None:
        if self.pure:
            self.pure.close()


class FsacState(smach.State):
    """One state: runs its skill once and returns the outcome (or `timeout`, `fault`)."""

    def __init__(self, runtime: Runtime, path: str, skill: str, who: str, outcomes: List[str],
                 reads: List[str], writes: List[str], params: Dict[str, Any], machine: str):
        smach.State.__init__(self, outcomes=outcomes + ["timeout", "fault"], input_keys=reads, output_keys=writes)
        self.rt, self.path, self.skill, self.who = runtime, path, skill, who
        self.skill_outcomes, self.reads, self.writes, self.params = outcomes, reads, writes, params
        self.prefix = path[: path.rfind("/") + 1]

    def execute(self, userdata) -> str:
        rt = self.rt
        if not rt.may_run(self.prefix):
            return "timeout"
        rt.steps += 1
        rt.own[self.prefix] = rt.own.get(self.prefix, 0) + 1
        slots = {k: getattr(userdata, k) for k in self.reads}
        try:
            if self.who == "robot":
                r = rt.robot._skills[self.skill](self.params, slots)
                r = Reply(r) if isinstance(r, str) else Reply(*r) if isinstance(r, tuple) else r
                outcome, writes = r.outcome, r.slots
            else:
                world = rt.world() if rt.world else None
                outcome, writes = rt.pure.run(self.path, slots, world)
        except Exception as e:  # a skill that raises ends the run as a fault
            rt.last_fault = f"{self.path}: {e}"
            return "fault"
        for k, v in writes.items():
            if k in self.writes:
                setattr(userdata, k, v)
        if outcome not in self.skill_outcomes:
            rt.last_fault = f"{self.path}: unknown outcome {outcome!r}"
            return "fault"
        return outcome
