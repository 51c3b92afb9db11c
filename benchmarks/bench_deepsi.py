"""Our simulation model against the field's own tool: deepSI's SUBNET, the same parts of each log.

    python -m venv ../deepsi-venv
    ../deepsi-venv/bin/pip install torch==2.13.0 deepSI==0.4.4 pandas
    python benchmarks/bench_deepsi.py --deepsi-python ../deepsi-venv/bin/python \\
        [--buck DIR] [--f16 PATH/f16.csv] [--positioner DIR] [--seeds 0-4] [--skip-record]
        [--ours defaults --ours epochs=200]

deepSI (PyTorch) is never a dependency of the project: it runs in its own virtual environment,
through `benchmarks/deepsi_subnet.py`, with its defaults (nx 10, na = nb = 20, T 50, batch 256,
Adam 1e-3, n_its 10,000 as its README example, the best model by validation simulation). Ours is
`whiten.Identifier(formulation="simulation")` with the CSV path's defaults (quick profile: nx 8,
lb 10, T 50, the size rule's batch and budget, the weights of the lowest validation free run
kept), MSE loss, one seed. `--ours seeds=K` is instead the model a user gets from K seeds, as
the CSV defaults train 3: `Identifier(seeds=...)` over seeds K*s to K*s+K-1 beside deepSI's
seed s (so no two pairs share a seed), keeping the mean of their simulations or one seed as
REPORT.md chooses on validation; its training time is all K fits and the mean's. Both get
the same train / validation / test parts and are scored the same way: the RMSE of the free-run
simulation of the whole test part after the first 20 samples (the longer of the two
initialization windows), and the training wall time. Each seed is one paired fit of each tool;
a second table gives, per log, each tool's median over the seeds and the paired ratio (ours /
deepSI, seed by seed): its median, min and max (`paired_summary`). The logs:

- the shipped DC-generator record, its built-in split (first 40% train, 10% validation, second
  half test);
- `--buck DIR`: the buck converter (`buck_id.csv`: train, its last 20% validation;
  `buck_valid.csv`: test), 1,000 + 1,000 samples;
- `--f16 PATH`: the F-16 ground-vibration record, 0.4 / 0.1 / 0.5 (SysIdentPy's halves), two
  inputs, 32,768 samples;
- `--positioner DIR`: the EMPS-like log of `bench_lookalikes.py` (`train.csv`: train, its last
  20% validation, as the CSV path splits it; `test.csv`: test), 24,841 + 24,841 samples at 1 kHz.

The development logs are not shipped: pass their paths. Both tools run one after the other on
the same cores; nothing else should run meanwhile.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from whiten.cli import parse_seeds  # noqa: E402
from whiten.data_gen import dc_generator  # noqa: E402
from whiten.machine import describe, machine  # noqa: E402

INIT = 20  # samples read before the scored free run (deepSI's max(na, nb); ours needs 10)


def logs(a) -> dict:
    """{name: (train, val, test, inputs, outputs)}."""
    out = {}
    rec = pd.read_csv(dc_generator.RECORD)
    n = len(rec)
    out["dc_generator"] = (rec.iloc[: int(0.4 * n)], rec.iloc[int(0.4 * n) : n // 2],
                           rec.iloc[n // 2 :], ["u"], ["y"])  # fmt: skip
    if a.buck:
        ident = pd.read_csv(Path(a.buck) / "buck_id.csv")
        cut = int(0.8 * len(ident))
        test = pd.read_csv(Path(a.buck) / "buck_valid.csv")
        out["buck_converter"] = (ident.iloc[:cut], ident.iloc[cut:], test, ["input"], ["y"])
    if a.positioner:
        ident = pd.read_csv(Path(a.positioner) / "train.csv")
        cut = round(0.8 * len(ident))  # as csv_log cuts the last 20% off for validation
        test = pd.read_csv(Path(a.positioner) / "test.csv")
        out["positioner"] = (ident.iloc[:cut], ident.iloc[cut:], test, ["tau"], ["q"])
    if a.f16:
        f16 = pd.read_csv(a.f16)
        n = len(f16)
        out["f16_gvt"] = (f16.iloc[: int(0.4 * n)], f16.iloc[int(0.4 * n) : n // 2],
                          f16.iloc[n // 2 :], ["x1", "x2"], ["y"])  # fmt: skip
    return out


def rmse(sim, y) -> float:
    sim, y = np.asarray(sim, float)[INIT:], np.asarray(y, float)[INIT:]
    return float(np.sqrt(np.mean((sim - y) ** 2)))


def ours(train, val, test, inputs, outputs, seed, options=None):
    from whiten import Identifier

    frames = [
        f.drop(columns=["t"], errors="ignore").reset_index(drop=True) for f in (train, val, test)
    ]  # fmt: skip  (rows are consecutive samples)
    options = dict(options or {})
    k = options.pop("seeds", None)  # K: seeds K*seed .. K*seed+K-1, disjoint between pairs
    which = {"seed": seed} if k is None else {"seeds": [k * seed + j for j in range(k)]}
    start = time.perf_counter()
    m = Identifier(formulation="simulation", **which, **options).fit(
        frames[0], inputs, outputs, val=frames[1]
    )
    seconds = time.perf_counter() - start
    sim = m.simulate(frames[2])[outputs].to_numpy()
    kept = "" if k is None else m.seeds_.loc[m.seeds_["kept"], "seed"].iloc[0]
    return {"rmse": rmse(sim, frames[2][outputs]), "train_seconds": seconds,
            "kept": "" if k is None else f" (kept: {'seed ' if kept != 'mean' else ''}{kept})"}


def deepsi(python, train, val, test, inputs, outputs, seed):
    with tempfile.TemporaryDirectory() as tmp:
        for name, f in (("train", train), ("val", val), ("test", test)):
            f.to_csv(Path(tmp) / f"{name}.csv", index=False)
        cmd = [python, str(ROOT / "benchmarks" / "deepsi_subnet.py"), "--parts", tmp, "--inputs",
               ",".join(inputs), "--outputs", ",".join(outputs), "--seed", str(seed)]  # fmt: skip
        env = {**os.environ, "HOME": tmp}  # deepSI's checkpoints go under ~/.deepSI-checkpoints
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        raise SystemExit(f"deepSI failed: {done.stderr.strip().splitlines()[-1]}")
    r = json.loads(done.stdout.strip().splitlines()[-1])
    return {"rmse": rmse(r["y_sim"], test[outputs]), "train_seconds": r["train_seconds"]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--deepsi-python", required=True, help="python of a venv with deepSI 0.4.4")
    p.add_argument("--buck", help="folder with buck_id.csv and buck_valid.csv")
    p.add_argument("--f16", help="the F-16 record f16.csv")
    p.add_argument(
        "--positioner",
        help="folder with bench_lookalikes.py's positioner train.csv "
        "and test.csv (written by its --out DIR, under DIR/positioner/data)",
    )
    p.add_argument("--seeds", default="0-4", help="seeds, e.g. 0-4 or 0,3 (each tool, each log)")
    p.add_argument("--skip-record", action="store_true", help="leave out the DC-generator record")
    p.add_argument(
        "--ours",
        action="append",
        type=options,
        help="ours with Identifier options instead of the defaults, e.g. epochs=200 (KEY=VALUE, "
        "comma-separated); repeat for several variants, 'defaults' for none; each is a row "
        "beside one deepSI fit per seed",
    )
    a = p.parse_args(argv)
    seeds = list(parse_seeds(a.seeds))
    print(f"machine: {describe(machine())}\n")  # where ours' digits come from
    print("| log | samples (train/val/test) | seed | ours | free-run RMSE ours | deepSI | ratio | "
          "training s ours | deepSI | ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    summaries = []
    for name, (train, val, test, inputs, outputs) in logs(a).items():
        if a.skip_record and name == "dc_generator":
            continue
        paired = {}
        for seed in seeds:
            runs = [(o, ours(train, val, test, inputs, outputs, seed, o)) for o in a.ours or [{}]]
            d = deepsi(a.deepsi_python, train, val, test, inputs, outputs, seed)
            for opts, o in runs:
                label = ", ".join(f"{k}={v}" for k, v in opts.items()) or "defaults"
                paired.setdefault(label, []).append((o, d))
                print(
                    f"| {name} | {len(train)}/{len(val)}/{len(test)} | {seed} | "
                    f"{label}{o.get('kept', '')} | "
                    f"{o['rmse']:.4g} | {d['rmse']:.4g} | {o['rmse'] / d['rmse']:.2f} | "
                    f"{o['train_seconds']:.0f} | {d['train_seconds']:.0f} | "
                    f"{o['train_seconds'] / d['train_seconds']:.2f} |",
                    flush=True,
                )
        summaries += [(name, label, pairs) for label, pairs in paired.items()]
    print("\n| log | ours | seeds | median free-run RMSE ours | deepSI | paired ratio: median "
          "(min, max) | median training s ours | deepSI | paired ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, label, pairs in summaries:
        cells = [f"| {name} | {label} | {len(pairs)} "]
        for what, digits in (("rmse", ".4g"), ("train_seconds", ".0f")):
            t = paired_summary([o[what] for o, _ in pairs], [d[what] for _, d in pairs])
            cells.append(f"| {t['ours']:{digits}} | {t['deepsi']:{digits}} | {t['ratio']:.2f} "
                         f"({t['ratio_min']:.2f}, {t['ratio_max']:.2f}) ")  # fmt: skip
        print("".join(cells) + "|")
    return 0


def paired_summary(ours_values, deepsi_values) -> dict:
    """Each tool's median over the seeds and the paired ratio ours / deepSI, seed by seed: its
    median, min and max (the spread a seed gives it)."""
    a, b = np.asarray(ours_values, dtype=float), np.asarray(deepsi_values, dtype=float)
    ratio = a / b
    return {"ours": float(np.median(a)), "deepsi": float(np.median(b)),
            "ratio": float(np.median(ratio)), "ratio_min": float(ratio.min()),
            "ratio_max": float(ratio.max())}  # fmt: skip


def options(text: str) -> dict:
    """`KEY=VALUE,...` -> Identifier options (numbers as numbers); 'defaults': none."""
    if text == "defaults":
        return {}
    out = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"{item!r}: KEY=VALUE expected")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out


if __name__ == "__main__":
    sys.exit(main())
