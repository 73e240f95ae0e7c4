"""Every command-line tool rejects bad arguments with exit status 2 and a one-line message,
before writing anything."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

TOOLS = [
    ["train.py"],
    ["-m", "benchmarks.steering"],
    ["-m", "benchmarks.throughput"],
    ["-m", "benchmarks.integrators"],
    ["-m", "benchmarks.physics"],
    ["-m", "benchmarks.tune"],
    ["-m", "benchmarks.animate"],
    ["-m", "rover_gym.analysis.figures"],
    ["-m", "rover_gym.commands.steady"],
]


def _run(tool, *args, cwd=ROOT, env=None):
    return subprocess.run(
        [sys.executable, *tool, *args], cwd=cwd, env=env, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip


@pytest.mark.parametrize("tool", TOOLS, ids=lambda t: t[-1])
def test_unknown_option_exits_2_with_one_line(tool, tmp_path):
    # run from an empty folder (train.py by its path), so a partial output would show there
    path = [str(ROOT / tool[0])] if tool[0].endswith(".py") else tool
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    out = _run(path, "--no-such-option", cwd=tmp_path, env=env)
    assert out.returncode == 2, out.stderr
    assert out.stderr.count("\n") == 1 and "error: unrecognized arguments" in out.stderr
    assert out.stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "args",
    [
        ["--candidates", "no_such_candidate"],
        ["--seeds", "0,x"],
        ["--seed", "1", "--seeds", "0,1"],
        ["--algo", "a2c"],
        ["--env", "NoSuchRover-v0"],
    ],
)
def test_tune_bad_values_exit_2_with_one_line(args):
    out = _run(["-m", "benchmarks.tune"], *args)
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert out.stderr.startswith("python -m benchmarks.tune: error:")


JSON_TOOLS = ["benchmarks.physics", "benchmarks.throughput", "benchmarks.integrators"]


@pytest.mark.parametrize("tool", JSON_TOOLS)
@pytest.mark.parametrize("where", ["missing_folder", "a_folder"])
def test_json_output_that_cannot_be_written_is_rejected_before_measuring(tool, where, tmp_path):
    # the measurements take minutes: a --json path in a folder that does not exist (or a
    # path that is a folder) must fail at once, exit 2, one line, nothing written
    path = tmp_path / "no_such_folder" / "out.json" if where == "missing_folder" else tmp_path
    out = _run(["-m", tool], "--json", str(path))
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert out.stderr.startswith(f"python -m {tool}: error: --json")
    assert out.stdout == "" and list(tmp_path.iterdir()) == []


FOLDER_TOOLS = [
    (["-m", "benchmarks.steering", "--quick"], "--out"),
    (["-m", "benchmarks.animate"], "--out"),
    (["-m", "rover_gym.analysis.figures", "--only", "5"], "--out"),
    (["-m", "benchmarks.tune", "--env", "SlipSteerRover-v0", "--candidates", "base_1M"], "--out"),
    (["train.py", "--timesteps", "64"], "--output"),
]


@pytest.mark.parametrize(
    "tool, option", FOLDER_TOOLS, ids=lambda t: t[1] if isinstance(t, list) else t
)
def test_an_output_folder_that_cannot_be_made_is_rejected_before_the_work(tool, option, tmp_path):
    # a folder under a regular file cannot be made (root included): exit 2, one line, at
    # once rather than a traceback after the work; the file is left as it was
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    out = _run(tool, option, str(blocker / "out"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert f"error: {option} {blocker / 'out'}: cannot make the folder" in out.stderr
    assert blocker.read_text() == "x" and [p.name for p in tmp_path.iterdir()] == ["a_file"]


def test_table_to_tees_the_printed_table_into_a_code_block(tmp_path, capsys):
    """``--table`` of the benchmarks: what the block prints still reaches stdout, and the
    same text lands in the file as one Markdown code block; a block that fails writes no
    file (nothing half-written)."""
    from rover_gym.commands.cli import table_to

    target = tmp_path / "table.md"
    with table_to(target):
        print("(a) step  20.6 us")
        print("(b) vector 0.25 M")
    assert capsys.readouterr().out == "(a) step  20.6 us\n(b) vector 0.25 M\n"
    assert target.read_text() == "```\n(a) step  20.6 us\n(b) vector 0.25 M\n```\n"
    failed = tmp_path / "failed.md"
    with pytest.raises(RuntimeError):
        with table_to(failed):
            print("partial")
            raise RuntimeError("measurement failed")
    assert not failed.exists()
    with table_to(None):
        print("plain")
    assert capsys.readouterr().out.endswith("plain\n")
