"""Native MuJoCo rollouts: the play env in plain MuJoCo C on a thread pool (see :mod:`.env`)."""
