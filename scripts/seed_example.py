#!/usr/bin/env python3
"""The method's worked example (paragraphs [0077]-[0097], Figs. 1-6) on the shipped YuMi right arm.

    python scripts/seed_example.py            # full run (``make example``): docs/seed-example.md +
    PNGs python scripts/seed_example.py --quick    # the test suite's run: no reference-mode solves
    python scripts/seed_example.py --out DIR  # write DIR/seed-example.md and
    DIR/img/seed-example/*.png

The task: the TCP ``yumi_tcp_r`` pushes along base (``yumi_body``) x with w = [1, 0, 0, 0, 0, 0] N,
objective ``rms`` (sqrt(tau^T Lambda tau), N m) with Lambda = diag(0, 0, 0, 1, 1, 0, 0) over the
free joints in chain order (yumi_joint_1_r, _2_r, _7_r, _3_r, _4_r, _5_r, _6_r), i.e. ABB axes 3
and 4 weighted. Three masks: Psi = I, rotation about x free, translation along y and z free; each
with gravity off and on. Every number in the markdown is written by this script.
"""

import argparse
import dataclasses
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MPLBACKEND", "Agg")
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pinocchio as pin  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from loadopt_ros import search  # noqa: E402
from loadopt_ros.model import RobotModel  # noqa: E402
from loadopt_ros.robots import model_info  # noqa: E402
from loadopt_ros.statics import joint_loads  # noqa: E402
from loadopt_ros.manifold import TaskManifold  # noqa: E402
from loadopt_ros.task import LoadTask  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import seed_collision  # noqa: E402

ROBOT = "yumi_right"
WRENCH = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
WEIGHTS = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
CASES = [  # key, Psi, label, the method's best tau_RMS (N m) and stated reduction (%)
    ("fixed", (1, 1, 1, 1, 1, 1), "Psi = I (pose fully fixed)", 0.0787, 73.0),
    (
        "rx_free",
        (1, 1, 1, 0, 1, 1),
        "rotation about base x free, Psi = diag(1,1,1,0,1,1)",
        0.0092,
        96.86,
    ),
    (
        "yz_free",
        (1, 0, 0, 1, 1, 1),
        "translation along y and z free, Psi = diag(1,0,0,1,1,1)",
        0.1050,
        96.40,
    ),
]
METHOD_INITIAL, METHOD_WORST = 0.2926, 0.2988

# The initial configuration (Fig. 1 of the method: human-like, elbow out, tool forward).
TCP_POSITION = np.array([0.45, -0.10, 0.30])  # m, base frame: in front of the right shoulder
TOOL_ROLLS_DEG = (
    0,
    45,
    90,
    135,
    180,
    225,
    270,
    315,
)  # tool x axis turned about base x from "down"
# The example as documented (docs/seed-example.md) is solved without collision checking, as
# the method does: its best configuration (Psi = I, gravity off) puts yumi_link_2_r into
# yumi_link_4_r. The collision-aware answers beside it: scripts/seed_collision.py.
COLLISION = False
SWIVEL_TARGET_DEG = -45.0  # elbow out (to -y) and down, halfway between "down" (0) and "out" (-90)
MARGIN = 0.2  # rad, every joint at least this far from its limits
N_IK_SEEDS = 60  # per tool roll
IK_SEED = 20250101
SWIVEL_SWEEP_DEG = (0, -30, -45, -60, -90, -120, -150, 180)
SOLVE_BUDGET = 10.0  # s per default-mode solve: enough for it to finish its whole search


# ------------------------------------------------------------------------------ geometry


def build_model(gravity: bool) -> RobotModel:
    info = model_info(ROBOT)
    return RobotModel.from_urdf(
        str(info.urdf_path),
        info.tcp_frame,
        info.base_frame,
        locked_joints=info.locked_joints,
        gravity=gravity,
    )


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


# tool z along base +x, tool x along base -z (down), tool y = z cross x = base +y
R_TOOL_FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def chain_points(model: RobotModel, q) -> np.ndarray:
    """Base-frame positions (m): base origin, every joint origin, the gripper, the TCP."""
    m, d = model.pin_model, model.data
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    pin.updateFramePlacements(m, d)
    pts = [model.oMb.translation]
    pts += [d.oMi[j].translation for j in range(1, m.njoints)]
    for name in ("yumi_gripper_r", model.tcp_frame):
        pts.append(d.oMf[m.getFrameId(name)].translation)
    return np.array([model.oMb.actInv(pin.SE3(np.eye(3), p)).translation for p in pts])


def swivel_deg(model: RobotModel, q) -> float:
    """Elbow swivel angle (deg): the direction of the elbow (ABB axis 3 origin) off the
    shoulder (axis 2) - wrist (axis 5) line, measured in the plane normal to that line from
    "straight down" (0), negative towards the robot's right (base -y, "out" for the right arm)."""
    P = chain_points(model, q)
    sh, el, wr = P[2], P[4], P[6]  # joint_2_r, joint_3_r, joint_5_r origins
    u = (wr - sh) / np.linalg.norm(wr - sh)
    off = el - sh
    off -= u * (off @ u)
    down = np.array([0.0, 0.0, -1.0])
    down -= u * (down @ u)
    down /= np.linalg.norm(down)
    side = np.cross(u, down)  # for an arm reaching forward (+x) this points to +y (inwards)
    return float(np.degrees(np.arctan2(off @ side, off @ down)))


def limit_margin(model: RobotModel, q) -> float:
    return float(np.min(np.minimum(q - model.lower, model.upper - q)))


def rms_cost(model: RobotModel, q) -> float:
    tau = joint_loads(model, q, WRENCH)
    return float(np.sqrt(tau @ (WEIGHTS * tau)))


def ik_samples(model: RobotModel, R, n_seeds: int, seed: int):
    """Admissible IK solutions (margin MARGIN) of the pose (TCP_POSITION, R) from random seeds."""
    quat = pin.Quaternion(R).coeffs()
    task = LoadTask(
        position=TCP_POSITION, orientation=quat, wrench=WRENCH, zeta1=MARGIN, collision=COLLISION
    )
    man = TaskManifold(model, task)
    rng = np.random.default_rng(seed)
    out = []
    for s in rng.uniform(man.seed_lo, man.seed_hi, size=(n_seeds, model.nq)):
        q, _, _, ok = man.project(s)
        if ok:
            out.append(q)
    return out


def choose_initial(model: RobotModel):
    """The human-like start, chosen by kinematics only (never by load): tool z along base +x at
    TCP_POSITION; over the tool rolls and IK seeds, the solution within MARGIN of no limit whose
    elbow swivel is nearest SWIVEL_TARGET_DEG (ties: the larger margin)."""
    best = None
    for k, roll in enumerate(TOOL_ROLLS_DEG):
        R = rot_x(np.radians(roll)) @ R_TOOL_FORWARD
        for q in ik_samples(model, R, N_IK_SEEDS, IK_SEED + k):
            key = (
                round(abs(swivel_deg(model, q) - SWIVEL_TARGET_DEG), 1),
                -limit_margin(model, q),
            )
            if best is None or key < best[0]:
                best = (key, roll, q)
    _, roll, q = best
    return {
        "q": q,
        "roll_deg": roll,
        "swivel_deg": swivel_deg(model, q),
        "margin": limit_margin(model, q),
    }


def swivel_sweep(model: RobotModel, roll_deg: float):
    """tau_RMS (gravity as in ``model``) at the IK sample nearest each swivel of SWIVEL_SWEEP_DEG
    (same TCP pose as the start)."""
    R = rot_x(np.radians(roll_deg)) @ R_TOOL_FORWARD
    qs = ik_samples(model, R, 4 * N_IK_SEEDS, IK_SEED + 99)
    rows = []
    for target in SWIVEL_SWEEP_DEG:

        def dist(q):
            return abs((swivel_deg(model, q) - target + 180.0) % 360.0 - 180.0)

        q = min(qs, key=dist)
        rows.append((target, swivel_deg(model, q), rms_cost(model, q)))
    return rows


# ------------------------------------------------------------------------------ solving


def make_task(model: RobotModel, q0, mask) -> LoadTask:
    p, R = model.fk(q0)
    return LoadTask(
        position=p,
        orientation=pin.Quaternion(R).coeffs(),
        wrench=WRENCH,
        fixed_axes=np.array(mask, dtype=bool),
        joint_weights=WEIGHTS,
        objective="rms",
        q_init=q0,
        time_budget=SOLVE_BUDGET,
        collision=COLLISION,
    )


def run_cases(q0, reference: bool):
    """{gravity: {case key: (SolveResult, seconds)}} for gravity False and True."""
    out = {}
    for gravity in (False, True):
        model = build_model(gravity)
        out[gravity] = {}
        for key, mask, *_ in CASES:
            t0 = time.perf_counter()
            res = search.solve(model, make_task(model, q0, mask), reference=reference)
            out[gravity][key] = (res, time.perf_counter() - t0)
    return out


def fine_self_motion(model: RobotModel, q0):
    """The self-motion through the start for Psi = I, traced at 0.03 rad (the default solve's
    0.3 rad gives too few points for a plot)."""
    cfg = dataclasses.replace(search.DEFAULT, trace_step=0.03, max_trace_steps=3000)
    res = search.solve(model, make_task(model, q0, CASES[0][1]), settings=cfg)
    sm = res.self_motion
    return np.array(sm["s"]), np.array(sm["cost"]), np.array(sm["q"])


# ------------------------------------------------------------------------------ pictures


def draw_arm(ax, model: RobotModel, q, title: str, geometry=None):
    """Stick figure of the arm at q with the body column (its collision boxes); ``geometry``:
    also every collision primitive, the links named in it red (``seed_collision``)."""
    P = chain_points(model, q)
    if geometry is None:
        seed_collision.draw_body(ax, model, q)
    else:
        seed_collision.draw_geometry(ax, model, q, highlight=geometry)
    ax.plot(P[1:, 0], P[1:, 1], P[1:, 2], "-o", color="tab:blue", lw=3, ms=4)
    ax.scatter(*P[4], color="tab:orange", s=40, depthshade=False, label="axis 3 (elbow)")
    ax.scatter(*P[-1], color="tab:red", s=50, marker="*", depthshade=False, label="TCP")
    R = model.fk(q)[1]
    ax.quiver(*P[-1], *(0.06 * R[:, 2]), color="tab:green", lw=1.5)  # tool z
    ax.quiver(*P[-1], *(0.12 * WRENCH[:3]), color="tab:red", lw=2.5, arrow_length_ratio=0.3)
    ax.set_xlim(-0.1, 0.6)
    ax.set_ylim(-0.45, 0.25)
    ax.set_zlim(0.0, 0.7)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=18, azim=-130)
    ax.set_title(title, fontsize=9)


def figure_case(path, model, confs, suptitle):
    """One 3-D panel per (q, title[, highlighted links]) of ``confs``."""
    fig = plt.figure(figsize=(12, 4.4))
    for i, (q, title, *geometry) in enumerate(confs):
        ax = fig.add_subplot(1, len(confs), i + 1, projection="3d")
        draw_arm(ax, model, q, title, geometry[0] if geometry else None)
        if i == 0:
            ax.legend(loc="upper left", fontsize=7)
    fig.suptitle(
        suptitle + "   (red arrow: force the tool exerts, 1 N along base x; green: tool z)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def figure_self_motion(path, S, C, Q, model, res):
    fig, ax = plt.subplots(figsize=(7.5, 4))
    ax.plot(S, C, "-", color="tab:blue", label="self-motion through the start")
    ax.plot(
        [0.0], [res.initial_cost], "o", color="tab:orange", label=f"initial {res.initial_cost:.4f}"
    )
    for q, c, lab, col, mk in (
        (res.q_worst, res.worst_cost, "worst", "tab:red", "v"),
        (res.q, res.cost, "best", "tab:green", "^"),
    ):
        d = np.linalg.norm(Q - q, axis=1)
        i = int(np.argmin(d))
        if d[i] < 0.05:
            ax.plot([S[i]], [c], mk, color=col, ms=9, label=f"{lab} {c:.4f} (on this branch)")
        else:
            ax.axhline(
                c,
                color=col,
                ls="--",
                label=f"{lab} {c:.4f} (seen elsewhere: not within 0.05 rad of this trace)",
            )
    ax.set_xlabel("arc length s along the self-motion (rad, joint space)")
    ax.set_ylabel("tau_RMS of axes 3, 4 (N m)")
    ax.set_title("Psi = I, gravity off: load along the self-motion of the start pose", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ------------------------------------------------------------------------------ the document


def fmt_deg(q):
    return ", ".join(f"{v:.2f}" for v in np.degrees(q))


def pct(a, b):
    return 100.0 * (a - b) / a


def write_markdown(path, ctx):
    init, runs, ref, sweep, imgs = ctx["init"], ctx["runs"], ctx["ref"], ctx["sweep"], ctx["imgs"]
    model0 = ctx["model0"]
    names = model0.joint_names
    L = []
    a = L.append
    a("# The method's worked example on the YuMi model")
    a("")
    a(
        "Generated by `scripts/seed_example.py` (`make example`; `python scripts/seed_example.py "
        "--quick` skips the reference-mode solves). Do not edit by hand: every number and picture "
        "below is written by the script."
    )
    a("")
    a(
        f"Run: {time.strftime('%Y-%m-%d %H:%M:%S %Z')}, mode "
        f"{'quick' if ctx['quick'] else 'full'}, "
        f"machine `{platform.node()}` ({platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}), Python {platform.python_version()}, "
        f"pinocchio {pin.__version__}, numpy {np.__version__}; total {ctx['elapsed']:.1f} s."
    )
    a("")
    a("## The task")
    a("")
    a(
        "- Robot: the shipped model `yumi_right` (robots/README.md: kinematics published, masses "
        "and "
        "inertias estimated), base `yumi_body`, TCP `yumi_tcp_r`, no payload."
    )
    a("- The tool pushes along base x: w = [1, 0, 0, 0, 0, 0] N (method [0081]).")
    a(
        "- Objective `rms`: tau_RMS = sqrt(tau^T Lambda tau), N m (the method's eq. 1, no 1/n "
        "factor), tau = G(q) + J(q)^T w."
    )
    a(
        f"- Weights Lambda = diag({', '.join(f'{w:g}' for w in WEIGHTS)}) over the free joints in "
        f"chain order {', '.join('`' + n + '`' for n in names)}."
    )
    a("")
    a(
        "**How the weights are read.** The method writes Lambda = diag(0,0,0,1,1,0) (six entries "
        "for a "
        "seven-axis arm, [0082]) and says it minimises the load of \"Verbindung 3\" (joint 3). In "
        "the "
        "YuMi's chain the third ABB axis is the fourth joint from the base (ABB axis 7 sits "
        "between "
        "axes 2 and 3), so the entries 4 and 5 in chain order are `yumi_joint_3_r` and "
        "`yumi_joint_4_r`, ABB axes 3 and 4: the elbow joint the text names and the next one. We "
        "read "
        "the six-entry diag as the chain-order diag(0,0,0,1,1,0,0) with the seventh (axis 6) "
        "unweighted; reading the entries in ABB axis numbering instead would weight axes 4 and 5 "
        "and "
        "leave joint 3 out, which contradicts the text."
    )
    a("")
    a("## The initial configuration (the method's Fig. 1)")
    a("")
    a(
        "Chosen by kinematics only, never by load: TCP at "
        f"({', '.join(f'{v:.2f}' for v in TCP_POSITION)}) m in the base frame (in front of the "
        "right "
        "shoulder, below it, at about chest height), tool z axis along base +x (tool pointing "
        "forward), the tool rolled about x by one of "
        f"{', '.join(str(r) for r in TOOL_ROLLS_DEG)} deg from \"tool x down\". For each roll "
        f"{N_IK_SEEDS} IK solutions from random seeds (fixed RNG) are taken that keep every joint "
        "at "
        f"least {MARGIN} rad from its limits; the one whose elbow swivel is nearest "
        f"{SWIVEL_TARGET_DEG:.0f} deg is the start. The swivel is the direction of the elbow "
        "(axis 3 "
        "origin) off the shoulder-wrist line (axis 2 to axis 5 origins), 0 = straight down, "
        "-90 = straight out to the robot's right (base -y): -45 is elbow out and down, as a "
        "person "
        "pushes a button in front of the shoulder."
    )
    a("")
    a(
        f"- Result: tool roll {init['roll_deg']} deg, swivel {init['swivel_deg']:.1f} deg, "
        "smallest "
        f"distance to a limit {init['margin']:.3f} rad."
    )
    a(f"- q_initial (deg, chain order) = [{fmt_deg(init['q'])}]")
    p, R = model0.fk(init["q"])
    a(
        f"- TCP position {np.round(p, 4).tolist()} m, tool z axis in base axes "
        f"{np.round(R[:, 2], 6).tolist()}."
    )
    a("")
    a("## Results")
    a("")
    a(
        "Default mode of `loadopt_ros.search.solve` (time budget "
        f"{SOLVE_BUDGET:g} s per solve, enough for it to finish). \"worst\" is the worst point "
        "the "
        "search saw on the task manifold; for Psi = I it covers every traced self-motion branch, "
        "for "
        "the two cases with a 2-D null space it is only the worst of the points visited, not a "
        "maximum."
    )
    a("")
    a(
        "| case | gravity | initial (N m) | worst (N m) | best (N m) | reduction | status | pose "
        "error | time (s) |"
    )
    a("|---|---|---|---|---|---|---|---|---|")
    for key, mask, label, *_ in CASES:
        for gravity in (False, True):
            r, t = runs[gravity][key]
            a(
                f"| {label} | {'on' if gravity else 'off'} | {r.initial_cost:.4f} | "
                f"{r.worst_cost:.4f} | "
                f"{r.cost:.4f} | {r.reduction:.1f} % | {r.status.name} | {r.pose_error:.1e} | "
                f"{t:.2f} |"
            )
    a("")
    a("### Beside the method's figures")
    a("")
    a("| case | method | ours, gravity off | ours, gravity on |")
    a("|---|---|---|---|")
    r0f, r0g = runs[False]["fixed"][0], runs[True]["fixed"][0]
    a(f"| Psi = I: initial | {METHOD_INITIAL} | {r0f.initial_cost:.4f} | {r0g.initial_cost:.4f} |")
    a(f"| Psi = I: worst | {METHOD_WORST} | {r0f.worst_cost:.4f} | {r0g.worst_cost:.4f} |")
    for key, mask, label, mbest, mred in CASES:
        rf, rg = runs[False][key][0], runs[True][key][0]
        a(f"| {label}: best | {mbest} | {rf.cost:.4f} | {rg.cost:.4f} |")
        implied = pct(METHOD_INITIAL, mbest)
        a(
            f"| {label}: reduction | {mred} % stated, {implied:.1f} % from its own numbers | "
            f"{rf.reduction:.1f} % | {rg.reduction:.1f} % |"
        )
    a("")
    a(
        f"What the method's numbers imply: (0.2926 - 0.0787) / 0.2926 = "
        f"{pct(METHOD_INITIAL, 0.0787):.1f} % (stated \"essentially 73 %\": consistent); "
        f"(0.2926 - 0.0092) / 0.2926 = {pct(METHOD_INITIAL, 0.0092):.2f} % (stated 96.86 %: "
        "consistent); "
        f"(0.2926 - 0.1050) / 0.2926 = {pct(METHOD_INITIAL, 0.1050):.1f} %, so the stated 96.40 % "
        "does "
        "not follow from its own initial 0.2926 (it would need a best of "
        f"{METHOD_INITIAL * (1 - 0.964):.4f} N m, or an initial of {0.1050 / (1 - 0.964):.3f} N "
        "m)."
    )
    a("")
    a("### Gravity")
    a("")
    g_off = runs[False]["fixed"][0]
    g_on = runs[True]["fixed"][0]
    a(
        f"With gravity off the loads of a 1 N push are {g_off.cost:.4f} .. {g_off.worst_cost:.4f} "
        "N m "
        "on this model, the same order as the method's 0.0787 .. 0.2988 N m. With gravity on "
        "(the "
        f"estimated link masses, robots/README.md) they are {g_on.cost:.2f} .. "
        f"{g_on.worst_cost:.2f} N m: "
        "the arm's own weight dominates a 1 N push by more than an order of magnitude. The "
        "method's "
        "figures therefore match the **gravity-off** run: its example leaves gravity out (or "
        "compensates it), and the pictures below are of that run."
    )
    a("")
    a(_shape_text(runs, sweep, ctx))
    a("")
    a("### Reference mode")
    a("")
    if ref is None:
        a("Not run in quick mode (`--quick`). Run `make example` for the comparison.")
    else:
        a(
            "`solve(..., reference=True)` (150 seeds, 0.04 rad trace, many more refinements; "
            "slower), "
            "gravity off and on:"
        )
        a("")
        a(
            "| case | gravity | default best (N m) | reference best (N m) | reference better by | "
            "reference time (s) |"
        )
        a("|---|---|---|---|---|---|")
        for key, mask, label, *_ in CASES:
            for gravity in (False, True):
                d, rr = runs[gravity][key][0], ref[gravity][key]
                a(
                    f"| {label} | {'on' if gravity else 'off'} | {d.cost:.5f} | {rr[0].cost:.5f} "
                    "| "
                    f"{d.cost - rr[0].cost:.2e} N m | {rr[1]:.1f} |"
                )
        a("")
        worse = [
            (k, g)
            for k, *_ in CASES
            for g in (False, True)
            if ref[g][k][0].cost < runs[g][k][0].cost - max(1e-4, 0.01 * runs[g][k][0].cost)
        ]
        if worse:
            a(
                "The reference mode found a better configuration (by more than 1 % or 1e-4 N m) "
                "in: " + ", ".join(f"{k} (gravity {'on' if g else 'off'})" for k, g in worse) + "."
            )
        else:
            a(
                "The reference mode found nothing better than the default mode by more than 1 % "
                "(or 1e-4 N m) in any case."
            )
    a("")
    a("### The best configurations (deg, chain order)")
    a("")
    for key, mask, label, *_ in CASES:
        for gravity in (False, True):
            r = runs[gravity][key][0]
            a(
                f"- {label}, gravity {'on' if gravity else 'off'}: best [{fmt_deg(r.q)}], "
                f"worst [{fmt_deg(r.q_worst)}]"
            )
    a("")
    L.extend(seed_collision.markdown(ctx, CASES))
    a("")
    a("## Pictures")
    a("")
    a(
        "Stick figures from pinocchio forward kinematics of the model (grey boxes: the body "
        "column, its collision boxes; blue: the arm, a dot per joint origin; orange: axis 3; red "
        "star: TCP; red arrow: the 1 N force along base x; green: the tool z axis), gravity-off "
        "run; the last picture draws every collision primitive (section above)."
    )
    a("")
    for rel, caption in imgs:
        a(f"![{caption}]({rel})")
        a("")
        a(f"*{caption}* (`{rel}`)")
        a("")
    Path(path).write_text("\n".join(L) + "\n")


def _shape_text(runs, sweep, ctx):
    r = {k: runs[False][k][0] for k, *_ in CASES}
    f = r["fixed"]
    pos = (f.initial_cost - f.cost) / max(f.worst_cost - f.cost, 1e-12)
    lines = ["### Shape: what matches and what departs", ""]
    g = {k: runs[True][k][0] for k, *_ in CASES}
    lines.append(
        f"- Reductions, gravity off: Psi = I {f.reduction:.1f} % (method 73 %), rotation about x "
        "free "
        f"{r['rx_free'].reduction:.1f} % (method 96.86 %), y and z free "
        f"{r['yz_free'].reduction:.1f} % "
        f"(method 96.40 % stated, 64.1 % implied). Gravity on: {g['fixed'].reduction:.1f} %, "
        f"{g['rx_free'].reduction:.1f} %, {g['yz_free'].reduction:.1f} %."
        + (
            ""
            if f.reduction > 40
            else " The fully fixed gravity-off reduction is small because the start is already "
            "near the "
            "best of its pose, not because the search misses a better point: the worst of the "
            "same "
            f"pose is {f.worst_cost:.4f} N m, so the best is {pct(f.worst_cost, f.cost):.1f} % "
            "below the "
            f"worst (the method: {pct(METHOD_WORST, 0.0787):.1f} %)."
        )
    )
    more = r["rx_free"].cost <= f.cost + 1e-9 and r["yz_free"].cost <= f.cost + 1e-9
    lines.append(
        f"- More freedom, less load: {'holds' if more else 'does NOT hold'} (best {f.cost:.4f} "
        "fixed, "
        f"{r['rx_free'].cost:.4f} rx free, {r['yz_free'].cost:.4f} y/z free). Freeing y and z "
        "lets "
        "the TCP slide until the push passes (nearly) through axes 3 and 4 of some configuration, "
        "so the weighted load can vanish; the method's y/z case is not that low, perhaps because "
        "its search stayed near the start."
    )
    lines.append(
        f"- Human-like start near the worst: the start sits at {100 * pos:.0f} % of the way from "
        "the "
        f"best ({f.cost:.4f}) to the worst ({f.worst_cost:.4f}) of the fully fixed pose "
        f"(method: {100 * (0.2926 - 0.0787) / (0.2988 - 0.0787):.0f} %). "
        + (
            "It matches."
            if pos > 0.8
            else "This departs from the method: on this model the elbow-out-and-down posture is "
            "not the "
            "worst one. The load depends mainly on the elbow swivel; the table below (same TCP "
            "pose, "
            "gravity off, Psi = I) shows it for IK samples around the swivel circle, so a reader "
            "can "
            "see which elbow posture would have been near the worst."
        )
    )
    lines.append("")
    lines.append("| swivel wanted (deg) | swivel of the sample (deg) | tau_RMS (N m) |")
    lines.append("|---|---|---|")
    for tgt, got, c in sweep:
        lines.append(f"| {tgt:.0f} | {got:.1f} | {c:.4f} |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ main


def run(out_dir, quick: bool = False):
    """Everything: choose the start, solve, draw, write ``out_dir/seed-example.md``. Returns a dict
    with ``init``, ``runs`` ({gravity: {case: (SolveResult, s)}}), ``ref``, ``markdown``,
    ``images``."""
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    img_dir = out_dir / "img" / "seed-example"
    img_dir.mkdir(parents=True, exist_ok=True)
    model0 = build_model(gravity=False)
    init = choose_initial(model0)
    q0 = init["q"]
    runs = run_cases(q0, reference=False)
    ref = None if quick else run_cases(q0, reference=True)
    sweep = swivel_sweep(model0, init["roll_deg"])

    imgs = []
    rf = runs[False]
    for i, (key, mask, label, *_) in enumerate(CASES):
        r = rf[key][0]
        name = f"{i + 1}_{key}.png"
        figure_case(
            img_dir / name,
            model0,
            [
                (r.q_initial, f"initial: {r.initial_cost:.4f} N m"),
                (r.q_worst, f"worst seen: {r.worst_cost:.4f} N m"),
                (r.q, f"best: {r.cost:.4f} N m ({r.reduction:.1f} %)"),
            ],
            label,
        )
        imgs.append(
            (
                f"img/seed-example/{name}",
                f"{label}: initial, worst and best configuration (method Figs. "
                f"{'1-3' if key == 'fixed' else ('4-5' if key == 'rx_free' else '4, 6')})",
            )
        )
    S, C, Q = fine_self_motion(model0, q0)
    figure_self_motion(img_dir / "4_self_motion.png", S, C, Q, model0, rf["fixed"][0])
    imgs.append(
        (
            "img/seed-example/4_self_motion.png",
            "Psi = I: tau_RMS along the self-motion through the start (traced at 0.03 rad)",
        )
    )
    rg = runs[True]
    name = "5_best_gravity_on.png"
    figure_case(
        img_dir / name,
        build_model(True),
        [(rg[k][0].q, f"{k}: best {rg[k][0].cost:.3f} N m") for k, *_ in CASES],
        "gravity on: best configurations",
    )
    imgs.append((f"img/seed-example/{name}", "gravity on: the best configuration of each case"))

    collision = seed_collision.run(
        model0, q0, runs, build_model, make_task, CASES, img_dir, figure_case, quick
    )
    imgs.append(collision.pop("image"))

    ctx = {
        **collision,
        "init": init,
        "runs": runs,
        "ref": ref,
        "sweep": sweep,
        "imgs": imgs,
        "model0": model0,
        "quick": quick,
        "elapsed": time.perf_counter() - t_start,
    }
    md = out_dir / "seed-example.md"
    write_markdown(md, ctx)
    return {
        "init": init,
        "runs": runs,
        "ref": ref,
        "markdown": md,
        "images": [out_dir / rel for rel, _ in imgs],
        "model": model0,
        "collision": collision["coll"],
        "collision_default": collision["coll_default"],
        "dense": collision["dense"],
        "off_check": collision["off_check"],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="skip the reference-mode solves (test suite)"
    )
    ap.add_argument(
        "--out",
        default=str(REPO / "docs"),
        help="folder for seed-example.md and img/seed-example/ (default: docs/)",
    )
    args = ap.parse_args(argv)
    out = run(args.out, quick=args.quick)
    print(f"wrote {out['markdown']} and {len(out['images'])} pictures")
    for gravity in (False, True):
        for key, *_ in CASES:
            r = out["runs"][gravity][key][0]
            print(
                f"gravity {'on ' if gravity else 'off'} {key:8s} initial {r.initial_cost:.4f} "
                f"worst {r.worst_cost:.4f} best {r.cost:.4f} reduction {r.reduction:.1f} %"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
