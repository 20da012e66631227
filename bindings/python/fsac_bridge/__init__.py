"""Python robot skills for fsac's runtime bridge (`fsac serve`, docs/bridge.md).

fsac is the executive: it runs the automaton, runs the pure skills (the
networks) itself and sends each state of a robot skill here as one JSON-RPC
2.0 request per line on the child's stdout; this module answers on its stdin.
"""

import json
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional

PROTOCOL = 1

__all__ = ["Robot", "Reply", "Summary", "SkillError", "PROTOCOL"]


class SkillError(Exception):
    """Raise from a skill to report an error: fsac ends the trial as `fault` and stops."""


@dataclass
class Reply:
    """A skill's answer: the outcome, slot writes (None empties a slot) and world fields."""

    outcome: str
    slots: Dict[str, Any] = field(default_factory=dict)
    world: Dict[str, Any] = field(default_factory=dict)


@dataclass
class Summary:
    """What a run did: one ending per trial (`success`, `failure`, `timeout`, `fault`)."""

    endings: List[str] = field(default_factory=list)
    rewards: List[float] = field(default_factory=list)
    returncode: Optional[int] = None
    stderr: str = ""
    skills: List[dict] = field(default_factory=list)

    @property
    def trials(self) -> int:
        return len(self.endings)

    @property
    def successes(self) -> int:
        return sum(1 for e in self.endings if e == "success")


class Robot:
    """Skill implementations by name, and the loop that serves them to fsac."""

    def __init__(self) -> None:
        self._skills: Dict[str, Callable[..., Any]] = {}
        self._trial_start: Optional[Callable[[int, dict], Any]] = None
        self._trial_end: Optional[Callable[[int, str], Any]] = None

    def skill(self, name: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        """Decorator: `fn(params, slots)` implements robot skill `name`.

        `params` maps parameter names to values in units (a number, or a
        list for `real[N]`); `slots` maps the slots the skill reads to their
        values (None while empty). Return an outcome name, a tuple
        `(outcome, slot_writes)`, or a `Reply`.
        """

        def register(fn: Callable[..., Any]) -> Callable[..., Any]:
            self._skills[name] = fn
            return fn

        return register

    def on_trial_start(self, fn: Callable[[int, dict], Any]) -> Callable[[int, dict], Any]:
        """Decorator: `fn(trial, world)` resets the robot; `world` is the world
        fsac drew (by field: `robot.x`, ...), for robots that simulate. It may
        return world fields for fsac's mirror."""
        self._trial_start = fn
        return fn

    def on_trial_end(self, fn: Callable[[int, str], Any]) -> Callable[[int, str], Any]:
        """Decorator: `fn(trial, ending)` is told how each trial ended."""
        self._trial_end = fn
        return fn

    @staticmethod
    def reply(outcome: str, slots: Optional[dict] = None, world: Optional[dict] = None) -> Reply:
        return Reply(outcome, slots or {}, world or {})

    # ------------------------------------------------------------ serving

    def _answer(self, method: str, params: dict, summary: Summary) -> Any:
        if method == "initialize":
            summary.skills = params.get("skills", [])
            missing = [s["name"] for s in summary.skills if s["name"] not in self._skills]
            if missing:
                raise SkillError("no implementation for robot skill(s): " + ", ".join(missing))
            return {"protocol": PROTOCOL}
        if method == "trial/start":
            start = self._trial_start
            world = start(params["trial"], params.get("world", {})) if start else None
            return {"world": world} if world else {}
        if method == "skill/run":
            fn = self._skills.get(params["skill"])
            if fn is None:
                raise SkillError(f"no implementation for robot skill {params['skill']}")
            r = fn(params.get("params", {}), params.get("slots", {}))
            if isinstance(r, str):
                r = Reply(r)
            elif isinstance(r, tuple):
                r = Reply(*r)
            out: Dict[str, Any] = {"outcome": r.outcome}
            if r.slots:
                out["slots"] = r.slots
            if r.world:
                out["world"] = r.world
            return out
        if method == "shutdown":
            return None
        raise SkillError(f"unknown method {method}")

    def serve(self, inp, out, summary: Optional[Summary] = None) -> Summary:
        """Answers fsac's messages read from `inp` (lines) on `out` until fsac ends."""
        summary = summary if summary is not None else Summary()
        for line in inp:
            line = line.strip()
            if not line:
                continue
            msg = json.loads(line)
            method = msg.get("method")
            params = msg.get("params") or {}
            if "id" not in msg:  # a notification
                if method == "trial/end":
                    summary.endings.append(params["ending"])
                    summary.rewards.append(params.get("reward", 0.0))
                    if self._trial_end:
                        self._trial_end(params["trial"], params["ending"])
                elif method == "exit":
                    break
                continue
            try:
                reply = {"jsonrpc": "2.0", "id": msg["id"], "result": self._answer(method, params, summary)}
            except SkillError as e:
                reply = {"jsonrpc": "2.0", "id": msg["id"], "error": {"code": -32000, "message": str(e)}}
            try:
                out.write(json.dumps(reply) + "\n")
                out.flush()
            except (BrokenPipeError, ConnectionResetError):
                # fsac has gone (it gave up waiting: a time-out, a cancel);
                # its exit status and stderr say why.
                break
            if method == "shutdown":
                break
        return summary

    def run(self, command: List[str], stderr=None) -> Summary:
        """Starts `command` (an `fsac serve ...` line), serves it, and waits for it."""
        proc = subprocess.Popen(
            command,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE if stderr is None else stderr,
            text=True,
            bufsize=1,
        )
        summary = Summary()
        # fsac's stderr is read as it comes: a spec with many warnings fills
        # a pipe (64 KiB) before the first request, and fsac would wait.
        err = _Drain(proc.stderr) if proc.stderr else None
        try:
            self.serve(proc.stdout, proc.stdin, summary)
        finally:
            try:
                proc.stdin.close()
            except (BrokenPipeError, ConnectionResetError):
                pass
            summary.returncode = proc.wait()
            summary.stderr = err.text() if err else ""
        return summary


class _Drain:
    """Reads a text stream to its end on a thread; `text()` waits for it."""

    def __init__(self, stream) -> None:
        self._parts: List[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for chunk in iter(lambda: stream.read(8192), ""):
            self._parts.append(chunk)

    def text(self) -> str:
        self._thread.join()
        return "".join(self._parts)

    def so_far(self) -> str:
        return "".join(self._parts)


def main() -> None:  # pragma: no cover - a manual entry point
    print("fsac_bridge: import it and register skills; see bindings/python/README.md", file=sys.stderr)
