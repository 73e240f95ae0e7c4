"""Stable-Baselines3 callbacks of the training runs (imports stable-baselines3)."""

from __future__ import annotations

from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

from rover_gym._io import atomic_write

from .sb3_agents import save_model_and_stats

__all__ = ["AtomicCheckpoint", "SaveStatsOnBest"]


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
