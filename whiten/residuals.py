"""The 1-step errors of a model on a log and their whiteness diagnostics (`residuals`)."""

from __future__ import annotations

import numpy as np
import pandas as pd


class Residuals:
    """A model's 1-step errors on a log (`errors`, a DataFrame) and their whiteness diagnostics,
    as `evaluate.py` computes them: the ACF with its 95% white-noise band and the Ljung-Box test
    per output, and the cross-correlation of the errors with each input."""

    def __init__(self, errors: pd.DataFrame, onestep: dict, outputs: list, inputs: list):
        from whiten import diagnostics

        self.errors, self.outputs, self.inputs = errors, outputs, inputs
        self.acf = pd.DataFrame({y: onestep["acf"][c] for c, y in enumerate(outputs)})
        self.acf.index.name = "lag"
        self.band = dict(zip(outputs, onestep["band"], strict=True))
        self.ljung_box = pd.DataFrame(
            {"q": onestep["lb_q"], "p_value": onestep["lb_pvalue"]}, index=outputs
        )
        ccf = diagnostics.ccf_per_output(onestep)
        self.ccf = pd.DataFrame(
            {
                f"e({y}) vs {u}": ccf[c][i]
                for c, y in enumerate(outputs)
                for i, u in enumerate(inputs)
            }  # fmt: skip
        )
        self.ccf.index.name = "lag"

    def __repr__(self):
        p = ", ".join(f"{y}: p = {self.ljung_box.loc[y, 'p_value']:.3g}" for y in self.outputs)
        return f"Residuals({len(self.errors)} samples; Ljung-Box {p})"

    def plot(self):
        """A matplotlib figure: per output, the error ACF (left) and its CCF with each input
        (right), each with the 95% white-noise band."""
        import matplotlib.pyplot as plt

        from whiten import diagnostics

        ncol = 1 + bool(self.inputs)
        fig, axes = plt.subplots(
            len(self.outputs), ncol, figsize=(5 * ncol, 2.4 * len(self.outputs)), squeeze=False
        )
        for r, y in enumerate(self.outputs):
            band = np.full(len(self.acf), self.band[y])
            band[0] = 0
            p = self.ljung_box.loc[y, "p_value"]
            diagnostics.draw_acf(axes[r, 0], self.acf[y].to_numpy(), band,
                                 f"{y}: 1-step error ACF, Ljung-Box p = {p:.2g}")  # fmt: skip
            if self.inputs:
                ax = axes[r, 1]
                for i, u in enumerate(self.inputs):
                    col = self.ccf[f"e({y}) vs {u}"].to_numpy()
                    diagnostics.draw_acf(ax, col, np.full(col.size, self.band[y]),
                                         f"e({y}) vs past inputs", lag0=True, ylabel="CCF",
                                         color=f"C{2 * i}", band=i == 0, name=u)  # fmt: skip
                ax.legend(loc="upper right", fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel("lag (samples)")
        fig.tight_layout()
        return fig
