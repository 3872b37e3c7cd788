"""Training entry: PPO (rsl_rl through mjlab) on a song, with run directories and resume.

A run directory holds everything needed to rebuild the exact environment:

    run.json          song source, task options, PPO config, seed, device, package version
    chain.npz         the ContactChain that was learned (exact score)
    model_<it>.pt     checkpoints (written atomically: temp file, then rename)
    events.out.*      TensorBoard logs (rsl_rl's writer)
    progress.csv      one row per iteration: env-steps/s, mean reward, training F1

``--resume RUN_DIR`` rebuilds the env from run.json/chain.npz, loads the last
checkpoint and continues for K more iterations, appending to the logs.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from robot_drummer import __version__
from robot_drummer.atomic import write_json
from robot_drummer.music.chain import ContactChain
from robot_drummer.task.env_cfg import TaskOptions

RUN_FILE = "run.json"
CHAIN_FILE = "chain.npz"
CKPT_RE = re.compile(r"model_(\d+)\.pt$")


@dataclass
class PPOOptions:
    """PPO hyperparameters (the paper's network; everything overridable)."""

    hidden_dims: tuple[int, ...] = (128, 64, 32)
    # Measured on CPU (BENCHMARKS.md): with init std 1.0 the joint-acceleration
    # penalty dwarfs the musical terms, and the adaptive schedule pins the
    # learning rate at 1e-5..4e-5; std 0.3 with a fixed 3e-4 learns.
    init_std: float = 0.3
    learning_rate: float = 3.0e-4
    schedule: str = "fixed"  # adaptive | fixed
    desired_kl: float = 0.01
    entropy_coef: float = 0.005
    gamma: float = 0.99
    lam: float = 0.95
    num_steps_per_env: int = 24
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    max_grad_norm: float = 1.0
    save_interval: int = 25


@dataclass
class RunConfig:
    song: str
    mapping: dict[str, str] | None = None
    merge_articulations: bool = False
    task: TaskOptions = field(default_factory=TaskOptions)
    ppo: PPOOptions = field(default_factory=PPOOptions)
    seed: int = 1
    device: str = "cpu"
    # Warm start: behaviour-clone the planner drummer into the actor before PPO.
    warm_start: bool = False
    bc_steps: int = 48  # env steps of planner demonstrations per env
    bc_epochs: int = 40
    version: str = __version__

    def to_json(self) -> dict:
        d = asdict(self)
        d["ppo"]["hidden_dims"] = list(self.ppo.hidden_dims)
        return d

    @classmethod
    def from_json(cls, d: dict) -> "RunConfig":
        d = dict(d)
        d["task"] = TaskOptions.from_dict(d["task"])
        ppo = dict(d["ppo"])
        ppo["hidden_dims"] = tuple(ppo["hidden_dims"])
        d["ppo"] = PPOOptions(**ppo)
        return cls(**d)


def runner_cfg(ppo: PPOOptions, seed: int, iterations: int):
    """mjlab's RslRlOnPolicyRunnerCfg for our PPO options."""
    from mjlab.rl import RslRlModelCfg, RslRlOnPolicyRunnerCfg, RslRlPpoAlgorithmCfg

    return RslRlOnPolicyRunnerCfg(
        seed=seed,
        actor=RslRlModelCfg(
            hidden_dims=tuple(ppo.hidden_dims),
            activation="elu",
            obs_normalization=True,
            distribution_cfg={"class_name": "GaussianDistribution", "init_std": ppo.init_std, "std_type": "scalar"},
        ),
        critic=RslRlModelCfg(hidden_dims=tuple(ppo.hidden_dims), activation="elu", obs_normalization=True),
        algorithm=RslRlPpoAlgorithmCfg(
            value_loss_coef=1.0,
            use_clipped_value_loss=True,
            clip_param=ppo.clip_param,
            entropy_coef=ppo.entropy_coef,
            num_learning_epochs=ppo.num_learning_epochs,
            num_mini_batches=ppo.num_mini_batches,
            learning_rate=ppo.learning_rate,
            schedule=ppo.schedule,
            gamma=ppo.gamma,
            lam=ppo.lam,
            desired_kl=ppo.desired_kl,
            max_grad_norm=ppo.max_grad_norm,
        ),
        experiment_name="robot_drummer",
        logger="tensorboard",
        upload_model=False,
        save_interval=ppo.save_interval,
        num_steps_per_env=ppo.num_steps_per_env,
        max_iterations=iterations,
    )


def latest_checkpoint(run_dir: Path) -> Path | None:
    ckpts = [(int(m.group(1)), p) for p in Path(run_dir).glob("model_*.pt") if (m := CKPT_RE.search(p.name))]
    return max(ckpts)[1] if ckpts else None


def load_run(run_dir: str | Path) -> tuple[RunConfig, ContactChain]:
    run_dir = Path(run_dir)
    if not (run_dir / RUN_FILE).is_file() or not (run_dir / CHAIN_FILE).is_file():
        raise FileNotFoundError(f"{run_dir}: not a Robot Drummer run directory (no {RUN_FILE}/{CHAIN_FILE})")
    cfg = RunConfig.from_json(json.loads((run_dir / RUN_FILE).read_text()))
    return cfg, ContactChain.load(run_dir / CHAIN_FILE)


def make_env(chain: ContactChain, task: TaskOptions, device: str, play: bool = False, quiet: bool = True, seed: int | None = None):
    """The mjlab env (wrapped for rsl_rl) of a chain."""
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.rl import RslRlVecEnvWrapper

    from robot_drummer.task.env_cfg import drumming_env_cfg

    cfg = drumming_env_cfg(chain, task, play=play)
    cfg.seed = seed
    with _quiet(quiet):
        env = ManagerBasedRlEnv(cfg=cfg, device=device)
    return RslRlVecEnvWrapper(env)


@contextlib.contextmanager
def _quiet(enabled: bool):
    """Silence mjlab/warp start-up chatter (manager tables, kernel compile lines)."""
    if not enabled:
        yield
        return
    import warp as wp

    old = wp.config.log_level
    wp.config.log_level = wp.LOG_WARNING
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            yield
    finally:
        wp.config.log_level = old


def _make_runner(env, cfg: RunConfig, run_dir: Path, iterations: int):
    from mjlab.rl import MjlabOnPolicyRunner

    class DrummerRunner(MjlabOnPolicyRunner):
        """mjlab's runner with atomic checkpoint writes."""

        def save(self, path: str, infos=None) -> None:
            tmp = path + ".tmp"
            super().save(tmp, infos)
            os.replace(tmp, path)

    agent = asdict(runner_cfg(cfg.ppo, cfg.seed, iterations))
    with _quiet(True):
        runner = DrummerRunner(env, agent, str(run_dir), cfg.device)
    return runner


def train(
    cfg: RunConfig,
    chain: ContactChain,
    run_dir: str | Path,
    iterations: int,
    resume: bool = False,
    progress: bool = True,
) -> dict:
    """Train (or resume) a run; returns the last iteration's stats."""
    import torch
    from tqdm import tqdm

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not resume:
        chain.save(run_dir / CHAIN_FILE)
        write_json(run_dir / RUN_FILE, cfg.to_json())
    torch.manual_seed(cfg.seed)
    t_start = time.time()
    env = make_env(chain, cfg.task, cfg.device, seed=cfg.seed)
    runner = _make_runner(env, cfg, run_dir, iterations)
    start_it = 0
    if resume:
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"{run_dir}: no checkpoint to resume from")
        with _quiet(True):
            runner.load(str(ckpt), map_location=cfg.device)
        start_it = runner.current_learning_iteration + 1
        runner.current_learning_iteration = start_it
    song_cmd = env.unwrapped.command_manager.get_term("song")
    if cfg.warm_start and not resume:
        bc = behaviour_clone(runner, env, chain, cfg)
        print(f"warm start: behaviour-cloned the planner on {bc['samples']} samples, action MSE {bc['mse_before']:.3f} → {bc['mse_after']:.3f}")
    song_cmd.pop_score()
    steps_per_it = cfg.ppo.num_steps_per_env * cfg.task.num_envs
    stats: dict = {}
    bar = tqdm(total=iterations, desc="train", unit="it", disable=not progress, dynamic_ncols=True)
    csv_path = run_dir / "progress.csv"
    t_last = time.time()
    logger = runner.logger
    original_log = logger.log

    def log_hook(**kw):
        nonlocal t_last
        with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl's per-iteration wall of text
            original_log(**kw)
        now = time.time()
        score = song_cmd.pop_score()
        it = kw["it"]
        mean_reward = float(sum(logger.rewbuffer) / len(logger.rewbuffer)) if len(logger.rewbuffer) else float("nan")
        stats.update(
            iteration=it,
            wall_s=round(now - t_start, 2),  # since this train() call began (env build and warm start included)
            env_steps=(it + 1) * steps_per_it,
            env_steps_per_s=steps_per_it / max(now - t_last, 1e-9),
            mean_reward=mean_reward,
            train_f1=score["f1"],
            train_precision=score["precision"],
            train_recall=score["recall"],
        )
        t_last = now
        if logger.writer is not None:
            logger.writer.add_scalar("Drumming/train_f1", score["f1"], it)
            logger.writer.add_scalar("Drumming/train_precision", score["precision"], it)
            logger.writer.add_scalar("Drumming/train_recall", score["recall"], it)
        with open(csv_path, "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(stats))
            if fh.tell() == 0:
                w.writeheader()
            w.writerow(stats)
        bar.set_postfix(
            {"steps/s": f"{stats['env_steps_per_s']:.0f}", "reward": f"{mean_reward:.2f}", "F1": f"{score['f1']:.3f}"}, refresh=False
        )
        bar.update(1)

    logger.log = log_hook
    try:
        with _quiet(True):
            runner.learn(num_learning_iterations=iterations, init_at_random_ep_len=False)
    finally:
        bar.close()
        env.close()
    return stats


def behaviour_clone(runner, env, chain: ContactChain, cfg: RunConfig) -> dict:
    """Fit the actor's mean action to the planner drummer's actions (warm start).

    Demonstrations come from the training env itself (segments, music state
    initialization) driven by the planner with small action noise, so the
    states cover what PPO will see. The observation normalizer is updated on
    the same data. Returns sample count and the action MSE before/after.
    """
    import torch
    from tensordict import TensorDict

    from robot_drummer.planner.plan import Planner

    base = env.unwrapped
    song = base.command_manager.get_term("song")
    plan = Planner(chain, cfg.task)
    actor = runner.alg.get_policy()
    gen = torch.Generator(device="cpu").manual_seed(cfg.seed)
    xs, ys = [], []
    with torch.inference_mode(), _quiet(True):
        obs = env.get_observations()
        for _ in range(cfg.bc_steps):
            target = torch.tensor(plan.action_at(song.step.cpu().numpy()), dtype=torch.float32, device=base.device)
            xs.append(obs["actor"].clone())
            ys.append(target.clone())
            actor.update_normalization(obs)
            noise = 0.05 * torch.randn(target.shape, generator=gen).to(base.device)
            obs, _, _, _ = env.step(target + noise)
        env.reset()  # PPO starts from fresh episodes (inside inference mode, like its rollouts)
    x = torch.cat(xs).to(cfg.device).clone()
    y = torch.cat(ys).to(cfg.device).clone()

    def mse() -> float:
        with torch.no_grad():
            return float(((actor(TensorDict({"actor": x}, batch_size=[len(x)])) - y) ** 2).mean())

    before = mse()
    opt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    batch = 512
    for _ in range(cfg.bc_epochs):
        perm = torch.randperm(len(x), generator=gen).to(x.device)
        for i in range(0, len(x), batch):
            idx = perm[i : i + batch]
            loss = ((actor(TensorDict({"actor": x[idx]}, batch_size=[len(idx)])) - y[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    return {"samples": len(x), "mse_before": before, "mse_after": mse()}
