"""Model predictive path integral control on the env's own compiled step (privileged)."""

from __future__ import annotations

import math

import numpy as np

from rover_gym.envs.rollout import Rollouts

from .base import Controller
from .lqr import LQRController


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class MPPIController(Controller):
    """Model predictive path integral control on the env's own compiled step: the bound.

    Privileged: it reads the env's full state and exact model, so its results bound what
    the physics allows a controller and the benchmark reports it apart. At every step it
    copies the rover's state into K rollouts (:class:`rover_gym.envs.rollout.Rollouts`),
    perturbs its plan of H actions, and moves the plan to the sequences' mean weighted by
    exp(-(S - S_min) / (lambda (S_med - S_min))), S a sequence's cost, so the weights do not
    depend on the cost's units; it applies the first action and shifts the plan.

    A step costs ``cross_track e^2 + heading e_psi^2 + speed ((ds/dt - V_ref)/V_ref)^2 +
    control_rate mean(da^2)``, ds/dt the progress rate; leaving the path costs ``failure``
    per remaining step. A horizon shorter than ``lookahead`` adds a terminal cost on the
    cross-track error projected to it. In slip steering each rollout step adds the ``lqr``'s
    path-error feedback on the differential (``feedback``), whose heading answers over tens
    of seconds; the design-notes page says why.

    Args:
        samples: K rollouts per step; horizon: H control periods each.
        temperature: lambda, > 0.
        noise: standard deviation of each action element's perturbation (one or per element).
        smoothing: AR(1) correlation of a perturbation between steps, in [0, 1).
        seed: of the perturbations, restarted at every episode start.
        cost_weights: overrides of :attr:`COST_WEIGHTS`.
        lookahead: the distance (m) a plan must see ahead (0: no terminal cost).
        feedback: close the rollouts on the path errors; default: on in slip steering only.
    """

    name = "mppi"
    privileged = True
    COST_WEIGHTS = {
        "cross_track": 400.0,  # 1/m^2: 5 cm costs 1
        "heading": 4.0,  # 1/rad^2: small, the rover crabs on slopes
        "speed": 25.0,  # 20% costs 1
        "control_rate": 10.0,
        "failure": 1000.0,
        "terminal": 8000.0,  # 1/m^2, at a horizon that reaches no distance at all
    }

    def __init__(
        self, env, samples: int = 512, horizon: int = 30, temperature: float = 0.1,
        noise=0.1, smoothing: float = 0.8, seed: int | None = 0,
        cost_weights: dict | None = None, lookahead: float = 1.0, feedback: bool | None = None,
        **kwargs,
    ):  # fmt: skip
        super().__init__(env, **kwargs)

        if feedback is None:
            feedback = self.mode == "slip"
        if not isinstance(feedback, (bool, np.bool_)):
            raise ValueError(f"feedback must be True, False or None, got {feedback!r}")
        if feedback and self.mode != "slip":
            raise ValueError("feedback acts on the differential: slip steering only")
        # the path-error gains of the lqr's Riccati solution (model knowledge, as the rest)
        self._lqr = LQRController(env) if feedback else None
        self.feedback = bool(feedback)

        if not (isinstance(lookahead, (int, float)) and math.isfinite(lookahead)
                and lookahead >= 0):  # fmt: skip
            raise ValueError(f"lookahead must be a non-negative distance (m), got {lookahead!r}")
        self.lookahead = float(lookahead)
        self.samples = _positive_int("samples", samples)
        self.horizon = _positive_int("horizon", horizon)
        if not (isinstance(temperature, (int, float)) and math.isfinite(temperature)):
            raise ValueError(f"temperature must be a positive number, got {temperature!r}")
        if temperature <= 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.temperature = float(temperature)
        noise = np.broadcast_to(np.asarray(noise, dtype=float), (self._action_size,)).copy()
        if not np.all(np.isfinite(noise) & (noise > 0)):
            raise ValueError(f"noise must be positive and finite, got {noise}")
        self.noise = noise
        if not (isinstance(smoothing, (int, float)) and 0.0 <= smoothing < 1.0):
            raise ValueError(f"smoothing must lie in [0, 1), got {smoothing!r}")
        self.smoothing = float(smoothing)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
            raise ValueError(f"seed must be an integer or None, got {seed!r}")
        self.seed = seed
        weights = dict(self.COST_WEIGHTS)
        unknown = set(cost_weights or {}) - set(weights)
        if unknown:
            raise ValueError(f"unknown cost_weights {sorted(unknown)}; known: {sorted(weights)}")
        weights.update(cost_weights or {})
        if not all(math.isfinite(w) and w >= 0 for w in weights.values()):
            raise ValueError(f"cost_weights must be non-negative, got {weights}")
        self.cost_weights = weights
        self._core = env.unwrapped.core
        self._rollouts = Rollouts(env, self.samples)
        self.reset()

    def reset(self) -> None:
        """Forget the plans and restart the perturbations' generator."""
        super().reset()
        self._rng = np.random.default_rng(self.seed)
        self._plans: dict[int, np.ndarray] = {}

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """Actions for the env's rovers (observations of shape (obs_dim,) or (N, obs_dim)
        of the env this controller was built on, in its row order)."""
        obs = np.asarray(obs)
        single = obs.ndim == 1
        n = 1 if single else obs.shape[0]
        if n != self._core.n:
            raise ValueError(f"mppi steps the env it was built on: {self._core.n} rovers, got {n}")
        if episode_start is not None and np.any(episode_start):
            starts = np.asarray(episode_start, dtype=bool).reshape(n)
            if starts.all():
                self.reset()
            for i in np.flatnonzero(starts):
                self._plans.pop(int(i), None)
        actions = np.stack([self.plan_step(i) for i in range(n)]).astype(np.float32)
        state = np.zeros((n, self.state_size))  # the plans are kept here, not in the state
        return (actions[0], state[0]) if single else (actions, state)

    def costs(
        self, result, actions: np.ndarray, previous: np.ndarray, progress: float, target: float
    ) -> np.ndarray:
        """The cost S (K,) of each rollout (see the class docstring) of ``actions`` (K, H, A)
        from a rover whose last action was ``previous`` (A,), at ``progress`` (m) along its
        path, with the target speed ``target`` (m/s)."""
        w = self.cost_weights
        k = actions.shape[0]
        rate = np.diff(result.progress, axis=1, prepend=np.full((k, 1), progress))
        rate /= self.params.control_dt
        step = (
            w["cross_track"] * result.cross_track**2
            + w["heading"] * result.heading_error**2
            + w["speed"] * ((rate - target) / target) ** 2
        )
        first = np.broadcast_to(previous, (actions.shape[0], 1, actions.shape[2]))
        change = np.diff(actions, axis=1, prepend=first)
        step += w["control_rate"] * np.mean(change**2, axis=2)
        ended = np.concatenate([np.zeros((k, 1), bool), result.terminated[:, :-1]], 1)
        failed = result.terminated & ~result.success
        step = np.where(ended, np.where(failed, w["failure"], 0.0), step)
        total = step.sum(axis=1)
        h = actions.shape[1]
        reach = self.lookahead - target * h * self.params.control_dt
        if w["terminal"] > 0 and reach > 0 and h > 1:  # the horizon falls short of lookahead
            e = result.cross_track
            slope = (e[:, -1] - e[:, -2]) / np.maximum(
                np.diff(result.progress[:, -2:], axis=1)[:, 0], 1e-6
            )
            ahead = e[:, -1] + reach * np.clip(slope, -1.0, 1.0)
            terminal = w["terminal"] * (reach / self.lookahead) * ahead**2
            total += np.where(result.terminated[:, -1], 0.0, terminal)
        return total

    def plan_step(self, row: int = 0) -> np.ndarray:
        """One MPPI iteration for rover ``row`` of the env: the action to apply now."""
        h, a = self.horizon, self._action_size
        plan = self._plans.get(row)
        if plan is None:
            plan = np.zeros((h, a))
        white = self._rng.standard_normal((self.samples, h, a))
        noise = np.empty_like(white)  # AR(1) in time: smooth perturbations, same variance
        noise[:, 0] = white[:, 0]
        c, root = self.smoothing, math.sqrt(1.0 - self.smoothing**2)
        for t in range(1, h):
            noise[:, t] = c * noise[:, t - 1] + root * white[:, t]
        noise *= self.noise
        noise[0] = 0.0  # the plan itself is one of the samples
        core = self._core
        feedback, correction = None, np.zeros(a)
        if self.feedback:
            gains = self._feedback_gains(row)
            errors = np.array(core.path_errors(row))
            feedback, correction = (gains, errors), gains @ errors
        actions = np.clip(plan[None] + noise, -1.0, 1.0)
        self._rollouts.load(core, row)
        result = self._rollouts.run(actions, feedback=feedback)
        cost = self.costs(
            result, result.actions, core.prev_action[row].copy(),
            float(core.progress[row]), float(core.target_speed[row]),
        )  # fmt: skip
        best = float(cost.min())
        spread = max(float(np.median(cost)) - best, 1e-12)
        weights = np.exp(-(cost - best) / (self.temperature * spread))
        plan = np.tensordot(weights / weights.sum(), actions, axes=1)
        self.last_plan = plan  # (H, A): the plan whose first action is applied now
        self._plans[row] = np.concatenate([plan[1:], plan[-1:]])
        return np.clip(plan[0] - correction, -1.0, 1.0)

    def _feedback_gains(self, row: int) -> np.ndarray:
        """(A, 2): the lqr's gains on the cross-track and heading errors, in differential
        action per m and per rad, at rover ``row``'s speed and its path's curvature there
        (the lqr's own floor at the start from rest)."""
        core, lqr = self._core, self._lqr
        speed = lqr.scheduled_speed(float(np.hypot(core.y[row, 3], core.y[row, 4])),
                                    float(core.target_speed[row]))  # fmt: skip
        kappa = float(core.paths.curvature[row, core.path_index[row]])
        gain = lqr._gain_at(speed, kappa)
        out = np.zeros((self._action_size, 2))
        out[1] = gain[2:4] / self.max_differential_force  # [drive, differential]
        return out
