"""mjlab's PPO runner config of the drumming task, from :class:`~robot_drummer.options.ppo.PPOOptions`."""

from __future__ import annotations

from mjlab.rl import RslRlModelCfg, RslRlOnPolicyRunnerCfg, RslRlPpoAlgorithmCfg

from robot_drummer.options.ppo import PPOOptions


def distribution_cfg(ppo: PPOOptions, seed: int) -> dict:
    """The actor's output head: rsl_rl's Gaussian, or its coloured-noise twin (``noise_beta`` > 0)."""
    gaussian = {"init_std": ppo.init_std, "std_type": "scalar"}
    if ppo.noise_beta == 0:
        return {"class_name": "GaussianDistribution", **gaussian}
    coloured = "robot_drummer.tasks.drumming.rl.noise:ColouredGaussianDistribution"
    return {"class_name": coloured, "beta": ppo.noise_beta, "seed": seed, **gaussian}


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
            distribution_cfg=distribution_cfg(ppo, seed),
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
