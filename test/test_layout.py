"""The package's functions stay short and shallow: at most ``MAX_LINES`` code lines and at most
``MAX_DEPTH`` nested compound statements each, measured by ``scripts/function_sizes.py``."""

import importlib.util
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MAX_LINES = 60
MAX_DEPTH = 4


def _sizes_module():
    spec = importlib.util.spec_from_file_location(
        "function_sizes", REPO / "scripts" / "function_sizes.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SIZES = _sizes_module()


def test_no_function_over_the_limits():
    """No function of ``loadopt_ros/`` has more than 60 code lines or nests deeper than 4."""
    over = SIZES.offenders(SIZES.measure([REPO / "loadopt_ros"]), MAX_LINES, MAX_DEPTH)
    names = [f"{Path(s.path).relative_to(REPO)}:{s.line} {s.name} {s.lines} lines, depth {s.depth}"
             for s in over]  # fmt: skip
    assert not names, "\n".join(names)


def test_the_measure_counts_code_lines_and_depth(tmp_path):
    """Docstring, comments and blank lines are not code lines; an ``elif`` is on its ``if``'s
    level, an ``if`` inside an ``else`` one deeper; a nested function is measured on its own."""
    source = textwrap.dedent('''
        def f(x):
            """A docstring
            over two lines."""
            # a comment

            if x:
                for i in range(3):
                    pass
            elif x is None:
                pass
            else:
                if x > 1:
                    while x:
                        x -= 1

            def g():
                return 1

            return g
    ''')
    path = tmp_path / "sample.py"
    path.write_text(source)
    sizes = {s.name: s for s in SIZES.measure_file(path)}
    assert (sizes["f"].lines, sizes["f"].depth) == (12, 3)
    assert (sizes["f.g"].lines, sizes["f.g"].depth) == (1, 0)
    assert SIZES.offenders(list(sizes.values()), 11, 4) == [sizes["f"]]
    assert SIZES.offenders(list(sizes.values()), 60, 2) == [sizes["f"]]
