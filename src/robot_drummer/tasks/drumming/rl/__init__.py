"""RL pieces of the drumming task: the runner and planner behaviour cloning."""
