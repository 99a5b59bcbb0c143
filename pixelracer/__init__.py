"""pixelracer: a fast racing simulator and a vision-based RL racing agent.

Layers (each imports only those to its left): sim -> render -> env -> agent -> train -> analysis.
Importing pixelracer registers the Gymnasium ids pixelracer/Monza-v0, Tokyo-v0, Spa-v0 and Race-v0.
"""
__version__ = "0.1.0"


def make_vec(scenario="monza", num_envs=16, api="gymnasium", **kwargs):
    """A vector env of `num_envs` cars in one batched world; see `pixelracer.env.make_vec`.

    api="gymnasium" gives Gymnasium's VectorEnv, api="sb3" a Stable-Baselines3 VecEnv.
    """
    from .env import make_vec as _make_vec
    return _make_vec(scenario, num_envs, api=api, **kwargs)


def _register() -> None:
    try:
        from .env import register_envs
    except ImportError:  # gymnasium missing: the simulator still works
        return
    register_envs()


_register()
