"""Where the follow loop's thread spends its CPU, section by section, in the node over DDS:

    source env.sh && python -m bench.follow_loop_sections [--repo PATH] [--seconds 10]
        [--json PATH]

Runs ``bench.follow_node_bench`` (the node in its own process, the robot in this one) on a copy
of ``PATH/loadopt_ros`` (default: this checkout; another checkout, e.g. ``git worktree add
/tmp/main main``, gives its figures beside these) whose ``follow_loop._Loop.one_cycle`` adds the
CPU time of its thread (``time.thread_time``) spent in each section of a cycle: the inputs (the
streams' takes and their decoding), the library cycle (``FollowSession.cycle``), the stamp (the
node's clock), the publishing (command, trajectory, status, feedback) and the log. Printed (and
written with ``--json``) as ms per cycle beside the benchmark's own figures; ``outside_library``
is their sum without the library's; ``gc`` (ms) and ``gc_collections`` per cycle: the garbage
collector's collections in the node process (any thread; within the sections). The copy is
instrumented by pattern (the lines of ``one_cycle``), so a checkout whose ``one_cycle`` reads
otherwise is refused by name.

The instrumentation itself costs about a microsecond per section per cycle (ten thread-clock
reads). On a shared machine every figure depends on what else runs: alternate two checkouts and
give the load with each.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Dict, List, Optional

REPO = Path(__file__).resolve().parent.parent
SECTIONS = [
    (r"inp = self\.action\._inputs\(t0\)", "inputs"),
    (r"c = session\.cycle\(inp\)", "library"),
    (
        r"stamp(_ns)? = (self\.node\.get_clock\(\)\.now\(\)\.[a-z_()]+"
        r"|clock_ns\(self\.node\.get_clock\(\)\))",
        "stamp",
    ),
    (r"st = self\.publish\(c, stamp(_ns)?, logged\)", "publish"),
    (r"self\.logger\.cycle\(self\.k, state_before, inp, c, st\)", "log"),
]
# the collector's collections and their CPU in the node process (any thread: gc.callbacks)
GC_COUNT = """_SECTIONS = {}
import gc as _gc
_GC_T0 = [0.0]


def _gc_count(phase, _info):
    if phase == "start":
        _GC_T0[0] = time.thread_time()
        _SECTIONS["gc_collections"] = _SECTIONS.get("gc_collections", 0.0) + 1.0
    else:
        _SECTIONS["gc"] = _SECTIONS.get("gc", 0.0) + time.thread_time() - _GC_T0[0]


_gc.callbacks.append(_gc_count)
"""
# the loop's close (typed or not: any checkout)
CLOSE = re.compile(r"^    def close\(self, result(: Any)?\) -> None:\n", re.M)


def instrument(source: str, out_path: str) -> str:
    """follow_loop.py's text with each section timed; the sums go to ``out_path`` (JSON) when
    the goal's loop closes."""
    for pattern, key in SECTIONS:
        m = re.search(r"^( +)(" + pattern + r")((?:  #.*)?)$", source, re.M)
        if m is None:
            raise SystemExit(f"follow_loop.py: no line for section {key!r} ({pattern})")
        ind, line = m.group(1), m.group(2) + m.group(m.re.groups)  # with its comment
        timed = (
            f"{ind}_t0 = time.thread_time()\n{ind}{line}\n"
            f"{ind}_SECTIONS[{key!r}] = _SECTIONS.get({key!r}, 0.0) + time.thread_time() - _t0"
        )
        source = source[: m.start()] + timed + source[m.end() :]
    close = CLOSE.search(source)
    if close is None or "\nR = Follow.Result\n" not in source:
        raise SystemExit("follow_loop.py: no _Loop.close or no R = Follow.Result")
    source = source.replace("\nR = Follow.Result\n", "\nR = Follow.Result\n" + GC_COUNT, 1)
    dump = (
        f"{close.group(0)}        import json as _json\n"
        f"        _SECTIONS['cycles'] = self.k\n"
        f"        with open({out_path!r}, 'w') as _f:\n"
        f"            _json.dump(_SECTIONS, _f)\n"
    )
    return source.replace(close.group(0), dump, 1)


def run(repo: Path, seconds: float) -> Dict[str, Any]:
    """The figures of one benchmark run of checkout ``repo``, instrumented."""
    with tempfile.TemporaryDirectory(prefix="follow_sections_") as tmp:
        # the checkout's tree, its package copied and instrumented, the rest linked; the
        # benchmark and the node (``python -m``) run from there and import the copy first
        for entry in repo.iterdir():
            if entry.name not in ("loadopt_ros", ".git"):
                os.symlink(entry, Path(tmp) / entry.name)
        shutil.copytree(repo / "loadopt_ros", Path(tmp) / "loadopt_ros")
        loop = Path(tmp) / "loadopt_ros" / "ros" / "follow_loop.py"
        sections_path = os.path.join(tmp, "sections.json")
        loop.write_text(instrument(loop.read_text(), sections_path))
        bench_json = os.path.join(tmp, "bench.json")
        cmd = [sys.executable, "-m", "bench.follow_node_bench", "--seconds", str(seconds)]
        cmd += ["--json", bench_json]
        subprocess.run(cmd, cwd=tmp, check=True, stdout=subprocess.DEVNULL)
        with open(bench_json) as f:
            bench = json.load(f)
        with open(sections_path) as f:
            sums = json.load(f)
    cycles = max(int(sums.pop("cycles")), 1)
    out: Dict[str, float] = {k: 1000.0 * v / cycles for k, v in sums.items()}
    # the collections are counted within the sections they ran in (or in other threads)
    out["gc_collections"] = out["gc_collections"] / 1000.0 if "gc_collections" in out else 0.0
    out["outside_library"] = sum(
        v for k, v in out.items() if k not in ("library", "gc", "gc_collections")
    )
    for key in ("cycles_lost_pct", "node_cpu_per_cycle_ms", "cycle_compute_median_ms"):
        out[key] = float(bench[key])
    out["loop_thread_ms"] = float(bench["threads_ms_per_cycle"][0][1])
    return {**out, "machine": str(bench["machine"])}


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repo", type=Path, default=REPO, help="the checkout to measure")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--json", default="", help="also write the figures to this file")
    args = ap.parse_args(argv)
    figures = run(args.repo.resolve(), args.seconds)
    text = json.dumps(figures, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
