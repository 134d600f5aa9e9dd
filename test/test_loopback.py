"""DDS stays on loopback: no RTPS frame on any other interface while a node serves requests.

The control half shows the capture would see DDS: the same run does put RTPS frames on lo.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path


from test_node import REPO, generic_q, make_request, shipped_model


def _sniffer(tmp: Path, tag: str, ifaces):
    stop, ready, report = tmp / f"{tag}.stop", tmp / f"{tag}.ready", tmp / f"{tag}.json"
    cmd = [
        sys.executable,
        str(REPO / "scripts" / "dds_sniff.py"),
        "--until-file",
        str(stop),
        "--ready-file",
        str(ready),
        "--report",
        str(report),
    ]
    for i in ifaces:
        cmd += ["--iface", i]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 10
    while not ready.exists():
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() < deadline, "sniffer did not start"
        time.sleep(0.05)
    time.sleep(0.3)  # the sockets are bound right after the ready file
    return proc, stop, report


def test_dds_traffic_stays_on_loopback(start_node, tmp_path):
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    sys.path.insert(0, str(REPO / "scripts"))
    from dds_sniff import interfaces

    outside = interfaces(include_lo=False)
    assert outside, "no outside interface to watch"
    out_proc, out_stop, out_report = _sniffer(tmp_path, "outside", outside)
    lo_proc, lo_stop, lo_report = _sniffer(tmp_path, "lo", ["lo"])
    try:
        node = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
        model = shipped_model("yumi_right")
        q0 = generic_q(model)
        for _ in range(3):
            assert node.call(make_request(model, q0, initial=q0)).success
        time.sleep(1.0)  # a few discovery announcements more
        node.close()
    finally:
        out_stop.touch()
        lo_stop.touch()
        out_text = out_proc.communicate(timeout=20)[0]
        lo_text = lo_proc.communicate(timeout=20)[0]
    outside_report = json.loads(out_report.read_text())
    lo_report_data = json.loads(lo_report.read_text())
    assert lo_report_data["rtps_frames"] > 0, f"control failed: no RTPS seen on lo ({lo_text})"
    assert outside_report["rtps_frames"] == 0, (
        f"DDS left loopback: {out_text} {outside_report['samples']}"
    )
