"""rover_gym.compiling: the notice while the package compiles, and the compile record.

The compiles here are real numba compiles of fresh dispatchers (no cache) of package
functions and of a function of this test module; only the timer is replaced, by one the
test fires itself, so that "the compile outlasts the threshold" does not hang on timing.
"""

import io
import os
import subprocess
import sys

import numba
import pytest
from numba.core import event

from rover_gym import compiling, tasks


class _Timer:
    """A stand-in for threading.Timer that records its calls; ``fire_on_start``: the
    compile outlasts the threshold (the callback runs as soon as the timer starts)."""

    made: list

    def __init__(self, fire_on_start, made):
        self.fire_on_start, self.made = fire_on_start, made

    def __call__(self, after, callback, args):
        self.callback, self.args = callback, args
        self.started = self.cancelled = False
        self.made.append(self)
        return self

    def start(self):
        self.started = True
        if self.fire_on_start:
            self.callback(*self.args)

    def cancel(self):
        self.cancelled = True


def _fresh_compile(py_func, *args):
    """Compile ``py_func`` in a new dispatcher (nothing cached) and call it."""
    return numba.njit(py_func)(*args)


def _local(x):
    return x + 1.0


@pytest.fixture
def notice():
    def make(fire_on_start):
        made = []
        stream = io.StringIO()
        listener = compiling.CompileNotice(
            after=1.0, stream=stream, timer=_Timer(fire_on_start, made)
        )
        event.register("numba:compile", listener)
        listeners.append(listener)
        return listener, stream, made

    listeners = []
    yield make
    for listener in listeners:
        event.unregister("numba:compile", listener)


def test_a_long_compile_of_the_package_writes_the_notice_once(notice):
    listener, stream, made = notice(fire_on_start=True)
    assert _fresh_compile(tasks.wrap.py_func, 7.0) == pytest.approx(tasks.wrap(7.0))
    assert _fresh_compile(tasks.wrap.py_func, 1) == tasks.wrap(1)  # a second compile
    text = stream.getvalue()
    assert text == compiling.NOTICE.format(what="rover_gym.tasks") + "\n"
    assert len(made) == 1  # one timer: after the notice, later compiles start none
    assert listener.shown


def test_a_short_compile_says_nothing_and_cancels_its_timer(notice):
    listener, stream, made = notice(fire_on_start=False)
    _fresh_compile(tasks.wrap.py_func, 7.0)
    assert stream.getvalue() == ""
    assert [(t.started, t.cancelled) for t in made] == [(True, True)]
    assert not listener.shown


def test_a_compile_outside_the_package_starts_no_timer(notice):
    listener, stream, made = notice(fire_on_start=True)
    assert _fresh_compile(_local, 1.0) == 2.0
    assert made == [] and stream.getvalue() == ""


def test_the_record_nests_inclusive_and_exclusive_times():
    inner = numba.njit(tasks.wrap.py_func)

    def outer_py(x):
        return inner(x) * 2.0

    outer = numba.njit(outer_py)
    with compiling.CompileRecord() as record:
        outer(3.0)
    entries = {e.name: e for e in record.entries}
    top, nested = (
        entries["test_the_record_nests_inclusive_and_exclusive_times.<locals>.outer_py"],
        entries["wrap"],
    )
    assert (top.depth, nested.depth) == (0, 1)
    # the outer compile's time holds the inner one's: its exclusive time is what is left
    assert top.inclusive >= nested.inclusive > 0
    assert top.exclusive == pytest.approx(
        top.inclusive - sum(e.inclusive for e in record.entries if e.depth == 1)
    )
    assert record.total == pytest.approx(top.inclusive)
    assert [e.name for e in record.ours()] == ["wrap"]  # the package's own functions only


def test_the_environment_variable_silences_the_notice():
    code = (
        "import rover_gym.compiling as c, numba.core.event as e;"
        "print(c.install_notice() is None, c._installed is None)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "ROVER_GYM_COMPILE_NOTICE": "0"},
        capture_output=True,
        text=True,
        check=True,
    )
    assert run.stdout.split() == ["True", "True"]
    run = subprocess.run(
        [sys.executable, "-c", code],
        env={k: v for k, v in os.environ.items() if k != "ROVER_GYM_COMPILE_NOTICE"},
        capture_output=True,
        text=True,
        check=True,
    )
    assert run.stdout.split() == ["False", "False"]


@pytest.mark.slow
def test_a_cold_first_step_says_it_compiles_once_and_a_warm_one_says_nothing(tmp_path):
    # the real kernel from an empty cache folder: by default it compiles in a child process
    # while the env steps interpreted (the background notice, once); compiled in the
    # process (ROVER_GYM_BACKGROUND_COMPILE=0) the real timer's notice; a process after
    # either loads it all from that folder and says nothing
    code = (
        "import numpy as np, gymnasium as gym, rover_gym;"
        "env = gym.make('SlipSteerRover-v0'); env.reset(seed=0);"
        "env.step(np.zeros(2, np.float32));"
        "job = env.unwrapped.core.step_kernel.pending;"
        "job is not None and job.wait()"
    )
    env = {k: v for k, v in os.environ.items() if k != "ROVER_GYM_COMPILE_NOTICE"}
    env.pop("ROVER_GYM_BACKGROUND_COMPILE", None)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "background")

    def run(environ):
        return subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True,
                              text=True)  # fmt: skip

    runs = [run(env) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0]
    assert runs[0].stderr == compiling.BACKGROUND_NOTICE + "\n"
    assert runs[1].stderr == ""
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "in_process"), ROVER_GYM_BACKGROUND_COMPILE="0")
    runs = [run(env) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0]
    assert runs[0].stderr == compiling.NOTICE.format(what="the env kernel") + "\n"
    assert runs[1].stderr == ""
