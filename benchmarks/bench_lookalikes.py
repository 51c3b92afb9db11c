"""The CSV defaults on simulated stand-ins for three benchmarks of the field the defaults never saw.

    python benchmarks/bench_lookalikes.py [--logs tanks,duffing,positioner] [--out DIR]
        [--train-args=--rollout]

The defaults are meant to hold up on any log without anyone tuning them. The field's public
benchmarks are not shipped (nor downloaded), so this writes three logs from the benchmarks'
published descriptions, with parameters fixed before any run, and gives them to `train.py`
exactly as a new user would, nothing but the files and the column names (each log can be run
alone with `--logs`):

- `tanks`: two cascaded water tanks (the structure of Schoukens, Mattson, Wigren, Noel,
  "Cascaded tanks benchmark", 2016): square-root outflows, the upper tank overflowing at 10 into
  the lower one, the lower tank's level measured; Ts 4 s, a random-phase multisine input below
  0.0144 Hz; 1,024 samples each in `train.csv` and `test.csv`, the test file starting from
  other levels. `--data train.csv --test test.csv --inputs u --outputs y`.
- `duffing`: a lightly damped oscillator with a cubic spring (the structure of the Silverbox,
  Wigren and Schoukens 2013): y'' + 2 z w y' + w^2 y + a y^3 = 0.01 w^2 u, w = 2 pi 60 rad/s,
  z 0.04, the cubic term 0.18x the linear one at the largest displacement; fs 610.35 Hz, a
  random-phase multisine below 200 Hz; 10,000 samples in one file (the time target's size),
  `--data log.csv --inputs u --outputs y` with the default split. Its output is of order 1e-3,
  so it also checks that no step depends on the units.
- `positioner`: a prismatic joint driven by a motor in closed loop (the structure of the EMPS,
  Janot, Gautier, Brunot 2019): M q'' = tau - Fv q' - Fc sign(q') - offset with M 95.1 kg,
  Fv 203.5 N s/m, Fc 20.4 N, offset -3.2 N (sign smoothed over 1 mm/s), tau from a PD
  controller (16,000 N/m, 1,500 N s/m) tracking a multisine reference below 1 Hz; fs 1 kHz,
  position noise std 2e-5 m; the force and position logged, 24,841 samples each in `train.csv`
  and `test.csv`. `--data train.csv --test test.csv --inputs tau --outputs q`. The plant is an
  integrator sampled far faster than its dynamics (M / Fv = 0.47 s is 467 samples).

Printed per log: the command's wall time, the network chosen on validation and the model
the log's REPORT.md says to use (that network, or a peer of lower validation score), and the
test k-step RMSE and free-run RRSE of every model (means over seeds). These
are not the benchmarks' data: their published figures cannot be compared with these numbers.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def multisine(n: int, dt: float, f_max: float, mean: float, std: float, rng) -> np.ndarray:
    """A random-phase multisine of every DFT frequency in (0, f_max], of that mean and std."""
    f = np.fft.rfftfreq(n, dt)
    spec = np.zeros(len(f), complex)
    band = (f > 0) & (f <= f_max)
    spec[band] = np.exp(1j * rng.uniform(0, 2 * np.pi, band.sum()))
    u = np.fft.irfft(spec, n)
    return mean + std * u / u.std()


def tanks(u, level0, rng, dt: float = 4.0, sub: int = 40) -> np.ndarray:
    """Lower tank level (noise std 0.03) of x1' = -k1 sqrt(x1) + k4 u,
    x2' = k2 sqrt(x1) - k3 sqrt(x2) (+ half of what the upper tank holds above 10, and k5 u
    while it overflows), both levels in [0, 10], u clipped at 0; Euler steps of dt / sub, the
    input held over a sample."""
    k1, k2, k3, k4, k5 = 0.055, 0.05, 0.05, 0.035, 0.01
    x1, x2 = level0
    h, out = dt / sub, []
    for uk in np.maximum(u, 0.0):
        for _ in range(sub):
            d1 = -k1 * np.sqrt(x1) + k4 * uk
            d2 = k2 * np.sqrt(x1) - k3 * np.sqrt(x2)
            x1 += h * d1
            over = max(x1 - 10.0, 0.0)
            x1 = min(max(x1, 0.0), 10.0)
            x2 += h * d2 + 0.5 * over + h * k5 * uk * (x1 >= 10.0)
            x2 = min(max(x2, 0.0), 10.0)
        out.append(x2)
    return np.array(out) + 0.03 * rng.standard_normal(len(u))


FS = 610.35
W, ZETA, CUBIC = 2 * np.pi * 60, 0.04, 4.0e8


def duffing(u, rng, sub: int = 20) -> np.ndarray:
    """Displacement (noise std 1% of its std) of y'' = 0.01 w^2 u - 2 z w y' - w^2 y - a y^3,
    RK4 steps of 1 / (fs sub), input held."""

    def acc(y, v, uk):
        return 0.01 * W * W * uk - 2 * ZETA * W * v - W * W * y - CUBIC * y**3

    h, y, v, out = 1 / FS / sub, 0.0, 0.0, []
    for uk in u:
        for _ in range(sub):
            k1y, k1v = v, acc(y, v, uk)
            k2y, k2v = v + h / 2 * k1v, acc(y + h / 2 * k1y, v + h / 2 * k1v, uk)
            k3y, k3v = v + h / 2 * k2v, acc(y + h / 2 * k2y, v + h / 2 * k2v, uk)
            k4y, k4v = v + h * k3v, acc(y + h * k3y, v + h * k3v, uk)
            y += h / 6 * (k1y + 2 * k2y + 2 * k3y + k4y)
            v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        out.append(y)
    y = np.array(out)
    return y + 0.01 * y.std() * rng.standard_normal(len(y))


M, FV, FC, OFFSET = 95.1, 203.5, 20.4, -3.2
KP, KD = 1.6e4, 1.5e3


def positioner(q_ref, rng, dt: float = 1e-3, sub: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Force and position of M q'' = tau - Fv q' - Fc tanh(q' / 1e-3) - offset under
    tau = Kp (q_ref - q_sensed) - Kd q', starting at rest at q_ref[0]: the controller senses the
    position at the start of each sample (noise std 2e-5 m), the force is held over the sample
    (semi-implicit Euler steps of dt / sub), and the log holds the force and the position at
    the sample's end with a noise draw of its own (std 2e-5 m)."""
    h, q, v, tau_log, q_log = dt / sub, float(q_ref[0]), 0.0, [], []
    for r in q_ref:
        tau = KP * (r - q - 2e-5 * rng.standard_normal()) - KD * v
        for _ in range(sub):
            v += h * (tau - FV * v - FC * np.tanh(v / 1e-3) - OFFSET) / M
            q += h * v
        tau_log.append(tau)
        q_log.append(q)
    return np.array(tau_log), np.array(q_log) + 2e-5 * rng.standard_normal(len(q_log))


def write(path: Path, u, y, columns=("u", "y")) -> Path:
    import pandas as pd

    from whiten.data_gen.io import write_csv

    return write_csv(pd.DataFrame({columns[0]: u, columns[1]: y}), path)


def make(name: str, folder: Path) -> list[str]:
    """Writes the log's files into `folder`; returns its `train.py` data and column options."""
    folder.mkdir(parents=True, exist_ok=True)
    columns = ["--inputs", "u", "--outputs", "y"]
    if name == "tanks":
        rng = np.random.default_rng(7)
        files = []
        for part, level0 in (("train", (4.0, 4.0)), ("test", (6.0, 7.0))):
            u = multisine(1024, 4.0, 0.0144, 4.0, 1.5, rng)
            files.append(write(folder / f"{part}.csv", u, tanks(u, level0, rng)))
        return ["--data", str(files[0]), "--test", str(files[1]), *columns]
    if name == "positioner":
        rng = np.random.default_rng(5)
        files = []
        for part in ("train", "test"):
            tau, q = positioner(multisine(24_841, 1e-3, 1.0, 0.1, 0.04, rng), rng)
            files.append(write(folder / f"{part}.csv", tau, q, ("tau", "q")))
        return ["--data", str(files[0]), "--test", str(files[1]),
                "--inputs", "tau", "--outputs", "q"]  # fmt: skip
    rng = np.random.default_rng(3)
    u = multisine(10_000, 1 / FS, 200.0, 0.0, 0.1, rng)
    return ["--data", str(write(folder / "log.csv", u, duffing(u, rng))), *columns]


def measure(name: str, folder: Path, extra: list | None = None) -> dict:
    from whiten.report.log_report import best, peer_is_better, rows
    from whiten.report.runs import finished, load_runs

    argv = [sys.executable, "train.py", "--system", "csv", *make(name, folder / "data"),
            "--name", name, "--out", str(folder / "out"), "--quiet", *(extra or ())]  # fmt: skip
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"{name}: train.py failed:\n{done.stderr[-2000:]}")
    table = rows(finished(load_runs(folder / "out", name)))
    net, peer = best(table, network=True), best(table, network=False)
    use = peer if peer_is_better(net, peer) else net  # as REPORT.md recommends
    return {"wall_s": wall, "rows": table, "chosen": net, "use": use}


def main(argv=None) -> int:
    from whiten.report.tables import free_run_cell

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--logs",
        default="tanks,duffing,positioner",
        help="comma list of tanks, duffing, positioner",
    )
    p.add_argument("--out", default=None, help="keep the logs and runs here (default: a temp dir)")
    p.add_argument(
        "--train-args",
        default="",
        help="options added to every train.py command, e.g. --train-args=--rollout (with '=': a "
        "value that starts with - is read as an option otherwise); default: none, the defaults "
        "as a new user gets them",
    )
    a = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(a.out) if a.out else Path(tmp)
        for name in a.logs.split(","):
            r = measure(name, root / name, shlex.split(a.train_args))
            chosen, use = r["chosen"], r["use"]
            print(f"\n{name}: {r['wall_s'] / 60:.1f} min whole command; network chosen on "
                  f"validation: {chosen['model_variant']} {chosen['loss_variant']}; REPORT.md's "
                  f"model to use: {use['model_variant']} {use['loss_variant']}")  # fmt: skip
            print("| model | loss | seeds | test k-step RMSE | test free-run RRSE | val score |")
            print("|---|---|---|---|---|---|")
            for row in r["rows"]:
                finite = row["free_run_rrse"]  # None: every seed diverged
                rrse = float(np.mean(finite)) if finite is not None else float("nan")
                free = free_run_cell(rrse, row["free_run_diverged"], row["seeds"])
                rmse = float(np.mean(row["rmse"]))
                print(f"| {row['model_variant']} | {row['loss_variant']} | {row['seeds']} | "
                      f"{rmse:.4g} | {free} | {row['val_score']:.4g} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
