"""Study throughput: a 2,000-task study with 1 and 2 Ray workers against a plain in-process loop,
and the same study path against a two-node Ray cluster on this machine.

    source env.sh && python -m bench.study_bench [--tasks 2000] [--cluster-tasks 400] [--quick]

The study is examples/yumi_plate_study.yaml reduced to one placement, with a finer plate
(tasks = positions x 2 wrenches x 2 objectives). Measured:

- ``loop``: every task built and solved by ``search.solve`` in this process, one after the other,
  single-threaded BLAS (what each Ray worker uses; solving.single_threaded);
- ``ray 1`` / ``ray 2``: ``run_study`` with 1 / 2 worker actors on a local Ray (2 CPUs, started
  before and not timed; its start time is printed). The time includes creating the actors,
  sending the chunks, writing every part file and the final Parquet file;
- ``cluster``: a head node (``ray start --head``) and a second node (``ray start --address``),
  1 CPU each, and ``run_study(address=...)`` with 2 workers (one per node). Ray refuses a second
  node with the loopback-only switch of the local Ray (RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0), and
  with any other node IP its gRPC servers listen on every interface; so this phase runs in a
  private network namespace that has nothing but loopback (``unshare --net``, root), where the
  node IP is 127.0.0.1. Every listening socket of both nodes is listed and checked.

Scaling efficiency = rate(2) / (2 rate(1)); overhead = 1 - rate(ray 1) / rate(loop). Results:
bench/study_bench.json; docs/benchmarks.md section "Studies" quotes them with the machine.
"""

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "test"))


def bench_study(n_tasks: int):
    """The example study with one placement and a plate of n_tasks / 4 points."""
    from loadopt_ros.study import study_from_dict

    d = yaml.safe_load((REPO / "examples" / "yumi_plate_study.yaml").read_text())
    n_pos = max(1, n_tasks // 4)
    nv = max(1, int(round(np.sqrt(n_pos * 0.8))))
    nu = max(1, n_pos // nv)
    d["sweep"]["positions"]["plane"].update(nu=nu, nv=nv)
    d["sweep"]["placements"] = [d["sweep"]["placements"][0]]
    return study_from_dict(d, str(REPO / "examples"))


def machine() -> dict:
    model = ""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next(
            (
                ln.split(":", 1)[1].strip()
                for ln in out.splitlines()
                if ln.startswith("Model name")
            ),
            "",
        )
    except OSError:
        pass
    return {"cpu": model, "nproc": os.cpu_count(), "python": platform.python_version()}


def load() -> list:
    return [round(x, 2) for x in os.getloadavg()]


class CpuMeter:
    """CPU seconds (user + system) used by this process and every process below it (a local
    Ray's daemons and workers) while running: sampled every 0.2 s from /proc, the last sample
    of each process kept, so processes that end during the phase (the actors) still count."""

    def __init__(self):
        import threading

        self._seen = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._tick = os.sysconf("SC_CLK_TCK")

    def _sample(self):
        from test_study_net import descendants

        for pid in descendants(os.getpid()):
            try:
                with open(f"/proc/{pid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                start = int(fields[19])
                self._seen[(pid, start)] = (int(fields[11]) + int(fields[12])) / self._tick
            except (OSError, IndexError, ValueError):
                pass

    def _run(self):
        while not self._stop.wait(0.2):
            self._sample()

    def __enter__(self):
        self._sample()
        self._before = dict(self._seen)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self._sample()
        self.cpu_s = sum(v - self._before.get(k, 0.0) for k, v in self._seen.items())


def time_loop(study) -> dict:
    """The plain in-process loop: build each task, solve it."""
    from loadopt_ros.search import solve
    from loadopt_ros.study.solving import ModelCache, build_task, single_threaded

    cache = ModelCache([t.task_dict for t in study.tools], study.base_dir)
    specs = study.specs()
    la = load()
    t0 = time.perf_counter()
    with CpuMeter() as cpu, single_threaded():
        for s in specs:
            model, task = build_task(cache, s)
            solve(model, task)
    wall = time.perf_counter() - t0
    return {
        "mode": "loop",
        "workers": 0,
        "tasks": len(specs),
        "wall_s": wall,
        "rate": len(specs) / wall,
        "cpu_s": cpu.cpu_s,
        "load_before": la,
        "load_after": load(),
    }


def time_ray(study, workers: int, out: str, address=None) -> dict:
    from loadopt_ros.study import RunSettings, run_study

    la = load()
    t0 = time.perf_counter()
    with CpuMeter() as cpu:
        rep = run_study(
            study,
            out,
            RunSettings(workers=workers, address=address, progress=False),
            overwrite=True,
        )
    wall = time.perf_counter() - t0
    return {
        "mode": "cluster" if address else f"ray {workers}",
        "workers": workers,
        "tasks": study.n_tasks,
        "wall_s": wall,
        "rate": study.n_tasks / wall,
        "first_rows_s": rep.first_rows_s,
        "cpu_s": cpu.cpu_s,
        "load_before": la,
        "load_after": load(),
        "counts": rep.summary.counts,
    }


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class TwoNodeCluster:
    """``ray start --head`` and ``ray start --address`` (1 CPU each, 127.0.0.1, no dashboard),
    each with ``--block`` in its own session; stopped by SIGTERM to those two processes, then
    SIGKILL to their process groups (nothing else on the machine is touched)."""

    def __init__(self, logdir: str):
        self.logdir = logdir
        self.port = _free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.procs = []

    def _start(self, args, name):
        env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
        env.pop("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", None)
        log = open(os.path.join(self.logdir, f"{name}.log"), "w")
        cmd = [
            "ray",
            "start",
            "--block",
            "--node-ip-address=127.0.0.1",
            "--num-cpus=1",
            "--object-store-memory=200000000",
            "--disable-usage-stats",
            f"--dashboard-agent-listen-port={_free_port()}",
        ] + args
        self.procs.append(
            subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
            )
        )

    def _wait_nodes(self, n, timeout=90.0):
        import ray

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if sum(1 for nd in ray.nodes() if nd["Alive"]) >= n:
                return
            time.sleep(0.5)
        raise RuntimeError(f"the cluster at {self.address} did not get {n} nodes")

    def __enter__(self):
        import ray

        self._start(["--head", f"--port={self.port}", "--include-dashboard=false"], "head")
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", self.port), 1).close()
                break
            except OSError:
                if time.monotonic() > deadline or self.procs[0].poll() is not None:
                    raise RuntimeError(f"ray head did not start (log {self.logdir}/head.log)")
                time.sleep(0.3)
        self._start([f"--address={self.address}"], "worker")
        ray.init(address=self.address, log_to_driver=False, configure_logging=False)
        self._wait_nodes(2)
        return self

    def listening(self) -> list:
        from test_study_net import descendants, listening

        pids = set()
        for p in self.procs:
            pids |= descendants(p.pid)
        return listening(pids)

    def __exit__(self, *exc):
        import ray

        ray.shutdown()
        for p in reversed(self.procs):
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def _same_file(a: str, b: str) -> bool:
    return Path(a).read_bytes() == Path(b).read_bytes()


def run_cluster(study, tmp: str, reference: str) -> dict:
    import ray
    from test_study_net import is_loopback

    with TwoNodeCluster(tmp) as c:
        nodes = [nd for nd in ray.nodes() if nd["Alive"]]
        cpus = [nd["Resources"].get("CPU", 0) for nd in nodes]
        addrs = c.listening()
        res = time_ray(study, 2, os.path.join(tmp, "cluster.parquet"), address=c.address)
    res.update(
        {
            "nodes": len(nodes),
            "cpus_per_node": cpus,
            "listening": sorted(addrs),
            "all_loopback": bool(addrs) and all(is_loopback(a) for a in addrs),
            "equals_local_ray_2": _same_file(os.path.join(tmp, "cluster.parquet"), reference),
        }
    )
    return res


def run_cluster_in_netns(n_tasks: int, tmp: str, reference: str) -> dict:
    """``run_cluster`` in a child process inside a new network namespace (only loopback)."""
    part = os.path.join(tmp, "cluster.json")
    inner = (
        f"ip link set lo up && exec {sys.executable} -m bench.study_bench --tasks {n_tasks} "
        f"--cluster-phase {tmp} --reference {reference}"
    )
    r = subprocess.run(["unshare", "--net", "--", "bash", "-c", inner], cwd=str(REPO))
    if r.returncode != 0 or not os.path.exists(part):
        raise RuntimeError(f"the cluster phase failed (exit {r.returncode}; logs in {tmp})")
    with open(part) as f:
        return json.load(f)


def run_local(study, tmp: str, rounds: int) -> list:
    """``rounds`` rounds of loop, ray 1, ray 2 (interleaved, so that they see the same load of
    a shared machine), on one local Ray (2 CPUs) started first."""
    import ray
    from loadopt_ros.study.runner import LOOPBACK, ray_environment

    ray_environment(None)
    t0 = time.perf_counter()
    ray.init(
        address="local",
        num_cpus=2,
        _node_ip_address=LOOPBACK,
        include_dashboard=False,
        object_store_memory=200 * 1024 * 1024,
        log_to_driver=False,
        configure_logging=False,
    )
    start = time.perf_counter() - t0
    out = []
    try:
        for k in range(rounds):
            out.append(dict(time_loop(study), round=k))
            for w in (1, 2):
                out.append(
                    dict(
                        time_ray(study, w, os.path.join(tmp, f"ray{w}.parquet")),
                        round=k,
                        ray_start_s=start,
                    )
                )
            out[-1]["equals_ray_1"] = _same_file(
                os.path.join(tmp, "ray1.parquet"), os.path.join(tmp, "ray2.parquet")
            )
    finally:
        ray.shutdown()
    return out


def _figures(rate: dict) -> dict:
    return {
        "scaling_efficiency": rate["ray 2"] / (2 * rate["ray 1"]),
        "overhead_1_worker": 1 - rate["ray 1"] / rate["loop"],
        "speedup_2_vs_loop": rate["ray 2"] / rate["loop"],
    }


def _cpu_figures(results: list) -> dict:
    """CPU ms per task of each mode (median over rounds) and the CPU overhead over the loop:
    what the load of other processes on a shared machine does not change."""
    per = {}
    for r in results:
        if "round" in r and "cpu_s" in r:
            per.setdefault(r["mode"], []).append(1e3 * r["cpu_s"] / r["tasks"])
    ms = {k: float(np.median(v)) for k, v in per.items()}
    out = {f"cpu_ms_per_task {k}": v for k, v in ms.items()}
    for k in ("ray 1", "ray 2"):
        if k in ms and "loop" in ms:
            out[f"cpu_overhead {k}"] = ms[k] / ms["loop"] - 1
    return out


def report(results: list) -> dict:
    """Per round and over the best rate of each mode (the least disturbed run)."""
    for r in results:
        extra = f"  first chunk after {r['first_rows_s']:.1f} s" if "first_rows_s" in r else ""
        cpu = f"  CPU {r['cpu_s']:.1f} s" if "cpu_s" in r else ""
        print(
            f"{r['mode']:<8} round {r.get('round', '-')}  {r['tasks']:>5} tasks "
            f"{r['wall_s']:7.1f} s {r['rate']:6.1f} tasks/s{cpu}  load {r['load_before']} -> "
            f"{r['load_after']}{extra}"
        )
    figures = {}
    for k in sorted({r["round"] for r in results if "round" in r}):
        figures[f"round {k}"] = _figures(
            {r["mode"]: r["rate"] for r in results if r.get("round") == k}
        )
    best = {}
    for r in results:
        if "round" in r:
            best[r["mode"]] = max(best.get(r["mode"], 0.0), r["rate"])
    figures["best rates"] = _figures(best)
    cpu = _cpu_figures(results)
    for name, f in figures.items():
        print(
            f"{name}: scaling efficiency {100 * f['scaling_efficiency']:.1f} %, overhead of "
            f"1 worker {100 * f['overhead_1_worker']:.1f} %, 2 workers / loop "
            f"{f['speedup_2_vs_loop']:.2f}x"
        )
    print(
        "CPU: "
        + ", ".join(
            f"{k} {v:.2f}" if k.startswith("cpu_ms") else f"{k} {100 * v:.1f} %"
            for k, v in cpu.items()
        )
    )
    figures["cpu"] = cpu
    return figures


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=2000)
    ap.add_argument("--no-cluster", action="store_true")
    ap.add_argument("--rounds", type=int, default=2, help="rounds of loop, ray 1, ray 2")
    ap.add_argument("--quick", action="store_true", help="200 tasks, for a smoke run")
    ap.add_argument("--json", default=str(REPO / "bench" / "study_bench.json"))
    ap.add_argument("--cluster-phase", metavar="TMP", help=argparse.SUPPRESS)
    ap.add_argument("--reference", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    n_tasks = 200 if args.quick else args.tasks
    study = bench_study(n_tasks)
    if args.cluster_phase:  # the child in its own network namespace
        res = run_cluster(study, args.cluster_phase, args.reference)
        with open(os.path.join(args.cluster_phase, "cluster.json"), "w") as f:
            json.dump(res, f)
        return 0
    print(f"study {study.name}: {study.n_tasks} tasks; machine {machine()}; load {load()}")
    with tempfile.TemporaryDirectory(prefix="sb-") as tmp:
        results = run_local(study, tmp, args.rounds)
        if not args.no_cluster:
            results.append(run_cluster_in_netns(n_tasks, tmp, os.path.join(tmp, "ray2.parquet")))
    figures = report(results)
    if not args.no_cluster:
        c = results[-1]
        print(
            f"cluster: {c['nodes']} nodes, CPUs {c['cpus_per_node']}, listening "
            f"{c['listening']}, all loopback {c['all_loopback']}, file equals local ray 2: "
            f"{c['equals_local_ray_2']}"
        )
    with open(args.json, "w") as f:
        json.dump({"machine": machine(), "results": results, "figures": figures}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
