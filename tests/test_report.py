"""Tables, paired statistics, the weight rule and the verdicts, on synthetic metrics.json files."""

import json

import pytest

from report import reproduction, tables
from report.__main__ import main as report_main
from report.runs import default_ljb_variant, load_runs

SPLITS = ("val", "test_interp", "test_extrap")


def fake_run(root, system, model, loss_variant, seed, rmse, sumac, outputs=("a", "b")):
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
                "acf": [[1.0] + [0.0] * 40] * 2,
                "band": [0.02, 0.02],
                "lb_pvalue": [0.5, 0.5],
            },
        }
    m = {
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


def test_paired_ratio_and_p_value(results):
    runs = load_runs(results, "pendulum")
    rows = tables.paired(runs, "test_extrap", default_ljb_variant("pendulum"), "sum_autocorr")
    lstm = next(r for r in rows if r["model_variant"] == "lstm")
    assert lstm["pairs"] == 3 and lstm["ratio_mean"] == pytest.approx(0.25)
    rows = tables.paired(runs, "test_extrap", default_ljb_variant("pendulum"), "rmse")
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
    rows = tables.sweep_rows(load_runs(tmp_path, "pendulum"))
    assert [r["weight"] for r in rows] == [0.0, 1e-3, 1e-2, 1e-1]
    assert tables.choose_weight(rows) == 1e-2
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
    stalled = tables.stalled_runs(load_runs(results, "pendulum"))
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
    from recipe import RunKey
    from report.tables import steps_markdown

    def row(mv, lf):
        r = {
            "key": RunKey.parse(mv, "mse"),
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
