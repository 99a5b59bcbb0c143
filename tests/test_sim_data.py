"""Car and tyre data files: every shipped one loads with plausible figures; bad files are clear errors."""
import copy
from pathlib import Path

import pytest
import yaml

from pixelracer.sim import DataFileError, UnknownNameError, World, car_names, load_car, load_track, load_tyre, tyre_names
from pixelracer.sim.car import parse_car

PAPER_CARS = {  # name: (mass kg, power PS) as published (FACTS.md)
    "ferrari_330_p4": (792, 455), "nismo_400r": (1550, 400), "alfa_romeo_4c": (940, 240),
    "porsche_959": (1450, 450), "peugeot_205_t16_evo2": (910, 455), "dodge_viper_gts": (1569, 454),
    "lamborghini_countach_25th": (1490, 455),
}


def test_all_paper_cars_ship_with_their_published_figures():
    assert set(PAPER_CARS) <= set(car_names())
    for name, (mass, ps) in PAPER_CARS.items():
        car = load_car(name)
        assert car.mass == pytest.approx(mass, rel=0.01)
        assert car.summary()["power_ps"] == pytest.approx(ps, rel=0.03), name
        assert car.estimates, f"{name} must list its estimated fields"


def test_tyre_compounds_peak_friction_ranges():
    assert {"racing_soft", "sport_soft", "sport_medium"} <= set(tyre_names())
    assert 1.5 <= load_tyre("racing_soft").mu <= 1.7
    # the sport compounds are calibrated to GT7's lap times (Spa: sport medium; Tokyo: sport soft),
    # not to road tyres (docs/cars.md, 'Real car or GT7')
    assert 1.4 <= load_tyre("sport_soft").mu <= 1.55
    assert 1.3 <= load_tyre("sport_medium").mu <= 1.5


def test_tyre_compounds_keep_gt7s_grip_order():
    order = ["racing_soft", "racing_medium", "sport_soft", "sport_medium", "comfort_medium"]
    mus = [load_tyre(name).mu for name in order]
    assert mus == sorted(mus, reverse=True) and len(set(mus)) == len(mus), dict(zip(order, mus))


def test_magic_formula_peaks_at_the_declared_slip():
    import numpy as np
    from pixelracer.sim.dynamics import magic_formula
    t = load_tyre("sport_medium")
    rho = np.linspace(0.01, 3, 3000)
    f = np.array([magic_formula(r, t.B, t.C, t.E) for r in rho])
    assert rho[f.argmax()] == pytest.approx(1.0, abs=0.01)
    assert f.max() == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("kind,name", [("track", "nurburgring"), ("car", "batmobile"), ("tyre", "wet_extreme")])
def test_unknown_names_list_what_is_allowed(kind, name):
    loader = {"track": load_track, "car": load_car, "tyre": load_tyre}[kind]
    with pytest.raises(UnknownNameError) as err:
        loader(name)
    assert name in str(err.value) and "allowed:" in str(err.value)
    with pytest.raises(UnknownNameError):
        World("oval" if kind != "track" else name, "alfa_romeo_4c" if kind != "car" else name,
              "sport_medium" if kind != "tyre" else name)


def _raw(name="alfa_romeo_4c"):
    return copy.deepcopy(load_car(name).raw)


@pytest.mark.parametrize("edit,field", [
    (lambda d: d.pop("mass_kg"), "mass_kg"),
    (lambda d: d.__setitem__("mass_kg", -5), "mass_kg"),
    (lambda d: d["engine"].__setitem__("torque_curve", [[1000, 100]]), "engine.torque_curve"),
    (lambda d: d["gearbox"].__setitem__("ratios", [1.0, 2.0]), "gearbox.ratios"),
    (lambda d: d["drivetrain"].__setitem__("layout", "4WD"), "drivetrain.layout"),
    (lambda d: d["aero"].__setitem__("cda_m2", float("nan")), "aero.cda_m2"),
    (lambda d: d["brakes"].__setitem__("abs", "yes"), "brakes.abs"),
])
def test_malformed_car_names_the_field(edit, field):
    raw = _raw()
    edit(raw)
    with pytest.raises(DataFileError) as err:
        parse_car(raw, "broken", "cars/broken.yaml")
    assert err.value.field == field
    assert "cars/broken.yaml" in str(err.value)


def test_car_file_by_path(tmp_path):
    raw = _raw()
    raw["mass_kg"] = 1000
    path = tmp_path / "heavier_4c.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert load_car(str(path)).mass == 1000
    path.write_text("mass_kg: [oops")
    with pytest.raises(DataFileError, match="not valid YAML"):
        load_car(str(path))


def test_tyre_file_by_path(tmp_path):
    fixture = Path(__file__).parent / "data" / "road_sport_medium.yaml"     # the learning tests' tyre
    assert load_tyre(str(fixture)).mu == 1.2
    own = dict(yaml.safe_load(fixture.read_text()), mu=1.1)
    path = tmp_path / "my_tyre.yaml"
    path.write_text(yaml.safe_dump(own))
    tyre = load_tyre(str(path))
    assert tyre.name == "my_tyre" and tyre.mu == 1.1
    path.write_text(yaml.safe_dump(dict(own, mu=9.0)))
    with pytest.raises(DataFileError, match="my_tyre.yaml.*mu"):
        load_tyre(str(path))
    with pytest.raises(UnknownNameError, match="sport_medium"):
        load_tyre(str(tmp_path / "missing.yaml"))
