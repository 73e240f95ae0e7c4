"""The environment pages of the documentation site, generated from the envs themselves.

Each registered id gets one page: its registration (entry points, the keyword arguments
the id sets), its action and observation elements as the env's own layouts define them
(:class:`~rover_gym.envs.layout.ActionLayout`, :class:`~rover_gym.envs.layout.ObservationLayout`),
and the env class's docstring, which is the one definition of the keyword arguments,
rewards, starting state and episode end. ``python -m rover_gym.envs.docpages docs`` writes
them under ``docs/environments/``; a test fails when the files there differ from what
:func:`pages` makes of the code, so the pages cannot drift from it.
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path

import gymnasium as gym

import rover_gym  # noqa: F401  (registers the ids)
from rover_gym.files import write_text

from .rover_env import env_class

__all__ = ["env_page", "index_page", "pages", "documented_kwargs", "main"]

_KWARG_ROW = re.compile(r"^\s*\|\s*``(\w+)``\s*\|", re.MULTILINE)


def _env_class(env_id: str):
    return env_class(env_id)


def _spec(env_id: str):
    return gym.spec(env_id)


def documented_kwargs(env_id: str) -> list[str]:
    """The keyword arguments of the kwarg table in ``env_id``'s class docstring, in order."""
    return _KWARG_ROW.findall(_env_class(env_id).__doc__ or "")


def _markdown(doc: str) -> str:
    """The docstring as Markdown: ``x`` (reST literals) to `x`, the headings one level down."""
    text = inspect.cleandoc(doc)
    text = re.sub(r"``([^`]+?)``", r"`\1`", text)
    return re.sub(r"^## ", "### ", text, flags=re.MULTILINE)


def _cell(text) -> str:
    return str(text).replace("|", "\\|")


def env_page(env_id: str) -> str:
    """The Markdown page of one registered id."""

    spec = _spec(env_id)
    cls = _env_class(env_id)
    env = gym.make(env_id)
    try:
        core = env.unwrapped.core
        actions, observations = core.action_layout, core.obs_layout
        action_space, observation_space = env.action_space, env.observation_space
    finally:
        env.close()
    summary, _, body = _markdown(cls.__doc__).partition("\n")
    lines = [
        f"# {env_id}",
        "",
        summary.strip(),
        "",
        "| | |",
        "|---|---|",
        f"| entry point | `{spec.entry_point}` |",
        f"| vector entry point | `{spec.vector_entry_point}` |",
        f"| steering | `{cls.steering}` |",
        "| keyword arguments set by the id | "
        + (", ".join(f"`{k}={v!r}`" for k, v in spec.kwargs.items()) or "none")
        + " |",
        f"| max_episode_steps | {spec.max_episode_steps} |",
        f"| action space (defaults) | `{action_space}` |",
        f"| observation space (defaults) | `{observation_space}` |",
        "",
        "```python",
        "import gymnasium as gym",
        "import rover_gym  # registers the ids",
        "",
        f'env = gym.make("{env_id}")',
        "obs, info = env.reset(seed=0)",
        "obs, reward, terminated, truncated, info = env.step(env.action_space.sample())",
        "```",
        "",
        f"![{cls.steering} steering over generated terrain](../{cls.steering}_slope.webp)",
        "",
        f"(The {cls.steering}-steered Mars rover over generated terrain on a 10 degree mean "
        'slope, `terrain_profile={"mean_slope": 0.1745}`, driven by the steady-state '
        "feedforward controller; `python -m benchmarks.animate` draws it.)",
        "",
        "## Action elements (defaults)",
        "",
        "| index | name | scale at 1 | unit | meaning |",
        "|---|---|---|---|---|",
    ]
    for i, a in enumerate(actions.elements):
        lines.append(f"| {i} | `{a.name}` | {a.scale:.4g} | {a.unit} | {_cell(a.meaning)} |")
    lines += [
        "",
        "## Observation elements (defaults)",
        "",
        "`env.unwrapped.observation_names` lists the names; "
        "`env.unwrapped.observation_layout` the rest of this table.",
        "",
        "| index | name | scaling | unit | meaning |",
        "|---|---|---|---|---|",
    ]
    for i, o in enumerate(observations.elements):
        lines.append(f"| {i} | `{o.name}` | {_cell(o.scaling)} | {o.unit} | {_cell(o.meaning)} |")
    lines += ["", "## Reference", "", body.strip(), ""]
    return "\n".join(lines)


def index_page() -> str:
    """The environments' overview page: one row per registered id."""

    lines = [
        "# Environments",
        "",
        "Every id follows a reference path at a target speed; the ids differ in the steering",
        "(slip steering by differential drive forces, or steered wheels) and the ground (flat,",
        "or a side slope). Each page below is generated from the env itself: its docstring",
        "(keyword arguments, rewards, start, end of an episode) and its action and",
        "observation layouts.",
        "",
        "| id | steering | set by the id | page |",
        "|---|---|---|---|",
    ]
    for env_id in rover_gym.ENV_IDS:
        spec, cls = _spec(env_id), _env_class(env_id)
        kwargs = ", ".join(f"`{k}={v!r}`" for k, v in spec.kwargs.items()) or "-"
        lines.append(f"| `{env_id}` | {cls.steering} | {kwargs} | [{env_id}]({env_id}.md) |")
    lines += [
        "",
        'Vector envs: `gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`',
        "steps the N rovers as one batch of the same compiled core (Gymnasium's next-step",
        "autoreset; sub-env i seeded with seed + i, equal to N single envs);",
        "`rover_gym.envs.sb3.make_sb3_vec_env(id, N, seed=0)` is a Stable-Baselines3",
        "`VecEnv` over the same core.",
        "",
    ]
    return "\n".join(lines)


def pages() -> dict[str, str]:
    """{path under docs/: Markdown} of every environment page and the index."""

    out = {"environments/index.md": index_page()}
    for env_id in rover_gym.ENV_IDS:
        out[f"environments/{env_id}.md"] = env_page(env_id)
    return out


def main(argv=None) -> int:
    """``python -m rover_gym.envs.docpages OUT``: write the pages under OUT (``docs``)."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m rover_gym.envs.docpages OUT", file=sys.stderr)
        return 2

    for rel, text in pages().items():
        target = Path(argv[0]) / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        write_text(target, text)
        print(target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
