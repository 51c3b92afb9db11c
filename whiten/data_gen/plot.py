"""Plot one extrapolating trajectory per system next to an interpolating one.

python -m data_gen.plot --out results/figures/trajectories.png   # reads data/<system>/
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from whiten.data_gen import SIMULATED, SYSTEMS, DataError, load_splits
from whiten.data_gen.io import save_figure
from whiten.data_gen.windows import segments


def plot(data_root: Path, path: Path, seconds: float = 5.0) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    systems = [s for s in SIMULATED if (data_root / s / "meta.json").is_file()]
    if not systems:
        raise DataError(f"{data_root}: no dataset found; run python -m data_gen --system S first")
    rows = sum(len(SYSTEMS[s].outputs) + bool(SYSTEMS[s].inputs) for s in systems)
    fig, axes = plt.subplots(rows, 1, figsize=(9, 1.6 * rows), squeeze=False)
    axes = iter(axes[:, 0])
    for s in systems:
        spec = SYSTEMS[s]
        frames = load_splits(s, data_root / s)
        for split in ("test_interp", "test_extrap"):
            df = frames[split]
            a, b = segments(df["t"].to_numpy(), spec.dt)[0]
            df = df.iloc[a : min(b, a + int(seconds / spec.dt))]
            frames[split] = df
        for col in (*spec.inputs, *spec.outputs):
            ax = next(axes)
            for split, color in (("test_interp", "C0"), ("test_extrap", "C3")):
                df = frames[split]
                ax.plot(
                    df["t"],
                    df[col],
                    color=color,
                    lw=1,
                    label="interpolating" if split == "test_interp" else "extrapolating",
                )
            ax.set_ylabel(f"{s}\n{col}", fontsize=8)
            ax.grid(alpha=0.3)
        ax.set_xlabel("t (s), first episode of each test set")
    fig.axes[0].legend(loc="upper right", fontsize=8)
    return save_figure(fig, path, dpi=100)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m data_gen.plot", description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, default=Path("data"), help="folder holding <system>/")
    p.add_argument("--out", type=Path, default=Path("results/figures/trajectories.png"))
    p.add_argument("--seconds", type=float, default=5.0, help="length of each trajectory shown")
    a = p.parse_args(argv)
    try:
        print(f"wrote {plot(a.data, a.out, a.seconds)}")
    except DataError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
