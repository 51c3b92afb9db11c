"""The report's figures, drawn from `metrics.json` files (and a CIFAR run's `samples.npz`).

- `<system>_acf_lstm.png`: 1-step residual ACF over time, LSTM vs LSTM+LJB, with the 95% band;
- `<system>_acf_lookforward_lstm.png`: the pooled ACF along the look-forward axis (what LJB sees);
- `<system>_ljb_weight.png`: RMSE and ΣAutoCorr against the LJB weight (the LSTM sweep);
- `cifar10_reconstructions.png`: the paper's Figure 4 grid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from whiten import diagnostics
from whiten.data_gen.io import save_figure
from whiten.report.runs import noise_of, weight_text


def acf_figure(runs, system, ljb_variant, path: Path, kind: str = "onestep"):
    """LSTM vs LSTM+LJB residual ACF on test_interp (lowest seed of each).

    kind "onestep": ACF over time of the 1-step-ahead residuals, lags 1-40, band 1.96/sqrt(N).
    kind "lookforward": pooled ACF along the look-forward axis (what the LJB term acts on), lags
    1..lf-1, band 1.96 sqrt(n-k) / (n sqrt(B)), exact only if the B windows were independent.
    """
    pick = {}
    for m in sorted(runs, key=lambda m: m["seed"]):
        if (
            m.get("status") == "ok"
            and m["model_variant"] == "lstm"
            and m["loss_variant"] in ("mse", ljb_variant)
        ):
            pick.setdefault(m["loss_variant"], m)
    if len(pick) < 2:
        return None
    series = {}
    for lv in ("mse", ljb_variant):
        m = pick[lv]
        split = m["splits"]["test_interp"]
        name_loss = "MSE" if lv == "mse" else f"MSE+LJB (λ = {weight_text(m['key'])})"
        for c, name in enumerate(m["outputs"]):
            if kind == "onestep":
                one = split["onestep"]
                rho = np.array(one["acf"][c])
                band = np.full(rho.size, one["band"][c])
                extra = f"Ljung-Box p = {one['lb_pvalue'][c]:.2g}"
            else:
                rho = np.array(split["acf_lookforward"])[:, c]
                n, b = rho.size, split["n_windows"]
                band = 1.959964 * np.sqrt(n - np.arange(n)) / (n * np.sqrt(b))
                extra = f"ΣAutoCorr = {split['sum_autocorr'][c]:.3f}"
            band[0] = 0
            series[f"LSTM {name_loss} · {name} · {extra} (seed {m['seed']})"] = (rho, band)
    title = {
        "onestep": "1-step residual ACF over time",
        "lookforward": "residual ACF along the look-forward axis (pooled)",
    }[kind]
    return diagnostics.plot_acf(series, path, title=f"{system}: {title}, interpolating test set")


def sweep_figure(rows, rows_scaled, system, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ws = [r["weight"] for r in rows if r["weight"] > 0]
    if not ws:
        return None
    zero_x = min(ws) / 10  # lambda = 0 drawn one decade left of the grid
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, metric, ylabel in (
        (axes[0], "rmse", "RMSE (channel mean)"),
        (axes[1], "sum_autocorr", "ΣAutoCorr (channel mean)"),
    ):
        for split, color in (("val", "C2"), ("test_interp", "C0"), ("test_extrap", "C3")):
            key = f"{split}_{metric}"
            pts = [
                (r["weight"] or zero_x, r[key], r.get(key + "_std", np.nan))
                for r in rows
                if key in r
            ]
            if not pts:
                continue
            x, y, e = map(np.array, zip(*pts, strict=True))
            ax.errorbar(
                x,
                y,
                yerr=np.nan_to_num(e),
                marker="o",
                color=color,
                capsize=3,
                label=f"{split} (MSE + λ·LJB)",
            )
            sc = [(r["weight"], r[key]) for r in rows_scaled if key in r]
            if sc:
                xs, ys = zip(*sc, strict=True)
                ax.plot(
                    xs, ys, "s", color=color, mfc="none", ms=8, label=f"{split} (MSE·(1+λ·LJB))"
                )
        ax.set_xscale("log")
        ax.set_xlabel(f"λ (leftmost point: λ = 0, drawn at {zero_x:g})")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7)
    fig.suptitle(f"{system}: LSTM, LJB weight sweep (mean ± std over seeds)", fontsize=10)
    return save_figure(fig, path, dpi=110)


def reconstruction_figure(runs, path):
    """Figure 4: clean, noisy input, MSE and MSE+LJB reconstructions of eight test images."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [m for m in runs if m.get("status") == "ok"]
    noisy = [m for m in ok if noise_of(m["key"])]
    pool = noisy or ok
    pick = {}
    for m in sorted(pool, key=lambda m: m["seed"]):
        pick.setdefault("mse" if m["loss"] == "mse" else "ljb", m)
    if set(pick) != {"mse", "ljb"}:
        return None
    s_mse = np.load(Path(pick["mse"]["path"]) / "samples.npz")
    s_ljb = np.load(Path(pick["ljb"]["path"]) / "samples.npz")
    rows = [("clean", s_mse["clean"])]
    if noisy:
        rows.append((f"noisy input ({noise_of(pick['mse']['key'])})", s_mse["input"]))
    rows += [("MSE", s_mse["reconstruction"]), ("MSE+LJB", s_ljb["reconstruction"])]
    n = rows[0][1].shape[0]
    fig, axes = plt.subplots(len(rows), n, figsize=(1.2 * n, 1.3 * len(rows)), squeeze=False)
    for i, (label, imgs) in enumerate(rows):
        for j in range(n):
            ax = axes[i, j]
            ax.imshow(np.clip(imgs[j], 0, 1), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
        axes[i, 0].set_ylabel(label, fontsize=8)
    fig.suptitle(f"cifar10 test images (seed {pick['mse']['seed']} runs)", fontsize=9)
    return save_figure(fig, path, dpi=110)
