"""PPO hyperparameters of the drumming task (the paper's network; everything overridable).

``tasks/drumming/config/g1/rl_cfg.py`` turns :class:`PPOOptions` into mjlab's runner config.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from robot_drummer.errors import UsageError
from robot_drummer.options.fields import knob

Schedule = Literal["adaptive", "fixed"]
SCHEDULES: tuple[str, ...] = get_args(Schedule)

# With std 0.3 PPO's exploration drifted a cloned planner policy's F1 on rock-beat down to nothing; with 0.1 it
# climbed. Measured on older code: BENCHMARKS.md, "Defaults chosen by superseded measurements".
WARM_START_STD = 0.1


@dataclass
class PPOOptions:
    """PPO hyperparameters."""

    hidden_dims: tuple[int, ...] = knob((128, 64, 32), "hidden layer sizes of actor and critic")
    # With init std 1.0 the joint-acceleration penalty dwarfed the musical terms and the adaptive schedule held
    # the learning rate far below its start; std 0.3 with a fixed 3e-4 learned. Measured on older code:
    # BENCHMARKS.md, "Defaults chosen by superseded measurements".
    init_std: float = knob(
        0.3, f"initial action std ({WARM_START_STD:g} with warm-start guidance, so exploration keeps the clone)"
    )
    # The actor's output layer starts at zero, so its mean action is exactly 0 (with the
    # residual: the planner itself) and PPO starts from the guide's performance. Set by the
    # guidance (new_run_config), not a setting of its own.
    zero_init_mean: bool = knob(False, expose=False)
    # Critic warm-up: for the first N iterations PPO updates only the value function and
    # the actor stays as it starts (residual RL's burn-in: an untrained critic's
    # advantages would move a good guided actor at random).
    critic_warmup: int = knob(
        0, "update only the value function for the first N iterations, the actor as it starts (residual RL's burn-in)"
    )
    # Noise correlated over a stroke's steps (tasks/drumming/rl/noise.py). Off by default: on a residual with
    # --randomize it kept nominal timing worse than white noise (BENCHMARKS.md, "Robust residual RL").
    noise_beta: float = knob(
        0.0,
        "exploration noise with power spectrum 1/f^B over time (0: white, rsl_rl's; 0.5: Hollenstein et al."
        " 2024's best for PPO)",
        flag="noise-beta",
        metavar="B",
    )
    learning_rate: float = knob(3.0e-4, "learning rate", flag="lr")
    schedule: Schedule = knob("fixed", "learning-rate schedule")
    desired_kl: float = knob(0.01, "target KL divergence of the adaptive schedule")
    entropy_coef: float = knob(0.005, "entropy bonus coefficient")
    gamma: float = knob(0.99, "discount factor")
    lam: float = knob(0.95, "GAE lambda")
    num_steps_per_env: int = knob(24, "env steps per env and iteration")
    num_learning_epochs: int = knob(5, "epochs over each iteration's samples")
    num_mini_batches: int = knob(4, "mini-batches per epoch")
    clip_param: float = knob(0.2, "PPO clipping range")
    max_grad_norm: float = knob(1.0, "gradient norm clip")
    save_interval: int = knob(25, "checkpoint every N iterations")

    def validate(self) -> None:
        """Raise UsageError naming the first impossible setting."""
        if self.schedule not in SCHEDULES:
            raise UsageError(f"{self.schedule!r} is not one of {', '.join(SCHEDULES)}", "schedule")
        if not self.hidden_dims or min(self.hidden_dims) < 1:
            raise UsageError("must be positive layer sizes", "hidden_dims")
        for name in ("init_std", "learning_rate", "desired_kl", "num_steps_per_env", "num_learning_epochs"):
            if not getattr(self, name) > 0:
                raise UsageError("must be positive", name)
        for name in ("num_mini_batches", "clip_param", "max_grad_norm", "save_interval"):
            if not getattr(self, name) > 0:
                raise UsageError("must be positive", name)
        for name in ("critic_warmup", "entropy_coef", "noise_beta"):
            if getattr(self, name) < 0:
                raise UsageError("must be >= 0", name)
        if not (0 < self.gamma <= 1 and 0 <= self.lam <= 1):
            raise UsageError("must be in (0, 1]", "gamma" if not 0 < self.gamma <= 1 else "lam")
