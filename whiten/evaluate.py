"""Metrics of a trained time-series model on one split, as stored in `metrics.json`.

Everything here is in physical units (targets de-normalized). Per output channel:

- `rmse`: the paper's "average 10 LookForward RMS error": mean over horizon steps j of
  RMSE_j = sqrt(mean over windows of e_j^2).
- `rmse_per_step`: RMSE_j for j = 1..lf.
- `err_std`: standard deviation of all errors (one reading of the paper's "Std" column; the tables
  show the standard deviation of `rmse` over seeds, the other reading).
- `sum_autocorr`: the paper's sum AutoCorr, `losses.sum_autocorr` (pooled, sum of |rho_1..5|).
- `ljb_q`: pooled Ljung-Box Q along the look-forward axis (what the loss minimizes).
- `acf_lookforward`: pooled rho_0..rho_{lf-1} along the look-forward axis.
- `onestep`: the 1-step-ahead residual series over time (windows in time order): its ACF up to
  `ACF_LAGS` with the white-noise band, Ljung-Box Q and p-value (statsmodels, 5 lags) and the
  cross-correlation with the first input (`ccf_u`, lags 0..ACF_LAGS, u leading; with several
  inputs also `ccf_inputs`: per output, per input), and, where the task gives the training
  input's AR filters, the same after prewhitening (`ccf_white`, per output, per input; `n_white`
  samples per input; the filters in `prewhiten`: `diagnostics.prewhitened_ccf`).
- `rrse_1step`, `rrse_lf`: root relative squared error of the 1-step and lf-step predictions,
  sqrt(sum e^2 / sum (y - mean y)^2), as SysIdentPy reports it.
- `free_run`: the model simulated on its own predictions over a long segment (RMSE and RRSE).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from whiten import diagnostics, losses
from whiten.data_gen.windows import Segment, WindowSpec, segments, with_history

ACF_LAGS = 40
LB_LAGS = 5
# The fewest windows a scored part may give, so that its residual tests are defined: the
# Ljung-Box test over LB_LAGS lags needs LB_LAGS + 1 one-step residuals, and the cross-correlation
# with the input a pair of samples left after the input's prewhitening filter has dropped up to
# PREWHITEN_MAX_ORDER of them.
MIN_WINDOWS = max(LB_LAGS + 1, diagnostics.PREWHITEN_MAX_ORDER + 2)


def _rrse(err, truth):
    den = np.sum((truth - truth.mean(axis=0)) ** 2, axis=0)
    return np.sqrt(np.sum(err**2, axis=0) / np.where(den > 0, den, np.nan))


def _list(a):
    return np.round(np.asarray(a, dtype=float), 8).tolist()


@dataclass(frozen=True)
class Split:
    """One part of a log as it is scored: its windows (`data_gen.windows.make_windows`) and its
    record (for the free run and a look-back longer than the windows')."""

    windows: object
    frame: object


@dataclass(frozen=True)
class Scoring:
    """How every part is scored: the windows' look-back and look-forward, the input and output
    columns (those in `relative` are modelled relative to their last observation), the lags of
    the residuals' ΣAutoCorr and Ljung-Box Q, the free run's length, the windows scored (all
    where None), the training input's prewhitening filters (`ccf_white`), and the batch size of
    the predictions."""

    spec: WindowSpec
    inputs: tuple
    outputs: tuple
    relative: tuple = ()
    lags: int = 5
    free_run_steps: int = 500
    max_windows: int | None = None
    prewhiten: list | None = None
    batch_size: int = 2048

    @classmethod
    def of(cls, run, system, **overrides) -> Scoring:
        """A run's scoring (`runspec.RunSpec`) on a system's columns, as every table scores it."""
        w = run.window
        made = dict(spec=w.spec, inputs=tuple(system.inputs), outputs=tuple(system.outputs),
                    relative=w.relative(system), lags=w.score_lags,
                    free_run_steps=run.free_run_steps,
                    max_windows=run.settings.max_eval_windows)  # fmt: skip
        return cls(**{**made, **overrides})


def evaluate_split(model, split: Split, scoring: Scoring, keep: dict | None = None) -> dict:
    """Metrics dict for one split (see the module docstring) of a predictor
    (`formulations.Predictor`): its window predictions and its free run, through
    `window_metrics` and `free_run_scores` (the same for every predictor), in the
    normalization it holds (`model.norm`).
    With `keep` (a dict), the predictions are left in it too: `pred_norm` `(N, lf, C)`,
    `segment` (`free_run_segment`'s) and `sim` (the free run, or None)."""
    split = dataclasses.replace(split, windows=first_windows(split.windows, scoring.max_windows))
    pred_norm, _ = window_predictions(model, split, scoring)
    out = window_metrics(split.windows, pred_norm, model.norm, scoring.lags, scoring.prewhiten)
    segment, sim = free_run(model, split, scoring)
    lb = scoring.spec.lb
    out["free_run"] = {"steps": 0} if segment is None else free_run_scores(sim, segment[1][lb:])
    if keep is not None:
        keep.update(pred_norm=np.asarray(pred_norm), segment=segment, sim=sim)
    return out


def _history(model, spec) -> int:
    """The samples a model reads before a window's first prediction: its look-back, at least lb
    (a peer's lag may be longer than the windows')."""
    return max(spec.lb, int(model.look_back or spec.lb))


def window_predictions(model, split: Split, scoring: Scoring):
    """A predictor's normalized predictions `(N, lf, C)` of a split's windows, and the window
    spec its inputs were cut with (a longer look-back reads further into the record). No
    metric: `Identifier.predict` calls this alone."""
    df, spec = split.frame, scoring.spec
    dt = float(df["t"].iloc[1] - df["t"].iloc[0])
    w_in, spec_in = with_history(split.windows, df, scoring.inputs, scoring.outputs, dt, spec,
                                 _history(model, spec), scoring.relative)  # fmt: skip
    return model.predict_windows(w_in, spec_in, batch_size=scoring.batch_size), spec_in


def free_run(model, split: Split, scoring: Scoring):
    """`(free_run_segment's segment, the simulated outputs (steps, C))` of a predictor over the
    longest episode of a split's record, from its first lb samples, for up to
    `scoring.free_run_steps` samples; `(None, None)` when that episode is shorter than lb + lf.
    No metric: `Identifier.simulate` calls this alone."""
    spec = scoring.spec
    segment = free_run_segment(split.frame, spec, scoring.inputs, scoring.outputs,
                               scoring.relative, scoring.free_run_steps)  # fmt: skip
    if segment is None:
        return None, None
    a, y, u, rel, steps = segment
    history = _history(model, spec)
    pad = history - spec.lb  # a longer look-back repeats the first sample before it
    y0 = np.concatenate([np.repeat(y[:1], pad, axis=0), y[: spec.lb]])
    u = np.concatenate([np.repeat(u[:1], pad, axis=0), u])
    spec_in = dataclasses.replace(spec, lb=history)
    return segment, model.free_run(Segment(y0, u, rel, steps, start=a + spec.lb - 1), spec_in)


def free_run_error(model, split: Split, scoring: Scoring) -> float:
    """What keeps the simulation model's weights (`--select free-run`): the RRSE of its free run
    (`free_run`, the evaluation's, over the split's longest episode), mean over the outputs
    that vary there, sqrt(sum e^2 / sum (y - mean y)^2) (deepSI's NRMS); inf where the run is
    not finite, the worst score. The episode must hold a free run (`tasks.ensure_data` checks
    it)."""
    segment, sim = free_run(model, split, scoring)
    truth = segment[1][scoring.spec.lb :]
    if not np.all(np.isfinite(sim)):
        return float("inf")
    with np.errstate(over="ignore", invalid="ignore"):
        rrse = _rrse(truth - sim, truth)  # NaN for an output constant over the episode
    rrse = rrse[~np.isnan(rrse)]  # inf where an error overflowed: the worst, as it should be
    return float(np.mean(rrse)) if rrse.size else float("inf")


def first_windows(w, max_windows=None):
    """The first `max_windows` windows (all when None)."""
    if max_windows is None or len(w.start) <= max_windows:
        return w
    keep = slice(0, max_windows)
    return type(w)(**{k: getattr(w, k)[keep] for k in w.__dataclass_fields__})


def window_metrics(w, pred_norm, norm, lags, prewhiten=None) -> dict:
    """Every window metric of the module docstring from normalized predictions `(N, lf, C)`."""
    y_norm = ((w.y_next - norm.y_mean) / norm.y_std).astype(np.float32)  # as `arrays` gives it
    truth = w.y_next
    pred = np.asarray(pred_norm, dtype=float) * norm.y_std + norm.y_mean
    err = truth - pred  # (N, lf, C), physical units
    per_step = np.sqrt(np.mean(err**2, axis=0))  # (lf, C)
    out = {
        "n_windows": int(err.shape[0]),
        "rmse": _list(per_step.mean(axis=0)),
        "rmse_norm": _list(np.sqrt(np.mean((y_norm - pred_norm) ** 2, axis=0)).mean(axis=0)),
        "rmse_per_step": _list(per_step),
        "err_std": _list(err.reshape(-1, err.shape[-1]).std(axis=0)),
        "sum_autocorr": _list(np.asarray(losses.sum_autocorr(err, lags))),
        "ljb_q": _list(np.asarray(losses.ljung_box(err, lags))),
        "acf_lookforward": _list(diagnostics.pooled_acf(err, err.shape[1] - 1)),
        "rrse_1step": _list(_rrse(err[:, 0], truth[:, 0] + w.offset)),
        "rrse_lf": _list(_rrse(err[:, -1], truth[:, -1] + w.offset)),
    }
    # The 1-step residual series in time order (windows are cut in order, stride 1).
    e1 = err[:, 0, :]
    onestep = {"n": int(e1.shape[0]), "acf": [], "band": [], "lb_q": [], "lb_pvalue": []}
    nlags = min(ACF_LAGS, e1.shape[0] - 2)
    for c in range(e1.shape[1]):
        rho, band = diagnostics.acf(e1[:, c], nlags)
        q, p = diagnostics.ljung_box_test(e1[:, c], LB_LAGS)
        onestep["acf"].append(_list(rho))
        onestep["band"].append(float(band[1]))
        onestep["lb_q"].append(round(q, 6))
        onestep["lb_pvalue"].append(float(p))
    if w.u_hist.shape[-1]:
        u_now = w.u_hist[:, -1, :]
        ccf = [
            [_list(diagnostics.ccf(e1[:, c], u_now[:, i], nlags)[0]) for i in range(u_now.shape[1])]
            for c in range(e1.shape[1])
        ]
        onestep["ccf_u"] = [per_input[0] for per_input in ccf]
        if u_now.shape[1] > 1:
            onestep["ccf_inputs"] = ccf
        if prewhiten is not None:  # both series through the input's AR filter first
            coefs = [np.asarray(a, dtype=float) for a in prewhiten]
            onestep["prewhiten"] = [_list(a) for a in coefs]
            onestep["ccf_white"] = [
                [_list(diagnostics.prewhitened_ccf(
                    e1[:, c], u_now[:, i], coefs[i], min(nlags, e1.shape[0] - coefs[i].size - 1)
                )[0]) for i in range(u_now.shape[1])]
                for c in range(e1.shape[1])
            ]  # fmt: skip
            onestep["n_white"] = [int(e1.shape[0] - (a.size - 1)) for a in coefs]
    out["onestep"] = onestep
    return out


def free_run_segment(df, spec, inputs, outputs, relative, steps):
    """The free-run segment of a split: its longest episode, from its first sample.

    Returns `(first row, y (lb + steps, C), u (lb + steps, U), relative mask, steps)`, or None
    when the episode is shorter than lb + lf.
    """
    dt = float(df["t"].iloc[1] - df["t"].iloc[0])
    a, b = max(segments(df["t"].to_numpy(), dt), key=lambda s: s[1] - s[0])
    steps = int(min(steps, b - a - spec.lb))
    if steps < spec.lf:
        return None
    y = df[list(outputs)].to_numpy(dtype=float)[a : a + spec.lb + steps]
    u = (
        df[list(inputs)].to_numpy(dtype=float)[a : a + spec.lb + steps]
        if inputs
        else np.zeros((spec.lb + steps, 0))
    )
    return a, y, u, np.array([c in relative for c in outputs]), steps


def free_run_frame(df, outputs, lb: int, segment, sim):
    """The free run as a frame: t, the measured outputs and `<y>_sim`, from the first window of
    the longest episode (`free_run`'s segment); its index is the rows of `df` it covers. None
    where the episode was too short for one."""
    if segment is None:
        return None
    start, steps = segment[0], segment[-1]
    free = df.iloc[start + lb : start + lb + steps][["t", *outputs]].copy()
    for c, name in enumerate(outputs):
        free[f"{name}_sim"] = sim[:, c]
    return free


def free_run_scores(sim, truth) -> dict:
    """RMSE and RRSE of a simulated segment `(steps, C)` against the measured one."""
    err = truth - sim
    finite = bool(np.all(np.isfinite(sim)))
    return {
        "steps": int(len(truth)),
        "finite": finite,
        "rmse": _list(np.sqrt(np.mean(err**2, axis=0))) if finite else None,
        "rrse": _list(_rrse(err, truth)) if finite else None,
    }


# ---- images (the CIFAR-10 autoencoder) ---------------------------------------------------------


def evaluate_images(model, x_in, x_clean, max_lag: int = 2, batch_size: int = 500):
    """Reconstruction metrics on one image split; pixels in [0, 1].

    - `mse`: mean squared error per pixel and channel; `mse_255`: the same on the 0-255 scale.
    - `ljb_q2d`: pooled 2-D Ljung-Box statistic of the residuals (`losses.spatial_ljung_box`, lags
      up to `max_lag`), channel mean, computed over batches of `batch_size` images and averaged;
      `ljb_q2d_window`: the per-image statistic, mean over images (close to 2K(K+1) if white).
    - `psnr`, `ssim`: mean over images (data range 1; SSIM with TensorFlow's 11 x 11 Gaussian).
    """
    import tensorflow as tf

    pred = model.predict(x_in, batch_size=batch_size, verbose=0)
    err = x_clean - pred
    q_pooled, q_window = [], []
    for i in range(0, len(err), batch_size):
        e = err[i : i + batch_size]
        q_pooled.append(float(np.mean(np.asarray(losses.spatial_ljung_box(e, max_lag)))))
        q_window.append(np.asarray(losses.spatial_ljung_box(e, max_lag, "window")).mean(axis=-1))
    mse = float(np.mean(err**2))
    return {
        "n_images": int(len(err)),
        "mse": mse,
        "mse_255": mse * 255.0**2,
        "ljb_q2d": float(np.mean(q_pooled)),
        "ljb_q2d_window": float(np.mean(np.concatenate(q_window))),
        "psnr": float(np.mean(tf.image.psnr(x_clean, pred, max_val=1.0).numpy())),
        "ssim": float(np.mean(tf.image.ssim(x_clean, pred, max_val=1.0).numpy())),
    }, pred
