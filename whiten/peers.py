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
The lag L is searched upwards over `LAG_GRID` until the validation error stops improving
(`search_lags`: the rule and its tolerance), so a high-order log gets a high-order peer; the NARX
takes degree-2 terms at short lags and linear terms at long ones (`narx_degree`), which keeps
FROLS's candidate set, and its cost, linear in the lag. The validation error of a candidate is the
geometric mean of its normalized k-step RMSE on the validation windows and its free-run RRSE on
the validation record, capped at 1 (`selection_score`): the two ways every table uses a peer,
each counting by its relative change; a free run that diverges counts as RRSE 1. Chosen on
validation only.

A peer whose lag exceeds the windows' look-back reads more history than the window carries
(`PolynomialPeer.look_back`): `evaluate.evaluate_split` cuts the same windows with that longer
look-back, the samples before an episode's first one repeating it.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from whiten.data_gen.windows import segments

# Lags tried, in this order, until `search_lags` stops: every lag up to 16, then ~15% apart (a
# structure of order ~20, as the F-16 record's, is reached in a few more fits), at most 98.
LAG_GRID = (*range(1, 17), 18, 21, 24, 28, 32, 37, 42, 49, 56, 64, 74, 85, 98)
LAG_TOL = 0.01  # an improvement counts when it lowers the best validation error by over 1%
LAG_MIN_SEARCH = 10  # ...and the ARX tries every lag up to 10 in any case (the paper's look-back);
NARX_MIN_SEARCH = 6  # the NARX, whose fits cost more, up to 6 (three linear fits past degree 2)
MIN_ROWS_PER_TERM = (
    20  # a lag whose ARX would have fewer training rows per coefficient is not tried
)
NARX_QUADRATIC_LAGS = 3  # NARX: degree 2 up to this lag (every product of two lagged signals)...
NARX_MAX_TERMS = 30  # ...where FROLS compares models of up to this many terms by the BIC;
NARX_MAX_LINEAR_TERMS = 40  # degree 1 beyond it, up to this many (SysIdentPy's F-16 example: 39)


@dataclass(frozen=True)
class Layout:
    """Where the parts of a window input live (see `data_gen.windows.model_inputs`)."""

    lb: int
    lf: int
    n_out: int
    n_u: int
    relative: tuple  # booleans, one per output

    def reading(self, lag: int) -> Layout:
        """The layout of a model with this largest lag: a look-back of at least `lag` rows, one
        more with a drifting output (its first increment is unknown)."""
        return dataclasses.replace(self, lb=max(self.lb, lag + any(self.relative)))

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

    @property
    def look_back(self) -> int:
        """Look-back rows the peer reads from a window (at least its largest lag)."""
        return self.layout.lb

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
    layout = layout.reading(lag)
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


def fit_narx(episodes, layout: Layout, lag: int, degree: int, input_lag=None) -> PolynomialPeer:
    """SysIdentPy FROLS polynomial NARX(lag, degree), BIC order selection, one per output; the
    other signals' lags are 1..`input_lag` (default: `lag`)."""
    xl = lag if input_lag is None else input_lag
    from sysidentpy.basis_function import Polynomial
    from sysidentpy.model_structure_selection import FROLS
    from sysidentpy.parameter_estimation import LeastSquares

    layout = layout.reading(max(lag, xl))
    s = np.concatenate([e[0] for e in episodes])
    u = np.concatenate([e[1] for e in episodes])
    codes, theta = [], []
    for c in range(layout.n_out):
        x = _signals(s, u, c)
        model = FROLS(
            ylag=lag,
            xlag=[list(range(1, xl + 1))] * x.shape[1] if x.shape[1] > 1 else xl,
            order_selection=True,
            info_criteria="bic",
            n_info_values=NARX_MAX_TERMS if degree > 1 else NARX_MAX_LINEAR_TERMS,
            estimator=LeastSquares(),
            basis_function=Polynomial(degree=degree),
            model_type="NARMAX" if x.shape[1] else "NAR",
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # FROLS warns when it stops before n_info_values
            model.fit(X=x if x.shape[1] else None, y=s[:, c : c + 1])
        codes.append(np.asarray(model.final_model, dtype=int))
        theta.append(np.asarray(model.theta, dtype=float).ravel())
    settings = {"lag": lag, "degree": degree, **({"input_lag": xl} if xl != lag else {})}
    return PolynomialPeer("narx", layout, codes, theta, settings)


def selection_score(kstep_rmse_norm, free_run_rrse) -> tuple[float, dict]:
    """A candidate's validation error: the geometric mean of (over outputs) its normalized k-step
    RMSE and its free-run RRSE capped at 1, where a free run that diverged counts as 1 (no
    better than the mean in simulation, like any model whose free run is that bad). Each of the
    two counts by its relative change: halving one error is worth doubling the other. inf when
    the k-step error is not finite. Returns `(score, {"val_kstep", "val_free_run"})`."""
    kstep = float(np.mean(np.asarray(kstep_rmse_norm, dtype=float)))
    rrse = np.asarray(free_run_rrse if free_run_rrse is not None else [np.inf], dtype=float)
    free = float(np.mean(np.where(np.isfinite(rrse), np.minimum(rrse, 1.0), 1.0)))
    value = float(np.sqrt(kstep * free))
    parts = {"val_kstep": round(kstep, 6), "val_free_run": round(free, 6)}
    return (value if np.isfinite(value) else float("inf")), parts


def search_lags(fit, score, lags, tol: float = LAG_TOL, at_least: int = LAG_MIN_SEARCH) -> tuple:
    """Fit and score candidates of growing lag until the validation error stops improving.

    Rule: lags are tried in the order given. The search stops once the lag has reached both
    `at_least` and twice the lag of the lowest error so far, and the last three candidates did
    not improve on the lowest before them by more than `tol` (a validation error that dips again
    at twice the lag is still found; a flat or rising one ends the search a few fits later).
    Kept: the shortest lag tried whose error is within `tol` of the lowest (the simplest of the
    equally good).

    Args:
        fit: `fit(lag) -> (model, settings dict)`.
        score: `score(model) -> float` or `(float, dict of parts kept in the table)` (lower is
            better; inf for a diverging model).
        lags: the lags in the order to try.

    Returns:
        `(chosen model, [settings + val_score + seconds per candidate tried])`.
    """
    tried, models, lowest, last_lag, stale = [], [], np.inf, 0, 0
    for lag in lags:
        start = time.perf_counter()
        model, settings = fit(lag)
        value = score(model)
        value, parts = value if isinstance(value, tuple) else (value, {})
        tried.append({**settings, "val_score": value, **parts,
                      "seconds": round(time.perf_counter() - start, 2)})  # fmt: skip
        models.append(model)
        stale = 0 if value < (1 - tol) * lowest else stale + 1
        if value < lowest:
            lowest, last_lag = value, lag
        if lag >= max(at_least, 2 * last_lag) and stale >= 3:
            break
    values = np.array([r["val_score"] for r in tried])
    pick = int(np.flatnonzero(values <= values.min() * (1 + tol))[0]) if np.isfinite(
        values.min()) else 0  # fmt: skip
    return models[pick], tried


def narx_degree(lag: int) -> int:
    """NARX polynomial degree at a lag: 2 at short lags, 1 beyond `NARX_QUADRATIC_LAGS`."""
    return 2 if lag <= NARX_QUADRATIC_LAGS else 1


def candidate_lags(episodes, layout) -> list:
    """`LAG_GRID` cut where an ARX would have under `MIN_ROWS_PER_TERM` training rows per term."""
    rows = sum(len(s) for s, _ in episodes)
    signals = layout.n_out + layout.n_u
    return [L for L in LAG_GRID if (1 + L * signals) * MIN_ROWS_PER_TERM <= rows - L] or [1]


def fit_best(name: str, episodes, layout, score) -> tuple[PolynomialPeer, list]:
    """Search the lag (`search_lags`) of an ARX or NARX; `score(peer)` is its validation error
    (`selection_score` of its validation metrics). Returns the chosen peer and the table of the
    candidates tried (settings, terms, validation error, seconds)."""

    def fit(lag):
        if name == "arx":
            peer = fit_arx(episodes, layout, lag)
        else:
            peer = fit_narx(episodes, layout, lag, narx_degree(lag))
        return peer, {**peer.settings, "terms": peer.count_params()}

    at_least = LAG_MIN_SEARCH if name == "arx" else NARX_MIN_SEARCH
    return search_lags(fit, score, candidate_lags(episodes, layout), at_least=at_least)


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


def to_json(peer: PolynomialPeer) -> dict:
    """The peer as plain JSON (`from_json` reads it back exactly): what a peer run saves."""
    return {
        "name": peer.name,
        "layout": dataclasses.asdict(peer.layout),
        "codes": [np.asarray(c).tolist() for c in peer.codes],
        "theta": [np.asarray(t, dtype=float).tolist() for t in peer.theta],  # repr round-trips
        "settings": peer.settings,
    }


def from_json(d: dict) -> PolynomialPeer:
    layout = {**d["layout"], "relative": tuple(d["layout"]["relative"])}
    return PolynomialPeer(
        d["name"],
        Layout(**layout),
        [np.asarray(c, dtype=int).reshape(len(c), -1) for c in d["codes"]],
        [np.asarray(t, dtype=float) for t in d["theta"]],
        d["settings"],
    )
