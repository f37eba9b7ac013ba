"""Gymnasium environment ``dcee_abs/Braking-v0`` on top of :class:`~dcee_abs.env.BrakingEnv`.

Needs the ``gym`` extra (``pip install 'dcee-abs[gym]'``).  Importing this
module registers the environment::

    import gymnasium as gym
    import dcee_abs.gym_env                      # registers dcee_abs/Braking-v0
    env = gym.make("dcee_abs/Braking-v0", road="wet", v0=20.0)

(``gym.make("dcee_abs.gym_env:dcee_abs/Braking-v0")`` imports it for you.)

* Observation: the measurement ``[U, omega_f, omega_r]`` [m/s, rad/s, rad/s],
  a float64 ``Box`` of +-:data:`SPEED_LIMIT` (and the wheel speeds that go with
  it), far beyond any stop a car makes, noise included.
* Action: the brake torque on each front wheel as a fraction of ``u_max``, a
  ``Box`` ``[0, 1]`` of shape ``(1,)`` (values outside are clipped).
* Reward: per step, the front tyres' friction utilisation minus one
  (``|F_x| / (mu_peak F_z) - 1``, 0 at the peak of the friction curve), and a
  further ``-1`` while a front wheel is locked (see :mod:`dcee_abs.env`).
* ``terminated`` when the car has stopped (body speed at ``v_stop``),
  ``truncated`` at ``t_max``; ``info`` carries ``t``, ``k`` and, at the stop,
  ``stop_time_s`` and ``stop_distance_m``.
* Randomness: the sensors draw from ``self.np_random`` only, seeded through
  ``reset(seed=...)`` as Gymnasium does.
"""

from __future__ import annotations

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # pragma: no cover - depends on the environment
    raise ImportError("the Gymnasium environment needs gymnasium: "
                      "pip install 'dcee-abs[gym]'") from None

from .env import DT, MAX_SPEED, V_STOP, BrakingEnv

#: The registered id.
ENV_ID = "dcee_abs/Braking-v0"
#: Largest speed magnitude of the observation space [m/s].
SPEED_LIMIT = MAX_SPEED


class BrakingGymEnv(gymnasium.Env):
    """A straight-line ABS stop as a Gymnasium environment (module doc).

    Parameters
    ----------
    road : Road, Surface or str
        The road, e.g. ``"dry"`` or ``"dry->wet@0.5s"`` (default ``"dry"``).
    v0 : float
        Initial speed [m/s] (default 20).
    vehicle, sensors, dt, substep, v_stop, t_max
        As for :class:`~dcee_abs.env.BrakingEnv`.
    render_mode : None
        No rendering (plot a recorded episode with :mod:`dcee_abs.plots`).
    """

    metadata = {"render_modes": []}

    def __init__(self, road="dry", v0: float = 20.0, *, vehicle=None, sensors=None,
                 dt: float = DT, substep: float = 1e-4, v_stop: float = V_STOP,
                 t_max: float | None = None, render_mode=None) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: this environment does not render")
        self.render_mode = None
        self.braking = BrakingEnv(road, v0, vehicle=vehicle, sensors=sensors, dt=dt,
                                  substep=substep, v_stop=v_stop, t_max=t_max)
        if not self.braking.v0 < SPEED_LIMIT / 2:
            raise ValueError(f"initial speed {v0!r} m/s: the observation space holds up to "
                             f"{SPEED_LIMIT / 2:g} m/s")
        w = SPEED_LIMIT / self.braking.vehicle.R
        high = np.array([SPEED_LIMIT, w, w])
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        self.action_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        y, info = self.braking.reset(seed=self.np_random, options=options)
        return np.asarray(y, dtype=np.float64), info

    def step(self, action):
        fraction = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], 0.0, 1.0))
        y, reward, terminated, truncated, info = self.braking.step(fraction
                                                                   * self.braking.u_max)
        return np.asarray(y, dtype=np.float64), reward, terminated, truncated, info


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (done once, on import)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=BrakingGymEnv)


register()
