"""The runs of a scenario, their table (text / Markdown), their JSON and their plots.

``run_scenario(name)``: solve the scenario's task (the service's answer, ``search.solve``), run
(a) the start posture and (b) the answer (``runs.press``), and collect per joint: MuJoCo's
torque (N m | N), its utilisation |tau| / effort limit, the reduction |tau_a| - |tau_b| (N m |
N), and the agreement tau_MuJoCo - tau_predicted as a share of the effort limit (%).
The rms figures are ``objectives.rms`` with unit weights (the scenarios' objective).
"""

import json
import os
from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np

from ..objectives import rms
from .runs import PressRun, press
from .scenarios import scenario_task
from .settings import SimSettings

AGREEMENT_TARGET = 0.02  # the target: |tau_MuJoCo - tau_predicted| <= 2 % of each effort limit


@dataclass
class ScenarioResult:
    """Both runs of a scenario and the service's answer."""

    name: str
    description: str
    joint_names: List[str]
    status: str  # the solve's status name
    predicted_reduction: float  # %, the service's rms reduction (its answer's ``reduction``)
    a: PressRun
    b: PressRun

    def measured_rms(self, run: PressRun) -> float:
        return rms(run.torque, np.ones(run.torque.size))

    @property
    def measured_reduction(self) -> float:
        """%: 100 (rms_a - rms_b) / rms_a of MuJoCo's torques."""
        ra, rb = self.measured_rms(self.a), self.measured_rms(self.b)
        return 100.0 * (ra - rb) / ra if ra > 0 else 0.0

    def worst_agreement(self) -> float:
        """The largest |tau_MuJoCo - tau_predicted| / effort over both runs' joints (fraction)."""
        return float(max(np.max(np.abs(r.difference) / r.effort) for r in (self.a, self.b)))

    def to_dict(self) -> Dict:
        def run(r: PressRun) -> Dict:
            return {
                "q_press": r.q_press.tolist(),
                "torque": r.torque.tolist(),
                "torque_std": r.torque_std.tolist(),
                "predicted": r.predicted.tolist(),
                "model_at_state": r.model_at_state.tolist(),
                "utilization": r.utilization.tolist(),
                "difference_share": (r.difference / r.effort).tolist(),
                "wrench": r.wrench.tolist(),
                "contact_wrench": r.contact.tolist(),
                "move_time": r.move_time,
                "approach_clearance": r.approach_clearance,
                "saturated": r.saturated,
            }

        return {
            "name": self.name,
            "description": self.description,
            "joint_names": self.joint_names,
            "status": self.status,
            "effort_limits": self.a.effort.tolist(),
            "predicted_reduction": self.predicted_reduction,
            "measured_reduction": self.measured_reduction,
            "worst_agreement": self.worst_agreement(),
            "a": run(self.a),
            "b": run(self.b),
        }


def run_scenario(name: str, settings: Optional[SimSettings] = None) -> ScenarioResult:
    """Solves the scenario's task and runs (a) and (b) in MuJoCo (module docstring)."""
    from ..search import solve

    sc, model, task = scenario_task(name)
    s = settings or SimSettings(force_target=sc.force)
    answer = solve(model, task)
    if answer.q is None:
        raise RuntimeError(f"scenario {name}: the solve gave no configuration: {answer.message}")
    assert task.q_init is not None
    a = press(model, task.position, sc.direction, task.q_init, task.q_init, s)
    b = press(model, task.position, sc.direction, task.q_init, answer.q, s)
    return ScenarioResult(
        name=name,
        description=sc.description,
        joint_names=list(model.joint_names),
        status=answer.status.name,
        predicted_reduction=float(answer.reduction),
        a=a,
        b=b,
    )


def markdown(result: ScenarioResult) -> str:
    """The scenario's per-joint table (Markdown) and its summary line."""
    r, a, b = result, result.a, result.b
    lines = [
        f"**{r.name}**: {r.description}; the service's answer: {r.status}.",
        "",
        "| joint | limit | (a) tau | (a) util | (b) tau | (b) util | reduction "
        "| (a) MuJoCo - predicted | (b) MuJoCo - predicted |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for i, j in enumerate(r.joint_names):
        lines.append(
            f"| {j} | {a.effort[i]:g} | {a.torque[i]:.3f} | {100 * a.utilization[i]:.1f} % "
            f"| {b.torque[i]:.3f} | {100 * b.utilization[i]:.1f} % "
            f"| {abs(a.torque[i]) - abs(b.torque[i]):+.3f} "
            f"| {100 * a.difference[i] / a.effort[i]:+.3f} % "
            f"| {100 * b.difference[i] / b.effort[i]:+.3f} % |"
        )
    lines += [
        "",
        f"rms of MuJoCo's torques: (a) {r.measured_rms(a):.3f}, (b) {r.measured_rms(b):.3f} "
        f"N m: measured reduction {r.measured_reduction:.1f} % (predicted by the service "
        f"{r.predicted_reduction:.1f} %). Contact force (F/T, along the press axis): "
        f"(a) {_force(a):.2f} N, (b) {_force(b):.2f} N (target {a.force_target:g} N). "
        f"Worst |MuJoCo - predicted|: {100 * r.worst_agreement():.2f} % of the joint's limit. "
        f"Move to (b): {b.move_time:.2f} s; {_crossing(b)}.",
    ]
    return "\n".join(lines)


def _crossing(run: PressRun) -> str:
    """How deep the tip went through the surface's plane on the move (contacts off then)."""
    depth = -run.approach_clearance
    if not depth > 1e-4:
        return "the tip stays in front of the surface's plane on the way"
    return f"on the way the tip passes {1000 * depth:.1f} mm through the surface's plane"


def _force(run: PressRun) -> float:
    return float(np.linalg.norm(run.wrench[:3]))


def text(result: ScenarioResult) -> str:
    """A plain table for the terminal."""
    r, a, b = result, result.a, result.b
    rows = [f"{r.name}: {r.description}; answer {r.status}"]
    rows.append(
        f"{'joint':<22}{'limit':>8}{'tau(a)':>10}{'util(a)':>9}{'tau(b)':>10}{'util(b)':>9}"
        f"{'reduct.':>9}{'dif(a)%':>9}{'dif(b)%':>9}"
    )
    for i, j in enumerate(r.joint_names):
        rows.append(
            f"{j[:21]:<22}{a.effort[i]:>8g}{a.torque[i]:>10.3f}{100 * a.utilization[i]:>8.1f}%"
            f"{b.torque[i]:>10.3f}{100 * b.utilization[i]:>8.1f}%"
            f"{abs(a.torque[i]) - abs(b.torque[i]):>+9.3f}"
            f"{100 * a.difference[i] / a.effort[i]:>+9.3f}"
            f"{100 * b.difference[i] / b.effort[i]:>+9.3f}"
        )
    rows.append(
        f"rms (a) {r.measured_rms(a):.3f} (b) {r.measured_rms(b):.3f}: measured reduction "
        f"{r.measured_reduction:.1f} % (predicted {r.predicted_reduction:.1f} %); force (a) "
        f"{_force(a):.2f} N (b) {_force(b):.2f} N; worst agreement "
        f"{100 * r.worst_agreement():.2f} % of a limit"
    )
    return "\n".join(rows)


def write_json(
    results: List[ScenarioResult],
    path: str,
    paths: Optional[List] = None,
    follows: Optional[List] = None,
) -> None:
    """The scenarios' figures (and the path runs', ``paths``, and the runs (c), ``follows``:
    ``follow_run.FollowRun``) as one JSON object."""
    data = {
        "scenarios": [r.to_dict() for r in results],
        "paths": paths or [],
        "follow": [_follow_dict(r) for r in follows or []],
    }
    with open(path, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=1)
        f.write("\n")


def _follow_dict(r) -> Dict:
    out = {}
    for k, v in vars(r).items():
        out[k] = v.tolist() if isinstance(v, np.ndarray) else v
    return out


def plot(result: ScenarioResult, folder: str) -> List[str]:
    """Two PNGs in ``folder``: torques over time of both runs, and |tau| per joint (a vs b vs
    predicted). Returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(folder, exist_ok=True)
    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=False)
    for ax, run, label in (
        (axes[0], result.a, "(a) start posture"),
        (axes[1], result.b, "(b) answer"),
    ):
        for i, j in enumerate(result.joint_names):
            ax.plot(run.times, run.torque_log[:, i], label=j)
        ax.set_title(f"{result.name} {label}: MuJoCo actuator torques")
        ax.set_ylabel("N m | N")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(fontsize=6, ncol=4)
    fig.tight_layout()
    paths.append(os.path.join(folder, f"sim_{result.name}_torques.png"))
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    paths.append(_bars(result, folder, plt))
    return paths


def _bars(result: ScenarioResult, folder: str, plt) -> str:
    x = np.arange(len(result.joint_names))
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.bar(x - 0.2, 100 * result.a.utilization, 0.4, label="(a) start, MuJoCo")
    ax.bar(x + 0.2, 100 * result.b.utilization, 0.4, label="(b) answer, MuJoCo")
    ax.plot(x - 0.2, 100 * np.abs(result.a.predicted) / result.a.effort, "k_", ms=14,
            label="predicted")  # fmt: skip
    ax.plot(x + 0.2, 100 * np.abs(result.b.predicted) / result.b.effort, "k_", ms=14)
    ax.set_xticks(x, result.joint_names, rotation=30, fontsize=7)
    ax.set_ylabel("|tau| / effort limit (%)")
    ax.set_title(f"{result.name}: utilisation per joint")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(folder, f"sim_{result.name}_utilization.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def run_path_file(path_file: str, settings: Optional[SimSettings] = None):
    """(PathRun, summary text, figures) of a path file solved, timed and executed in MuJoCo
    (``path_run``)."""
    from ..path import solve_path
    from ..path.pathfile import load_path_file
    from ..path.timing import time_path
    from .path_run import run_path, summary

    model, pt = load_path_file(path_file)
    res = solve_path(model, pt)
    if res.q is None or not len(res.q):
        raise RuntimeError(f"{path_file}: no joint path: {res.message}")
    timed = time_path(model, pt, res)
    run = run_path(model, pt, timed, settings or SimSettings())
    text, figs = summary(run)
    figs.update(path_file=path_file, duration=float(timed.duration),
                approach_duration=float(timed.approach_duration))  # fmt: skip
    return run, text, figs


def plot_path(run, name: str, folder: str) -> str:
    """One PNG: MuJoCo's torques and the predicted loads (utilisation) over the path, and the
    contact force against its target."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(folder, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, j in enumerate(run.joint_names):
        (line,) = axes[0].plot(run.times, 100 * run.utilization[:, i], label=j)
        axes[0].plot(
            run.times, 100 * run.predicted_utilization[:, i], "--", color=line.get_color()
        )
    axes[0].set_ylabel("|tau| / limit (%)")
    axes[0].set_title(f"{name} in MuJoCo: measured (solid) vs predicted (dashed)")
    axes[0].legend(fontsize=6, ncol=4)
    axes[1].plot(run.times, run.force, label="measured (F/T)")
    axes[1].plot(run.times, run.force_target, "--", label="target")
    axes[1].set_ylabel("contact force (N)")
    axes[1].set_xlabel("trajectory time (s)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(folder, f"sim_path_{name}.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
