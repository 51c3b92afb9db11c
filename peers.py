"""Classical peers: a least-squares ARX and SysIdentPy's polynomial NARX (FROLS), run like networks.

A peer is a one-step model fitted on the training series and simulated recursively over each
window's look-forward horizon, with the window's known future actuation. It takes the same
normalized window input `(N, T_in, F)` as a network and returns normalized predictions
`(N, lf, n_outputs)`, so `evaluate.evaluate_split` computes its per-step RMSE, ΣAutoCorr,
Ljung-Box p, RRSE and free run with the very code it uses for the networks.

Formula (one model per output c; z are the model's signals, in normalized units):
    s_c(k) = sum_i theta_ci prod_j z_j(k - lag_ij)          (SysIdentPy's regressor codes)
    z = (s_c, u_1..u_U, s_other...): the output itself, the actuation, the other outputs
    s_c = y_c for most outputs; s_c = y_c(k) - y_c(k-1) for outputs that drift (`relative`), so
    that the model does not depend on where the window starts.
- ARX(L): every linear term of lags 1..L of every signal plus a constant, by least squares
  (`numpy.linalg.lstsq`), rows taken inside each episode only.
- NARX(L, degree): SysIdentPy's FROLS picks polynomial terms of lags 1..L up to `degree` by the
  BIC and estimates them by least squares, on the training episodes put end to end (the first L
  rows of each episode see the previous one; at most L / 500 of the rows).
The lag L (and degree) is chosen on the validation windows only: the lowest normalized RMSE over
the horizon, mean over the outputs.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from data_gen.windows import segments

ARX_LAGS = (1, 2, 3, 4, 5, 6)
NARX_LAGS = (1, 2, 3)
NARX_DEGREES = (2,)
NARX_MAX_TERMS = 30  # FROLS: models of up to this many terms are compared by the BIC


@dataclass(frozen=True)
class Layout:
    """Where the parts of a window input live (see `data_gen.windows.model_inputs`)."""

    lb: int
    lf: int
    n_out: int
    n_u: int
    relative: tuple  # booleans, one per output

    def split(self, x: np.ndarray):
        """(y history (N, lb, C), actuation u_{t-lb+1 .. t+lf-1} (N, lb + lf - 1, U))."""
        c, u = self.n_out, self.n_u
        y_hist = x[:, : self.lb, :c].astype(float)
        u_hist = x[:, : self.lb, c : c + u].astype(float)
        if x.shape[1] == self.lb + self.lf:  # future actuation rows: row j holds u_{t+j-1}
            u_future = x[:, self.lb + 1 :, c : c + u].astype(float)
        else:  # the paper-literal inputs: the future actuation is unknown, hold the last one
            u_future = np.repeat(u_hist[:, -1:], self.lf - 1, axis=1)
        return y_hist, np.concatenate([u_hist, u_future], axis=1)


@dataclass
class PolynomialPeer:
    """A fitted peer: per output, regressor codes `(terms, degree)` and their coefficients."""

    name: str
    layout: Layout
    codes: list  # per output: int array (n_terms, degree); 0 = 1, 1000 + i = s_c(k-i), ...
    theta: list  # per output: (n_terms,)
    settings: dict = field(default_factory=dict)

    def count_params(self) -> int:
        return int(sum(t.size for t in self.theta))

    def predict(self, x, batch_size=None, verbose=0) -> np.ndarray:
        return self(x)

    def __call__(self, x, training=False) -> np.ndarray:
        """Normalized predictions `(N, lf, n_out)` for normalized window inputs `(N, T_in, F)`."""
        with np.errstate(all="ignore"):  # a diverging peer gives inf/nan, scored as such
            return self._forecast(np.asarray(x))

    def _forecast(self, x) -> np.ndarray:
        lay = self.layout
        y_hist, u = lay.split(x)
        n, lb = y_hist.shape[0], lay.lb
        rel = np.array(lay.relative)
        s = np.full((n, lb + lay.lf, lay.n_out), np.nan)
        s[:, :lb] = np.where(rel, np.nan, y_hist)
        s[:, 1:lb, rel] = np.diff(y_hist[:, :, rel], axis=1)
        y_last = y_hist[:, -1].copy()
        out = np.empty((n, lay.lf, lay.n_out))
        for j in range(1, lay.lf + 1):
            now = lb - 1 + j  # index of time t + j
            for c in range(lay.n_out):
                s[:, now, c] = _evaluate(self.codes[c], self.theta[c], s, u, c, now, lay)
            y_last = np.where(rel, y_last + s[:, now], s[:, now])
            out[:, j - 1] = y_last
        return out.astype(np.float32)


def _signal(s, u, c, code, now, lay: Layout):
    """The value of one regressor code at time index `now` (see `PolynomialPeer.codes`)."""
    which, lag = divmod(int(code), 1000)
    if which == 1:
        return s[:, now - lag, c]
    col = which - 2  # SysIdentPy's X columns: the actuation, then the other outputs
    if col < lay.n_u:
        return u[:, now - lag, col]
    others = [o for o in range(lay.n_out) if o != c]
    return s[:, now - lag, others[col - lay.n_u]]


def _evaluate(codes, theta, s, u, c, now, lay):
    total = np.zeros(s.shape[0])
    for row, coef in zip(codes, theta, strict=True):
        term = np.ones(s.shape[0])
        for code in row:
            if code:
                term = term * _signal(s, u, c, code, now, lay)
        total += coef * term
    return total


# ---- fitting -------------------------------------------------------------------------------------


def training_series(frames: dict, split: str, system, norm) -> list:
    """Per episode: (s (n, C), u (n, U)) in normalized units; drifting outputs as increments."""
    df = frames[split]
    y = (df[list(system.outputs)].to_numpy(float) - norm.y_mean) / norm.y_std
    u = (
        (df[list(system.inputs)].to_numpy(float) - norm.u_mean) / norm.u_std
        if system.inputs
        else np.zeros((len(df), 0))
    )
    rel = np.array([o in system.relative for o in system.outputs])
    episodes = []
    for a, b in segments(df["t"].to_numpy(), system.dt):
        s = y[a:b].copy()
        s[1:, rel] = np.diff(y[a:b, rel], axis=0)
        episodes.append((s[1:], u[a + 1 : b]))  # the first row has no increment
    return episodes


def _signals(s, u, c):
    """SysIdentPy's X for output c: the actuation, then the other outputs."""
    others = [o for o in range(s.shape[1]) if o != c]
    return np.concatenate([u, s[:, others]], axis=1)


def fit_arx(episodes, layout: Layout, lag: int) -> PolynomialPeer:
    """ARX(lag): every linear term of lags 1..lag plus a constant, least squares per output."""
    codes, theta = [], []
    for c in range(layout.n_out):
        n_x = layout.n_u + layout.n_out - 1
        row_codes = [0] + [1000 + i for i in range(1, lag + 1)]
        row_codes += [(2 + j) * 1000 + i for j in range(n_x) for i in range(1, lag + 1)]
        phi, target = [], []
        for s, u in episodes:
            x = _signals(s, u, c)
            k = np.arange(lag, len(s))
            cols = [np.ones(k.size)] + [s[k - i, c] for i in range(1, lag + 1)]
            cols += [x[k - i, j] for j in range(n_x) for i in range(1, lag + 1)]
            phi.append(np.column_stack(cols))
            target.append(s[k, c])
        coef, *_ = np.linalg.lstsq(np.concatenate(phi), np.concatenate(target), rcond=None)
        codes.append(np.array(row_codes)[:, None])
        theta.append(coef)
    return PolynomialPeer("arx", layout, codes, theta, {"lag": lag})


def fit_narx(episodes, layout: Layout, lag: int, degree: int) -> PolynomialPeer:
    """SysIdentPy FROLS polynomial NARX(lag, degree), BIC order selection, one per output."""
    from sysidentpy.basis_function import Polynomial
    from sysidentpy.model_structure_selection import FROLS
    from sysidentpy.parameter_estimation import LeastSquares

    s = np.concatenate([e[0] for e in episodes])
    u = np.concatenate([e[1] for e in episodes])
    codes, theta = [], []
    for c in range(layout.n_out):
        x = _signals(s, u, c)
        model = FROLS(
            ylag=lag,
            xlag=[list(range(1, lag + 1))] * x.shape[1] if x.shape[1] > 1 else lag,
            order_selection=True,
            info_criteria="bic",
            n_info_values=NARX_MAX_TERMS,
            estimator=LeastSquares(),
            basis_function=Polynomial(degree=degree),
            model_type="NARMAX" if x.shape[1] else "NAR",
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # FROLS warns when it stops before n_info_values
            model.fit(X=x if x.shape[1] else None, y=s[:, c : c + 1])
        codes.append(np.asarray(model.final_model, dtype=int))
        theta.append(np.asarray(model.theta, dtype=float).ravel())
    return PolynomialPeer("narx", layout, codes, theta, {"lag": lag, "degree": degree})


def validation_rmse(peer, xv, yv) -> float:
    """Normalized RMSE over the horizon, mean over outputs (inf for a diverging peer)."""
    with np.errstate(all="ignore"):
        err = peer(xv) - yv
        value = float(np.mean(np.sqrt(np.mean(err.astype(float) ** 2, axis=0))))
    return value if np.isfinite(value) else float("inf")


def fit_best(name: str, episodes, layout, xv, yv) -> tuple[PolynomialPeer, list]:
    """Fit every order on the grid; keep the one with the lowest validation RMSE."""
    grid = (
        [{"lag": L} for L in ARX_LAGS if L < layout.lb]
        if name == "arx"
        else [{"lag": L, "degree": d} for L in NARX_LAGS if L < layout.lb for d in NARX_DEGREES]
    )
    tried = []
    for settings in grid:
        start = time.perf_counter()
        peer = (fit_arx if name == "arx" else fit_narx)(episodes, layout, **settings)
        tried.append(
            {
                **settings,
                "val_rmse_norm": validation_rmse(peer, xv, yv),
                "terms": peer.count_params(),
                "seconds": round(time.perf_counter() - start, 2),
                "peer": peer,
            }
        )
    best = min(tried, key=lambda r: r["val_rmse_norm"])
    return best["peer"], [{k: v for k, v in r.items() if k != "peer"} for r in tried]


def describe(peer: PolynomialPeer, outputs, inputs) -> list[dict]:
    """The fitted terms in words, per output: e.g. '0.98 theta_dot(k-1) * u(k-1)'."""
    out = []
    for c, name in enumerate(outputs):
        others = [o for i, o in enumerate(outputs) if i != c]
        names = {1: f"s_{name}", **{2 + j: n for j, n in enumerate([*inputs, *others])}}
        terms = []
        for row, coef in zip(peer.codes[c], peer.theta[c], strict=True):
            factors = [
                f"{names[code // 1000] if code // 1000 != 1 else name}(k-{code % 1000})"
                for code in row
                if code
            ]
            terms.append(f"{coef:.6g}" + "".join(f" * {f}" for f in factors))
        out.append({"output": name, "terms": terms})
    return out
