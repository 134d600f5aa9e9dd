"""bench/follow_loop_sections' instrumentation of the follow loop: every section of a cycle is
timed in the loop's own text (it compiles, each section's line is kept once), and a loop whose
lines read otherwise is refused by name rather than measured wrongly."""

from pathlib import Path

import pytest

from bench.follow_loop_sections import SECTIONS, instrument

LOOP = Path(__file__).resolve().parent.parent / "loadopt_ros" / "ros" / "follow_loop.py"


def test_every_section_timed_and_dumped() -> None:
    source = LOOP.read_text()
    out = instrument(source, "/tmp/x.json")
    compile(out, str(LOOP), "exec")
    for _, key in SECTIONS:
        assert out.count(f"_SECTIONS[{key!r}] = _SECTIONS.get({key!r}, 0.0)") == 1
    assert out.count("time.thread_time()") == 2 * len(SECTIONS) + 2  # + the collector's
    assert "_gc.callbacks.append(_gc_count)" in out
    assert "_json.dump(_SECTIONS, _f)" in out and "'/tmp/x.json'" in out
    # the loop's own lines are all still there
    assert all(line in out for line in source.splitlines())


def test_a_loop_of_another_shape_is_refused() -> None:
    source = LOOP.read_text().replace("c = session.cycle(inp)", "c = session.step(inp)")
    with pytest.raises(SystemExit, match="library"):
        instrument(source, "/tmp/x.json")
