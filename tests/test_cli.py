"""The command line: `pixelracer info` and `pixelracer bench sim` from an installed package."""
import json
import os
import subprocess
import sys

import pytest

from pixelracer.cli import main


def test_info_lists_everything(capsys):
    assert main(["info", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {t["name"] for t in data["tracks"]} >= {"oval", "skidpad"}
    assert {c["name"] for c in data["cars"]} >= {"ferrari_330_p4", "nismo_400r", "alfa_romeo_4c"}
    assert set(data["scenarios"]) == {"monza", "tokyo", "spa"}
    assert main(["info"]) == 0
    assert "SCENARIOS" in capsys.readouterr().out


def test_bench_sim_prints_json(capsys):
    assert main(["bench", "sim", "--track", "oval", "--batch", "8", "--seconds", "0.3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["car_steps_per_s"] > 0 and data["single_car_steps_per_s"] > 0
    assert data["machine"]["cores"] >= 1
    assert data["machine"]["cpu"] and data["machine"]["arch"]  # the CPU model names the machine


def test_unknown_track_is_a_clear_cli_error(capsys):
    assert main(["bench", "sim", "--track", "nowhere", "--seconds", "0.1"]) == 2
    assert "unknown track 'nowhere'" in capsys.readouterr().err


def test_idle_threads_sleep_for_evaluations_not_for_training(monkeypatch):
    import sys as _sys
    from pixelracer.cli import quiet_idle_threads
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    monkeypatch.delitem(_sys.modules, "torch")          # as in a fresh `pixelracer` process
    assert not quiet_idle_threads(["train", "--epochs", "1"]) and "OMP_WAIT_POLICY" not in os.environ
    assert not quiet_idle_threads(["bench", "learner"]) and not quiet_idle_threads([])
    assert quiet_idle_threads(["eval", "--checkpoint", "x.pt"]) and os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")      # the caller's choice wins
    assert not quiet_idle_threads(["select", "--run", "r"]) and os.environ["OMP_WAIT_POLICY"] == "ACTIVE"


@pytest.mark.parametrize("command, spin", [("eval", "0"), ("train", "300000")])
def test_the_wait_policy_reaches_torchs_openmp(command, spin):
    """libgomp's own report of its settings (OMP_DISPLAY_ENV): no spinning for an evaluation."""
    code = f"from pixelracer.cli import quiet_idle_threads; quiet_idle_threads([{command!r}]); import torch"
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OMP_DISPLAY_ENV": "VERBOSE"},
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    if "GOMP_SPINCOUNT" not in out.stderr:
        pytest.skip("torch's OpenMP runtime is not libgomp")
    assert f"GOMP_SPINCOUNT = '{spin}'" in out.stderr
