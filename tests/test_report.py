"""Tables, paired statistics, the weight rule and the verdicts, on synthetic metrics.json files."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from tests.fakes import run_key
from whiten.report import paired, reproduction, sweep, tables
from whiten.report.__main__ import main as report_main
from whiten.report.runs import default_ljb_variant, load_runs

SPLITS = ("val", "test_interp", "test_extrap")


def fake_run(root, system, model, loss_variant, seed, rmse, sumac, outputs=("a", "b"),
             time_sac=None):  # fmt: skip
    """A run's metrics.json; `time_sac`: the 1-step residuals' ΣAC in time (default: sumac)."""
    time_sac = sumac if time_sac is None else time_sac
    loss = "mse" if loss_variant == "mse" else loss_variant.split("-w")[0]
    splits = {}
    for split in SPLITS:
        r, s = rmse[split] if isinstance(rmse, dict) else rmse, sumac
        splits[split] = {
            "rmse": [r, 2 * r],
            "rmse_norm": [r, r],
            "sum_autocorr": [s, s],
            "free_run": {"rmse": [r, r]},
            "n_windows": 1000,
            "acf_lookforward": [[1.0, 1.0]] + [[0.1, 0.1]] * 9,
            "rmse_per_step": [[r, 2 * r]] * 10,
            "onestep": {
                "acf": [[1.0] + [time_sac / 5] * 5 + [0.0] * 35] * 2,
                "band": [0.02, 0.02],
                "lb_pvalue": [0.5, 0.5],
            },
        }
    m = {
        "key": run_key(system, model, loss_variant, seed),
        "status": "ok",
        "system": system,
        "model": model.split("-")[0],
        "loss": loss,
        "seed": seed,
        "model_variant": model,
        "loss_variant": loss_variant,
        "outputs": list(outputs),
        "splits": splits,
    }
    path = root / "runs" / system / model / loss_variant / f"seed{seed}"
    path.mkdir(parents=True)
    (path / "metrics.json").write_text(json.dumps(m))


@pytest.fixture
def results(tmp_path):
    w = default_ljb_variant("pendulum")
    for seed in (0, 1, 2):
        for model in ("dense", "lstm"):
            fake_run(tmp_path, "pendulum", model, "mse", seed, 0.10 + 0.01 * seed, 2.0)
            fake_run(tmp_path, "pendulum", model, w, seed, 0.11 + 0.01 * seed, 0.5)
    return tmp_path


def test_tables_show_means_std_over_seeds_and_the_paper_side_by_side(results):
    written = tables.build_tables(results, ["pendulum"], "cmd")
    md = (results / "tables" / "pendulum_test_interp.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| LSTM (LJB) |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[1] == "3" and float(cells[2]) == pytest.approx(0.12)
    assert float(cells[3]) == pytest.approx(0.01, rel=1e-6)  # std over seeds 0.11, 0.12, 0.13
    assert "Paper, Table 1" in md and "| LSTM (LJB) | 0.017 |" in md
    assert results / "tables" / "pendulum_paired.md" in written
    steps = (results / "tables" / "pendulum_test_interp_steps.md").read_text()
    lstm = next(line for line in steps.split("## b")[1].splitlines() if line.startswith("| LSTM |"))
    cells = [c.strip() for c in lstm.split("|")[1:-1]]
    assert cells[1] == "3" and float(cells[2]) == pytest.approx(0.22)  # 2 x mean(0.10, .11, .12)
    assert cells[-1] == "0.5 - 0.5" and len(cells) == 2 + 10 + 1


def test_a_seed_whose_free_run_diverged_is_counted_not_averaged_away(results):
    """The free-run column is the mean over the seeds whose free run stayed finite and says how
    many did not: LSTM seed 1 diverges (row: the mean of seeds 0 and 2), Dense's three all do."""
    for model, seeds in (("lstm", (1,)), ("dense", (0, 1, 2))):
        for seed in seeds:
            path = results / "runs" / "pendulum" / model / "mse" / f"seed{seed}" / "metrics.json"
            m = json.loads(path.read_text())
            m["splits"]["test_interp"]["free_run"] = {"finite": False, "rmse": None, "rrse": None}
            path.write_text(json.dumps(m))
    tables.build_tables(results, ["pendulum"], "cmd")
    md = (results / "tables" / "pendulum_test_interp.md").read_text()
    ours = md.split("Paper, Table")[0]  # not the paper's rows below
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[1:-1]]
            for line in ours.splitlines() if line.startswith("| ")}  # fmt: skip
    assert rows["LSTM"][5] == "0.11 (1 of 3 diverged)"  # output a: seeds 0.10 and 0.12
    assert rows["Dense"][5] == "diverged" and rows["Dense (LJB)"][5] == "0.12"


def test_paired_ratio_and_p_value(results):
    runs = load_runs(results, "pendulum")
    rows = paired.paired(runs, "test_extrap", default_ljb_variant("pendulum"), "sum_autocorr")
    lstm = next(r for r in rows if r["model_variant"] == "lstm")
    assert lstm["pairs"] == 3 and lstm["ratio_mean"] == pytest.approx(0.25)
    rows = paired.paired(runs, "test_extrap", default_ljb_variant("pendulum"), "rmse")
    lstm = next(r for r in rows if r["model_variant"] == "lstm")
    assert lstm["p_paired_t"] < 1e-6  # LJB is 0.01 worse on every seed


def test_weight_rule_uses_validation_only(tmp_path):
    # lambda = 1e-2 whitens most on validation within the 10% band; 1e-1 is out of the band even
    # though it is best on the test sets: the rule must not look at them.
    specs = {
        0.0: (0.100, 2.0, 0.50),
        1e-3: (0.105, 1.0, 0.45),
        1e-2: (0.109, 0.4, 0.48),
        1e-1: (0.150, 0.1, 0.20),
    }
    for w, (val, sac, extrap) in specs.items():
        lv = "mse" if w == 0 else f"mse+ljb-w{w:g}"
        for seed in (0, 1, 2):
            fake_run(
                tmp_path,
                "pendulum",
                "lstm",
                lv,
                seed,
                {"val": val, "test_interp": val, "test_extrap": extrap},
                sac,
            )
    rows = sweep.sweep_rows(load_runs(tmp_path, "pendulum"))
    assert [r["weight"] for r in rows] == [0.0, 1e-3, 1e-2, 1e-1]
    assert sweep.choose_weight(rows) == 1e-2
    tables.build_tables(tmp_path, ["pendulum"], "cmd")
    assert "λ = 0.01" in (tmp_path / "tables" / "pendulum_ljb_weight.md").read_text()
    assert (tmp_path / "figures" / "pendulum_ljb_weight.png").is_file()


def test_reproduction_verdicts_follow_their_rules(results):
    text = reproduction.write(results, "cmd").read_text()
    section = lambda title: text.split(title)[1].split("\n## ")[0]  # noqa: E731
    assert "Verdict: **reproduced** (2 of 2" in section("(a) LJB lowers")  # ratio 0.25
    assert "Verdict: **reproduced** (2 of 2" in section("(b) LJB costs")  # ratio ~1.09
    assert "**not reproduced**" in section("(c) LJB improves")  # LJB worse
    assert "Not measured" in section("(e) Dropout")


def test_a_run_that_did_not_train_is_listed_and_the_median_ratio_shown(results):
    w = default_ljb_variant("pendulum")
    fake_run(results, "pendulum", "dense", "mse", 3, 1.0, 2.0)  # 10x the others on validation
    fake_run(results, "pendulum", "dense", w, 3, 0.14, 0.5)
    stalled = paired.stalled_runs(load_runs(results, "pendulum"))
    assert [(r["model_variant"], r["loss_variant"], r["seed"]) for r in stalled] == [
        ("dense", "mse", 3)
    ]
    text = reproduction.write(results, "cmd").read_text()
    listed = text.split("## Runs that did not train")[1]
    assert "| pendulum | dense | mse | 3 |" in listed
    # Dense interp RMSE ratio: seeds 0-2 ~1.09, seed 3 0.14: mean 0.85, median ~1.09.
    b = text.split("(b) LJB costs")[1].split("\n## ")[0]
    row = next(line for line in b.splitlines() if line.startswith("| pendulum | Dense |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert float(cells[5]) < 0.9 and float(cells[7]) == pytest.approx(1.08, abs=0.02)


def test_report_cli_without_runs_exits_2(tmp_path, capsys):
    assert report_main(["--out", str(tmp_path)]) == 2
    assert "not found" in capsys.readouterr().err


def test_paper_profile_runs_get_their_own_ratio_section(results):
    text = reproduction.write(results, "cmd").read_text()
    assert "## The same ratios after paper-length training" not in text  # no results/paper yet
    w = default_ljb_variant("pendulum")
    fake_run(results / "paper", "pendulum", "lstm", "mse", 0, 0.10, 2.0)
    fake_run(results / "paper", "pendulum", "lstm", w, 0, 0.05, 1.0)
    text = reproduction.write(results, "cmd").read_text()
    section = text.split("## The same ratios after paper-length training")[1]
    assert "| pendulum | LSTM | 1 | 0.500 | 0.500 | 0.500 |" in section


def test_the_steps_table_takes_rows_of_different_horizons():
    from whiten.report.tables import steps_markdown
    from whiten.run_folders import RunKey

    def row(mv, lf):
        r = {
            "key": RunKey.from_json(run_key("pendulum", mv)),
            "model_variant": mv,
            "loss_variant": "mse",
            "loss": "mse",
            "seeds": 1,
            "outputs": ["y"],
            "y_lb_p_min": 0.1,
            "y_lb_p_max": 0.2,
        }
        r.update({f"y_rmse_step{j}": float(j) for j in range(1, lf + 1)})
        return r  # fmt: skip

    text = steps_markdown([row("dense", 10), row("dense-lb5-lf8", 8)], ["y"], "t", "cmd")
    short = next(line for line in text.splitlines() if "lb5-lf8" in line)
    assert short.count("–") == 2 and "| 8 |" in short


# ---- a log's REPORT.md: verdicts and numbers on residuals with a known answer -------------------


def leak_log(n=3000, seed=0):
    """y(k) = 0.8 y(k-1) + 0.5 u(k-1) + 0.4 u(k-3) + e(k), u and e white: (u, y, e)."""
    rng = np.random.default_rng(seed)
    u, e = rng.standard_normal(n), 0.1 * rng.standard_normal(n)
    y = np.zeros(n)
    for k in range(3, n):
        y[k] = 0.8 * y[k - 1] + 0.5 * u[k - 1] + 0.4 * u[k - 3] + e[k]
    return u, y, e


# The one-step predictors of the log, by their coefficients (y(k-1), u(k-1), u(k-3)): the ARX
# with the log's structure leaves e (white, independent of u); one without the u(k-3) term
# leaves 0.4 u(k-3) + e (white, as u is, but holding the input); one with too short a memory
# leaves 0.3 y(k-1) + e (coloured, and holding the input through y).
PREDICTORS = {
    ("arx", "mse"): (0.8, 0.5, 0.4),
    ("dense", "mse"): (0.8, 0.5, 0.0),
    ("dense", default_ljb_variant("mylog")): (0.5, 0.5, 0.4),
}
VERDICTS = {  # row label: (whiteness, independence)
    "ARX": ("white", "independent"),
    "Dense": ("white", "input left in the errors"),
    "Dense (LJB)": ("not white", "input left in the errors"),
}


def split_metrics(coef, seed, prewhiten=True):
    """evaluate.window_metrics of one predictor on its own draw of the log (windows lb 3, lf 3;
    step j of a window predicts y(t + j) from the measured past, so every step's error is the
    1-step one), with the input's prewhitening filter (unless not `prewhiten`), as a run stores
    them."""
    from whiten import diagnostics, evaluate
    from whiten.data_gen.windows import Normalizer, WindowSpec, make_windows

    u, y, _ = leak_log(seed=seed)
    df = pd.DataFrame({"t": np.arange(u.size, dtype=float), "u": u, "y": y})
    w = make_windows(df, ("u",), ("y",), 1.0, WindowSpec(3, 3, True))
    pred_1 = np.full(y.size, np.nan)
    pred_1[3:] = coef[0] * y[2:-1] + coef[1] * u[2:-1] + coef[2] * u[:-3]
    rows = w.start[:, None] + np.arange(1, 4)  # y(t + j), j = 1..lf
    norm = Normalizer(np.zeros(1), np.ones(1), np.zeros(1), np.ones(1))
    filters = [diagnostics.prewhitening_filter(u)] if prewhiten else None
    out = evaluate.window_metrics(w, pred_1[rows][..., None], norm, 2, filters)
    out["free_run"] = {"steps": 100, "finite": True, "rmse": [0.2], "rrse": [0.3]}
    e1 = y[w.start + 1] - pred_1[w.start + 1]
    return out, e1, u[w.start]


def lb_p_by_hand(e, lags=5):
    """Ljung-Box p-value: Q = N (N + 2) sum_k rho_k^2 / (N - k) against chi^2(lags)."""
    d = e - e.mean()
    n = d.size
    rho = np.array([d[k:] @ d[: n - k] for k in range(1, lags + 1)]) / (d @ d)
    q = n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, lags + 1)))
    return float(stats.chi2.sf(q, lags))


def ccf_p_by_hand(e, u, coef, lags=40):
    """The prewhitened cross-correlation test: both series through the AR filter
    [m, a_1..a_p] (w_t = x_t - m - sum a_i (x_{t-i} - m)), r(k) = corr(e_{t+k}, u_t),
    S = N sum_{k=0..lags} r(k)^2 against chi^2(lags + 1)."""
    taps = np.concatenate([[1.0], -np.asarray(coef[1:])])
    ew, uw = (np.convolve(x - coef[0], taps, mode="valid") for x in (e, u))
    n = ew.size
    de, du = ew - ew.mean(), uw - uw.mean()
    r = np.array([de[k:] @ du[: n - k] for k in range(lags + 1)]) / (n * de.std() * du.std())
    return float(stats.chi2.sf(n * np.sum(r**2), lags + 1))


@pytest.fixture(scope="module")
def log_report(tmp_path_factory):
    from whiten.report import log_report

    root = tmp_path_factory.mktemp("log_report")
    expected = {}
    for i, ((model, lv), coef) in enumerate(PREDICTORS.items()):
        val, _, _ = split_metrics(coef, seed=10 + i, prewhiten=False)
        test, e1, u_now = split_metrics(coef, seed=20 + i)
        coef_u = test["onestep"]["prewhiten"][0]
        expected[model, lv] = (test, lb_p_by_hand(e1), ccf_p_by_hand(e1, u_now, coef_u))
        m = {
            "key": run_key("mylog", model, lv), "status": "ok", "system": "mylog",
            "model": model, "loss": lv.split("-w")[0],
            "seed": 0, "model_variant": model, "loss_variant": lv, "outputs": ["y"],
            "profile": "smoke", "splits": {"val": val, "test_interp": test},
        }  # fmt: skip
        path = root / "runs" / "mylog" / model / lv / "seed0"
        path.mkdir(parents=True)
        (path / "metrics.json").write_text(json.dumps(m))
    written = log_report.write(root, "mylog", "python -m report")
    assert log_report.report_path(root, "mylog") in written
    return log_report.report_path(root, "mylog").read_text(), expected


def _table(text, title):
    """{row label: cells} of the first table after the heading `title`."""
    lines = text.split(title)[1].split("\n## ")[0].splitlines()
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in lines if line.startswith("| ")]
    return {r[0]: r[1:] for r in rows[1:]}


def _p_cell(cell, p):
    if cell == "< 1e-16":
        return p < 1e-16
    return float(cell) == pytest.approx(p, rel=0.05)  # printed to two digits


def test_log_report_verdicts_on_residuals_with_a_known_answer(log_report):
    text, expected = log_report
    white = _table(text, "## Are the prediction errors white?")
    independent = _table(text, "## Are the prediction errors independent of the input?")
    assert set(white) == set(independent) == set(VERDICTS)
    for label, (whiteness, independence) in VERDICTS.items():
        assert white[label][-1] == whiteness, label
        assert independent[label][-1] == independence, label
    assert "White 1-step errors: 2 of 3 models." in text


def test_log_report_prints_the_p_values_and_accuracy_of_the_metrics(log_report):
    text, expected = log_report
    white = _table(text, "## Are the prediction errors white?")
    independent = _table(text, "## Are the prediction errors independent of the input?")
    accuracy = _table(text, "## Accuracy on the test set")
    labels = dict(zip(PREDICTORS, VERDICTS, strict=True))
    for key, (m, lb_p, ccf_p) in expected.items():
        label = labels[key]
        assert m["onestep"]["lb_pvalue"][0] == pytest.approx(lb_p, rel=1e-6, abs=1e-300)
        assert _p_cell(white[label][0], lb_p), (label, white[label], lb_p)
        assert _p_cell(independent[label][0], ccf_p), (label, independent[label], ccf_p)
        # seeds, then per output: RMSE, RRSE 1-step, RRSE last step, RRSE free run, ΣAC
        cells = accuracy[label]
        assert cells[0] == "1"
        assert float(cells[1]) == pytest.approx(m["rmse"][0], rel=5e-3)
        assert float(cells[2]) == pytest.approx(m["rrse_1step"][0], rel=5e-3)
        assert float(cells[3]) == pytest.approx(m["rrse_lf"][0], rel=5e-3)
        assert float(cells[4]) == pytest.approx(0.3)


def test_the_time_axis_whiteness_ratio_sums_lags_one_to_lags_of_each_output():
    """(a) for a one-step model: sum_{k=1..lags} |ACF_k| of its 1-step residuals in time, per
    output, means over seeds, then the mean over outputs of MSE+LJB / MSE."""
    from whiten.report.rows import time_sac_ratio

    def run(*acfs):
        return {"splits": {"test_interp": {"onestep": {"acf": [list(a) for a in acfs]}}}}

    # lags 1-3 count; lag 0 and lag 4 (the 9s) never do
    mse = [run([1, 0.4, -0.4, 0.2, 9], [1, 0.1, 0.1, 0.0, 9]),
           run([1, 0.4, 0.4, 0.2, 9], [1, -0.3, 0.1, 0.0, 9])]  # fmt: skip
    ljb = [run([1, 0.1, 0.0, -0.1, 0], [1, 0.1, 0.0, 0.0, 0])]
    # output 0: 0.2 / 1.0; output 1: 0.1 / mean(0.2, 0.4) = 1/3
    assert time_sac_ratio(ljb, mse, "test_interp", 3) == pytest.approx((0.2 + 1 / 3) / 2)
    assert np.isnan(time_sac_ratio(ljb, mse, "test_extrap", 3))


def _log_runs(tmp_path, coefs):
    """metrics.json files of `{(model, seed): predictor coefficients}` on the log of
    `split_metrics` (whose own predictor is (0.8, 0.5, 0.4))."""
    for (model, seed), coef in coefs.items():
        val, _, _ = split_metrics(coef, seed=10 + seed, prewhiten=False)
        test, _, _ = split_metrics(coef, seed=20 + seed)
        m = {
            "key": run_key("mylog", model, "mse", seed), "status": "ok", "system": "mylog",
            "model": model, "loss": "mse", "seed": seed, "model_variant": model,
            "loss_variant": "mse", "outputs": ["y"], "profile": "smoke",
            "splits": {"val": val, "test_interp": test},
        }  # fmt: skip
        path = tmp_path / "runs" / "mylog" / model / "mse" / f"seed{seed}"
        path.mkdir(parents=True)
        (path / "metrics.json").write_text(json.dumps(m))


def test_a_log_report_names_the_run_to_use_the_seed_best_on_validation(tmp_path):
    """The "Which model to use" section points at the chosen network's seed of the lowest
    validation error (seed 1, whose predictor has the log's structure), not its first seed."""
    from whiten.report import log_report

    _log_runs(
        tmp_path,
        {("dense", 0): (0.8, 0.5, 0.0), ("dense", 1): (0.8, 0.5, 0.4), ("arx", 0): (0.5, 0.5, 0.4)},
    )  # seed 1: the log's own predictor
    log_report.write(tmp_path, "mylog", "python -m report")
    text = log_report.report_path(tmp_path, "mylog").read_text()
    assert "the best network is **Dense**" in text
    assert "Its run to use on a new log is `runs/mylog/dense/mse/seed1/`" in text
    from whiten.report.runs import fmt  # that seed's own test figures, not the means over seeds

    kept = json.loads((tmp_path / "runs/mylog/dense/mse/seed1/metrics.json").read_text())
    test = kept["splits"]["test_interp"]
    own = f"k-step RMSE {fmt(test['rmse'][0])}, free-run RRSE {fmt(test['free_run']['rrse'][0])}"
    assert f"that run's own test figures: {own}." in text


def test_a_log_report_counts_a_seed_whose_free_run_diverged(tmp_path):
    """REPORT.md's accuracy table and its free-run comparison use the seeds whose free run stayed
    finite and say how many did not (Dense seed 0 diverges: the figures are seed 1's)."""
    from whiten.report import log_report
    from whiten.report.runs import fmt

    _log_runs(
        tmp_path,
        {("dense", 0): (0.8, 0.5, 0.0), ("dense", 1): (0.8, 0.5, 0.4), ("arx", 0): (0.5, 0.5, 0.4)},
    )
    path = tmp_path / "runs/mylog/dense/mse/seed0/metrics.json"
    m = json.loads(path.read_text())
    m["splits"]["test_interp"]["free_run"] = {"finite": False, "rmse": None, "rrse": None}
    path.write_text(json.dumps(m))
    kept = json.loads((tmp_path / "runs/mylog/dense/mse/seed1/metrics.json").read_text())
    rrse = kept["splits"]["test_interp"]["free_run"]["rrse"][0]
    log_report.write(tmp_path, "mylog", "python -m report")
    text = log_report.report_path(tmp_path, "mylog").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| Dense |"))
    assert row.split("|")[6].strip() == f"{fmt(rrse)} (1 of 2 diverged)"
    assert f"network {fmt(rrse)}, peer " in text
    assert "(1 of the network's 2 seeds diverged, left out)." in text


def test_a_log_report_says_when_the_peer_is_the_model_to_use(tmp_path):
    """When a peer scores better on validation than every network (here the ARX holds the log's
    own predictor), the report tells the user to use the peer and names its run; the network's
    run is named as the best network's, not as the one to use."""
    from whiten.report import log_report

    _log_runs(tmp_path, {("dense", 0): (0.8, 0.5, 0.0), ("dense", 1): (0.5, 0.5, 0.4),
                         ("arx", 0): (0.8, 0.5, 0.4)})  # fmt: skip
    log_report.write(tmp_path, "mylog", "python -m report")
    text = log_report.report_path(tmp_path, "mylog").read_text()
    assert "**On this log the peer is the model to use:**" in text
    assert "Its run is `runs/mylog/arx/mse/seed0/`" in text
    lower = float(text.split("its validation score is ")[1].split("x lower")[0])
    assert lower > 1
    assert (
        "The best network's run, the seed of the lowest validation score, is "
        "`runs/mylog/dense/mse/seed0/`" in text
    )
    assert "Its run to use on a new log" not in text


def test_a_network_whose_free_run_diverges_is_not_the_one_to_use():
    """The log's choice weighs the free run as the peers' lag search does: a network of the
    better k-step error (0.05) whose validation free run diverged scores as if its RRSE were 1,
    behind one of k-step 0.1 that simulates the log (RRSE 0.1)."""
    from whiten.report.log_report import best, val_score
    from whiten.run_folders import RunKey

    def run(model, kstep, free):
        key = RunKey.from_json(run_key("mylog", model))
        return {"key": key, "splits": {"val": {"rmse": [kstep], "rmse_norm": [kstep],
                                               "free_run": free}}}  # fmt: skip

    diverged = run("dense", 0.05, {"finite": False, "rrse": None})
    steady = run("lstm", 0.1, {"finite": True, "rrse": [0.1]})
    scores = [val_score(m, {}) for m in (diverged, steady)]
    assert scores == [pytest.approx(np.sqrt(0.05)), pytest.approx(0.1)]
    rows = [{"key": diverged["key"], "val_score": scores[0]},
            {"key": steady["key"], "val_score": scores[1]}]  # fmt: skip
    assert best(rows, network=True)["key"].model == "lstm"


def test_the_tables_name_the_lags_their_autocorrelation_sums():
    """ΣAC sums lags 1..min(5, lf - 1): one range where the rows share it, each named by its
    look-forward where they do not."""
    from whiten.run_folders import RunKey

    def rows(*lfs):
        return [{"key": RunKey("log", "mlp", lf=lf)} for lf in lfs]

    assert tables.lags_text(rows(10, 6)) == "1-5"
    assert tables.lags_text(rows(2)) == "1"
    assert tables.lags_text(rows(10, 4)) == "1-3 (lf 4), 1-5 (lf 10)"
