"""Running the cases: every controller and agent on every case, serially, in processes or on Ray."""

from __future__ import annotations

import time

from .cases import ENV_IDS, MPPI_DEFAULTS, certify_case, path_length

# the compiled physics, the agents and matplotlib are imported in the functions that use
# them: rover-bench --help and a report from a saved CSV (--summary-from) need none of it


def agent_reads_target_speed(model_path: str) -> bool:
    """Whether the model was trained with ``target_speed_range`` (the speed observed)."""
    from agents.sb3_agents import run_config

    env_kwargs = run_config(model_path).get("env_kwargs") or {}
    return env_kwargs.get("target_speed_range") is not None


def agent_is_slip(model_path: str) -> bool:
    """Whether the model was trained on a slip-steering id (its run's config.yml; a model
    without one is taken for the default id, SlipSteerRover-v0)."""
    import rover_gym  # noqa: F401  (registers the ids)
    from agents.sb3_agents import run_config
    from rover_gym.envs.rover_env import steering_of

    return steering_of(run_config(model_path).get("env", "SlipSteerRover-v0")) == "slip"


PRETRAINED_IDS = {
    "slip": "SlipSteerRoverSlope-v0",
    "conventional": "ConventionalSteerRoverSlope-v0",
}


def run_benchmark(
    grid, model_path=None, progress=print, record: bool = True, mppi=MPPI_DEFAULTS,
    mppi_min_speed: float = 0.0, pretrained: bool = False, jobs: int = 1,
    ray: bool = False, address: str | None = None, terrain: str = "firm",
):  # fmt: skip
    """Run every controller (and the agents) on every (vehicle, scenario, speed).

    ``model_path`` is a trained SB3 model, or a list of them (one slip-steering and one
    conventional agent compare the two steering modes with learned controllers too); each
    runs as ``agent`` in the steering mode of the env it was trained on. ``pretrained``:
    also the shipped agents (:func:`agents.load_pretrained` of :data:`PRETRAINED_IDS`, the
    case's preset), as ``pretrained``. ``mppi`` holds the keyword arguments of the ``mppi``
    controller (None: leave it out); it runs on the cases of at least ``mppi_min_speed``
    (m/s) only (its cost grows with the number of steps). ``jobs`` > 1 runs the cases in
    that many processes; ``ray`` runs them as Ray tasks (one CPU each, retried when their
    worker dies) on this machine or the cluster at ``address``; every case is seeded and
    independent of the others, so the rows are the serial run's, in the same order.
    ``terrain``: ``"firm"`` or a soil preset name, the envs' ``terrain=`` (every row names
    it in its ``terrain`` column).

    Returns ``(rows, traces)``: one summary row per case and controller (with the case's
    certificate, :func:`certify_case`, and whether the controller is ``privileged``), and
    recorded trajectories of the first seed for plotting.
    """
    paths = (
        [] if model_path is None else [model_path] if isinstance(model_path, str) else model_path
    )
    modes = [("slip" if agent_is_slip(path) else "conventional") for path in paths]
    if len(set(modes)) < len(modes):
        raise ValueError("two models of one steering mode given; pass one per steering mode")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    setup = (tuple(paths), record, mppi, mppi_min_speed, pretrained, terrain)
    cases = [(setup, case) for case in grid]
    rows, traces = [], []
    start = time.time()
    if ray:
        results = ray_results(cases, address)
    elif jobs == 1:
        results = map(run_case, cases)
    else:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(jobs)
        results = pool.imap(run_case, cases)  # in the grid's order
    try:
        for k, ((vehicle, scenario, speed), (case_rows, case_traces)) in enumerate(
            zip(grid, results, strict=True), start=1
        ):
            rows += case_rows
            traces += case_traces
            progress(
                f"[{k}/{len(grid)}] {terrain}: {vehicle} {scenario.name} {speed:g} m/s "
                f"({time.time() - start:.0f} s)"
            )
    finally:
        if jobs > 1 and not ray:
            pool.terminate()
    return rows, traces


def ray_results(cases, address: str | None):
    """The cases' results from Ray tasks, in the grid's order (a generator: each is
    reported as soon as it and the ones before it are in)."""
    import ray

    from benchmarks.seeds import ray_session

    with ray_session(address):
        task = ray.remote(num_cpus=1, max_retries=2)(run_case)
        refs = [task.remote(case) for case in cases]
        for ref in refs:
            yield ray.get(ref)


_LOADED: dict = {}  # a process's agents, loaded once: (kind, key) -> (policy, reads speed)


def make_agent(kind: str, key):
    """An agent of this process: a trained model (``kind`` "agent", ``key`` its path) or a
    shipped one ("pretrained", (mode, vehicle)), with whether it observes the target speed."""
    if (kind, key) not in _LOADED:
        if kind == "agent":
            from agents.sb3_agents import load_agent

            _LOADED[kind, key] = (load_agent(key), agent_reads_target_speed(key))
        else:
            from agents.pretrained import load_pretrained

            agent = load_pretrained(PRETRAINED_IDS[key[0]], key[1])
            _LOADED[kind, key] = (agent, "target_speed_range" in agent.env_kwargs)
    return _LOADED[kind, key]


KEY_COLUMNS = ("vehicle", "terrain", "scenario", "speed", "mode", "controller")


def case_env(vehicle: str, scenario, speed: float, mode: str, terrain: str = "firm"):
    """``(env id, env kwargs, episode steps, env)`` of one case in one steering mode: the
    scenario's env at ``speed`` on ``terrain``, its episodes 1.5 times the path's length at
    the target speed plus 200 steps long."""
    import gymnasium as gym

    import rover_gym  # noqa: F401

    env_id = ENV_IDS[mode]
    kwargs = dict(scenario.env_kwargs, vehicle=vehicle, target_speed=speed)
    if terrain != "firm":
        kwargs["terrain"] = terrain
    env = gym.make(env_id, **kwargs)
    env.reset(seed=scenario.seeds[0])
    steps = int(1.5 * path_length(env) / (speed * env.unwrapped.cfg.control_dt)) + 200
    return env_id, kwargs, steps, gym.make(env_id, max_episode_steps=steps, **kwargs)


def case_row(key: dict, policy, env, seeds, certificate: dict, record: bool = False):
    """``(row, episodes)``: ``policy`` run on ``env`` for one episode per seed, summarised
    into a results row under ``key`` (:data:`KEY_COLUMNS`) with the case's certificate;
    ``record`` keeps the first episode's trajectory."""
    from agents.evaluation import run_episode, summarise

    episodes = [
        run_episode(env, policy, seed=s, record=record and i == 0) for i, s in enumerate(seeds)
    ]
    row = {
        **key,
        "privileged": bool(getattr(policy, "privileged", False)),
        **certificate,
        **summarise(episodes),
    }
    return row, episodes


def rerun_row(saved: dict) -> dict:
    """One row of a saved results CSV rerun with the current code: the same case, terrain
    and controller (a reference controller of the benchmark, not ``mppi``, whose settings
    the row does not hold, nor a learned agent), the same seeds, the uneven-terrain
    family's cases with its default settings (no slope preview); returns the new row."""
    from agents import make_controller
    from agents.controllers import CONTROLLERS

    from .cases import SCENARIOS, TERRAIN_SCENARIOS

    name = saved["controller"]
    if name not in CONTROLLERS or name == "mppi":
        raise ValueError(f"only the reference controllers' rows can be rerun, not {name!r}")
    known = SCENARIOS + TERRAIN_SCENARIOS
    scenario = next((sc for sc in known if sc.name == saved["scenario"]), None)
    if scenario is None:
        raise ValueError(f"unknown scenario {saved['scenario']!r}")
    speed = float(saved["speed"])
    _, _, _, env = case_env(saved["vehicle"], scenario, speed, saved["mode"], saved["terrain"])
    key = dict(zip(KEY_COLUMNS, (saved["vehicle"], saved["terrain"], scenario.name, speed,
                                 saved["mode"], name), strict=True))  # fmt: skip
    row, _ = case_row(
        key, make_controller(name, env), env, scenario.seeds, certify_case(env, scenario.seeds)
    )
    return row


def run_case(job) -> tuple[list, list]:
    """The rows and traces of one (vehicle, scenario, speed) case, both steering modes."""
    import gymnasium as gym

    from agents import controllers_for, make_controller

    (paths, record, mppi, mppi_min_speed, pretrained, terrain), (vehicle, scenario, speed) = job
    agents = {("slip" if agent_is_slip(p) else "conventional"): p for p in paths}
    rows, traces = [], []
    for mode in ENV_IDS:
        env_id, kwargs, steps, env = case_env(vehicle, scenario, speed, mode, terrain)
        certificate = certify_case(env, scenario.seeds)
        names = controllers_for(mode, privileged=False)
        policies = [(name, make_controller(name, env), env) for name in names]
        if mppi is not None and speed >= mppi_min_speed:
            policies.append(("mppi", make_controller("mppi", env, **mppi), env))
        learned = []
        if mode in agents:
            learned.append(("agent", *make_agent("agent", agents[mode])))
        if pretrained:
            learned.append(("pretrained", *make_agent("pretrained", (mode, vehicle))))
        for name, agent, reads_speed in learned:
            agent_env = env
            if reads_speed:  # its observation ends with the target speed: a range of one
                agent_env = gym.make(  # speed draws the same episodes as target_speed
                    env_id, max_episode_steps=steps, **kwargs, target_speed_range=(speed, speed)
                )  # fmt: skip
            policies.append((name, agent, agent_env))
        for name, policy, run_env in policies:
            key = dict(zip(KEY_COLUMNS, (vehicle, terrain, scenario.name, speed, mode, name),
                           strict=True))  # fmt: skip
            row, episodes = case_row(key, policy, run_env, scenario.seeds, certificate, record)
            rows.append(row)
            if record:  # the first seed's episode, its path and (uneven ground) its map
                ep = episodes[0]
                run_env.reset(seed=scenario.seeds[0])
                path = run_env.unwrapped.core.paths.path(0)
                traces.append(
                    {
                        **key,
                        "states": ep["states"],
                        "cross_track": ep["cross_track"],
                        "time": ep["time"],
                        "path_x": path.x,
                        "path_y": path.y,
                        "ground": run_env.unwrapped.episode_height_field(),
                    }
                )
    return rows, traces


# turns on the spot (slip steering only): heading changes (deg), flat ground and a slope
