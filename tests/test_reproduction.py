"""REPRODUCTION.md: every claim's rule just either side of its thresholds, the one verdict helper,
the paired statistics against scipy, and the generated sentences (plurals, ordinals, conditions)."""

import json

import numpy as np
import pytest
from scipy import stats

from tests.fakes import run_key
from tests.test_report import fake_run
from whiten.recipe import Profile
from whiten.report import claims as cl
from whiten.report import reproduction as rp
from whiten.report import runs as rr
from whiten.report.paired import paired

LJB = rr.default_ljb_variant("pendulum")
EPS = 1e-3  # relative step either side of a threshold


def edit(root, system, model, loss_variant, seed, change):
    path = root / "runs" / system / model / loss_variant / f"seed{seed}" / "metrics.json"
    m = json.loads(path.read_text())
    change(m)
    path.write_text(json.dumps(m))


def pairs_with(root, ratios, split, metric, system="pendulum"):
    """One (MSE, MSE+LJB) pair per model, seeds 0-1, with the given LJB / MSE ratio of `metric`."""
    models = ("dense", "rnn", "cnn", "lstm")[: len(ratios)]
    ljb = rr.default_ljb_variant(system)
    for model, ratio in zip(models, ratios, strict=True):
        for seed in (0, 1):
            rmse = {s: 0.1 for s in ("val", "test_interp", "test_extrap")}
            if metric == "rmse":
                fake_run(root, system, model, "mse", seed, rmse, 2.0)
                fake_run(root, system, model, ljb, seed, {**rmse, split: 0.1 * ratio}, 2.0)
            else:
                fake_run(root, system, model, "mse", seed, rmse, 2.0)
                fake_run(root, system, model, ljb, seed, rmse, 2.0 * ratio)
    return cl.Results.load(root)


# ---- the verdict helper ------------------------------------------------------------------------


def test_verdict_rule():
    assert cl.verdict(0, 0) == "not measured"
    assert cl.verdict(3, 3) == "**reproduced**"
    assert cl.verdict(2, 3) == "**partly reproduced**"
    assert cl.verdict(0, 3) == "**not reproduced**"
    assert cl.verdict(3, 4, share=0.75) == "**reproduced**"
    assert cl.verdict(2, 4, share=0.75) == "**partly reproduced**"
    assert cl.verdict(4, 4, share=0.75, worse=1) == "**partly reproduced**"
    assert cl.verdict(1, 4, partial=0) == "**not reproduced**"  # only the partial check counts
    assert cl.verdict(0, 4, partial=1) == "**partly reproduced**"


# ---- (a)-(c): ratio rules --------------------------------------------------------------------


@pytest.mark.parametrize(
    "ratio, expected",
    [(0.5, "**reproduced** (2 of 2"), (0.5 * (1 + EPS), "**not reproduced** (0 of 2")],
)
def test_claim_a_threshold(tmp_path, ratio, expected):
    res = pairs_with(tmp_path, [ratio, ratio], "test_interp", "sum_autocorr")
    assert expected in cl.claim_a(res).verdict


def test_claim_a_partly_when_some_pairs_pass(tmp_path):
    res = pairs_with(tmp_path, [0.5 * (1 - EPS), 0.5 * (1 + EPS)], "test_interp", "sum_autocorr")
    assert "**partly reproduced** (1 of 2" in cl.claim_a(res).verdict


@pytest.mark.parametrize(
    "ratio, expected",
    [(1.2 * (1 - EPS), "**reproduced** (2 of 2"), (1.2 * (1 + EPS), "**not reproduced** (0 of 2")],
)
def test_claim_b_threshold(tmp_path, ratio, expected):
    res = pairs_with(tmp_path, [ratio, ratio], "test_interp", "rmse")
    assert expected in cl.claim_b(res).verdict


@pytest.mark.parametrize(
    "ratios, expected",
    [
        ([0.95 * (1 - EPS)] * 3 + [1.0], "**reproduced** (3 of 4 pairs better by 5% or more, 0"),
        ([0.95 * (1 - EPS)] * 2 + [0.95, 1.0], "**partly reproduced** (2 of 4"),  # 0.95 fails
        (
            [0.95 * (1 - EPS)] * 3 + [1.05 * (1 + EPS)],
            "**partly reproduced** (3 of 4 pairs better by 5% or more, 1 worse",
        ),  # fmt: skip
        ([0.95 * (1 - EPS)] * 3 + [1.05 * (1 - EPS)], "**reproduced** (3 of 4"),
        ([0.95 * (1 + EPS)] * 4, "**not reproduced** (0 of 4"),
    ],
)
def test_claim_c_share_and_worse_rules(tmp_path, ratios, expected):
    res = pairs_with(tmp_path, ratios, "test_extrap", "rmse")
    assert expected in cl.claim_c(res).verdict


# ---- (d) whiteness of the double pendulum's LSTM -----------------------------------------------


def whiteness_runs(root, p_mse, p_ljb, inside_ljb):
    """Double-pendulum LSTM runs with given Ljung-Box p (every state) and lags inside the band."""
    ljb = rr.default_ljb_variant("double_pendulum")
    for lv, p, inside in (("mse", p_mse, 0), (ljb, p_ljb, inside_ljb)):
        fake_run(root, "double_pendulum", "lstm", lv, 0, 0.1, 1.0)

        def change(m, p=p, inside=inside):
            acf = [1.0] + [0.0] * inside + [0.5] * (40 - inside)
            m["splits"]["test_interp"]["onestep"].update(
                acf=[acf, acf], band=[0.02, 0.02], lb_pvalue=[p, p]
            )

        edit(root, "double_pendulum", "lstm", lv, 0, change)
    return cl.Results.load(root)


@pytest.mark.parametrize(
    "p_mse, p_ljb, inside, expected",
    [
        (0.049, 0.051, 0, "**reproduced**"),  # LJB white, MSE not (p either side of 0.05)
        (0.051, 0.051, 0, "**not reproduced**"),  # both white: no difference
        (0.01, 0.05, 0, "**not reproduced**"),  # p = 0.05 is not above 0.05
        (0.01, 0.01, 38, "**reproduced**"),  # 38 of 40 lags = 95% inside the band
        (0.01, 0.01, 37, "**not reproduced**"),  # 92.5%
    ],
)
def test_claim_d_rule(tmp_path, p_mse, p_ljb, inside, expected):
    claim = cl.claim_d(whiteness_runs(tmp_path, p_mse, p_ljb, inside))
    assert claim.verdict == f"Verdict: {expected}."


def test_claim_d_not_measured_without_runs(tmp_path):
    (tmp_path / "runs").mkdir()
    claim = cl.claim_d(cl.Results.load(tmp_path))
    assert claim.verdict is None and claim.rule.startswith("Not measured")


# ---- (e) regularizers -----------------------------------------------------------------------


def regularizer_runs(root, extrap: dict):
    ljb = rr.default_ljb_variant("dc_motor")
    variants = {"none": "lstm", "dropout": "lstm-do0.1-rd0.25", "l2": "lstm-l20.001"}
    for (kind, with_ljb), rmse in extrap.items():
        splits = {"val": 0.1, "test_interp": 0.1, "test_extrap": rmse}
        fake_run(root, "dc_motor", variants[kind], ljb if with_ljb else "mse", 0, splits, 1.0)
    return cl.Results.load(root)


BASE_E = {
    ("none", False): 1.0,
    ("none", True): 1.0,
    ("dropout", False): 1.0,
    ("dropout", True): 0.9,
    ("l2", False): 0.95,
    ("l2", True): 0.95,
}


@pytest.mark.parametrize(
    "change, expected",
    [
        ({}, "**reproduced**"),  # dropout + LJB lowest, L2 + LJB = L2 (not better)
        ({("l2", True): 0.95 * (1 - EPS)}, "**partly reproduced**"),  # L2 + LJB a bit better
        ({("none", False): 0.9 * (1 - EPS)}, "**partly reproduced**"),  # plain LSTM lowest
        ({("none", False): 0.8, ("l2", True): 0.94}, "**not reproduced**"),
    ],
)
def test_claim_e_rule(tmp_path, change, expected):
    claim = cl.claim_e(regularizer_runs(tmp_path, {**BASE_E, **change}))
    assert claim.verdict.startswith(f"Verdict: {expected}.")


def test_claim_e_needs_all_six_variants(tmp_path):
    res = regularizer_runs(tmp_path, {k: v for k, v in BASE_E.items() if k[0] != "l2"})
    assert cl.claim_e(res).verdict is None


# ---- (f) the autoencoder ----------------------------------------------------------------------


def image_runs(root, values: dict):
    """{(noise, with LJB): (mse, q2d)} -> CIFAR-10 runs."""
    for (noise, with_ljb), (mse, q2d) in values.items():
        variant = "autoencoder-noise0.1" if noise else "autoencoder"
        lv = "mse+ljb-w1e-05" if with_ljb else "mse"
        folder = root / "runs" / "cifar10" / variant / lv / "seed0"
        folder.mkdir(parents=True)
        split = dict(
            mse=mse, mse_255=mse * 255**2, ljb_q2d=q2d, ljb_q2d_window=q2d, psnr=20.0, ssim=0.5
        )
        m = {
            "key": run_key("cifar10", variant, lv),
            "status": "ok",
            "system": "cifar10",
            "model": "autoencoder",
            "seed": 0,
            "loss": "mse+ljb" if with_ljb else "mse",
            "model_variant": variant,
            "loss_variant": lv,
            "outputs": ["rgb"],
            "splits": {"test": {**split, "data_source": "image folder /some/where/cifar (x)"}},
        }
        (folder / "metrics.json").write_text(json.dumps(m))
    return cl.Results.load(root)


@pytest.mark.parametrize(
    "ljb, expected",
    [
        ((0.0099, 99.0), "**reproduced** (Q2D lower with LJB in 2 of 2 settings, MSE lower in 2)"),
        (
            (0.0100, 99.0),
            "**partly reproduced** (Q2D lower with LJB in 2 of 2 settings, MSE lower in 0)",
        ),  # fmt: skip
        (
            (0.0099, 100.0),
            "**not reproduced** (Q2D lower with LJB in 0 of 2 settings, MSE lower in 2)",
        ),  # fmt: skip
    ],
)
def test_claim_f_rule(tmp_path, ljb, expected):
    values = {(n, False): (0.01, 100.0) for n in (False, True)}
    values.update({(n, True): ljb for n in (False, True)})
    claim = cl.claim_f(image_runs(tmp_path, values))
    assert claim.verdict.startswith(f"Verdict: {expected}")
    assert "/some/where" not in claim.rule  # the data source is named without its folders


def test_claim_f_with_one_setting_is_at_most_partly(tmp_path):
    claim = cl.claim_f(
        image_runs(tmp_path, {(False, False): (0.01, 100), (False, True): (0.009, 90)})
    )
    assert "**partly reproduced** (Q2D lower with LJB in 1 of 1 setting," in claim.verdict


# ---- paired statistics against scipy -----------------------------------------------------------


def test_paired_interval_and_p_values_equal_scipy(tmp_path):
    rng = np.random.default_rng(7)
    a = 0.1 + 0.01 * rng.standard_normal(8)
    b = a * (1.05 + 0.05 * rng.standard_normal(8))
    for seed in range(8):
        fake_run(tmp_path, "pendulum", "lstm", "mse", seed, float(a[seed]), 1.0)
        fake_run(tmp_path, "pendulum", "lstm", LJB, seed, float(b[seed]), 1.0)
    (row,) = paired(rr.load_runs(tmp_path, "pendulum"), "test_interp", LJB, "rmse")
    # channel means: fake runs store [r, 2r], so each channel-mean is 1.5 r
    ma, mb = 1.5 * a, 1.5 * b
    ratio = mb / ma
    lo, hi = stats.t.interval(0.95, 7, loc=ratio.mean(), scale=stats.sem(ratio))
    assert row["pairs"] == 8
    assert row["ratio_mean"] == pytest.approx(ratio.mean(), rel=1e-12)
    assert row["ratio_median"] == pytest.approx(np.median(ratio), rel=1e-12)
    assert (row["ratio_lo"], row["ratio_hi"]) == pytest.approx((lo, hi), rel=1e-10)
    assert row["p_paired_t"] == pytest.approx(stats.ttest_rel(mb, ma).pvalue, rel=1e-10)
    assert row["p_wilcoxon"] == pytest.approx(stats.wilcoxon(mb, ma).pvalue, rel=1e-10)
    assert 0 < row["p_paired_t"] < 1


# ---- generated sentences -------------------------------------------------------------------------


def test_plurals_and_ordinals():
    assert [rr.plural(n, "seed") for n in (0, 1, 2)] == ["0 seeds", "1 seed", "2 seeds"]
    assert rr.plural(1, "setting") == "1 setting"
    words = "1st 2nd 3rd 4th 11th 12th 13th 21st 22nd 23rd 101st 111th 112th".split()
    assert [rr.ordinal(int(w[:-2])) for w in words] == words


def test_seed_text():
    assert rp.seed_text([{"seeds": 1}]) == "1 seed each"
    assert rp.seed_text([{"seeds": 5}, {"seeds": 5}]) == "5 seeds each"
    assert rp.seed_text([{"seeds": 2}, {"seeds": 5}]) == "2-5 seeds"
    assert rp.seed_text([{"pairs": 1}], "pairs", "") == "1 seed"


def test_seed_caveat():
    assert "no paired interval" in rp.seed_caveat([{"pairs": 1}])
    assert rp.seed_caveat([{"pairs": 5}]).startswith("With 5 seeds the paired p-values")


def test_profile_text_ordinals(monkeypatch):
    for stride, words in ((1, "every training window"), (2, "every 2nd"), (3, "every 3rd")):
        monkeypatch.setitem(rp.PROFILES, "x", Profile(9, 3, 2, "0", train_stride=stride))
        assert words in rp.profile_text("x")
    assert "at most 9 epochs" in rp.profile_text("x")


def test_paper_profile_sentence_follows_the_runs(tmp_path):
    fake_run(tmp_path, "pendulum", "lstm", "mse", 0, 0.1, 1.0)
    text = lambda: rp.build(tmp_path, "cmd")  # noqa: E731
    assert "**No paper-profile run is included**" in text()
    assert "## The same ratios after paper-length training" not in text()
    fake_run(tmp_path / "paper", "pendulum", "lstm", "mse", 0, 0.1, 1.0)
    t = text()
    assert "**No paper-profile run" not in t and "a paper-profile subset is under" in t
    assert "## The same ratios after paper-length training" in t
    # runs of the paper profile in this report itself
    edit(tmp_path, "pendulum", "lstm", "mse", 0, lambda m: m.update(profile="paper"))
    assert "The paper-profile runs here cover pendulum with 1 seed" in text()


def test_sections_of_missing_runs_say_not_measured(tmp_path):
    fake_run(tmp_path, "pendulum", "lstm", "mse", 0, 0.1, 1.0)
    t = rp.build(tmp_path, "cmd")
    assert "Not measured (no double-pendulum LSTM runs)." in t
    assert "Not measured (the dropout / L2 runs are missing)." in t
    assert "Not measured (no CIFAR-10 runs with both losses)." in t
    assert "## Real DC motor/generator logs\n\nNot run." in t
    assert "Verdict: not measured (0 of 0" in t


def test_oracle_and_not_white_sections_follow_their_runs(tmp_path):
    fake_run(tmp_path, "pendulum", "lstm", "mse", 0, 0.1, 1.0)
    fake_run(tmp_path, "pendulum", "lstm", LJB, 0, 0.12, 0.5)
    t = rp.build(tmp_path, "cmd")
    assert "## How close to the best possible\n\n" in t and "No oracle runs yet." in t
    assert "## Where the best predictor is not white" not in t
    fake_run(tmp_path, "pendulum", "oracle_est", "none", 0, 0.05, 2.0)
    fake_run(tmp_path, "pendulum", "oracle_true", "none", 0, 0.04, 0.1)
    t = rp.build(tmp_path, "cmd")
    assert "| pendulum | LSTM | MSE+LJB | 1 | 2.4 |" in t  # RMSE 0.12 / 0.05
    assert "1 of 1 MSE+LJB model here are whiter" in t  # 0.5 < 2.0
    for model, lv, r, sac in (("lstm-pn0.3", "mse", 0.1, 2.0), ("lstm-pn0.3", LJB, 0.2, 0.5),
                              ("oracle_est-pn0.3", "none", 0.05, 2.5),
                              ("oracle_true-pn0.3", "none", 0.04, 1.9)):  # fmt: skip
        fake_run(tmp_path, "pendulum", model, lv, 0, r, sac)
    t = rp.build(tmp_path, "cmd")
    section = t.split("## Where the best predictor is not white")[1].split("\n## ")[0]
    assert "| process noise 0.3 N m | LSTM [pn0.3] (LJB) | 1 | 4 | 0.5 |" in section
    assert "MSE+LJB / MSE = 2.00 (interp RMSE)" in section
    assert "the true-state oracle's interp ΣAutoCorr is 1.9" in section


def test_every_formulation_against_the_oracle_in_the_order_of_validation(tmp_path):
    """One row per MSE network and per peer, by validation RMSE, each state's RMSE over the
    estimated-state oracle's on both test sets; the network chosen on validation (here an
    MSE+LJB one, shown beside the MSE rows) in bold; an MSE+LJB one not chosen left out."""
    from whiten.report.oracle_rows import best_against_oracle

    def rmse(val, interp, extrap):
        return {"val": val, "test_interp": interp, "test_extrap": extrap}

    fake_run(tmp_path, "pendulum", "oracle_est", "none", 0, rmse(0.01, 0.05, 0.1), 2.0)
    fake_run(tmp_path, "pendulum", "dense", "mse", 0, rmse(0.3, 0.2, 0.5), 2.0)
    fake_run(tmp_path, "pendulum", "dense", LJB, 0, rmse(0.4, 0.2, 0.5), 2.0)
    fake_run(tmp_path, "pendulum", "mlp-onestep", "mse", 0, rmse(0.1, 0.1, 0.2), 2.0)
    fake_run(tmp_path, "pendulum", "mlp-onestep", LJB, 0, rmse(0.05, 0.15, 0.3), 2.0)
    fake_run(tmp_path, "pendulum", "arx", "mse", 0, rmse(0.2, 0.06, 0.4), 2.0)
    rows = [r for r in best_against_oracle(cl.Results.load(tmp_path), ["pendulum"])
            if r.startswith("| pendulum")]  # fmt: skip
    assert rows == [
        "| pendulum | **MLP [onestep] (LJB)** | 1 | 0.05 | 3.00, 3.00 | 3.00, 3.00 |",
        "| pendulum | MLP [onestep] | 1 | 0.1 | 2.00, 2.00 | 2.00, 2.00 |",
        "| pendulum | ARX | 1 | 0.2 | 1.20, 1.20 | 4.00, 4.00 |",
        "| pendulum | Dense | 1 | 0.3 | 4.00, 4.00 | 5.00, 5.00 |",
    ]


def test_a_delta_run_is_ranked_by_its_rmse_in_the_plain_scale(tmp_path):
    """A `--delta` run's rmse_norm is in units of its own targets (here 6x smaller in std than
    the plain ones, so 6x its plain value): it is chosen by its RMSE over the plain runs' output
    scale (not an oracle's, whose tiny RMSE gives no scale), where its error (0.08) is below the
    plain MLP's (0.1), and its row shows that value."""
    from whiten.report.oracle_rows import best_against_oracle

    def rmse(val):
        return {"val": val, "test_interp": 0.1, "test_extrap": 0.2}

    fake_run(tmp_path, "pendulum", "oracle_est", "none", 0, rmse(0.01), 2.0)
    fake_run(tmp_path, "pendulum", "oracle_true", "none", 0, rmse(1e-5), 2.0)
    fake_run(tmp_path, "pendulum", "mlp-onestep", "mse", 0, rmse(0.1), 2.0)
    fake_run(tmp_path, "pendulum", "mlp-onestep-delta", "mse", 0, rmse(0.08), 2.0)
    # the delta run's own normalization; the oracles' rmse_norm of a near-zero RMSE, rounded
    for model, factor in (("mlp-onestep-delta", 6), ("oracle_est", 3), ("oracle_true", 3)):
        path = tmp_path / f"runs/pendulum/{model}/{'none' if 'oracle' in model else 'mse'}"
        path = path / "seed0" / "metrics.json"
        m = json.loads(path.read_text())
        for split in m["splits"].values():
            split["rmse_norm"] = [factor * x for x in split["rmse_norm"]]
        path.write_text(json.dumps(m))
    lines = best_against_oracle(cl.Results.load(tmp_path), ["pendulum"])
    rows = [r.split(" | ")[1:4] for r in lines if r.startswith("| pendulum")]
    assert rows == [["**MLP [onestep-delta]**", "1", "0.08"], ["MLP [onestep]", "1", "0.1"]]


def test_the_seed_a_user_keeps_is_chosen_on_validation(tmp_path):
    """Under the every-formulation table and the DC generator's: of the chosen network's seeds,
    the one of the lowest validation error (seed 1 here), with its own test figures, although
    another seed (0) is better on the test sets."""
    from whiten.report.oracle_rows import best_against_oracle
    from whiten.report.references import dc_generator_section

    for system in ("pendulum", "dc_generator"):
        fake_run(tmp_path, system, "oracle_est", "none", 0, 0.01, 2.0)
        for seed, val, test in ((0, 0.2, 0.02), (1, 0.1, 0.04), (2, 0.3, 0.03)):
            rmse = {"val": val, "test_interp": test, "test_extrap": 2 * test}
            fake_run(tmp_path, system, "mlp-onestep", "mse", seed, rmse, 2.0)
            path = tmp_path / f"runs/{system}/mlp-onestep/mse/seed{seed}/metrics.json"
            m = json.loads(path.read_text())
            m["splits"]["test_interp"].update(rrse_1step=[test], rrse_lf=[2 * test])
            m["splits"]["test_interp"]["free_run"]["rrse"] = [3 * test]
            path.write_text(json.dumps(m))
    res = cl.Results.load(tmp_path)
    assert "- pendulum, MLP [onestep] seed 1: interp 4.00, 4.00; extrap 8.00, 8.00." in (
        best_against_oracle(res, ["pendulum"])
    )
    text = "\n".join(dc_generator_section(res))
    assert "seed 1, 1-step / 10-step / free-run RRSE 0.04 / 0.08 / 0.12;" in text


def test_the_best_networks_claims_pick_on_validation_and_pair_the_twin(tmp_path):
    """The section pairs the MSE model of the lowest validation error (here the one-step MLP,
    not the better-on-test Dense) with its MSE+LJB twin, and applies each claim's rule; (a) on
    the axis a one-step model's LJB acts on (its 1-step residuals in time), not the horizon."""
    from whiten.report.references import best_formulation_claims

    val_rmse = {"mlp-onestep": 0.05, "dense": 0.2}
    for model, ljb_ratio in (("mlp-onestep", 1.5), ("dense", 0.5)):
        for seed in (0, 1, 2):
            extrap = 0.2 if seed == 2 else 0.1  # seed 2's pair: 0.2 both, ratio 1
            rmse = {"val": val_rmse[model], "test_interp": 0.1, "test_extrap": extrap}
            fake_run(tmp_path, "pendulum", model, "mse", seed, rmse, 2.0)
            extrap = 0.2 if seed == 2 else 0.1 * ljb_ratio
            ljb_rmse = {**rmse, "test_interp": 0.1 * ljb_ratio, "test_extrap": extrap}
            fake_run(tmp_path, "pendulum", model, LJB, seed, ljb_rmse, 2.0, time_sac=2.0 * 0.4)
    claim = best_formulation_claims(cl.Results.load(tmp_path))
    row = next(line for line in claim.table if line.startswith("| pendulum"))
    cells = "| 1.000 | 0.400 | 1.500 | 1.250 | 1.000-1.500 | – |"  # per seed: 1.5, 1.5, 1
    assert row == "| pendulum | MLP [onestep] | 3 " + cells
    assert "(a) **reproduced** (1 of 1 whiter" in claim.verdict
    assert "(b) **not reproduced** (0 of 1 within 20%)" in claim.verdict
    assert "(c) **not reproduced** (0 of 1 better by 5% or more, 1 worse" in claim.verdict
    assert "better by 5% or more in every seed: 0 of 1)" in claim.verdict


@pytest.mark.parametrize("seed2_ratio, every_seed", [(0.9, 1), (1.0, 0)])
def test_the_best_networks_extrapolation_counts_the_pairs_better_in_every_seed(
    tmp_path, seed2_ratio, every_seed
):
    """A mean ratio below 0.95 (0.8, 0.8 and seed 2's) passes (c) on the mean; the count of
    pairs better by 5% in every seed takes it only where seed 2 is better too."""
    from whiten.report.references import best_formulation_claims

    for seed in (0, 1, 2):
        ratio = seed2_ratio if seed == 2 else 0.8
        rmse = {"val": 0.05, "test_interp": 0.1, "test_extrap": 0.1}
        fake_run(tmp_path, "pendulum", "mlp-onestep", "mse", seed, rmse, 2.0)
        ljb_rmse = {**rmse, "test_extrap": 0.1 * ratio}
        fake_run(tmp_path, "pendulum", "mlp-onestep", LJB, seed, ljb_rmse, 2.0)
    claim = best_formulation_claims(cl.Results.load(tmp_path))
    assert "(c) **reproduced** (1 of 1 better by 5% or more, 0 worse" in claim.verdict
    assert f"better by 5% or more in every seed: {every_seed} of 1)" in claim.verdict


@pytest.mark.parametrize("variant, whiter", [("mlp-onestep", True), ("mlp-onestep-rollout", False)])
def test_a_rollout_models_whiteness_is_judged_along_the_horizon(tmp_path, variant, whiter):
    """(a) on the axis LJB acts on: a one-step model's 1-step residuals in time (ratio 0.4
    here), but a --rollout model's simulated residuals, i.e. the look-forward horizon (1.0)."""
    from whiten.report.references import best_formulation_claims

    for seed in (0, 1, 2):
        rmse = {"val": 0.05, "test_interp": 0.1, "test_extrap": 0.1}
        fake_run(tmp_path, "pendulum", variant, "mse", seed, rmse, 2.0)
        fake_run(tmp_path, "pendulum", variant, LJB, seed, rmse, 2.0, time_sac=2.0 * 0.4)
    claim = best_formulation_claims(cl.Results.load(tmp_path))
    expected = "(a) **reproduced** (1 of 1" if whiter else "(a) **not reproduced** (0 of 1"
    assert expected in claim.verdict


@pytest.mark.parametrize("mse_extrap, cell", [(0.08, "–"), (0.2, "0.500")])
def test_the_excess_over_the_oracle_is_undefined_for_a_model_better_than_the_oracle(
    tmp_path, mse_extrap, cell
):
    """A best network below the estimated-state oracle's extrapolating RMSE (0.08 against 0.1)
    has a negative excess: its MSE+LJB twin at 0.09 is farther from it, and the ratio of the two
    negative excesses (0.5) must not read as closer. Above it (0.2 -> excess 1, twin 0.15 ->
    0.5) the ratio is the excess ratio and is counted."""
    from whiten.report.references import best_formulation_claims

    ljb_extrap = 0.09 if mse_extrap < 0.1 else 0.15
    for seed in (0, 1, 2):
        rmse = {"val": 0.05, "test_interp": 0.1, "test_extrap": mse_extrap}
        fake_run(tmp_path, "pendulum", "mlp-onestep", "mse", seed, rmse, 2.0)
        fake_run(tmp_path, "pendulum", "mlp-onestep", LJB, seed,
                 {**rmse, "test_extrap": ljb_extrap}, 2.0)  # fmt: skip
    fake_run(tmp_path, "pendulum", "oracle_est", "none", 0, 0.1, 2.0)
    claim = best_formulation_claims(cl.Results.load(tmp_path))
    row = next(line for line in claim.table if line.startswith("| pendulum"))
    assert row.endswith(f"| {cell} |")
    counted = "(0 of 0 closer" if cell == "–" else "(1 of 1 closer"
    assert counted in claim.verdict


def test_the_oracle_claim_leaves_out_a_pair_whose_mse_model_beats_the_oracle(tmp_path):
    """(c) against the oracle over the paper's families: the Dense pair, below the oracle's
    extrapolating RMSE (0.08 and 0.09 against 0.1), gets "–" and is not counted; the LSTM pair
    (0.2 -> excess 1, 0.15 -> 0.5) is, with ratio 0.5."""
    from whiten.report.oracle_rows import claim_c_oracle

    for model, mse, ljb in (("dense", 0.08, 0.09), ("lstm", 0.2, 0.15)):
        for seed in (0, 1):
            rmse = {"val": 0.05, "test_interp": 0.1, "test_extrap": mse}
            fake_run(tmp_path, "pendulum", model, "mse", seed, rmse, 2.0)
            fake_run(tmp_path, "pendulum", model, LJB, seed, {**rmse, "test_extrap": ljb}, 2.0)
    fake_run(tmp_path, "pendulum", "oracle_est", "none", 0, 0.1, 2.0)
    claim = claim_c_oracle(cl.Results.load(tmp_path), ["pendulum"])
    rows = {line.split(" | ")[1]: line for line in claim.table if line.startswith("| pendulum")}
    assert rows["Dense"].endswith("| – |") and rows["LSTM"].endswith("| 0.500 |")
    assert "(1 of 1 pairs closer by 5% or more" in claim.verdict
