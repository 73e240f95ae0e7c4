"""Stable-Baselines3 callbacks of the training runs (imports stable-baselines3)."""

from __future__ import annotations

import signal
import threading
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

from rover_gym.files import atomic_write

from .sb3_agents import save_model_and_stats

__all__ = ["AtomicCheckpoint", "CtrlCStops", "SaveStatsOnBest"]


class AtomicCheckpoint(BaseCallback):
    """Every ``every`` steps, save the model and the VecNormalize statistics atomically as
    ``checkpoint.zip`` / ``checkpoint_vecnormalize.pkl`` in ``folder``."""

    def __init__(self, folder, every: int):
        super().__init__()
        self.folder = Path(folder)
        self.every = max(int(every), 1)
        self._last = 0

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last >= self.every:
            self._last = self.num_timesteps
            save_model_and_stats(self.model, self.folder, "checkpoint")
        return True


class SaveStatsOnBest(BaseCallback):
    """For EvalCallback's ``callback_on_new_best``: saves the VecNormalize statistics beside
    its ``best_model.zip`` (atomically)."""

    def __init__(self, folder):
        super().__init__()
        self.folder = Path(folder)

    def _on_step(self) -> bool:
        env = self.model.get_env()
        if hasattr(env, "obs_rms"):
            atomic_write(self.folder / "best_model_vecnormalize.pkl", lambda p: env.save(p))
        return True


class CtrlCStops(BaseCallback):
    """Inside ``with`` it, a first Ctrl-C ends training at the next env step, where the
    model, its buffers and the VecNormalize statistics are consistent (``requested`` then
    says so); a second raises KeyboardInterrupt at once, as Python does.

    A KeyboardInterrupt raised wherever the signal lands can leave a half-done update
    behind (an optimizer step, a VecNormalize update), and code that catches exceptions on
    its way, as numba's argument unboxing does, may turn it into another. The handler is
    installed only in the main thread and only over Python's default one (a SIGINT that is
    ignored, or handled by the program, stays so); it is restored on leaving the block."""

    def __init__(self):
        super().__init__()
        self.requested = False
        self._installed = False

    def __enter__(self):
        self.requested = False
        self._installed = (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler
        )
        if self._installed:
            signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc_info):
        if self._installed and signal.getsignal(signal.SIGINT) == self._handle:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        self._installed = False
        return False

    def _handle(self, signum, frame):
        # nothing printed here: the handler may run in the middle of a write to the stream
        self.requested = True
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second one: at once

    def _on_step(self) -> bool:
        return not self.requested
