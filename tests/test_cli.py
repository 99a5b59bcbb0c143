"""The command line: `pixelracer info` and `pixelracer bench sim` from an installed package."""
import json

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
