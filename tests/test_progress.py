"""The training progress bar: what it counts (seconds of a --hours budget, or gradient steps of an
--epochs budget, with a total and so an ETA) and how it reads."""
from pixelracer.train import TrainConfig
from pixelracer.train.loop import _progress, progress_budget, progress_position


def test_an_epoch_budget_counts_gradient_steps_out_of_its_total():
    assert progress_budget(TrainConfig(epochs=173)) == (173_000, "step")
    assert progress_budget(TrainConfig(epochs=11, grad_steps_per_epoch=500)) == (5_500, "step")


def test_a_wall_clock_budget_counts_seconds_and_wins_over_epochs():
    assert progress_budget(TrainConfig(hours=1.5)) == (5400, "s")
    assert progress_budget(TrainConfig(hours=0.5, epochs=3)) == (1800, "s")


def test_no_budget_counts_steps_without_a_total():
    assert progress_budget(TrainConfig()) == (None, "step")


def test_position_is_seconds_or_steps():
    assert progress_position("s", 61.9, 4000) == 61
    assert progress_position("step", 61.9, 4000) == 4000


def test_the_bar_reads_steps_out_of_the_total_from_a_resumed_position(capsys):
    bar = _progress(173_000, "step", 40_000, True)
    bar.update(2_000)
    bar.refresh()
    bar.close()
    err = capsys.readouterr().err
    assert "42000/173000 step" in err and "s/s" not in err


def test_a_disabled_bar_is_none():
    assert _progress(10, "step", 0, False) is None
