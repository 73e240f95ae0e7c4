"""Optuna studies for the tuning of the SB3 agents (the engine behind ``benchmarks.tune``).

The conventions are rl-baselines3-zoo's: one study per (env id, algorithm) in a storage many
workers share, a documented search space, the trials trained by ``train.py`` and pruned on
intermediate results. What this module adds is what a shared storage needs to count right:

- **Exactly N trials.** The worker that creates the study queues N trials at once (the named
  candidates first, with their values, then empty ones the sampler fills when they start) and
  records N; every worker then only *pops* queued trials (Optuna's atomic WAITING -> RUNNING
  claim), so two workers can neither run one trial twice nor start an N+1-th. A later call
  with a larger ``--n-trials`` queues the difference.
- **Killed workers.** A running trial records a heartbeat (a user attribute, every
  ``heartbeat`` seconds, from a thread). A worker that finds a trial whose heartbeat is older
  than ``STALE_AFTER`` heartbeats marks it FAIL (``stale: True``) and queues a retry with the
  same values (``retry_of``), so the study still completes N trials and the killed one shows
  as failed, not lost. A worker leaves only when no trial is queued or running.
- **One study, one meaning.** The study records its env id, algorithm, budget and seeds; a
  worker started with others is refused before any training.

The value a trial minimises is, averaged over its seeds, ``(1 - completed) + RMS
cross-track error (m)`` of the agent on the *training* paths of ``train.py``'s evaluation (an
uncompleted path costs as much as a metre of error); the held-out paths are recorded as
user attributes and never ranked on. After each seed the running mean is reported, so the
median pruner stops a trial whose first seeds are worse than the median of the others'.
"""

from __future__ import annotations

import copy
import math
import os
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import yaml

from benchmarks.runs import CODE_ROOT, agent_rows, die_with_parent, train_command
from rover_gym.files import write_text

STALE_AFTER = 3.0  # heartbeats without news after which a running trial counts as dead
READY_TIMEOUT = 120.0  # s a joining worker waits for the creator to queue the trials

__all__ = [
    "SEARCH_SPACES",
    "suggest",
    "entry_from_params",
    "params_of_entry",
    "make_storage",
    "open_study",
    "run_worker",
    "fail_stale_trials",
    "trial_runner",
    "trials_table",
    "best_entry",
    "StudyMismatch",
]


class StudyMismatch(ValueError):
    """The study exists with another env id, algorithm, budget or seeds."""


# The search space: name -> ("float_log", low, high) or ("categorical", choices). The reward
# weights are those that mattered in the candidates (cross-track, control rate).
_SHARED = {
    "gamma": ("categorical", [0.98, 0.99, 0.995]),
    "net_width": ("categorical", [64, 128, 256]),
    "cross_track_weight": ("categorical", [1.0, 2.0, 4.0, 8.0]),
}
SEARCH_SPACES = {
    "ppo": {
        "learning_rate": ("float_log", 1e-5, 1e-3),
        "n_steps": ("categorical", [128, 256, 512]),
        "batch_size": ("categorical", [256, 512, 1024]),
        "n_epochs": ("categorical", [5, 10, 20]),
        "gae_lambda": ("categorical", [0.9, 0.95, 0.98]),
        "ent_coef": ("categorical", [0.0, 1e-4, 1e-3, 1e-2]),
        **_SHARED,
        "control_rate_weight": ("categorical", [0.1, 0.3, 1.0]),
        # "random": a target speed drawn per episode over the benchmark's speeds, observed
        "target_speed": ("categorical", ["fixed", "random"]),
    },
    "sac": {
        "learning_rate": ("float_log", 1e-4, 3e-3),
        "batch_size": ("categorical", [128, 256, 512]),
        "tau": ("categorical", [0.005, 0.01, 0.02]),
        **_SHARED,
        "norm_reward": ("categorical", [True, False]),
    },
}
SEARCH_SPACES["td3"] = SEARCH_SPACES["sac"]
_DEFAULT_WEIGHTS = {"cross_track": 1.0, "control_rate": 0.1}
SPEED_RANGE = [0.2, 2.5]  # m/s: target_speed="random" draws from it per episode
SB3_DEFAULTS = {"tau": 0.005}  # the value an entry without the key trains with


def suggest(trial, algo: str, budgets: list[int] | None = None) -> dict:
    """The trial's values of the search space (and of the budget ``n_timesteps`` when
    ``budgets`` offers more than one)."""
    out = {}
    for name, spec in SEARCH_SPACES[algo].items():
        if spec[0] == "float_log":
            out[name] = trial.suggest_float(name, spec[1], spec[2], log=True)
        else:
            out[name] = trial.suggest_categorical(name, spec[1])
    if budgets and len(budgets) > 1:
        out["n_timesteps"] = trial.suggest_categorical("n_timesteps", budgets)
    return out


def entry_from_params(base: dict, params: dict, algo: str, n_timesteps: int) -> dict:
    """The hyperparameter entry (as in ``agents/hyperparams/<algo>.yml``) of the values
    ``params`` over the untuned ``base``."""
    entry = copy.deepcopy(base)
    entry["n_timesteps"] = int(params.get("n_timesteps", n_timesteps))
    policy_kwargs = dict(entry.get("policy_kwargs") or {})
    policy_kwargs["net_arch"] = [int(params["net_width"])] * 2
    entry["policy_kwargs"] = policy_kwargs
    env_kwargs = dict(entry.get("env_kwargs") or {})
    weights = dict(env_kwargs.get("reward_weights") or {})
    weights["cross_track"] = float(params["cross_track_weight"])
    if algo == "ppo":
        entry["learning_rate"] = f"lin_{params['learning_rate']:.6g}"
        for key in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef"):
            entry[key] = params[key]
        weights["control_rate"] = float(params["control_rate_weight"])
        if params["target_speed"] == "random":
            env_kwargs["target_speed_range"] = list(SPEED_RANGE)
        else:
            env_kwargs.pop("target_speed_range", None)
    else:
        entry["learning_rate"] = float(params["learning_rate"])
        for key in ("batch_size", "gamma", "tau"):
            entry[key] = params[key]
        entry["normalize"] = (
            True if params["norm_reward"] else {"norm_obs": True, "norm_reward": False}
        )
    env_kwargs["reward_weights"] = weights
    entry["env_kwargs"] = env_kwargs
    return entry


def _learning_rate(value) -> float:
    if isinstance(value, str):
        return float(value.split("_", 1)[1]) if "_" in value else float(value)
    return float(value)


def params_of_entry(entry: dict, algo: str, budgets: list[int] | None = None) -> dict | None:
    """The search-space values of a hyperparameter entry (a named candidate), or None where
    a value lies outside the space."""
    weights = {**_DEFAULT_WEIGHTS, **(entry.get("env_kwargs") or {}).get("reward_weights", {})}
    net = (entry.get("policy_kwargs") or {}).get("net_arch", [64, 64])
    if not (isinstance(net, list) and len(set(net)) == 1):
        return None
    values = {
        "learning_rate": _learning_rate(entry["learning_rate"]),
        "net_width": int(net[0]),
        "cross_track_weight": float(weights["cross_track"]),
    }
    if algo == "ppo":
        for key in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef"):
            values[key] = entry[key]
        values["control_rate_weight"] = float(weights["control_rate"])
        speeds = (entry.get("env_kwargs") or {}).get("target_speed_range")
        if speeds is not None and list(speeds) != SPEED_RANGE:
            return None
        values["target_speed"] = "fixed" if speeds is None else "random"
    else:
        for key in ("batch_size", "gamma", "tau"):
            values[key] = entry.get(key, SB3_DEFAULTS.get(key))
        norm = entry.get("normalize", False)
        values["norm_reward"] = bool(norm if not isinstance(norm, dict) else norm.get(
            "norm_reward", True))  # fmt: skip
    for name, spec in SEARCH_SPACES[algo].items():
        value = values[name]
        if spec[0] == "float_log" and not spec[1] <= value <= spec[2]:
            return None
        if spec[0] == "categorical" and value not in spec[1]:
            return None
    if budgets and len(budgets) > 1:
        if entry["n_timesteps"] not in budgets:
            return None
        values["n_timesteps"] = int(entry["n_timesteps"])
    return values


# ---------------------------------------------------------------- storage and study


def make_storage(spec: str):
    """A journal file (a path) or an RDB storage (an SQLAlchemy URL such as
    ``postgresql://user@host/db`` or ``sqlite:///study.db``). Raises ValueError naming the
    problem when it cannot be opened or reached."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if "://" in spec:
        for attempt in range(5):
            try:
                return optuna.storages.RDBStorage(spec)
            except Exception as exc:  # SQLAlchemy's errors: the driver, the host, the login
                text = str(exc).strip()
                # workers that open a fresh database together race to create its tables:
                # the loser sees the winner's (a unique violation) and tries again
                if attempt < 4 and ("UniqueViolation" in text or "already exists" in text):
                    time.sleep(0.5 + attempt)
                    continue
                first = text.splitlines()[0] if text else type(exc).__name__
                raise ValueError(f"cannot open storage {spec}: {first}") from None
    path = Path(spec)
    if not path.parent.is_dir():
        raise ValueError(f"storage {spec}: folder {path.parent} does not exist")
    return JournalStorage(JournalFileBackend(str(path)))


def open_study(
    storage, name: str, meta: dict, n_trials: int, candidates: dict[str, dict],
    sampler=None, pruner=None, log: Callable = print,
):  # fmt: skip
    """Create the study (and queue its ``n_trials`` trials, ``candidates`` first) or join it.
    ``meta`` (env id, algorithm, budget, seeds) must equal the study's, else
    :class:`StudyMismatch`. Returns the study."""
    import optuna

    try:
        study = optuna.create_study(
            study_name=name, storage=storage, sampler=sampler, pruner=pruner,
            direction="minimize", load_if_exists=False,
        )  # fmt: skip
        for key, value in meta.items():
            study.set_user_attr(key, value)
        queued = 0
        for cname, values in list(candidates.items())[:n_trials]:
            study.enqueue_trial(values, user_attrs={"candidate": cname})
            queued += 1
        for _ in range(n_trials - queued):
            study.enqueue_trial({})
        study.set_user_attr("n_trials", n_trials)
        log(f"created study {name}: {n_trials} trials queued ({queued} named candidates)")
        return study
    except optuna.exceptions.DuplicatedStudyError:
        pass
    study = optuna.load_study(study_name=name, storage=storage, sampler=sampler, pruner=pruner)
    deadline = time.monotonic() + READY_TIMEOUT
    while "n_trials" not in study.user_attrs:  # the creator is still queueing
        if time.monotonic() > deadline:
            raise StudyMismatch(f"study {name} has no queued trials (its creator stopped?)")
        time.sleep(0.2)
    attrs = study.user_attrs
    other = {k: attrs.get(k) for k in meta if attrs.get(k) != meta[k]}
    if other:
        raise StudyMismatch(
            f"study {name} exists with {', '.join(f'{k}={v!r}' for k, v in other.items())}; "
            f"this run has {', '.join(f'{k}={meta[k]!r}' for k in other)}: give another "
            "--study-name"
        )
    if n_trials > attrs["n_trials"]:
        for _ in range(n_trials - attrs["n_trials"]):
            study.enqueue_trial({})
        study.set_user_attr("n_trials", n_trials)
        log(f"study {name}: {n_trials - attrs['n_trials']} more trials queued")
    return study


class _Heartbeat:
    """Record ``heartbeat`` (the time) on a running trial every ``interval`` seconds, from a
    thread, until the block ends."""

    def __init__(self, study, trial_id: int, interval: float):
        self.study, self.trial_id, self.interval = study, trial_id, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True)

    def _beat(self):
        while not self._stop.wait(self.interval):
            try:
                self.study._storage.set_trial_user_attr(self.trial_id, "heartbeat", time.time())
            except Exception:  # the trial finished meanwhile
                return

    def __enter__(self):
        self.study._storage.set_trial_user_attr(self.trial_id, "heartbeat", time.time())
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        return False


def fail_stale_trials(study, heartbeat: float, log: Callable = print) -> list[int]:
    """Mark FAIL the running trials whose heartbeat is older than ``STALE_AFTER`` heartbeats
    and queue a retry of each with the same values; returns the numbers failed here."""
    from optuna.trial import TrialState

    now, failed = time.time(), []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        beat = t.user_attrs.get("heartbeat")
        if beat is None or now - beat <= STALE_AFTER * heartbeat:
            continue
        try:
            study._storage.set_trial_user_attr(t._trial_id, "stale", True)
            study.tell(t.number, state=TrialState.FAIL)
        except Exception:  # another worker failed it first
            continue
        retried = {x.user_attrs.get("retry_of") for x in study.get_trials(deepcopy=False)}
        if t.number not in retried:
            attrs = {"retry_of": t.number}
            if "candidate" in t.user_attrs:
                attrs["candidate"] = t.user_attrs["candidate"]
            study.enqueue_trial(dict(t.params), user_attrs=attrs)
        failed.append(t.number)
        log(
            f"trial {t.number}: no heartbeat for {now - beat:.0f} s, marked failed and queued again"
        )
    return failed


def run_worker(study, run_trial: Callable, heartbeat: float = 30.0, log: Callable = print) -> int:
    """Run queued trials until none is queued or running; returns how many this worker ran.
    ``run_trial(trial)`` returns the value, or raises ``optuna.TrialPruned``."""
    import optuna
    from optuna.trial import TrialState

    ran = 0
    while True:
        fail_stale_trials(study, heartbeat, log)
        trial_id = study._pop_waiting_trial_id()  # the atomic claim of a queued trial
        if trial_id is None:
            if study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
                time.sleep(min(heartbeat, 5.0) / 2)  # others' trials may die and come back
                continue
            return ran
        trial = optuna.Trial(study, trial_id)
        value, state = None, TrialState.COMPLETE
        try:
            with _Heartbeat(study, trial_id, heartbeat):
                value = run_trial(trial)
        except optuna.TrialPruned:
            state = TrialState.PRUNED
        except KeyboardInterrupt:
            study.tell(trial, state=TrialState.FAIL)
            raise
        except Exception as exc:  # a failed training: recorded, not retried
            log(f"trial {trial.number} failed: {exc}")
            state = TrialState.FAIL
        if state == TrialState.COMPLETE:
            study.tell(trial, value)
        else:
            study.tell(trial, state=state)
        ran += 1
        log(f"trial {trial.number}: {state.name.lower()}" + (
            f", value {value:.4f}" if value is not None else ""))  # fmt: skip


# ---------------------------------------------------------------- the trials themselves


def trial_runner(
    env_id: str, algo: str, base: dict, n_timesteps: int, budgets: list[int] | None,
    seeds: list[int], out: Path, eval_episodes: int = 10,
) -> Callable:  # fmt: skip
    """``run_trial(trial)`` for :func:`run_worker`: the trial's entry written to
    ``out/trial_<n>/hyperparams.yml``, trained by ``train.py`` with each seed into
    ``out/trial_<n>/seed_<s>``, evaluated on the training and held-out paths (agent only)."""
    import optuna

    def run_trial(trial) -> float:
        params = suggest(trial, algo, budgets)
        entry = entry_from_params(base, params, algo, n_timesteps)
        folder = out / f"trial_{trial.number:04d}"
        folder.mkdir(parents=True, exist_ok=True)
        hp_file = folder / "hyperparams.yml"

        write_text(hp_file, yaml.safe_dump({env_id: entry}, sort_keys=False))
        scores = []
        for step, seed in enumerate(seeds):
            run_dir = folder / f"seed_{seed}"
            cmd = train_command(
                env_id, algo, seed, "--hyperparams", hp_file, "--output", run_dir,
                "--eval-episodes", eval_episodes, "--eval-agent-only", "--no-progress",
                "--eval-every", 10**12,  # no periodic evaluation: the trial evaluates
            )  # fmt: skip
            with open(folder / f"seed_{seed}.log", "w") as logfile:
                done = subprocess.run(
                    cmd, cwd=CODE_ROOT, stdout=logfile, stderr=subprocess.STDOUT,
                    preexec_fn=die_with_parent if os.name == "posix" else None,
                )  # fmt: skip
            if done.returncode != 0:
                raise RuntimeError(f"train.py exited {done.returncode}: see {logfile.name}")
            rows = agent_rows(run_dir)
            train, held = rows["training paths"], rows["held-out paths"]
            score = (1.0 - float(train["completed"])) + float(train["rms_cross_track"])
            scores.append(score)
            trial.set_user_attr(f"seed_{seed}", {
                "train_completed": float(train["completed"]),
                "train_rms_e": float(train["rms_cross_track"]),
                "heldout_completed": float(held["completed"]),
                "heldout_rms_e": float(held["rms_cross_track"]),
            })  # fmt: skip
            trial.report(sum(scores) / len(scores), step)
            if step + 1 < len(seeds) and trial.should_prune():
                raise optuna.TrialPruned()
        return sum(scores) / len(scores)

    return run_trial


def trials_table(study) -> list[dict]:
    """One row per trial: number, state, value, candidate or retry, values, and the mean
    training and held-out metrics over its seeds."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        seeds = [v for k, v in t.user_attrs.items() if k.startswith("seed_")]
        row = {
            "number": t.number, "state": t.state.name,
            "value": t.value if t.value is not None else math.nan,
            "candidate": t.user_attrs.get("candidate", ""),
            "retry_of": t.user_attrs.get("retry_of", ""),
        }  # fmt: skip
        for key in ("train_completed", "train_rms_e", "heldout_completed", "heldout_rms_e"):
            row[key] = sum(s[key] for s in seeds) / len(seeds) if seeds else math.nan
        row.update({f"param_{k}": v for k, v in t.params.items()})
        rows.append(row)
    return rows


def best_entry(study, base: dict, algo: str, n_timesteps: int) -> tuple[int, dict] | None:
    """(number, hyperparameter entry) of the best completed trial, or None."""
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not done:
        return None
    best = min(done, key=lambda t: t.value)
    return best.number, entry_from_params(base, best.params, algo, n_timesteps)
