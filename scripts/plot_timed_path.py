"""Plot a timed path against its limits: solve a path file, time it (loadopt_ros.path.timing) and
draw, over time, every free joint's position (fraction of its range: 0 = lower, 1 = upper
limit), velocity, acceleration and load (fractions of their limits: +-1 = at the limit), with
the waypoints' times marked; the title says what limited the timing.

    source env.sh
    python scripts/plot_timed_path.py examples/yumi_path_press_edge.yaml \
        docs/img/path/yumi_path_press_edge_timed.png [--max-acceleration 150]

Prints the timing summary. The figure in docs/path.md was made with this command.
"""

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pathfile")
    ap.add_argument("output", help="PNG file to write")
    ap.add_argument("--max-acceleration", type=float, nargs="+", default=None)
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from loadopt_ros.path import solve_path
    from loadopt_ros.path.pathfile import load_path_file
    from loadopt_ros.path.timing import time_path

    model, pt = load_path_file(args.pathfile)
    res = solve_path(model, pt)
    tp = time_path(model, pt, res, max_acceleration=args.max_acceleration)
    print(tp.summary())
    if not tp.timed:
        return 1
    lim, t = tp.limits, tp.times
    span = np.where(np.isfinite(model.upper - model.lower), model.upper - model.lower, np.nan)
    panels = [
        ("position\n(fraction of range)", (tp.positions - model.lower) / span, (0.0, 1.0)),
        ("velocity / limit", tp.velocities / lim.velocity, (-1.0, 1.0)),
        ("acceleration / limit", tp.accelerations / lim.acceleration, (-1.0, 1.0)),
        ("load / effort limit", tp.loads / lim.effort, (-1.0, 1.0)),
    ]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 10), sharex=True)
    wp_times = t[tp.waypoint_points]
    for ax, (label, values, bounds) in zip(axes, panels):
        for j, name in enumerate(tp.joint_names):
            ax.plot(t, values[:, j], lw=1.2, label=name)
        for b in bounds:
            ax.axhline(b, color="k", ls="--", lw=0.8)
        for w in wp_times:
            ax.axvline(w, color="0.85", lw=0.5, zorder=0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=7, fontsize=7, bbox_to_anchor=(0.5, 0.97))
    axes[-1].set_xlabel("time (s); grey lines: the waypoints")
    top = tp.bindings[0] if tp.bindings else None
    acc = "default" if args.max_acceleration is None else args.max_acceleration
    title = f"{args.pathfile} (max acceleration {acc} rad/s^2): {tp.duration:.3g} s"
    if top is not None:
        title += f", limited mostly by {top.kind} of {tp.joint_names[top.joint]}"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
