"""Readers per format in a loadopt_ros package folder: which modules parse robot XML, SRDF,
parameter files, open files with a bound, define rotation helpers or compose forward kinematics by
hand. The figures before and after a change of the readers.

    python scripts/readers_per_format.py                       # this checkout's loadopt_ros/
    python scripts/readers_per_format.py /path/to/loadopt_ros  # another checkout (e.g. main's)

The rotation, FK and XML columns are test/test_readers.py's source scan (the test requires them
empty outside the reader modules); the others are plain text searches of the source.
"""

import argparse
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))

from test_readers import fk_violations, rotation_violations  # noqa: E402

XML_IMPORT = re.compile(
    r"^\s*(import (xml\.(etree|dom|parsers)|lxml|defusedxml)|from (xml\.(etree|dom|parsers)|lxml"
    r"|defusedxml)[\w.]* import|from xml\.sax import|import xml\.sax\b(?!\.saxutils))",
    re.M,
)
SRDF_PARSE = re.compile(r"^\s*def (_srdf_root|parse_srdf)\(", re.M)
YAML_LOAD = re.compile(r"\b(yaml|yamltext)\.(safe_)?load\(")
PARAMS = re.compile(r"ros__parameters|NODE_NAME")
BOUNDED_OPEN = re.compile(r"os\.open\(.*O_NONBLOCK")


def counts(root: Path) -> dict:
    """{what: sorted module paths} for the package folder ``root``."""
    texts = {p.relative_to(root).as_posix(): p.read_text() for p in sorted(root.rglob("*.py"))}
    found = {
        "modules importing an XML parser": [m for m, t in texts.items() if XML_IMPORT.search(t)],
        "SRDF parse functions": [m for m, t in texts.items() if SRDF_PARSE.search(t)],
        "parameter-file YAML readers": [
            m for m, t in texts.items() if YAML_LOAD.search(t) and PARAMS.search(t)
        ],
        "bounded file readers (os.open O_NONBLOCK)": [
            m for m, t in texts.items() if BOUNDED_OPEN.search(t)
        ],
        "rotation-helper modules outside rotations.py": sorted(
            {m for m, _, _ in rotation_violations(root)}
        ),
        "hand-composed FK chains": sorted({m for m, _ in fk_violations(root)}),
    }
    return found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("package", nargs="?", default=str(REPO / "loadopt_ros"))
    args = ap.parse_args(argv)
    for what, modules in counts(Path(args.package)).items():
        print(f"{what}: {len(modules)}  {' '.join(modules)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
