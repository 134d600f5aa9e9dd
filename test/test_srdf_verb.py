"""``loadopt srdf`` (cli/srdf.py): the automatic rule's SRDF round trip (its output
passed back as an SRDF, or through a task file's robot.srdf, gives the same pairs), its options
and bad input, the shipped SRDFs made by the same code, and the status-14 report naming the
blocking pair, its distance range and the remedy."""

import re

import numpy as np
import pytest
import yaml

from loadopt_ros import cli, robots
from loadopt_ros.collision import Clearance, read_srdf_reasons
from loadopt_ros.collision.pair_rule import DEFAULT_MARGIN, SAMPLES
from loadopt_ros.collision.auto_srdf import auto_srdf
from loadopt_ros.result import Status
from loadopt_ros.search import solve
from loadopt_ros.search.collision_hooks import blocking_text
from loadopt_ros.task import LoadTask
from loadopt_ros.taskfile import load_task_file
from test_pair_rule import TIAGO, TIAGO_HELD, tiago, tiago_poses


@pytest.fixture(scope="module")
def tiago_srdf(tmp_path_factory):
    out = tmp_path_factory.mktemp("srdf") / "tiago.srdf"
    assert cli.main(["srdf", TIAGO, "--output", str(out)]) == 0
    return out


def test_srdf_round_trip_gives_the_same_pairs(tiago_srdf, tmp_path, capsys):
    auto = tiago().collision_model()
    back = tiago(srdf=str(tiago_srdf)).collision_model()
    assert back.source == "srdf" and back.disabled == auto.disabled
    assert back.self_pairs == auto.self_pairs
    # MoveIt's format and reason words, one entry per pair, the robot's name
    text = tiago_srdf.read_text()
    assert '<robot name="tiago">' in text
    assert read_srdf_reasons(text) == auto.reasons
    assert set(auto.reasons.values()) == {"Adjacent", "Default", "Margin"}
    # through a task file's robot.srdf key, relative to the task file
    (tmp_path / "robot.srdf").write_text(text)
    task = {
        "robot": {
            "urdf": TIAGO,
            "tcp_frame": "arm_tool_link",
            "base_frame": "base_footprint",
            "locked_joints": TIAGO_HELD,
            "srdf": "robot.srdf",
        },
        "pose": {"position": [0.5, 0.0, 0.8], "orientation": [0, 0, 0, 1]},
        "wrench": [0, 0, 0, 0, 0, 0],
    }
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump(task))
    model, _ = load_task_file(str(path))
    assert model.collision_model().disabled == auto.disabled
    # stdout when no --output, the summary on stderr
    capsys.readouterr()
    assert cli.main(["srdf", "yumi_right", "--samples", "50"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("<?xml") and "<robot name=\"yumi_right\">" in out
    assert "9 link pairs disabled (Adjacent 8, Default 1)" in err and "50 configurations" in err


def test_srdf_options_margin_never_and_bad_input(tmp_path, capsys):
    wide = tmp_path / "wide.srdf"
    assert cli.main(["srdf", TIAGO, "-o", str(wide), "--margin", "0.015"]) == 0
    reasons = read_srdf_reasons(str(wide))
    assert reasons[("arm_6_link", "wrist_ft_tool_link")] == "Margin"  # 14.4 mm apart always
    assert "collision_margin 0.015 m" in wide.read_text()
    never = tmp_path / "never.srdf"
    assert cli.main(["srdf", "yumi_right", "-o", str(never), "--never"]) == 0
    assert "Never" in set(read_srdf_reasons(str(never)).values())
    capsys.readouterr()
    for argv, words in [
        (["srdf", str(tmp_path / "none.urdf")], "neither a URDF file nor a shipped model"),
        (["srdf", "yumi_right", "--margin", "-0.1"], "--margin -0.1"),
        (["srdf", "yumi_right", "--samples", "0"], "--samples 0"),
        (["srdf", "yumi_right", "-o", str(tmp_path / "no" / "dir.srdf")], "cannot write"),
    ]:
        assert cli.main(argv) == 2, argv
        assert words in capsys.readouterr().err
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j'")
    assert cli.main(["srdf", str(bad)]) == 2
    assert "could not be parsed" in capsys.readouterr().err


def test_the_shipped_srdfs_are_the_rules_output():
    """robots/*.srdf are what scripts/make_srdf.py writes with collision.auto_srdf.auto_srdf."""
    for name in robots.model_names():
        info = robots.model_info(name)
        text, _, _ = auto_srdf(
            str(info.urdf_path), DEFAULT_MARGIN, generator="scripts/make_srdf.py"
        )
        assert info.urdf_path.with_suffix(".srdf").read_text() == text, name


def test_status_14_names_the_pair_its_range_and_the_remedy(tmp_path):
    """With an SRDF that keeps the TIAGo wrist pairs (the old rule's), every pose is 14: the
    message says which pair blocks, that no sampled configuration separates it, and the fix."""
    old = {p: r for p, r in tiago().collision_model().reasons.items() if r != "Margin"}
    srdf = tmp_path / "old.srdf"
    from loadopt_ros.collision import srdf_text

    srdf.write_text(srdf_text("tiago", old))
    model = tiago(srdf=str(srdf))
    (p, R) = tiago_poses(model, 1)[0]
    res = solve(model, LoadTask(p, R, np.zeros(6), time_budget=2.0))
    assert res.status == Status.NO_ADMISSIBLE_CONFIGURATION and res.q is None
    msg = res.message
    assert re.search(
        r"closest pair: arm_5_link with (arm_tool_link|wrist_ft_link), [\d.]+ mm", msg
    )
    m = re.search(
        rf"Over {SAMPLES} sampled configurations of the free joints that pair is "
        r"([\d.]+) to ([\d.]+) mm apart: no configuration keeps it 10 mm apart",
        msg,
    )
    assert m, msg
    low, high = float(m.group(1)), float(m.group(2))
    assert 0 < low <= 1000 * res.min_distance <= high < 10
    assert "the SRDF given keeps it" in msg
    assert '<disable_collisions link1="arm_5_link" link2=' in msg and 'reason="User"/>' in msg
    assert "robot_description_semantic" in msg and "loadopt srdf" in msg
    assert f"collision_margin below {1000 * res.min_distance:.1f} mm" in msg
    # the remedy works: the pair disabled, or a margin below the best candidate's distance
    ok = solve(model, LoadTask(p, R, np.zeros(6), time_budget=2.0, collision_margin=0.004))
    assert ok.success and ok.collision_checked, ok.message


def test_blocking_text_for_obstacles_and_penetration():
    model = tiago()
    text = blocking_text(model, Clearance(0.004, "arm_4_link", "table"), 0.01)
    assert "move obstacle 'table'" in text and "'arm_4_link' to its touch_links" in text
    assert "collision_margin below 4.0 mm" in text
    text = blocking_text(model, Clearance(-0.02, "arm_4_link", "wheel_left_link"), 0.01)
    assert "a smaller collision_margin does not help" in text
    assert "other configurations separate it, this pose does not" in text
    assert "the automatic pair rule keeps it" not in text  # separable: not said
