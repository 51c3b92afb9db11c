"""deepSI's SUBNET with its defaults on one train / validation / test split (for bench_deepsi.py).

    PYTHON_WITH_DEEPSI benchmarks/deepsi_subnet.py --parts DIR --inputs u --outputs y [--seed 0]

Runs in a virtual environment of its own (deepSI 0.4.4 and PyTorch; never a dependency of the
project): DIR holds train.csv, val.csv and test.csv. deepSI writes its checkpoints under
~/.deepSI-checkpoints (bench_deepsi.py points HOME at a temporary folder).
`dsi.SUBNET(nu, ny, norm)` keeps deepSI's defaults (nx 10, na = nb = 20, residual MLPs of width
64), `dsi.fit` its own (T 50, batch 256, Adam 1e-3, the best model by validation simulation NRMS
every 250 steps) with n_its = 10,000, the value of deepSI's README example. Prints one JSON
line: the free-run simulation of the test part and the training wall time.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

N_ITS = 10_000  # deepSI's README example; fit() has no default


def io_data(dsi, df, inputs, outputs):
    u, y = (np.ascontiguousarray(df[c].to_numpy(float)) for c in (inputs, outputs))  # torch views
    return dsi.Input_output_data(u=u, y=y)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--parts", required=True)
    p.add_argument("--inputs", required=True)
    p.add_argument("--outputs", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-its", type=int, default=N_ITS)
    a = p.parse_args()
    import deepSI as dsi
    import torch

    torch.manual_seed(a.seed)
    np.random.seed(a.seed)
    inputs, outputs = a.inputs.split(","), a.outputs.split(",")
    parts = {k: pd.read_csv(Path(a.parts) / f"{k}.csv") for k in ("train", "val", "test")}
    train, val, test = (io_data(dsi, parts[k], inputs, outputs) for k in ("train", "val", "test"))
    nu, ny, norm = dsi.get_nu_ny_and_auto_norm(train)
    model = dsi.SUBNET(nu, ny, norm)
    start = time.perf_counter()
    dsi.fit(model, train, val, n_its=a.n_its)
    seconds = time.perf_counter() - start
    sim = np.asarray(model.simulate(test).y, dtype=float).reshape(len(parts["test"]), -1)
    print(
        json.dumps(
            {
                "y_sim": sim.tolist(),
                "init": max(model.na, model.nb),
                "train_seconds": seconds,
                "n_params": int(sum(q.numel() for q in model.parameters())),
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
