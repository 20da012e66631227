"""The independent oracle of fsac's LTLf translation (tests/it/props.rs).

Usage: ltlf_oracle.py FORMULAS ATOMS

FORMULAS holds one LTLf formula a line in ltlf2dfa's syntax over the atoms
`a`, `b`, ... (ATOMS of them). For each, ltlf2dfa asks MONA for the DFA
(DOT text: states, accepting states, edges labelled with boolean formulas
over the atoms); this prints it as one JSON line: `init`, `accepting` (by
state), `delta` (by state, by letter; bit k of a letter is atom k), the
transition table complete over every valuation of the atoms.
"""

import json
import re
import sys

from ltlf2dfa.parser.ltlf import LTLfParser


def guard(label, names):
    """A DOT edge label (`~a & b | c`, `true`) as a Python predicate on a valuation."""
    expr = label.strip()
    if expr in ("true", ""):
        return lambda v: True
    if expr == "false":
        return lambda v: False
    py = expr.replace("~", " not ").replace("&", " and ").replace("|", " or ").replace("!", " not ")
    code = compile(py.strip(), "<guard>", "eval")
    return lambda v: bool(eval(code, {"__builtins__": {}, "true": True, "false": False}, dict(zip(names, v))))


def table(dot, atoms):
    names = [chr(ord("a") + k) for k in range(atoms)]
    accepting = set()
    m = re.search(r"node \[shape = doublecircle\];([^\n]*)", dot)
    if m:
        accepting = {int(s) for s in re.findall(r"\d+", m.group(1))}
    init = int(re.search(r"init -> (\d+);", dot).group(1))
    edges = []
    states = {init} | accepting
    for src, dst, label in re.findall(r"(\d+) -> (\d+) \[label=\"([^\"]*)\"\];", dot):
        edges.append((int(src), int(dst), guard(label, names)))
        states |= {int(src), int(dst)}
    order = sorted(states)
    index = {s: i for i, s in enumerate(order)}
    # A sink for valuations no edge takes (MONA leaves none, but be total).
    sink = len(order)
    delta = []
    for s in order:
        row = []
        for letter in range(1 << atoms):
            v = [bool(letter >> k & 1) for k in range(atoms)]
            to = [d for (a, d, g) in edges if a == s and g(v)]
            if len(set(to)) > 1:
                raise SystemExit(f"non-deterministic at {s} on {v}: {to}")
            row.append(index[to[0]] if to else sink)
        delta.append(row)
    delta.append([sink] * (1 << atoms))
    return {
        "init": index[init],
        "accepting": [s in accepting for s in order] + [False],
        "delta": delta,
    }


def main():
    path, atoms = sys.argv[1], int(sys.argv[2])
    parser = LTLfParser()
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            dot = parser(line).to_dfa()
            print(json.dumps(table(dot, atoms)), flush=True)


if __name__ == "__main__":
    main()
