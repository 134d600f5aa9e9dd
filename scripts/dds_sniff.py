"""Count DDS (RTPS) packets on network interfaces: the check that DDS traffic stays on loopback.

    python scripts/dds_sniff.py --seconds 30                 # every interface but lo, 30 s
    python scripts/dds_sniff.py --until-file STOP --report R # until STOP exists; JSON report to R
    python scripts/dds_sniff.py --iface lo --seconds 5       # control: loopback does carry RTPS

A raw packet socket (AF_PACKET, needs root or CAP_NET_RAW) sees every frame an interface sends or
receives; a frame counts as DDS when it is IPv4/IPv6 UDP and its payload starts with b"RTPS" (the
RTPS header magic, any port). Nothing is sent. Exit status: 0 with no RTPS frame on the watched
interfaces (or with --expect-some, with at least one), 1 otherwise, 2 if it cannot capture.
"""

import argparse
import json
import os
import select
import socket
import struct
import sys
import time

ETH_P_ALL = 0x0003


def interfaces(include_lo: bool):
    """Interfaces that can carry traffic now (operstate up or unknown; a down one cannot)."""
    out = []
    for n in sorted(os.listdir("/sys/class/net")):
        try:
            state = open(f"/sys/class/net/{n}/operstate").read().strip()
        except OSError:
            state = "unknown"
        if (include_lo or n != "lo") and state in ("up", "unknown"):
            out.append(n)
    return out


def rtps_udp(frame: bytes, linktype_lo: bool) -> bool:
    """True if an Ethernet (or loopback, which Linux also frames as Ethernet) frame is UDP/RTPS."""
    if len(frame) < 14:
        return False
    ethertype = struct.unpack("!H", frame[12:14])[0]
    off = 14
    if ethertype == 0x8100 and len(frame) >= 18:  # VLAN tag
        ethertype = struct.unpack("!H", frame[16:18])[0]
        off = 18
    if ethertype == 0x0800:  # IPv4
        if len(frame) < off + 20:
            return False
        ihl = (frame[off] & 0x0F) * 4
        proto = frame[off + 9]
        udp = off + ihl
    elif ethertype == 0x86DD:  # IPv6 (no extension headers expected for DDS)
        if len(frame) < off + 40:
            return False
        proto = frame[off + 6]
        udp = off + 40
    else:
        return False
    if proto != 17 or len(frame) < udp + 8 + 4:
        return False
    return frame[udp + 8 : udp + 12] == b"RTPS"


def sniff(ifaces, seconds=None, until_file=None):
    socks = {}
    for name in ifaces:
        s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
        s.bind((name, 0))
        s.setblocking(False)
        socks[s] = name
    counts = {n: {"frames": 0, "rtps": 0} for n in ifaces}
    samples = []
    t_end = None if seconds is None else time.monotonic() + seconds
    try:
        while True:
            if t_end is not None and time.monotonic() >= t_end:
                break
            if until_file and os.path.exists(until_file):
                break
            ready, _, _ = select.select(list(socks), [], [], 0.2)
            for s in ready:
                name = socks[s]
                while True:
                    try:
                        frame, addr = s.recvfrom(65535)
                    except BlockingIOError:
                        break
                    except OSError as exc:  # the interface went down: it carries nothing more
                        counts[name]["error"] = str(exc)
                        socks.pop(s).close()
                        break
                    counts[name]["frames"] += 1
                    if rtps_udp(frame, name == "lo"):
                        counts[name]["rtps"] += 1
                        if len(samples) < 5:
                            samples.append(
                                {"iface": name, "bytes": len(frame), "head": frame[:64].hex()}
                            )
    finally:
        for s in list(socks):
            s.close()
    return counts, samples


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--iface", action="append", help="interface to watch (repeatable); default: all but lo"
    )
    ap.add_argument("--seconds", type=float, help="capture this long")
    ap.add_argument("--until-file", help="capture until this file exists")
    ap.add_argument("--ready-file", help="create this file once the sockets are open")
    ap.add_argument("--report", help="write the JSON report here")
    ap.add_argument(
        "--expect-some", action="store_true", help="succeed only if RTPS frames were seen"
    )
    args = ap.parse_args(argv)
    if args.seconds is None and not args.until_file:
        ap.error("give --seconds or --until-file")
    ifaces = args.iface or interfaces(include_lo=False)
    try:
        if args.ready_file:
            # open-and-close once to fail early without root, then signal readiness
            probe = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
            probe.close()
            open(args.ready_file, "w").close()
        counts, samples = sniff(ifaces, args.seconds, args.until_file)
    except PermissionError as exc:
        print(
            f"dds_sniff: cannot open a packet socket ({exc}): run as root or with CAP_NET_RAW",
            file=sys.stderr,
        )
        return 2
    total = sum(c["rtps"] for c in counts.values())
    report = {"interfaces": counts, "rtps_frames": total, "samples": samples}
    text = json.dumps(report, indent=1)
    if args.report:
        with open(args.report, "w") as f:
            f.write(text)
    print(
        f"dds_sniff: {total} RTPS frame(s) on {', '.join(ifaces)}; frames per interface: "
        + ", ".join(f"{n} {c['frames']} ({c['rtps']} RTPS)" for n, c in counts.items())
    )
    if args.expect_some:
        return 0 if total > 0 else 1
    return 0 if total == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
