"""Run directories and the public API to rebuild what a run trained.

A run directory holds everything needed to rebuild the exact environment:

    run.json          format_version, song source(s), task options (the planner's PlannerParams among them), PPO
                      config, seed, device, package version
    chain.npz         the ContactChain that was learned (exact score); a multi-song run: its first song's
    chain_<i>.npz     a multi-song run: the chain of song i (i = 1, 2, …; ``songs`` in run.json lists them)
    model_<it>.pt     checkpoints (written atomically: temp file, then rename)
    model_best.pt     with eval_every > 0: the actor of the best full-song validation, best.json its scores
    events.out.*      TensorBoard logs (rsl_rl's writer)
    progress.csv      one row per iteration: env-steps/s, mean reward, training F1

:func:`load_run` reads run.json of any earlier format and upgrades it
(:data:`FORMAT_VERSION` is bumped here whenever the layout changes);
:func:`new_run_config` builds a new run's :class:`RunConfig` from a preset and the
settings the user changed. Reading run directories imports no simulator (the CLI
checks them first); :func:`make_env` (the training or play env of a chain on a backend), :func:`load_actor`
(the inference policy of a checkpoint) and :func:`quiet` (silences mjlab/warp
start-up chatter) import it when called.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import re
from collections.abc import Generator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from robot_drummer import __version__
from robot_drummer.errors import UsageError
from robot_drummer.options.evaluate import Backend, check_backend, default_backend
from robot_drummer.options.fields import apply, knob
from robot_drummer.options.ppo import WARM_START_STD, PPOOptions
from robot_drummer.options.presets import DEFAULT_PRESET, PRESETS, PresetName
from robot_drummer.options.task import TaskOptions

if TYPE_CHECKING:
    from robot_drummer.mdp.layout import LayoutPlan
    from robot_drummer.music.chain import ContactChain
    from robot_drummer.options.perturb import Perturbation

RUN_FILE = "run.json"
CHAIN_FILE = "chain.npz"
CKPT_RE = re.compile(r"model_(\d+)\.pt$")
# 1: the first run directories (no format_version field); 2: format_version added;
# 3: task.planner_timing (runs before it were guided by the open-loop planner);
# 4: songs (every song of the run; multi-song runs store chain_<i>.npz for song i >= 1);
# 5: warm start is task.guidance = "warm-start" (was the flag warm_start);
# 6: task.planner, every PlannerParams field (was task.planner_timing, the others at their defaults);
# 7: backend (the runs before it trained on mjlab);
# 8: task.planner.edge_margin (the planner of earlier runs landed strikes nearest the MIDI onset only);
# 9: command (the command line that wrote the run; "" before);
# 10: task.planner.dynamics (the planner of earlier runs played one intensity);
# 11: preset (the named configuration the run started from; earlier runs recorded only its values: null).
# 12: task.randomize_latency is the largest latency drawn (steps), was a switch (0…round(randomize));
#     task.history_steps (0 before).
# 13: task.plan_lead (0 before), task.observe_tracking (off before); with task.history_steps the
#     planner_targets term shows its history too
#     (a format-12 residual run with a history observed the current targets only: it no longer loads).
FORMAT_VERSION = 13


class RunDirError(UsageError, FileNotFoundError):
    """A run directory (or a checkpoint in it) that is missing or unreadable."""


@dataclass
class RunConfig:
    song: str = knob(expose=False)  # the first (for a one-song run: the) song
    # The preset (options.presets) under the settings given; its values are the task's and PPO's below.
    preset: PresetName | None = knob(
        DEFAULT_PRESET, "the named configuration the run starts from (the settings given win over its values)"
    )
    mapping: dict[str, str] | None = knob(None, expose=False)  # the note → drum mapping the songs were read with
    merge_articulations: bool = knob(False, "keep every articulation of a drum (default: the most frequent only)")
    task: TaskOptions = knob(default_factory=TaskOptions, flag_format="{}")
    ppo: PPOOptions = knob(default_factory=PPOOptions, flag_format="{}")
    seed: int = knob(1, "random seed of PPO and the envs")
    device: str = knob("cpu", expose=False)  # "cpu" or "cuda:N"
    # The one --backend of every command (train, evaluate, play, bench): unset, the device decides.
    backend: Backend = knob(
        "native",
        "simulator: native (plain MuJoCo on a thread pool; CPU only) or mjlab (MuJoCo Warp; CPU or CUDA)",
        shown="native on --device cpu, mjlab on cuda",
    )
    # Warm start (task.guidance "warm-start"): planner demonstrations behaviour-cloned before PPO.
    bc_steps: int = knob(48, "warm start: env steps of planner demonstrations per env")
    bc_epochs: int = knob(40, "warm start: behaviour-cloning epochs")
    # Full-song validation every N iterations, the best actor kept as model_best.pt (0: off).
    eval_every: int = knob(
        25,
        "play the whole song with the deterministic actor before PPO and every N iterations (native backend;"
        " counts in the wall-clock budget), keep the best as model_best.pt (0: off)",
    )
    songs: list[str] = knob(default_factory=list, expose=False)  # every song the policy trains on (default: [song])
    command: str = knob("", expose=False)  # the command line that wrote the run ("" when not known)
    version: str = knob(__version__, expose=False)
    format_version: int = knob(FORMAT_VERSION, expose=False)

    def __post_init__(self) -> None:
        if not self.songs:
            self.songs = [self.song]
        if self.songs[0] != self.song:
            raise ValueError(f"songs[0] ({self.songs[0]}) must be the run's song ({self.song})")

    def validate(self) -> None:
        """Raise UsageError naming the first impossible setting (``task.num_envs``, ``eval_every``, …)."""
        for name, part in (("task", self.task), ("ppo", self.ppo)):
            try:
                part.validate()
            except UsageError as exc:
                raise exc.within(name) from None
        if self.eval_every < 0:
            raise UsageError("must be >= 0", "eval_every")
        check_backend(self.backend, self.device)
        if self.task.full_kit:
            raise UsageError(
                "full: training on the full kit is not built; the planner plays it"
                " (play/evaluate --policy planner --kit full)",
                "task.drum_kit",
            )
        for name in ("bc_steps", "bc_epochs"):
            if getattr(self, name) < 1:
                raise UsageError("must be >= 1", name)

    def to_json(self) -> dict:
        d = asdict(self)
        d["ppo"]["hidden_dims"] = list(self.ppo.hidden_dims)
        return d

    @classmethod
    def from_json(cls, d: dict) -> RunConfig:
        d = upgrade_run_json(d)
        d["task"] = TaskOptions.from_dict(d["task"])
        ppo = dict(d["ppo"])
        ppo["hidden_dims"] = tuple(ppo["hidden_dims"])
        d["ppo"] = PPOOptions(**ppo)
        return cls(**d)


def upgrade_run_json(d: dict) -> dict:
    """run.json of any earlier format → the current format (a new dict)."""
    d = dict(d)
    version = int(d.get("format_version", 1))
    if version > FORMAT_VERSION:
        raise ValueError(
            f"run.json has format_version {version}; this robot-drummer ({__version__}) reads up to {FORMAT_VERSION}"
        )
    if version == 1:  # identical fields, the version was implicit
        version = 2
    if version == 2:  # the planner that guided (and that replays) these runs timed its strokes open-loop
        d["task"] = {**d["task"], "planner_timing": d["task"].get("planner_timing", "open-loop")}
        version = 3
    if version == 3:  # one song per run
        d["songs"] = [d["song"]] if "song" in d else []
        version = 4
    if version == 4:  # the warm start flag became a guidance
        if d.pop("warm_start", False):
            d["task"] = {**d["task"], "guidance": "warm-start"}
        version = 5
    if version == 5:  # the planner's timing became one field of the planner's params
        task = dict(d["task"])
        task["planner"] = {"timing": task.pop("planner_timing", "open-loop")}
        d["task"] = task
        version = 6
    if version == 6:  # every run trained on mjlab's env
        d["backend"] = d.get("backend", "mjlab")
        version = 7
    if version == 7:  # their guide and their planner replay chose landings without an edge margin
        task = cast(dict[str, Any], dict(d["task"]))
        task["planner"] = {"edge_margin": 0, **task.get("planner", {})}
        d["task"] = task
        version = 8
    if version == 8:  # what wrote them was not recorded
        d["command"] = d.get("command", "")
        version = 9
    if version == 9:  # their guide and their planner replay were velocity-blind
        task = cast(dict[str, Any], dict(d["task"]))
        task["planner"] = {"dynamics": False, **task.get("planner", {})}
        d["task"] = task
        version = 10
    if version == 10:  # their preset's values are recorded, not its name
        d["preset"] = d.get("preset")
        version = 11
    if version == 11:  # the latency switch drew 0…round(randomize) steps
        task = cast(dict[str, Any], dict(d["task"]))
        on = bool(task.get("randomize_latency", False))
        task["randomize_latency"] = round(float(task.get("randomize", 0.0))) if on else 0
        d["task"] = task
        version = 12
    if version == 12:  # no plan lead (its default)
        task = d.get("task", {})
        if task.get("guidance") == "residual" and task.get("history_steps", 0) > 0:
            raise ValueError("a format-12 residual run with a history: its observation (planner_targets without "
                             "their history) is no longer built; train it again")  # fmt: skip
        version = 13
    d["format_version"] = version
    return d


BEST_CHECKPOINT = "model_best.pt"
BEST_FILE = "best.json"


def read_best(run_dir: str | Path) -> dict[str, Any] | None:
    """best.json of a run: the scores behind model_best.pt (None when the run kept no best checkpoint)."""
    run_dir = Path(run_dir)
    if not (run_dir / BEST_FILE).is_file() or not (run_dir / BEST_CHECKPOINT).is_file():
        return None
    return json.loads((run_dir / BEST_FILE).read_text())


def resolve_checkpoint(run_dir: str | Path, checkpoint: str | None = None) -> Path:
    """The checkpoint a command plays: ``None`` → model_best.pt if the run kept one, else the latest;
    ``best``, ``latest``; ``N`` → model_N.pt; a file name in the run directory, or a path.

    Raises :class:`RunDirError` (one line, naming the setting ``checkpoint``) when there is no such checkpoint.
    """
    run_dir = Path(run_dir)
    if checkpoint is None or checkpoint == "latest":
        ckpt = (run_dir / BEST_CHECKPOINT) if checkpoint is None and read_best(run_dir) else latest_checkpoint(run_dir)
        if ckpt is None:
            raise RunDirError(f"{run_dir}: has no checkpoint (model_*.pt)")
        return ckpt
    if checkpoint == "best":
        ckpt = run_dir / BEST_CHECKPOINT
    elif re.fullmatch(r"\d+", checkpoint):
        ckpt = run_dir / f"model_{checkpoint}.pt"
    elif (run_dir / checkpoint).is_file():
        ckpt = run_dir / checkpoint
    else:
        ckpt = Path(checkpoint)
    if not ckpt.is_file():
        raise RunDirError(f"{checkpoint}: no such checkpoint ({ckpt})", "checkpoint")
    return ckpt


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The checkpoint with the highest iteration in ``run_dir`` (None if there is none)."""
    ckpts = [(int(m.group(1)), p) for p in Path(run_dir).glob("model_*.pt") if (m := CKPT_RE.search(p.name))]
    return max(ckpts)[1] if ckpts else None


def chain_file(i: int) -> str:
    """File name of song i's chain in a run directory (song 0: chain.npz, as in one-song runs)."""
    return CHAIN_FILE if i == 0 else f"chain_{i}.npz"


def save_chains(run_dir: Path, chains: list[ContactChain]) -> None:
    for i, c in enumerate(chains):
        c.save(run_dir / chain_file(i))


def load_run(run_dir: str | Path) -> tuple[RunConfig, ContactChain]:
    """(config, chain) of a run directory — of a multi-song run, its first song's (see :func:`load_run_chains`).

    :class:`RunDirError` names what is wrong.
    """
    run_dir = Path(run_dir)
    if not (run_dir / RUN_FILE).is_file() or not (run_dir / CHAIN_FILE).is_file():
        raise RunDirError(f"{run_dir}: not a Robot Drummer run directory (no {RUN_FILE}/{CHAIN_FILE})")
    from robot_drummer.music.chain import ContactChain  # numpy: only once there is a run to read

    try:
        cfg = RunConfig.from_json(json.loads((run_dir / RUN_FILE).read_text()))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise RunDirError(f"{run_dir / RUN_FILE}: unreadable run configuration ({exc})") from None
    return cfg, ContactChain.load(run_dir / CHAIN_FILE)


def load_run_chains(run_dir: str | Path) -> tuple[RunConfig, list[ContactChain]]:
    """(config, the chain of every song in ``cfg.songs`` order) of a run directory."""
    run_dir = Path(run_dir)
    cfg, first = load_run(run_dir)
    from robot_drummer.music.chain import ContactChain

    chains = [first]
    for i in range(1, len(cfg.songs)):
        path = run_dir / chain_file(i)
        if not path.is_file():
            raise RunDirError(f"{run_dir}: {path.name} (the chain of {cfg.songs[i]}) is missing")
        chains.append(ContactChain.load(path))
    return cfg, chains


@contextlib.contextmanager
def quiet(enabled: bool = True) -> Generator[None, None, None]:
    """Silence mjlab/warp start-up chatter (manager tables, kernel compile lines) on stdout."""
    if not enabled:
        yield
        return
    import warp as wp

    old = wp.config.log_level
    wp.config.log_level = wp.LOG_WARNING
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        wp.config.log_level = old


def make_env(
    chain: ContactChain | Sequence[ContactChain],
    task: TaskOptions,
    device: str = "cpu",
    play: bool = False,
    seed: int | None = None,
    plan: LayoutPlan | None = None,
    *,
    backend: Backend = "mjlab",
    num_envs: int | None = None,
    nthread: int | None = None,
    perturbation: Perturbation | None = None,
    progress: bool = False,
    worlds: Sequence[Perturbation] | None = None,
):
    """The env of a chain (several: a multi-song training env) on a backend, from a run's options:
    the one place that builds a training or play env.

    * ``mjlab`` (MuJoCo Warp on ``device``): the mjlab env of ``make_drumming_env_cfg`` wrapped for
      rsl_rl (``RslRlVecEnvWrapper``; :class:`~robot_drummer.evaluate.rollout.MjlabPlayEnv` plays it);
    * ``native`` (plain MuJoCo on a pool of ``nthread`` threads, default all cores):
      :class:`~robot_drummer.native.env.NativeTrainEnv`, with ``play``
      :class:`~robot_drummer.native.env.NativePlayEnv`.

    ``play``: whole-song rollouts of one chain from rest (no rewards, no resets). ``num_envs``: the
    envs (play: the rollouts; default ``task.num_envs``). ``seed``: of the envs (play on native:
    default 0). ``plan``: the planner data the env needs (:func:`~robot_drummer.mdp.episode.plan_for_env`);
    computed here (``progress``: with a bar; minutes on a long song with a cold cache) when the options
    need one and none is given. ``perturbation``: play on native: the world (default: the nominal one);
    ``worlds``: play on native, instead: rollout r in ``worlds[r % W]``.
    """
    from robot_drummer.mdp.episode import plan_for_env

    if (perturbation is not None or worlds) and not (play and backend == "native"):
        raise ValueError("a perturbation is a native play env's world")
    if plan is None:
        plan = plan_for_env(chain, task, play=play, progress=progress)
    if backend == "native":
        from robot_drummer.music.chain import ContactChain
        from robot_drummer.native.env import NativePlayEnv, NativeTrainEnv

        if not play:
            return NativeTrainEnv(chain, task, plan=plan, seed=seed, nthread=nthread, num_envs=num_envs)
        if not isinstance(chain, ContactChain):
            raise ValueError("a play env plays one chain")
        return NativePlayEnv(
            chain,
            task,
            task.num_envs if num_envs is None else num_envs,
            nthread=nthread,
            plan=plan,
            progress=progress,
            perturbation=perturbation,
            seed=0 if seed is None else seed,
            worlds=worlds,
        )
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.rl import RslRlVecEnvWrapper

    from robot_drummer.tasks.drumming.drumming_env_cfg import make_drumming_env_cfg

    if num_envs is not None:
        task = task.replace(num_envs=num_envs)
    cfg = make_drumming_env_cfg(chain, task, play=play, plan=plan, seed=seed or 0)
    cfg.seed = seed
    with quiet():
        env = ManagerBasedRlEnv(cfg=cfg, device=device)
    return RslRlVecEnvWrapper(env)


def make_runner(env, cfg: RunConfig, run_dir: str | Path, iterations: int):
    """The drumming runner for a run (constructing it writes nothing; logging starts in learn())."""
    from robot_drummer.tasks.drumming.config.g1.rl_cfg import unitree_g1_drumming_ppo_runner_cfg
    from robot_drummer.tasks.drumming.rl.runner import DrummerRunner

    agent = asdict(unitree_g1_drumming_ppo_runner_cfg(cfg.ppo, cfg.seed, iterations))
    with quiet():
        runner = DrummerRunner(env, agent, str(run_dir), cfg.device)
    if cfg.ppo.zero_init_mean:
        zero_output_layer(runner.alg.get_policy())
    runner.critic_warmup = cfg.ppo.critic_warmup
    return runner


def zero_output_layer(actor) -> None:
    """Zero the weights and bias of the actor MLP's last linear layer: its mean action is 0."""
    import torch

    last = [m for m in actor.mlp.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()


def make_actor(ppo: PPOOptions, obs_dim: int, num_actions: int):
    """The rsl_rl actor (MLP + observation normalizer + Gaussian head) as the runner builds it."""
    import torch
    from rsl_rl.utils import resolve_callable
    from tensordict import TensorDict

    from robot_drummer.tasks.drumming.config.g1.rl_cfg import unitree_g1_drumming_ppo_runner_cfg

    actor_cfg = asdict(unitree_g1_drumming_ppo_runner_cfg(ppo))["actor"]
    actor_cls = resolve_callable(actor_cfg.pop("class_name"))
    for opt in ("cnn_cfg", "distribution_cfg"):  # as MjlabOnPolicyRunner: None-valued options are absent
        if actor_cfg.get(opt) is None:
            actor_cfg.pop(opt, None)
    if actor_cfg.get("rnn_type") is None:
        for opt in ("rnn_type", "rnn_hidden_dim", "rnn_num_layers"):
            actor_cfg.pop(opt, None)
    example = TensorDict({"actor": torch.zeros(1, obs_dim)}, batch_size=[1])
    return actor_cls(example, {"actor": ["actor"]}, "actor", num_actions, **actor_cfg)


def load_actor(run_dir: str | Path, obs_dim: int, device: str = "cpu", checkpoint: str | Path | None = None):
    """(trained actor with its observation normalizer, checkpoint path) of a run — no env needed (its
    action size is the run's ``TaskOptions.action_dim``).

    Call it as ``actor(TensorDict({"actor": obs}), stochastic_output=...)``; ``checkpoint`` as
    :func:`resolve_checkpoint` reads it (default: the best, else the latest).
    """
    import torch

    run_dir = Path(run_dir)
    cfg, _ = load_run(run_dir)
    ckpt = resolve_checkpoint(run_dir, None if checkpoint is None else str(checkpoint))
    actor = make_actor(cfg.ppo, obs_dim, cfg.task.action_dim)
    actor.load_state_dict(torch.load(ckpt, map_location=device, weights_only=False)["actor_state_dict"])
    return actor.to(device).eval(), ckpt


def new_run_config(
    song: str,
    task: TaskOptions | None = None,
    ppo: PPOOptions | None = None,
    preset: str = DEFAULT_PRESET,
    changes: Mapping[str, Any] | None = None,
    **run: Any,
) -> RunConfig:
    """The RunConfig of a new run, as ``robot-drummer train`` and experiment specs build it.

    ``preset`` (``options.presets.PRESETS``, recorded as ``RunConfig.preset``): its values are set on
    ``task`` and ``ppo`` (default: the dataclass defaults); then the dotted ``changes``
    (``{"task.tolerance_steps": 1, "task.rewards.restrike": -0.5, "ppo.learning_rate": 1e-3}``,
    what the user set) win over both. The guidance (``task.guidance``) decides two PPO
    settings the user did not set: warm start explores with std :data:`WARM_START_STD`
    (``ppo.init_std``), and the residual's actor starts with a zero output layer
    (``PPOOptions.zero_init_mean``: PPO starts from the planner itself). The device decides the
    backend the user did not set: native on the CPU, mjlab on CUDA.
    ``run``: the other RunConfig fields (seed, device, mapping, songs, …).
    UsageError names the first impossible setting (dotted from the RunConfig).
    """
    changes = dict(changes or {})
    preset = changes.pop("preset", preset)  # the train flag --preset: a setting like the others
    if preset not in PRESETS:
        raise UsageError(f"{preset!r} is not one of {', '.join(PRESETS)}", "preset")
    named = cast(PresetName, preset)
    base = RunConfig(song=song, preset=named, task=task or TaskOptions(), ppo=ppo or PPOOptions(), **run)
    cfg = apply(base, {**PRESETS[preset].values, **changes})
    if "backend" not in changes:
        cfg.backend = default_backend(cfg.device)
    guidance = cfg.task.guidance
    if guidance == "warm-start" and "ppo.init_std" not in changes:
        cfg.ppo = dataclasses.replace(cfg.ppo, init_std=WARM_START_STD)
    if guidance == "residual":
        cfg.ppo = dataclasses.replace(cfg.ppo, zero_init_mean=True)
    cfg.validate()
    return cfg
