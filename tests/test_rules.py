"""Rules pinned by values computed by hand, for inputs where a plausible one-line mistake
changes the answer: the peers' selection score and lag search, and the size rule of a log."""

import math

import pytest

from whiten.peers import search_lags, selection_score
from whiten.recipe import training_budget


def test_the_selection_score_is_the_geometric_mean_with_the_free_run_capped_at_1():
    # k-step mean (0.04 + 0.16) / 2 = 0.1; free run (0.4, 2.0 -> 1.0) mean 0.7
    value, parts = selection_score([0.04, 0.16], [0.4, 2.0])
    assert value == pytest.approx(math.sqrt(0.1 * 0.7))  # 0.2646: arithmetic would be 0.4
    assert parts == {"val_kstep": 0.1, "val_free_run": 0.7}  # uncapped: 1.2
    # a diverged free run (none, or NaN on an output) counts as 1 on that output
    assert selection_score([0.04, 0.16], None)[0] == pytest.approx(math.sqrt(0.1))
    assert selection_score([0.04, 0.16], [0.4, math.nan])[0] == pytest.approx(math.sqrt(0.07))
    assert selection_score([math.inf], [0.5])[0] == math.inf


def _search(scores, at_least=4):
    tried = []

    def fit(lag):
        tried.append(lag)
        return lag, {"lag": lag}

    chosen, rows = search_lags(fit, lambda lag: scores[lag - 1], range(1, len(scores) + 1),
                               tol=0.01, at_least=at_least)  # fmt: skip
    return chosen, tried


def test_the_lag_search_stops_after_three_stale_candidates_past_twice_the_best_lag():
    # lowest at lag 2; lags 3, 4, 5 do not beat it by 1%: stale 1, 2, 3; lag 5 >= max(4, 2 * 2)
    chosen, tried = _search([1.0, 0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1])
    assert tried == [1, 2, 3, 4, 5] and chosen == 2
    # the search goes on until the lag reaches at_least, however stale (and finds lag 6)
    chosen, tried = _search([1.0, 0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
                            at_least=6)  # fmt: skip
    assert chosen == 6 and tried == list(range(1, 13))
    # a lower error at lag 4 moves the bar to twice that lag: stale at 7, stopped at 8
    chosen, tried = _search([1.0, 0.5, 0.5, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4])
    assert chosen == 4 and tried == [1, 2, 3, 4, 5, 6, 7, 8]


def test_the_lag_search_keeps_the_shortest_lag_within_tol_of_the_lowest():
    # 0.498 is the lowest; 0.5 <= 0.498 * 1.01, so lag 2 is kept
    assert _search([1.0, 0.5, 0.498, 0.5, 0.5, 0.5])[0] == 2
    assert _search([1.0, 0.5, 0.49, 0.5, 0.5, 0.5, 0.5])[0] == 3  # 0.5 > 0.49 * 1.01


@pytest.mark.parametrize(
    "n, simulation, want",
    [
        # batch 2^round(log2(100/64)) = 2 -> 16; 7 batches an epoch; 5000/7 -> 715 epochs, capped
        # at 500; patience 500 // 5 = 100, halved for the plateau
        (100, False, (16, 500, 100, 50)),
        # batch 2^round(log2(12.5)) = 16; 50 batches; 5000/50 = 100 epochs; 100 // 5 = 20
        (800, False, (16, 100, 20, 10)),
        # batch 2^round(log2(312.5)) = 256; 79 batches; growth min(20000/6000, 2) = 2:
        # ceil(10000/79) = 127 epochs; patience max(10, ceil(5000/79) // 5 = 12), 6
        (20000, False, (256, 127, 12, 6)),
        # the simulation model at 256: batch 64 (313 batches), 4 x 5000 steps -> 64 epochs;
        # patience max(10, 16 // 5), max(5, 10 // 2)
        (20000, True, (64, 64, 10, 5)),
        (800, True, (16, 100, 20, 10)),  # below 256 the simulation model's budget is the same
    ],
)
def test_the_size_rule_by_hand(n, simulation, want):
    rule = training_budget(n, simulation=simulation)
    assert (rule["batch_size"], rule["epochs"], rule["es_patience"], rule["lr_patience"]) == want
