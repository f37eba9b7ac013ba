"""The README's library examples run as written."""

import re
from pathlib import Path

import pytest

README = (Path(__file__).parents[1] / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


def test_the_readme_has_its_examples():
    assert any("BrakingEnv" in b for b in BLOCKS) and any("gym.make" in b for b in BLOCKS)


def test_environment_example_runs():
    block = next(b for b in BLOCKS if "BrakingEnv" in b)
    scope = {}
    exec(block, scope)
    assert scope["info"]["stop_distance_m"] > scope["env"].bound.distance


def test_gymnasium_example_runs_a_policy_to_the_stop():
    pytest.importorskip("gymnasium")
    block = next(b for b in BLOCKS if "gym.make" in b)
    assert len(block.strip().splitlines()) == 5
    scope = {}
    exec(block, scope)
    assert scope["terminated"] and scope["info"]["stop_distance_m"] > 0
