"""Lap statistics (pixelracer.analysis.lapstats): spread, share faster, the Wilcoxon test against scipy, the plot."""
import math
import os

import numpy as np
import pytest
from scipy.stats import wilcoxon

from pixelracer.analysis.lapstats import (ALPHA, compare_to_reference, describe, lap_statistics,
                                          plot_lap_distributions, share_faster, wilcoxon_less)

REF = 100.0


def test_describe_known_numbers():
    s = describe([101.0, 102.0, 103.0, 104.0, 105.0])
    assert (s.n, s.min_s, s.max_s, s.mean_s, s.median_s) == (5, 101.0, 105.0, 103.0, 103.0)
    assert s.std_s == pytest.approx(math.sqrt(2.5))          # sample standard deviation (ddof 1)
    assert (s.q1_s, s.q3_s, s.iqr_s) == (102.0, 104.0, 2.0)
    one = describe([99.5])
    assert one.n == 1 and one.std_s == 0.0 and one.iqr_s == 0.0 and one.median_s == 99.5
    empty = describe([])
    assert empty.n == 0 and empty.mean_s is None and empty.iqr_s is None


def test_share_faster_is_strict():
    assert share_faster([99.0, 100.0, 101.0, 98.0], REF) == 0.5          # a lap equal to the reference is not faster
    assert share_faster([99.0] * 3, REF) == 1.0 and share_faster([101.0], REF) == 0.0
    assert share_faster([], REF) is None


def test_all_laps_below_the_reference_is_significant_with_the_exact_p():
    times = REF - 0.1 * np.arange(1, 21)                       # 20 laps, every one faster, distinct gaps
    t = compare_to_reference(times, REF)
    expected = wilcoxon(times - REF, alternative="less")
    assert t.p_value == pytest.approx(float(expected.pvalue)) and t.statistic == float(expected.statistic)
    assert t.p_value == pytest.approx(2.0 ** -20)              # exact null distribution: every sign negative
    assert t.significant and t.p_value < ALPHA == 0.001
    assert (t.n, t.faster, t.share_faster, t.alternative) == (20, 20, 1.0, "less")


def test_laps_symmetric_around_the_reference_are_not_faster():
    gaps = 0.1 * np.arange(1, 11)
    times = np.r_[REF - gaps, REF + gaps]
    t = compare_to_reference(times, REF)
    assert t.p_value == pytest.approx(float(wilcoxon(times - REF, alternative="less").pvalue))
    assert t.p_value >= 0.5 and not t.significant and t.share_faster == 0.5


def test_slower_laps_and_random_laps_match_scipy():
    slow = compare_to_reference(REF + 0.1 * np.arange(1, 16), REF)
    assert slow.p_value > 0.999 and not slow.significant and slow.faster == 0
    rng = np.random.default_rng(3)
    times = REF + rng.normal(-0.3, 1.0, 100)                   # slightly faster on average, 100 laps as in the paper
    ours = wilcoxon_less(times, REF)
    theirs = wilcoxon(times - REF, alternative="less")
    assert ours == (pytest.approx(float(theirs.statistic)), pytest.approx(float(theirs.pvalue)))
    t = compare_to_reference(times, REF)
    assert t.significant == (theirs.pvalue < 0.001)
    assert t.share_faster == pytest.approx(np.mean(times < REF))


def test_a_small_sample_cannot_reach_the_papers_threshold():
    t = compare_to_reference(REF - 0.1 * np.arange(1, 6), REF)  # 5 laps, all faster: p = 1/32
    assert t.p_value == pytest.approx(1 / 32) and t.p_value < 0.05 and not t.significant


def test_degenerate_inputs():
    equal = compare_to_reference([REF] * 4, REF)
    assert equal.p_value == 1.0 and not equal.significant and equal.note == "every lap equals the reference"
    none = compare_to_reference([], REF)
    assert none.p_value is None and none.share_faster is None and not none.significant and none.note == "no laps"
    with pytest.raises(ValueError, match="finite and > 0"):
        describe([100.0, float("nan")])
    with pytest.raises(ValueError, match="reference time"):
        compare_to_reference([100.0], 0.0)
    with pytest.raises(ValueError, match="reference time"):
        compare_to_reference([100.0], float("inf"))


def test_lap_statistics_skips_missing_references():
    times = [99.0, 98.0, 101.0]
    out = lap_statistics(times, {"reference": REF, "builtin_ai": None})
    assert set(out["vs"]) == {"reference"} and out["summary"]["n"] == 3
    assert out["vs"]["reference"]["faster"] == 2
    assert out["vs"]["reference"]["p_value"] == pytest.approx(compare_to_reference(times, REF).p_value)


def test_plot_writes_a_png_atomically(tmp_path):
    path = tmp_path / "laps.png"
    groups = {"seed 0": [100.2, 100.5, 100.1, 101.0], "seed 1": [100.3] * 3, "one lap": [99.9], "none": []}
    assert plot_lap_distributions(groups, path, reference_s=99.0, builtin_ai_s=101.5, title="oval") == str(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    assert os.listdir(tmp_path) == ["laps.png"]                 # no temporary file left
