"""The CIFAR-10 autoencoder's table (paper Table 6: MSE, the 2-D LJB statistic, PSNR, SSIM)
and its reconstruction figure."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from whiten.report import figures
from whiten.report.paper import paper_rows
from whiten.report.runs import by_variant, csv_text, fmt, noise_of, write_file


def image_rows(runs, split="test"):
    groups = by_variant(runs, split)
    rows = []
    for (mv, lv), ms in sorted(groups.items()):
        row = {
            "model_variant": mv,
            "loss_variant": lv,
            "loss": ms[0]["loss"],
            "seeds": len(ms),
            "noise": "yes" if noise_of(ms[0]["key"]) else "no",
            "data_source": without_folders(ms[0]["splits"][split].get("data_source", "")),
        }
        for key in ("mse", "mse_255", "ljb_q2d", "ljb_q2d_window", "psnr", "ssim"):
            vals = [m["splits"][split][key] for m in ms]
            row[key] = float(np.mean(vals))
            row[key + "_std"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else np.nan
        rows.append(row)
    return rows


def without_folders(text: str) -> str:
    """'image folder ../x/cifar10-jpeg (...)' -> 'image folder cifar10-jpeg (...)': the data
    source without the folders of the machine that read it."""
    return re.sub(r"\S*/(?=\S)", "", text)


def image_table_markdown(rows, command):
    sources = sorted({r["data_source"] for r in rows})
    lines = [
        "# cifar10: autoencoder reconstruction, test set (paper Table 6)",
        "",
        f"Built by `{command}` from the runs' metrics.json files. Data: "
        + "; ".join(sources)
        + (
            ""
            if not any("re-encoded" in s for s in sources)
            else " — **the JPEG-compressed copy, not the official pickles**: absolute numbers "
            "differ "
            "from the official CIFAR-10 by JPEG artifacts."
        ),
        "",
        "MSE per pixel and channel on [0, 1] pixels (and on the 0-255 scale); Q2D: pooled "
        "2-D Ljung-Box statistic of the residuals (lags up to 2, batches of 500 images), and "
        "the per-image one (about 12 for white residuals); PSNR in dB; SSIM; mean over seeds.",
        "",
        "| Method | Noise | seeds | MSE | MSE (0-255) | Q2D pooled | Q2D per image | PSNR | SSIM |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: (r["loss"] != "mse", r["noise"])):
        method = "AutoEncoder" if r["loss"] == "mse" else f"AutoEncoder+LJB ({r['loss_variant']})"
        lines.append(
            f"| {method} | {r['noise']} | {r['seeds']} | {fmt(r['mse'])} | "
            f"{fmt(r['mse_255'])} | {fmt(r['ljb_q2d'])} | {fmt(r['ljb_q2d_window'])} | "
            f"{r['psnr']:.2f} | {r['ssim']:.4f} |"
        )
    paper = paper_rows(6)
    if not paper.empty:
        lines += [
            "",
            "Paper, Table 6 (published numbers, for comparison only; units not stated):",
            "",
            "| Method | Noise | MSE | LJB |",
            "|---|---|---|---|",
        ]
        for (loss, noise), g in paper.groupby(["loss", "noise"], sort=False):
            vals = {r.metric: r.value for r in g.itertuples()}
            method = "AutoEncoder" if loss == "mse" else "AutoEncoder+LJB"
            lines.append(f"| {method} | {noise} | {vals.get('mse')} | {vals.get('ljb')} |")
    return "\n".join(lines) + "\n"


def image_tables(out: Path, runs, command, written):
    rows = image_rows(runs)
    if not rows:
        return
    write_file(out / "tables" / "cifar10_test.md", image_table_markdown(rows, command), written)
    write_file(out / "tables" / "cifar10_test.csv", csv_text(rows), written)
    fig = figures.reconstruction_figure(runs, out / "figures" / "cifar10_reconstructions.png")
    if fig:
        written.append(fig)
