"""A client of `fsac serve --pure`: runs an automaton's pure skills (the
networks) inside fsac, bit for bit as in evaluation, for executives that run
the automaton themselves (the SMACH export)."""

import json
import subprocess
from typing import Any, Dict, List, Optional, Tuple

from . import _Drain


class PureSkills:
    def __init__(self, command: List[str]):
        self.proc = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1
        )
        # Read as it comes: warnings over a pipe's 64 KiB would block fsac.
        self._stderr = _Drain(self.proc.stderr)
        self.next_id = 0
        self.call("initialize", {"protocol": 1})

    @property
    def stderr(self) -> str:
        """What fsac wrote to stderr so far (all of it after `close`)."""
        return self._stderr.so_far()

    def call(self, method: str, params: Any) -> Any:
        self.next_id += 1
        try:
            self.proc.stdin.write(json.dumps({"jsonrpc": "2.0", "id": self.next_id, "method": method, "params": params}) + "\n")
            self.proc.stdin.flush()
            line = self.proc.stdout.readline()
        except (BrokenPipeError, ConnectionResetError):
            line = ""
        if not line:
            self.proc.wait()
            raise RuntimeError("fsac serve --pure ended: " + self._stderr.text())
        msg = json.loads(line)
        if "error" in msg:
            raise RuntimeError(msg["error"]["message"])
        return msg["result"]

    def trial(self, trial: int) -> dict:
        """Starts trial t (fsac's random stream as `fsac eval` trial t); the world fsac drew."""
        return self.call("trial/start", {"trial": trial}).get("world", {})

    def run(self, state: str, slots: Dict[str, Any], world: Optional[dict] = None) -> Tuple[str, Dict[str, Any]]:
        r = self.call("pure/run", {"state": state, "slots": slots, "world": world or {}})
        return r["outcome"], r.get("slots", {})

    def close(self) -> None:
        try:
            self.call("shutdown", None)
        except Exception:
            pass
        try:
            self.proc.stdin.close()
        except (BrokenPipeError, ConnectionResetError):
            pass
        self.proc.wait()
        self._stderr.text()
