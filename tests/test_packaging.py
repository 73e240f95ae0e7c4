"""What an installed rover_gym carries: a built wheel holds the packages, the files they read
at run time and the console scripts."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_wheel_carries_the_hyperparameter_files_and_the_commands(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "-w", str(tmp_path), str(ROOT)],
        check=True, capture_output=True, cwd=tmp_path,
    )  # fmt: skip
    (wheel,) = tmp_path.glob("rover_gym-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for algo in ("ppo", "sac", "td3"):  # rover-train reads them (agents.sb3_agents)
        assert f"agents/hyperparams/{algo}.yml" in names
    assert "rover_gym/envs/kernels/step.py" in names and "agents/training.py" in names
    (entry_points,) = [n for n in names if n.endswith("entry_points.txt")]
    scripts = zipfile.ZipFile(wheel).read(entry_points).decode()
    for line in (
        "rover-train = agents.training:main",
        "rover-steady = rover_gym.commands.steady:main",
        "rover-bench = benchmarks.steering:main",
        "rover-figures = rover_gym.analysis.figures:main",
    ):
        assert line in scripts
