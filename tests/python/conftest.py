"""Fixtures for the Python API tests (ctest runs them with PYTHONPATH=<build>/python and
RELOC_BUILD_DIR=<build>), made once per pytest run."""
import pytest

from helpers import run_tool


@pytest.fixture(scope="session")
def town(tmp_path_factory):
    """A small demo-preset town (one test drive of 3 scans) and random tiny bundles for it."""
    d = tmp_path_factory.mktemp("town")
    run_tool("tools/model/reloc_model", "init", "--profile", "tiny", "--out", d / "models", "--scene", "town",
             "--seed", "1", log=d / "init.log")
    run_tool("tools/sim/reloc_sim", "generate", "--preset", "demo", "--seed", "1", "--train", "0", "--test", "1",
             "--scans", "3", "--out", d / "data", log=d / "sim.log")
    return {"dir": d, "backbone": d / "models/backbone.safetensors", "scene": d / "models/town.safetensors",
            "data": d / "data"}
