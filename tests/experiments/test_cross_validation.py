"""What the cross-validation scripts over flights share (``scripts.cross_validation``):
the folds, and the command line's refusals, on both scripts.

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import json

import pytest
from quadlab.experiments.scripts import replay_cv, thrust_offset_cv
from quadlab.experiments.scripts.cross_validation import shuffled_folds


@pytest.mark.parametrize(("n", "folds", "repeats"), [(35, 5, 4), (7, 2, 1), (5, 5, 2)])
def test_each_flight_is_held_out_once_per_shuffle(n, folds, repeats):
    """Each shuffle's folds part the flights: held out once each, trained on in the others,
    never both in one fold; the folds' sizes differ by one at most."""
    cut = list(shuffled_folds(n, folds, repeats))
    assert len(cut) == folds * repeats
    for k in range(repeats):
        shuffle = cut[k * folds : (k + 1) * folds]
        held = [i for _, h in shuffle for i in h]
        assert sorted(held) == list(range(n))
        for train, h in shuffle:
            assert sorted(train + h) == list(range(n)) and not set(train) & set(h)
        sizes = [len(h) for _, h in shuffle]
        assert max(sizes) - min(sizes) <= 1


@pytest.mark.parametrize("script", [thrust_offset_cv, replay_cv])
@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--folds", "1"], "folds 1: expected an integer >= 2"),
        (["--folds", "99"], "folds 99: more than the 35 usable flights"),
        (["--repeats", "0"], "repeats 0: expected an integer >= 1"),
        (["/no/such"], "no flight log"),
    ],
)
def test_bad_input_exits_2_with_one_line(script, args, words, flight_log, capsys):
    flight_log("nanobench/B2_circle_fast_rep1.csv.gz")  # skips without the shared logs
    assert script.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and err.startswith(script.__name__.split(".")[-1])


def test_the_json_holds_what_is_printed(flight_log, tmp_path, capsys):
    """``--json OUT`` writes the figures the script printed (two folds, one shuffle)."""
    folder = flight_log("nanobench/B2_circle_fast_rep1.csv.gz").parent
    out = tmp_path / "cv.json"
    assert (
        thrust_offset_cv.main([str(folder), "--folds", "2", "--repeats", "1", "--json", str(out)])
        == 0
    )
    doc = json.loads(out.read_text())
    printed = capsys.readouterr().out
    assert doc["folds"] == 2 and doc["repeats"] == 1
    assert f"worst {doc['middle']['az_max']:.3f}" in printed
