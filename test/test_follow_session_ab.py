"""bench/follow_session_ab against this checkout itself: the other session and limiter are loaded
from their files as separate modules, and the two compute the same commands bit for bit."""

from pathlib import Path

from bench import follow_session_ab

REPO = Path(__file__).resolve().parent.parent


def test_ab_against_itself_gives_the_same_commands():
    figures = follow_session_ab.run(REPO, 14)
    assert figures["max_command_difference_rad"] == 0.0
    other = follow_session_ab._load(REPO, "limiter")
    assert other.__name__ == "loadopt_ros.online._other_limiter"
    for key in ("this_cycle_cpu_ms", "other_cycle_cpu_ms"):
        assert figures[key]["median"] > 0.0
