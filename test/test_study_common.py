"""Shared pieces of the study tests: a small YuMi study written to a temporary folder."""

import os
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
EXAMPLE_TASK = REPO / "examples" / "yumi_push.yaml"


def base_task(time_budget=30.0) -> dict:
    """examples/yumi_push.yaml with a long budget: no test solve may stop on time (that would
    make its numbers depend on the machine's load)."""
    d = yaml.safe_load(EXAMPLE_TASK.read_text())
    d["time_budget"] = time_budget
    return d


def small_study(nu=4, nv=4, **sweep) -> dict:
    """A plate of nu x nv TCP positions (tool down) under the YuMi right arm, pressing down and
    pushing along x, with objectives rms and force; 2 x 2 x nu x nv tasks by default."""
    sw = {
        "positions": {
            "plane": {
                "origin": [0.15, -0.6, 0.5],
                "u": [0.3, 0, 0],
                "v": [0, 0.5, 0],
                "nu": nu,
                "nv": nv,
            }
        },
        "orientations": [[1, 0, 0, 0]],
        "wrenches": {"list": [[0, 0, -10, 0, 0, 0], [5, 0, 0, 0, 0, 0]]},
        "objectives": ["rms", "force"],
    }
    sw.update(sweep)
    return {"name": "test_plate", "task": base_task(), "sweep": sw}


def write_study(folder, d, name="study.yaml") -> str:
    path = os.path.join(str(folder), name)
    with open(path, "w") as f:
        yaml.safe_dump(d, f, sort_keys=False)
    return path
