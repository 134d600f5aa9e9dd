"""Generate the SRDFs of the shipped robots (robots/<name>.srdf) with the automatic rule of
``loadopt_ros.collision.pair_rule`` at the default collision margin (0.01 m): the same code as
``loadopt srdf URDF`` (``collision.auto_srdf.auto_srdf``). Documented in robots/README.md.

    python scripts/make_srdf.py          # after scripts/make_robots.py
"""

import pathlib
import sys
from collections import Counter

from loadopt_ros import robots
from loadopt_ros.collision.pair_rule import DEFAULT_MARGIN
from loadopt_ros.collision.auto_srdf import auto_srdf

OUT = pathlib.Path(__file__).resolve().parent.parent / "robots"


def srdf_text(name: str) -> str:
    """The SRDF of one shipped robot (the full URDF: locked joints are a task's choice)."""
    path = robots.model_info(name).urdf_path
    text, _, _ = auto_srdf(str(path), DEFAULT_MARGIN, generator="scripts/make_srdf.py")
    return text


def main() -> int:
    for name in robots.model_names():
        path = robots.model_info(name).urdf_path
        text, reasons, _ = auto_srdf(str(path), DEFAULT_MARGIN, generator="scripts/make_srdf.py")
        (OUT / f"{name}.srdf").write_text(text, encoding="utf-8")
        counts = ", ".join(f"{r} {n}" for r, n in sorted(Counter(reasons.values()).items()))
        print(f"wrote robots/{name}.srdf: {len(reasons)} disabled pairs ({counts})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
