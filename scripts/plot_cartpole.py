#!/usr/bin/env python3
"""Plots of the cart-pole demo (examples/cartpole): reads the CSV files that
example_cartpole writes and renders PNGs (and a GIF of the swing-up) with matplotlib.

    scripts/plot_cartpole.py CSV_DIR [OUT_DIR] [--no-gif]

OUT_DIR defaults to CSV_DIR. Files that are missing (e.g. the MuJoCo runs of a build
without MuJoCo) are skipped.
"""
import math
import os
import sys

from plot_common import load, parse_dirs  # selects the Agg backend
import matplotlib.pyplot as plt  # noqa: E402

TRACK = 1.0  # |p| <= 1 m in the CBF stage


def wrap(a):
    return [math.remainder(v, 2 * math.pi) for v in a]


def plot_balance(d, out):
    runs = [(load(os.path.join(d, "lqr_balance.csv")), "RK4 plant", "C0"),
            (load(os.path.join(d, "mujoco_balance.csv")), "MuJoCo, pole +10 %", "C3")]
    runs = [r for r in runs if r[0]]
    if not runs:
        return
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for c, label, color in runs:
        ax[0].plot(c["t"], wrap([th - math.pi for th in c["theta"]]), color=color, label=label)
        ax[1].plot(c["t"], c["p"], color=color)
        ax[2].plot(c["t"], c["u"], color=color)
    ax[0].axhspan(-0.01, 0.01, color="0.85", label="|theta - pi| <= 0.01")
    ax[0].axvline(2.0, color="k", ls=":", lw=1)
    ax[0].set_ylabel("theta - pi [rad]")
    ax[1].set_ylabel("p [m]")
    ax[2].set_ylabel("u [N]")
    ax[2].set_xlabel("t [s]")
    ax[0].legend()
    ax[0].set_title("1. LQR balance from theta0 = pi + 0.3 (100 Hz, |u| <= 10 N)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "cartpole_lqr.png"), dpi=110)
    plt.close(fig)
    return True


def plot_swingup(d, out):
    plan = load(os.path.join(d, "ddp_plan.csv"))
    runs = [(load(os.path.join(d, "nmpc_swingup.csv")), "NMPC + LQR, RK4 plant", "C0"),
            (load(os.path.join(d, "mujoco_swingup.csv")), "NMPC + LQR, MuJoCo (pole +10 %, pushes)", "C3")]
    runs = [r for r in runs if r[0]]
    if not plan and not runs:
        return
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    if plan:
        ax[0].plot(plan["t"], plan["theta"], "k--", lw=1, label="box-DDP plan")
        ax[1].plot(plan["t"], plan["p"], "k--", lw=1)
        ax[2].step(plan["t"], plan["u"], "k--", lw=1, where="post")
    for c, label, color in runs:
        ax[0].plot(c["t"], c["theta"], color=color, label=label)
        ax[1].plot(c["t"], c["p"], color=color)
        ax[2].step(c["t"], c["u"], color=color, where="post")
        hand = [t for t, m in zip(c["t"], c["mode"]) if m == "lqr"]
        if hand:
            for a in ax:
                a.axvline(hand[0], color=color, ls=":", lw=1)
    ax[0].axhline(math.pi, color="0.6", lw=0.8)
    ax[2].axhspan(-10, 10, color="0.93")
    ax[0].set_ylabel("theta [rad]")
    ax[1].set_ylabel("p [m]")
    ax[2].set_ylabel("u [N]")
    ax[2].set_xlabel("t [s]  (dotted: handover to LQR)")
    ax[0].legend(loc="lower right")
    ax[0].set_title("2-3. box-DDP swing-up plan tracked by the RTI-NMPC, LQR at the top")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "cartpole_swingup.png"), dpi=110)
    plt.close(fig)
    return True


def plot_cbf(d, out):
    c = load(os.path.join(d, "cbf_track.csv"))
    if not c:
        return
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for flag, label, color in ((0, "nominal policy alone", "C1"), (1, "through the CBF-QP filter", "C0")):
        idx = [i for i, f in enumerate(c["filtered"]) if int(f) == flag]
        t = [c["t"][i] for i in idx]
        ax[0].plot(t, [c["p"][i] for i in idx], color=color, label=label)
        ax[1].plot(t, [c["u"][i] for i in idx], color=color, label="u applied, " + label)
    idx = [i for i, f in enumerate(c["filtered"]) if int(f) == 1]
    ax[1].plot([c["t"][i] for i in idx], [c["u_nom"][i] for i in idx], color="0.6", lw=0.8, label="u_nom")
    for s in (-1, 1):
        ax[0].axhline(s * TRACK, color="r", lw=1)
    ax[0].set_ylabel("p [m]  (red: track ends)")
    ax[1].set_ylabel("u [N]")
    ax[1].set_xlabel("t [s]")
    ax[0].legend()
    ax[1].legend(fontsize=8)
    ax[0].set_title("4. HOCBF track limit |p| <= 1 m against a policy aiming at 3 m")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "cartpole_cbf.png"), dpi=110)
    plt.close(fig)
    return True


def plot_latency(d, out):
    sw = load(os.path.join(d, "nmpc_swingup.csv"))
    cb = load(os.path.join(d, "cbf_track.csv"))
    if not sw and not cb:
        return
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    if sw:
        v = [x for x, m in zip(sw["solve_us"], sw["mode"]) if m == "nmpc" and not math.isnan(x)]
        ax[0].hist(v, bins=30, color="C0")
        ax[0].set_title(f"NMPC feedback (QP) per tick, {len(v)} ticks")
        ax[0].set_xlabel("us")
    if cb:
        v = [x for x, f in zip(cb["filter_us"], cb["filtered"]) if int(f) == 1]
        ax[1].hist(v, bins=[i * 0.05 for i in range(41)], color="C2")
        ax[1].set_title(f"CBF filter() per tick, {len(v)} ticks (clipped at 2 us)")
        ax[1].set_xlabel("us")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "cartpole_solve_times.png"), dpi=110)
    plt.close(fig)
    return True


def animate(d, out):
    c = load(os.path.join(d, "nmpc_swingup.csv"))
    if not c:
        return
    try:
        from matplotlib.animation import FuncAnimation, PillowWriter
    except ImportError:
        return
    frames, next_t = [], 0.0
    for i, t in enumerate(c["t"]):  # one frame per 50 ms
        if t + 1e-9 >= next_t:
            frames.append(i)
            next_t += 0.05
    length = 0.5
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-0.8, 0.8)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.5", lw=1)
    cart, = ax.plot([], [], "s", ms=14, color="C0")
    pole, = ax.plot([], [], "-o", lw=2, color="C3")
    label = ax.text(-1.45, 0.65, "", fontsize=8)

    def draw(i):
        p, th = c["p"][i], c["theta"][i]
        x, y = p + length * math.sin(th), -length * math.cos(th)
        cart.set_data([p], [0])
        pole.set_data([p, x], [0, y])
        label.set_text(f"t = {c['t'][i]:.2f} s  {c['mode'][i].upper()}")
        return cart, pole, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=True)
    anim.save(os.path.join(out, "cartpole_swingup.gif"), writer=PillowWriter(fps=20), dpi=64)
    plt.close(fig)
    return True


def main(argv):
    dirs = parse_dirs(argv)
    if not dirs:
        print(__doc__)
        return 2
    d, out = dirs
    written = [plot_balance(d, out), plot_swingup(d, out), plot_cbf(d, out), plot_latency(d, out)]
    if "--no-gif" not in argv:
        written.append(animate(d, out))
    n = sum(1 for w in written if w)
    if n == 0:
        print(f"no demo CSV files found in {d}/", file=sys.stderr)
        return 1
    print(f"{n} plots written to {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
