"""Shared fixtures: the `biped` command (to compare with), the repository's files."""

import json
import os
import pathlib
import subprocess

import pytest

import biped

REPO = pathlib.Path(__file__).resolve().parents[2]


def _cli_path() -> pathlib.Path:
    given = os.environ.get("BIPED_CLI")
    if given:
        return pathlib.Path(given)
    for profile in ("debug", "release"):
        candidate = REPO / "target" / profile / "biped"
        if candidate.exists():
            return candidate
    raise RuntimeError("no `biped` binary to compare with: run `cargo test` (its process tests build target/debug/biped) or set BIPED_CLI")


@pytest.fixture(scope="session")
def cli():
    """Runs `biped ARGS... --json` and returns the JSON it printed."""
    path = _cli_path()

    def run(*args: str) -> dict:
        done = subprocess.run([str(path), *args, "--json"], capture_output=True, text=True, timeout=300, cwd=REPO)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout.strip().splitlines()[-1])

    return run


@pytest.fixture(scope="session")
def three_link():
    return biped.Robot("three_link")


@pytest.fixture(scope="session")
def gait_path():
    return REPO / "model" / "gaits" / "three_link_walking.json"


@pytest.fixture(scope="session")
def designed(three_link):
    """The three-link's energy-optimal gait at 0.8 m/s from its built-in problem."""
    return biped.design(three_link, speed=0.8)
