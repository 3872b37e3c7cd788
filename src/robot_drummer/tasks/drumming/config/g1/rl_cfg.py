"""PPO configuration of the drumming task (the paper's network; everything overridable)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from mjlab.rl import RslRlModelCfg, RslRlOnPolicyRunnerCfg, RslRlPpoAlgorithmCfg

Schedule = Literal["adaptive", "fixed"]

# Measured (BENCHMARKS.md): with std 0.3 PPO's exploration drifts a cloned
# planner policy from F1 0.82 to 0 on rock-beat; with 0.1 it climbs to 1.0.
WARM_START_STD = 0.1


@dataclass
class PPOOptions:
    """PPO hyperparameters."""

    hidden_dims: tuple[int, ...] = (128, 64, 32)
    # Measured on CPU (BENCHMARKS.md): with init std 1.0 the joint-acceleration
    # penalty dwarfs the musical terms, and the adaptive schedule pins the
    # learning rate at 1e-5..4e-5; std 0.3 with a fixed 3e-4 learns.
    init_std: float = 0.3
    # The actor's output layer starts at zero, so its mean action is exactly 0 (with the
    # residual: the planner itself) and PPO starts from the guide's performance.
    zero_init_mean: bool = False
    # Critic warm-up: for the first N iterations PPO updates only the value function and
    # the actor stays as it starts (residual RL's burn-in: an untrained critic's
    # advantages would move a good guided actor at random).
    critic_warmup: int = 0
    learning_rate: float = 3.0e-4
    schedule: Schedule = "fixed"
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


def unitree_g1_drumming_ppo_runner_cfg(
    ppo: PPOOptions | None = None, seed: int = 1, iterations: int = 1500
) -> RslRlOnPolicyRunnerCfg:
    """mjlab's RslRlOnPolicyRunnerCfg for the drumming task (the paper: 1500 iterations)."""
    ppo = ppo or PPOOptions()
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
