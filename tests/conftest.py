"""Test-wide settings: commands that record laps (eval, reference, drive) write into a lap store of
the test session's own, never into the user's (~/.local/share/pixelracer/laps.sqlite)."""
import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_lap_store(tmp_path_factory):
    import os
    previous = os.environ.get("XDG_DATA_HOME")
    os.environ["XDG_DATA_HOME"] = str(tmp_path_factory.mktemp("xdg_data"))
    yield
    if previous is None:
        os.environ.pop("XDG_DATA_HOME", None)
    else:
        os.environ["XDG_DATA_HOME"] = previous
