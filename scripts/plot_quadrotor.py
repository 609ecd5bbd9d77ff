#!/usr/bin/env python3
"""Plots of the quadrotor full-stack example (examples/quadrotor): reads the CSV files
that example_quadrotor writes and renders PNGs with matplotlib (Agg backend):

    quadrotor_path3d.png       3-D paths: set-point + figure-eight (RK4 and MuJoCo plants),
                               the ball lifted over by the CBF filter, the pillar avoided
                               by the NMPC's path constraint
    quadrotor_attitude.png     roll / pitch / yaw over time, every stage
    quadrotor_thrusts.png      rotor thrusts T1..T4 over time, every stage
    quadrotor_solve_times.png  histograms of the NMPC feedback, CBF filter and tube MPC times
    quadrotor_cbf.png          the two obstacle scenarios: side and top views, h(t), thrust
    quadrotor_tube.png         tube MPC altitude: z, vz, collective thrust, wind vs. bounds

    scripts/plot_quadrotor.py CSV_DIR [OUT_DIR]

OUT_DIR defaults to CSV_DIR. Missing files (e.g. the MuJoCo runs of a build without
MuJoCo) are skipped; the exit code is 1 when no CSV file of the example is found.
"""
import math
import os
import sys

from plot_common import load, parse_dirs  # selects the Agg backend
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def select(c, key, value):
    """Rows of c whose column `key` equals `value`, as a new column dict."""
    idx = [i for i, v in enumerate(c[key]) if v == value]
    return {k: [c[k][i] for i in idx] for k in c}


def concat(a, b):
    if not a:
        return b
    if not b:
        return a
    return {k: a[k] + b[k] for k in a if k in b}


class Data:
    def __init__(self, d):
        self.flight = concat(load(os.path.join(d, "setpoint.csv")), load(os.path.join(d, "eight.csv")))
        self.mujoco = concat(load(os.path.join(d, "mujoco_setpoint.csv")), load(os.path.join(d, "mujoco_eight.csv")))
        sphere = load(os.path.join(d, "cbf_sphere.csv"))
        self.sphere = select(sphere, "filtered", 1.0) if sphere else None
        self.sphere_unf = select(sphere, "filtered", 0.0) if sphere else None
        self.pillar = load(os.path.join(d, "cbf_pillar.csv"))
        self.tube = load(os.path.join(d, "tube_altitude.csv"))
        design = load(os.path.join(d, "tube_design.csv"))
        self.design = dict(zip(design["key"], design["value"])) if design else {}
        self.obstacles = {}
        obs = load(os.path.join(d, "obstacles.csv"))
        if obs:
            for i, kind in enumerate(obs["kind"]):
                self.obstacles[kind] = {k: obs[k][i] for k in obs}

    def any(self):
        return any(x for x in (self.flight, self.mujoco, self.sphere, self.pillar, self.tube))

    def series(self):
        """(label, columns, colour) of every trajectory with attitude and thrust columns."""
        out = []
        if self.flight:
            out.append(("set-point + figure-eight, RK4", self.flight, "C0"))
        if self.mujoco:
            out.append(("set-point + figure-eight, MuJoCo (+10 % m, wind)", self.mujoco, "C3"))
        if self.sphere:
            out.append(("ball, CBF-filtered", self.sphere, "C2"))
        if self.pillar:
            out.append(("pillar, NMPC path constraint", self.pillar, "C4"))
        if self.tube:
            out.append(("tube MPC altitude (run 0)", self.tube, "C1"))
        return out


def sphere_mesh(c, r, n=24):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n + 1), np.linspace(0, np.pi, n // 2 + 1))
    return c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v)


def cylinder_mesh(cx, cy, r, z0, z1, n=24):
    u, z = np.meshgrid(np.linspace(0, 2 * np.pi, n + 1), np.array([z0, z1]))
    return cx + r * np.cos(u), cy + r * np.sin(u), z


def plot_path3d(data, out):
    if not (data.flight or data.mujoco or data.sphere or data.pillar):
        return False
    fig = plt.figure(figsize=(13, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for label, c, color in (("RK4 plant", data.flight, "C0"), ("MuJoCo (+10 % m, wind)", data.mujoco, "C3")):
        if c:
            ax.plot(c["x"], c["y"], c["z"], color=color, label=label)
    if data.flight:
        ax.plot(data.flight["xref"], data.flight["yref"], data.flight["zref"], "k--", lw=0.8, label="reference")
        ax.scatter([data.flight["x"][0]], [data.flight["y"][0]], [data.flight["z"][0]], color="k", s=15)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("1-2, 5. NMPC set-point (0,0,1) -> (2,1,1.5), figure-eight")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(1, 2, 2, projection="3d")
    ball = data.obstacles.get("ball")
    if ball:
        ax.plot_wireframe(*sphere_mesh((ball["cx"], ball["cy"], ball["cz"]), ball["r"]), color="0.6", lw=0.4)
    pil = data.obstacles.get("pillar")
    if pil:
        ax.plot_wireframe(*cylinder_mesh(pil["cx"], pil["cy"], pil["r"], 0.0, 1.6), color="C4", lw=0.4, alpha=0.5)
    if data.sphere_unf:
        ax.plot(data.sphere_unf["x"], data.sphere_unf["y"], data.sphere_unf["z"], color="C1", label="NMPC alone")
    if data.sphere:
        ax.plot(data.sphere["x"], data.sphere["y"], data.sphere["z"], color="C2", label="NMPC + CBF filter")
    if data.pillar:
        ax.plot(data.pillar["x"], data.pillar["y"], data.pillar["z"], color="C4", label="NMPC path constraint (pillar)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("3. obstacles: ball (CBF lifts), pillar (NMPC steers)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "quadrotor_path3d.png"), dpi=110)
    plt.close(fig)
    return True


def plot_attitude(data, out):
    series = data.series()
    if not series:
        return False
    fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for label, c, color in series:
        for i, key in enumerate(("roll", "pitch", "yaw")):
            ax[i].plot(c["t"], c[key], color=color, lw=1, label=label if i == 0 else None)
    for i, key in enumerate(("roll", "pitch", "yaw")):
        ax[i].set_ylabel(key + " [rad]")
        ax[i].grid(alpha=0.3)
    ax[2].set_xlabel("t [s] (each stage from its own start)")
    ax[0].legend(fontsize=7, loc="upper right")
    ax[0].set_title("attitude (Z-Y-X Euler angles of the body->world quaternion)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "quadrotor_attitude.png"), dpi=110)
    plt.close(fig)
    return True


def plot_thrusts(data, out):
    series = data.series()
    if not series:
        return False
    fig, ax = plt.subplots(len(series), 1, figsize=(10, 2.3 * len(series) + 0.6), sharex=False, squeeze=False)
    for row, (label, c, _) in enumerate(series):
        a = ax[row][0]
        for i in range(1, 5):
            a.step(c["t"], c["T%d" % i], where="post", lw=0.8, label="T%d" % i)
        a.axhspan(0, 10, color="0.94", zorder=0)
        a.set_ylim(-0.5, 10.5)
        a.set_ylabel("[N]")
        a.set_title(label, fontsize=9)
        if row == 0:
            a.legend(fontsize=7, ncol=4, loc="upper right")
    ax[-1][0].set_xlabel("t [s]  (shaded: rotor limits 0..10 N)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "quadrotor_thrusts.png"), dpi=110)
    plt.close(fig)
    return True


def finite(v):
    return [x for x in v if isinstance(x, float) and not math.isnan(x)]


def plot_solve_times(data, out):
    panels = []
    if data.flight:
        panels.append(("NMPC feedback (QP), RK4 flight", finite(data.flight["solve_us"]), "C0"))
    if data.mujoco:
        panels.append(("NMPC feedback (QP), MuJoCo flight", finite(data.mujoco["solve_us"]), "C3"))
    if data.pillar:
        # mpc_us is logged on every 2 ms filter tick; one NMPC solve per 25 ticks.
        v = [x for i, x in enumerate(data.pillar["mpc_us"]) if i % 25 == 0]
        panels.append(("NMPC feedback with the pillar path constraint", finite(v), "C4"))
    if data.sphere:
        panels.append(("CbfQpFilter::filter(), ball", finite(data.sphere["filter_us"]), "C2"))
    if data.tube:
        panels.append(("TubeMpc::step()", [x for x in finite(data.tube["tube_us"]) if x > 0], "C1"))
    panels = [p for p in panels if p[1]]
    if not panels:
        return False
    cols = min(3, len(panels))
    rows = (len(panels) + cols - 1) // cols
    fig, ax = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for i, (title, v, color) in enumerate(panels):
        a = ax[i // cols][i % cols]
        v = sorted(v)
        hi = v[min(len(v) - 1, int(0.99 * len(v)))] * 1.2  # clip the histogram at 1.2 x p99
        a.hist([min(x, hi) for x in v], bins=40, color=color)
        a.set_title(f"{title}\n{len(v)} calls, median {v[len(v) // 2]:.2f} us", fontsize=9)
        a.set_xlabel("us (clipped at 1.2 x p99)")
    for j in range(len(panels), rows * cols):
        ax[j // cols][j % cols].axis("off")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "quadrotor_solve_times.png"), dpi=110)
    plt.close(fig)
    return True


def plot_cbf(data, out):
    if not (data.sphere or data.pillar):
        return False
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    ball = data.obstacles.get("ball")
    a = ax[0][0]
    if ball and data.sphere:
        y0 = data.sphere["y"][0]
        rr = ball["r"] ** 2 - (y0 - ball["cy"]) ** 2
        if rr > 0:  # the ball's section in the plane y = y0
            a.add_patch(plt.Circle((ball["cx"], ball["cz"]), math.sqrt(rr), color="0.8"))
    if data.sphere_unf:
        a.plot(data.sphere_unf["x"], data.sphere_unf["z"], color="C1", label="NMPC alone")
    if data.sphere:
        a.plot(data.sphere["x"], data.sphere["z"], color="C2", label="NMPC + CBF filter")
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("z [m]")
    a.set_title("3a. side view: the filter lifts the vehicle over the ball", fontsize=10)
    a.legend(fontsize=8)
    a = ax[0][1]
    if data.sphere_unf:
        a.plot(data.sphere_unf["t"], data.sphere_unf["h"], color="C1", label="h, NMPC alone")
    if data.sphere:
        a.plot(data.sphere["t"], data.sphere["h"], color="C2", label="h, filtered")
        a.plot(data.sphere["t"], [f / 10 for f in data.sphere["F_nom"]], color="0.5", lw=0.8,
               label="collective thrust, nominal [N] / 10")
        a.plot(data.sphere["t"], [f / 10 for f in data.sphere["F"]], color="k", lw=0.8,
               label="collective thrust, filtered [N] / 10")
    a.axhline(0, color="r", lw=1)
    a.set_xlabel("t [s]")
    a.set_ylabel("h = |p - c|^2 - r^2 [m^2]")
    a.legend(fontsize=7)
    a.set_title("3a. barrier value and the thrust the filter adds", fontsize=10)
    pil = data.obstacles.get("pillar")
    a = ax[1][0]
    if pil:
        a.add_patch(plt.Circle((pil["cx"], pil["cy"]), pil["r"], color="C4", alpha=0.5, label="pillar"))
        a.add_patch(plt.Circle((pil["cx"], pil["cy"]), pil["r_mpc"], fill=False, ls="--", color="C4",
                               label="NMPC constraint"))
    if data.pillar:
        a.plot(data.pillar["x"], data.pillar["y"], color="C4", label="path")
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.legend(fontsize=8)
    a.set_title("3b. top view: lateral avoidance by the NMPC path constraint", fontsize=10)
    a = ax[1][1]
    if data.pillar:
        a.plot(data.pillar["t"], data.pillar["h"], color="C4", label="h of the real pillar")
        act = [t for t, v in zip(data.pillar["t"], data.pillar["active"]) if v == 1.0]
        if act:
            a.plot(act, [0] * len(act), "|", color="r", label="CBF net active")
    a.axhline(0, color="r", lw=1)
    a.set_xlabel("t [s]")
    a.set_ylabel("h [m^2]")
    a.legend(fontsize=8)
    a.set_title("3b. the CBF filter as a safety net", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "quadrotor_cbf.png"), dpi=110)
    plt.close(fig)
    return True


def plot_tube(data, out):
    c = data.tube
    if not c:
        return False
    d = data.design
    fig, ax = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    ax[0].plot(c["t"], c["z"], color="C1", label="z")
    ax[0].plot(c["t"], c["z_nom"], color="k", lw=0.8, ls="--", label="nominal z")
    ax[0].plot(c["t"], c["zref"], color="0.5", lw=0.8, label="set-point")
    if d:
        for v in (d["z_min"], d["z_max"]):
            ax[0].axhline(v, color="r", lw=1)
        for v in (d["z_min"] + d["z_tube"], d["z_max"] - d["z_tube"]):
            ax[0].axhline(v, color="r", lw=0.8, ls=":")
    ax[0].set_ylabel("z [m]")
    ax[0].legend(fontsize=8, loc="lower right")
    ax[0].set_title("4. tube MPC altitude under bounded wind (red: bounds; dotted: tightened for the nominal)")
    ax[1].plot(c["t"], c["vz"], color="C1", label="vz")
    ax[1].plot(c["t"], c["vz_nom"], color="k", lw=0.8, ls="--", label="nominal vz")
    if d:
        for s in (-1, 1):
            ax[1].axhline(s * d["vz_max"], color="r", lw=1)
    ax[1].set_ylabel("vz [m/s]")
    ax[1].legend(fontsize=8)
    ax[2].step(c["t"], c["F"], where="post", color="C1", lw=0.8, label="collective thrust F")
    ax[2].step(c["t"], c["F_nom"], where="post", color="k", lw=0.8, ls="--", label="nominal")
    if d:
        for v in (d["F_min"], d["F_max"]):
            ax[2].axhline(v, color="r", lw=1)
    ax[2].set_ylabel("F [N]")
    ax[2].legend(fontsize=8)
    ax[3].step(c["t"], c["wind_z"], where="post", color="C0", lw=0.8, label="vertical wind")
    ax[3].step(c["t"], c["wind_x"], where="post", color="C2", lw=0.6, label="wind x")
    ax[3].step(c["t"], c["wind_y"], where="post", color="C4", lw=0.6, label="wind y")
    ax[3].set_ylabel("force [N]")
    ax[3].set_xlabel("t [s]")
    ax[3].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "quadrotor_tube.png"), dpi=110)
    plt.close(fig)
    return True


def main(argv):
    dirs = parse_dirs(argv)
    if not dirs:
        print(__doc__)
        return 2
    d, out = dirs
    data = Data(d)
    if not data.any():
        print(f"no quadrotor CSV files found in {d}/", file=sys.stderr)
        return 1
    written = [plot_path3d(data, out), plot_attitude(data, out), plot_thrusts(data, out),
               plot_solve_times(data, out), plot_cbf(data, out), plot_tube(data, out)]
    n = sum(1 for w in written if w)
    print(f"{n} plots written to {out}/")
    return 0 if n else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
