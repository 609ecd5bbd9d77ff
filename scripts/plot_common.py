"""Shared by the examples' plotting scripts (plot_cartpole.py, plot_quadrotor.py): the CSV
reader and the command line. Importing it selects matplotlib's file-only Agg backend."""
import csv
import math
import os

import matplotlib

matplotlib.use("Agg")


def load(path):
    """Columns of a CSV file as lists (floats where possible, "" as NaN), or None when the
    file is missing or has no rows."""
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    cols = {}
    for key in rows[0].keys():
        vals = []
        for r in rows:
            v = r[key]
            try:
                vals.append(float(v))
            except (TypeError, ValueError):
                vals.append(v if v not in ("", None) else math.nan)
        cols[key] = vals
    return cols


def parse_dirs(argv):
    """(csv_dir, out_dir) from `script CSV_DIR [OUT_DIR] [--flags]`, or None without CSV_DIR;
    out_dir defaults to csv_dir and is created."""
    args = [a for a in argv[1:] if not a.startswith("--")]
    if not args:
        return None
    out = args[1] if len(args) > 1 else args[0]
    os.makedirs(out, exist_ok=True)
    return args[0], out
